"""Check isopanel's nested stock sheets with ezdxf and shapely, independently
of the Rust code that wrote them.

Usage: python check_sheets.py MANIFEST.json

The manifest is a JSON object:
  out            the run's output directory (holds cut/, sheets/)
  sheet_mm       [W, H] of a sheet
  edge_margin_mm least distance from a part to a sheet edge
  gap_mm         spacing_mm + kerf_mm: least distance between two parts
  rotation       "90" or "free"
  allow_mirror   whether a part may be placed mirrored
  panels         ids of the panels that must be on a sheet, each exactly once
  unfit          ids of the panels that must be on no sheet (default [])

Checks, on sheets/nesting.json and every sheets/sheet-NNN.dxf:
  - the sheet files are sheet-001 … sheet-N, N = nesting.json's "sheets";
    every file opens, ezdxf's audit reports no errors and made no fixes,
    $INSUNITS is 4 (mm) and $EXTMIN/$EXTMAX enclose the CUT outlines;
  - every panel of `panels` appears exactly once in nesting.json, no panel
    of `unfit` appears, and each sheet holds as many CUT outlines as
    nesting.json puts on it;
  - congruence: the CUT outline of cut/<panel>.dxf moved by nesting.json's
    p' = R(rotation_deg)·S·p + translate_mm (S mirrors y if "mirrored")
    is, vertex by vertex within 0.01 mm (up to the starting vertex and the
    direction), one CUT outline of its sheet; mirrored only if allowed,
    rotations multiples of 90° under "90"; the DRILL circles and LABEL
    texts of the cut file land on the sheet likewise (centres within 0.01
    mm, same radii, same texts);
  - no two parts overlap, and any two are at least gap_mm - 0.01 apart
    (shapely distance between the CUT polygons);
  - every part lies inside the sheet minus edge_margin_mm (-0.01 tolerance);
  - every LABEL text box (insert point, rotation, 0.75 · height per
    character wide, height high) lies inside its part's CUT outline and
    clear of its DRILL circles.
Prints one line per sheet and a last line with the figures; exits 1 if any
check failed.
"""

import glob
import json
import math
import os
import sys

import ezdxf
from shapely.affinity import rotate, translate
from shapely.geometry import Point, Polygon, box

TOL = 0.01


def cut_outlines(msp):
    return [[tuple(p) for p in e.get_points("xy")] for e in msp.query('LWPOLYLINE[layer=="CUT"]')]


def circles(msp):
    return [(tuple(c.dxf.center)[:2], c.dxf.radius) for c in msp.query('CIRCLE[layer=="DRILL"]')]


def texts(msp):
    out = []
    for t in msp.query('TEXT[layer=="LABEL"]'):
        ins = tuple(t.dxf.insert)[:2]
        out.append((t.dxf.text, ins, t.dxf.height, t.dxf.get("rotation", 0.0)))
    return out


def move(p, place):
    x, y = p
    if place["mirrored"]:
        y = -y
    th = math.radians(place["rotation_deg"])
    c, s = math.cos(th), math.sin(th)
    tx, ty = place["translate_mm"]
    return (c * x - s * y + tx, s * x + c * y + ty)


def same_loop(a, b):
    """Largest vertex distance if loops a and b are the same points up to
    the starting vertex and direction, else None."""
    n = len(a)
    if n != len(b) or n == 0:
        return None
    best = None
    for j in range(n):
        if math.dist(a[0], b[j]) > TOL:
            continue
        for step in (1, -1):
            worst = 0.0
            for i in range(n):
                d = math.dist(a[i], b[(j + step * i) % n])
                worst = max(worst, d)
                if worst > TOL:
                    break
            if worst <= TOL and (best is None or worst < best):
                best = worst
    return best


def text_box(ins, height, rot, value):
    w = 0.75 * height * len(value)
    r = box(ins[0], ins[1], ins[0] + w, ins[1] + height)
    return rotate(r, rot, origin=ins, use_radians=False)


def open_doc(path, problems):
    doc = ezdxf.readfile(path)
    auditor = doc.audit()
    if auditor.has_errors:
        problems.append(f"{path}: audit errors {[e.message for e in auditor.errors][:3]}")
    if auditor.fixes:
        problems.append(f"{path}: {len(auditor.fixes)} audit fixes")
    if doc.header.get("$INSUNITS") != 4:
        problems.append(f"{path}: $INSUNITS = {doc.header.get('$INSUNITS')}, want 4 (mm)")
    msp = doc.modelspace()
    lo, hi = doc.header.get("$EXTMIN"), doc.header.get("$EXTMAX")
    for loop in cut_outlines(msp):
        for p in loop:
            if not all(lo[a] - 1e-9 <= p[a] <= hi[a] + 1e-9 for a in range(2)):
                problems.append(f"{path}: CUT point {p} outside $EXTMIN/$EXTMAX {lo} {hi}")
                break
    return msp


