"""Check isopanel DXF files with ezdxf, an independent DXF reader.

Usage: python check_dxf.py MANIFEST.json

The manifest is a JSON object {"dxf": [entry, ...]}; each entry:
  path          the DXF file
  cut           number of closed outlines expected on layer CUT (default 1)
  trim          number of closed outlines expected on layer TRIM (2-D or 3-D, default 0)
  trim_3d       true if the TRIM outline(s) must be 3-D polylines (default false)
  outline       number of closed outlines expected on layer OUTLINE (default 0)
  drill         number of CIRCLEs expected on layer DRILL (default 0)
  labels_apart  true: no two TEXT boxes on LABEL overlap (boxes measured by
                ezdxf.bbox, compared with shapely)
  labels        texts that must appear on layer LABEL (default [])
  edge_lengths  optional: the 3-D panel boundary edge lengths in outline order
                (the closing edge last); the CUT outline's edge lengths must match
  l_err         tolerance for edge_lengths: ||L' - L|| / ||L|| <= l_err (+1e-12)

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
from shapely.geometry import box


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
        ("TRIM", entry.get("trim", 0), entry.get("trim_3d", False)),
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
    if "edge_lengths" in entry:
        cut = outlines(msp, "CUT")
        want = entry["edge_lengths"]
        if cut:
            pts = cut[0][2]
            n = len(pts)
            got = [math.dist(pts[k][:2], pts[(k + 1) % n][:2]) for k in range(n)]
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
    print(f"ezdxf {ezdxf.__version__} checked {len(manifest['dxf'])} files, {failed} bad")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
