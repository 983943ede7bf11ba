"""Check isopanel DXF files with ezdxf, an independent DXF reader.

Usage: python check_dxf.py MANIFEST.json

The manifest is a JSON object {"dxf": [entry, ...]}; each entry:
  path          the DXF file
  cut           number of closed outlines expected on layer CUT (default 1)
  trim          number of closed outlines expected on layer TRIM (default 0)
  trim_3d       number of closed 3-D polylines expected on layer TRIM_3D (default 0)
  outline       number of closed outlines expected on layer OUTLINE (default 0)
  drill         number of CIRCLEs expected on layer DRILL (default 0)
  labels_apart  true: no two TEXT boxes on LABEL overlap (boxes measured by
                ezdxf.bbox, compared with shapely)
  labels        texts that must appear on layer LABEL (default [])
  edge_lengths  optional: the 3-D panel boundary edge lengths in outline order
                (the closing edge last); the CUT outline's edge lengths must match
  l_err         tolerance for edge_lengths: ||L' - L|| / ||L|| <= l_err (+1e-12)
                (the CUT outline starts at the boundary's first vertex; it may
                run in either direction, CUT's winding is checked by "part")
  part          true: a cut file. Only the layers CUT, DRILL, MARK, LABEL
                (declared and used); CUT is one closed counter-clockwise
                LWPOLYLINE; no polyline segment shorter than 0.01 mm; every
                entity inside CUT's bounding box + 0.01 mm; $EXTMIN/$EXTMAX
                equal to the true extents within 0.01 mm; every TEXT box
                (width 0.75 x height per character, rotated) inside the CUT
                polygon, clear of every DRILL circle and of each other; the
                bounding box is the minimum-area rectangle (area within
                1e-6, shapely), long side along X
  marks         number of closed MARK polylines expected (with "part")

Checks every file: it opens, ezdxf's audit reports no errors and made no
fixes on load (a file a reader has to repair is not clean), $INSUNITS is 4
(millimetres), $EXTMIN/$EXTMAX enclose the geometry, outlines are closed.
Prints one line per file and exits 1 if any check failed.
"""

import json
import math
import sys

import ezdxf
from ezdxf import bbox
from shapely.geometry import Point, Polygon, box

PART_LAYERS = {"CUT", "DRILL", "MARK", "LABEL"}
MIN_SEGMENT = 0.01
TOL = 0.01
FIGURES = []  # per cut file checked: (outside, shortest, labels)


def text_box(t):
    """The TEXT's box as isopanel estimates it: 0.75 x height per character."""
    h = t.dxf.height
    w = 0.75 * h * len(t.dxf.text)
    a = math.radians(t.dxf.rotation)
    c, s = math.cos(a), math.sin(a)
    x, y = t.dxf.insert.x, t.dxf.insert.y
    return Polygon([(x + c * u - s * v, y + s * u + c * v) for u, v in ((0, 0), (w, 0), (w, h), (0, h))])