def main():
    m = json.load(open(sys.argv[1]))
    out = m["out"]
    W, H = m["sheet_mm"]
    margin = m["edge_margin_mm"]
    gap = m["gap_mm"]
    problems = []
    nest = json.load(open(os.path.join(out, "sheets", "nesting.json")))
    n = nest["sheets"]
    files = sorted(glob.glob(os.path.join(out, "sheets", "sheet-*.dxf")))
    want_files = [os.path.join(out, "sheets", f"sheet-{k:03d}.dxf") for k in range(1, n + 1)]
    if files != want_files:
        problems.append(f"sheet files {[os.path.basename(f) for f in files]}, want sheet-001 … sheet-{n:03d}")
    seen = {}
    for p in nest["parts"]:
        seen[p["panel"]] = seen.get(p["panel"], 0) + 1
    for pid in m["panels"]:
        if seen.get(pid, 0) != 1:
            problems.append(f"panel {pid} appears {seen.get(pid, 0)} times in nesting.json")
    for pid in m.get("unfit", []):
        if pid in seen:
            problems.append(f"panel {pid} fits no sheet but is in nesting.json")
    extra = set(seen) - set(m["panels"])
    if extra:
        problems.append(f"nesting.json has unknown panels {sorted(extra)}")

    usable = box(margin - TOL, margin - TOL, W - margin + TOL, H - margin + TOL)
    min_gap = math.inf
    worst_congruence = 0.0
    checked_labels = 0
    area = 0.0
    for k, path in enumerate(want_files, start=1):
        if not os.path.exists(path):
            continue
        sheet_problems = []
        msp = open_doc(path, sheet_problems)
        loops = cut_outlines(msp)
        sheet_circles = circles(msp)
        sheet_texts = texts(msp)
        on = [p for p in nest["parts"] if p["sheet"] == k]
        if len(loops) != len(on):
            sheet_problems.append(f"{len(loops)} CUT outlines, nesting.json puts {len(on)} parts here")
        used = set()
        parts = []  # (panel, polygon, circles, texts)
        for place in on:
            pid = place["panel"]
            if place["mirrored"] and not m["allow_mirror"]:
                sheet_problems.append(f"{pid} is mirrored, which the stock does not allow")
            if m["rotation"] == "90":
                q = place["rotation_deg"] / 90.0
                if abs(q - round(q)) > 1e-9:
                    sheet_problems.append(f"{pid} turned by {place['rotation_deg']}°, not a multiple of 90°")
            cmsp = open_doc(os.path.join(out, "cut", f"{pid}.dxf"), sheet_problems)
            cloops = cut_outlines(cmsp)
            if len(cloops) != 1:
                sheet_problems.append(f"cut/{pid}.dxf has {len(cloops)} CUT outlines")
                continue
            moved = [move(p, place) for p in cloops[0]]
            match = None
            for j, loop in enumerate(loops):
                if j in used:
                    continue
                d = same_loop(moved, loop)
                if d is not None:
                    match = j
                    worst_congruence = max(worst_congruence, d)
                    break
            if match is None:
                sheet_problems.append(f"{pid}: its cut/ outline moved by nesting.json matches no CUT outline of the sheet")
                continue
            used.add(match)
            poly = Polygon(loops[match])
            if not poly.is_valid:
                sheet_problems.append(f"{pid}: the CUT outline is not a simple polygon")
            area += poly.area
            # Its holes and labels, moved: each must be on the sheet.
            mine_c = []
            for c, r in circles(cmsp):
                mc = move(c, place)
                hit = [sc for sc in sheet_circles if math.dist(sc[0], mc) <= TOL and abs(sc[1] - r) <= 1e-6]
                if not hit:
                    sheet_problems.append(f"{pid}: drill hole at {c} is not on the sheet at {mc}")
                mine_c.append((mc, r))
            mine_t = []
            for value, ins, h, _rot in texts(cmsp):
                mi = move(ins, place)
                hit = [t for t in sheet_texts if t[0] == value and math.dist(t[1], mi) <= TOL and abs(t[2] - h) <= 1e-6]
                if not hit:
                    sheet_problems.append(f"{pid}: label {value!r} is not on the sheet at {mi}")
                else:
                    mine_t.append(hit[0])
            parts.append((pid, poly, mine_c, mine_t))
        for pid, poly, mine_c, mine_t in parts:
            if not usable.contains(poly):
                b = poly.bounds
                sheet_problems.append(f"{pid} (bounds {tuple(round(v, 3) for v in b)}) is not inside the sheet minus the {margin} mm margin")
            for value, ins, h, rot in mine_t:
                tb = text_box(ins, h, rot, value)
                checked_labels += 1
                if not poly.buffer(TOL).contains(tb):
                    sheet_problems.append(f"{pid}: label {value!r} leaves its CUT outline")
                for c, r in mine_c:
                    if tb.intersects(Point(c).buffer(r, quad_segs=32)):
                        sheet_problems.append(f"{pid}: label {value!r} covers the drill hole at {c}")
        for i in range(len(parts)):
            for j in range(i + 1, len(parts)):
                a, b = parts[i][1], parts[j][1]
                if a.intersects(b):
                    sheet_problems.append(f"{parts[i][0]} and {parts[j][0]} overlap")
                    continue
                d = a.distance(b)
                min_gap = min(min_gap, d)
                if d < gap - TOL:
                    sheet_problems.append(f"{parts[i][0]} and {parts[j][0]} are {d:.4f} mm apart, want >= {gap} mm")
        if sheet_problems:
            print(f"FAIL {path}: " + "; ".join(sheet_problems[:10]))
            problems.extend(sheet_problems)
        else:
            print(f"ok   {path}: {len(parts)} parts, utilisation {100 * sum(p[1].area for p in parts) / (W * H):.1f} %")
    util = area / (n * W * H) if n else 0.0
    gap_text = f"{min_gap:.3f}" if min_gap < math.inf else "-"
    print(
        f"ezdxf {ezdxf.__version__}: {n} sheets, {len(nest['parts'])} parts, utilisation {100 * util:.1f} %, "
        f"least gap {gap_text} mm, worst congruence {worst_congruence:.2e} mm, {checked_labels} labels, "
        f"{len(problems)} problems"
    )
    sys.exit(1 if problems else 0)


if __name__ == "__main__":
    main()