def check_part(doc, msp, entry, problems):
    """The cut-file checks ("part" in the module doc); returns figures."""
    declared = {l.dxf.name for l in doc.layers} - {"0", "Defpoints"}
    if declared - PART_LAYERS:
        problems.append(f"layers {sorted(declared - PART_LAYERS)} declared in a cut file")
    used = {e.dxf.layer for e in msp}
    if used - PART_LAYERS:
        problems.append(f"entities on layers {sorted(used - PART_LAYERS)}")
    cut = [e for e in msp if e.dxf.layer == "CUT"]
    if len(cut) != 1 or cut[0].dxftype() != "LWPOLYLINE" or not cut[0].closed:
        problems.append(f"CUT holds {[e.dxftype() for e in cut]}, want one closed LWPOLYLINE")
        return {}
    pts = [tuple(p) for p in cut[0].get_points("xy")]
    poly = Polygon(pts)
    n = len(pts)
    area2 = sum(pts[k][0] * pts[(k + 1) % n][1] - pts[(k + 1) % n][0] * pts[k][1] for k in range(n))
    if area2 <= 0:
        problems.append("CUT runs clockwise")
    if not poly.is_valid:
        problems.append("CUT is self-intersecting")
    x0, y0, x1, y1 = poly.bounds
    shortest = math.inf
    for e in msp.query("LWPOLYLINE"):
        q = [tuple(p) for p in e.get_points("xy")]
        m = len(q)
        for k in range(m if e.closed else m - 1):
            shortest = min(shortest, math.dist(q[k], q[(k + 1) % m]))
    if shortest < MIN_SEGMENT:
        problems.append(f"a segment of {shortest:.3g} mm, shorter than {MIN_SEGMENT} mm")
    # Every entity's points and the true extents.
    outside = 0.0
    ext = [math.inf, math.inf, -math.inf, -math.inf]

    def take(x, y):
        nonlocal outside
        outside = max(outside, x0 - x, x - x1, y0 - y, y - y1)
        ext[0], ext[1] = min(ext[0], x), min(ext[1], y)
        ext[2], ext[3] = max(ext[2], x), max(ext[3], y)

    circles = list(msp.query('CIRCLE[layer=="DRILL"]'))
    for e in msp:
        kind = e.dxftype()
        if kind == "LWPOLYLINE":
            for x, y in e.get_points("xy"):
                take(x, y)
        elif kind == "CIRCLE":
            c, r = e.dxf.center, e.dxf.radius
            take(c.x - r, c.y - r)
            take(c.x + r, c.y + r)
        elif kind == "TEXT":
            for x, y in text_box(e).exterior.coords:
                take(x, y)
        else:
            problems.append(f"a {kind} in a cut file")
    if outside > TOL:
        problems.append(f"an entity {outside:.3f} mm outside CUT's bounding box")
    lo, hi = doc.header.get("$EXTMIN"), doc.header.get("$EXTMAX")
    off = max(abs(lo[0] - ext[0]), abs(lo[1] - ext[1]), abs(hi[0] - ext[2]), abs(hi[1] - ext[3]))
    if off > TOL or abs(lo[2]) > TOL or abs(hi[2]) > TOL:
        problems.append(f"$EXTMIN/$EXTMAX {lo} {hi}, true extents {ext}")
    texts = list(msp.query('TEXT[layer=="LABEL"]'))
    discs = [Point(c.dxf.center.x, c.dxf.center.y).buffer(c.dxf.radius, 64) for c in circles]
    boxes = [text_box(t) for t in texts]
    for i in range(len(boxes)):
        for j in range(i + 1, len(boxes)):
            if boxes[i].intersects(boxes[j]):
                problems.append(f"labels {texts[i].dxf.text!r} and {texts[j].dxf.text!r} overlap")
    for t in texts:
        b = text_box(t)
        if not poly.contains(b):
            problems.append(f"label {t.dxf.text!r} not inside CUT")
        if any(b.intersects(d) for d in discs):
            problems.append(f"label {t.dxf.text!r} over a DRILL hole")
    for c in circles:
        if not poly.contains(Point(c.dxf.center.x, c.dxf.center.y).buffer(c.dxf.radius, 64)):
            problems.append("a DRILL hole not inside CUT")
    rect = poly.minimum_rotated_rectangle
    w, h = x1 - x0, y1 - y0
    if w * h > rect.area * (1 + 1e-6):
        problems.append(f"bounding box {w:.2f} x {h:.2f} is not the minimum-area rectangle ({rect.area:.1f})")
    if w < h:
        problems.append(f"long side along Y ({w:.2f} x {h:.2f})")
    if "marks" in entry:
        closed = [e for e in msp.query('LWPOLYLINE[layer=="MARK"]') if e.closed]
        if len(closed) != entry["marks"]:
            problems.append(f"{len(closed)} closed MARK polylines, want {entry['marks']}")
    FIGURES.append((outside, shortest, len(texts)))
    return {"outside": outside, "shortest": shortest, "labels": len(texts), "size": (w, h)}


def outlines(msp, layer):
    """Closed-flag, 3-D flag and (x, y[, z]) points of the polylines on a layer."""
    out = []
    for e in msp.query(f'LWPOLYLINE[layer=="{layer}"]'):
        out.append((e.closed, False, [tuple(p) for p in e.get_points("xy")]))
    for e in msp.query(f'POLYLINE[layer=="{layer}"]'):
        pts = [tuple(v.dxf.location) for v in e.vertices]
        out.append((e.is_closed, e.is_3d_polyline, pts))
    return out


def check(entry):
    problems = []
    doc = ezdxf.readfile(entry["path"])
    auditor = doc.audit()
    if auditor.has_errors:
        problems.append(f"audit errors: {[e.message for e in auditor.errors]}")
    if auditor.fixes:
        problems.append(f"{len(auditor.fixes)} audit fixes: {[e.message for e in auditor.fixes][:3]}")
    if doc.header.get("$INSUNITS") != 4:
        problems.append(f"$INSUNITS = {doc.header.get('$INSUNITS')}, want 4 (mm)")
    msp = doc.modelspace()
    lo = doc.header.get("$EXTMIN")
    hi = doc.header.get("$EXTMAX")
    for layer, want, want_3d in (
        ("CUT", entry.get("cut", 1), False),
        ("TRIM", entry.get("trim", 0), False),
        ("TRIM_3D", entry.get("trim_3d", 0), True),
        ("OUTLINE", entry.get("outline", 0), False),
    ):
        got = outlines(msp, layer)
        if len(got) != want:
            problems.append(f"{len(got)} outlines on {layer}, want {want}")
        for closed, is3d, pts in got:
            if not closed:
                problems.append(f"an outline on {layer} is not closed")
            if len(pts) < 3:
                problems.append(f"an outline on {layer} has {len(pts)} points")
            if want_3d and not is3d:
                problems.append(f"the outline on {layer} is not a 3-D polyline")
            for p in pts:
                for a in range(len(p)):
                    if not (lo[a] - 1e-9 <= p[a] <= hi[a] + 1e-9):
                        problems.append(f"point {p} outside $EXTMIN/$EXTMAX {lo} {hi}")
                        break
    circles = msp.query('CIRCLE[layer=="DRILL"]')
    if len(circles) != entry.get("drill", 0):
        problems.append(f"{len(circles)} circles on DRILL, want {entry.get('drill', 0)}")
    texts = [t.dxf.text for t in msp.query('TEXT[layer=="LABEL"]')]
    if entry.get("labels_apart", False):
        boxes = []
        for t in msp.query('TEXT[layer=="LABEL"]'):
            e = bbox.extents([t])
            boxes.append((t.dxf.text, box(e.extmin.x, e.extmin.y, e.extmax.x, e.extmax.y)))
        for i in range(len(boxes)):
            for j in range(i + 1, len(boxes)):
                if boxes[i][1].intersects(boxes[j][1]):
                    problems.append(f"labels {boxes[i][0]!r} and {boxes[j][0]!r} overlap")
    for label in entry.get("labels", []):
        if label not in texts:
            problems.append(f"label {label!r} missing on LABEL (have {texts})")
    stats = ""
    if entry.get("part", False):
        f = check_part(doc, msp, entry, problems)
        if f:
            stats += (
                f" part {f['size'][0]:.1f}x{f['size'][1]:.1f} outside_bbox {f['outside']:.3g}"
                f" shortest {f['shortest']:.4g} labels {f['labels']}"
            )
    if "edge_lengths" in entry:
        cut = outlines(msp, "CUT")
        want = entry["edge_lengths"]
        if cut:
            pts = cut[0][2]
            n = len(pts)
            got = [math.dist(pts[k][:2], pts[(k + 1) % n][:2]) for k in range(n)]
            # Backwards from the same first vertex: edges n-1, ..., 0.
            back = got[::-1]
            if n == len(want) and sum((g - w) ** 2 for g, w in zip(back, want)) < sum(
                (g - w) ** 2 for g, w in zip(got, want)
            ):
                got = back
            if n != len(want):
                problems.append(f"CUT outline has {n} edges, the panel boundary {len(want)}")
            else:
                num = math.sqrt(sum((g - w) ** 2 for g, w in zip(got, want)))
                den = math.sqrt(sum(w * w for w in want))
                rel = num / den
                worst = max(abs(g - w) / w for g, w in zip(got, want))
                stats = f" outline L-err {rel:.3e} (max edge {worst:.3e})"
                if rel > entry["l_err"] + 1e-12:
                    problems.append(
                        f"outline edge lengths differ from the panel's: {rel:.3e} > L-err {entry['l_err']:.3e}"
                    )
    return problems, f"{len(auditor.fixes)} load fixes, {len(circles)} drill" + stats


def main():
    manifest = json.load(open(sys.argv[1]))
    failed = 0
    for entry in manifest["dxf"]:
        try:
            problems, info = check(entry)
        except Exception as e:  # unreadable file: a failure, not a crash
            problems, info = [f"{type(e).__name__}: {e}"], ""
        if problems:
            failed += 1
            print(f"FAIL {entry['path']}: " + "; ".join(problems))
        else:
            print(f"ok   {entry['path']}: {info}")
    if FIGURES:
        print(
            f"cut files {len(FIGURES)}: max outside bbox {max(f[0] for f in FIGURES):.3g} mm, "
            f"shortest segment {min(f[1] for f in FIGURES):.4g} mm, "
            f"labels per part {min(f[2] for f in FIGURES)}..{max(f[2] for f in FIGURES)}"
        )
    print(f"ezdxf {ezdxf.__version__} checked {len(manifest['dxf'])} files, {failed} bad")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
