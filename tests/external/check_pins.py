"""Check the locating pins of an isopanel run, from its output files only.

Usage: python check_pins.py MANIFEST.json

The manifest is {"runs": [run, ...]}; each run:
  dir             the run's output directory
  pin_diameter    fabrication.pin_diameter_mm
  half_thickness  half of fabrication.panel_thickness_mm
  tol             how close (mm) a carried blank hole must land to its mold hole
  molds           [{"id", "panels": [panel ids]}] of the curved molds

Per mold: molds/<id>/holes.csv has exactly the header
hole,x_mm,y_mm,z_mm,diameter_mm,depth_mm,panels; at most 2 + ceil(n / 4)
holes for n panels; no hole circle touches any panel's trim outline (read
from the setup sheets molds/<id>/setup/<panel>.dxf, layer TRIM) and every
hole lies inside the mold outline (layer OUTLINE).
Per panel: cut/<panel>.dxf has two DRILL circles of the pin diameter, outside
the trim line (the largest closed MARK polyline) and inside the blank
outline (CUT). Each blank hole is carried onto the mold independently of
isopanel's own code: the flattening -> on-mold map is rebuilt from
panels/<panel>-flat.obj (in the cut file's frame) and
panels/<panel>-on-mold.obj (barycentric in the flat grid's triangle holding
the point, or the affine extension of the nearest triangle), the model ->
STL motion is fitted (Umeyama, with scale) from the on-mold grid's boundary
to the setup sheet's 3-D trim line (TRIM_3D), the flat boundary must turn
the same way as the 3-D trim line seen from above (the cut file shows the
part from above as it lies on its mold), the point is wrapped onto the mold
STL (the foot on the plane of the STL facet nearest to it, raised by half the
panel thickness along that facet's normal) and its (x, y) must lie within `tol` of
a hole of holes.csv that lists the panel.
Prints one line per mold and per panel failing, the figures, exits 1 on any
failure.
"""

import csv
import glob
import json
import math
import sys

import ezdxf
import numpy as np
import trimesh
from shapely.geometry import Point, Polygon

HEADER = ["hole", "x_mm", "y_mm", "z_mm", "diameter_mm", "depth_mm", "panels"]


def read_obj_grid(path):
    rows = cols = None
    verts, quads = [], []
    for line in open(path):
        if line.startswith("# structured quad grid:"):
            w = line.split()
            rows, cols = int(w[4]), int(w[7])
        elif line.startswith("v "):
            verts.append([float(x) for x in line.split()[1:4]])
        elif line.startswith("f "):
            quads.append([int(x.split("/")[0]) - 1 for x in line.split()[1:5]])
    return rows, cols, np.array(verts), quads


def boundary_loop(rows, cols):
    idx = lambda i, j: i * cols + j
    loop = [idx(0, j) for j in range(cols)]
    loop += [idx(i, cols - 1) for i in range(1, rows)]
    loop += [idx(rows - 1, j) for j in range(cols - 2, -1, -1)]
    loop += [idx(i, 0) for i in range(rows - 2, 0, -1)]
    return loop


def umeyama(src, dst):
    """s, R, t with dst ~ s R src + t."""
    mu_s, mu_d = src.mean(0), dst.mean(0)
    a, b = src - mu_s, dst - mu_d
    u, sig, vt = np.linalg.svd(b.T @ a / len(src))
    d = np.eye(3)
    if np.linalg.det(u @ vt) < 0:
        d[2, 2] = -1
    r = u @ d @ vt
    s = np.trace(np.diag(sig) @ d) / (a ** 2).sum(1).mean()
    return s, r, mu_d - s * r @ mu_s


def carry(f, flat, on_mold, quads):
    """Flat point f (2-D) -> on-mold point (3-D, model units): barycentric in
    the flat triangle holding f, else the affine map of the nearest one."""
    q = np.array(quads)
    tris = np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]])
    p = flat[tris][:, :, :2]
    e1, e2, r = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0], f - p[:, 0]
    det = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    u = (r[:, 0] * e2[:, 1] - r[:, 1] * e2[:, 0]) / det
    v = (e1[:, 0] * r[:, 1] - e1[:, 1] * r[:, 0]) / det
    # Distance from f to each triangle: 0 inside, else to the nearest edge.
    def seg(a, b):
        ab = b - a
        t = np.clip(((f - a) * ab).sum(1) / (ab * ab).sum(1), 0, 1)
        return np.linalg.norm(f - (a + t[:, None] * ab), axis=1)
    dist = np.minimum(np.minimum(seg(p[:, 0], p[:, 1]), seg(p[:, 1], p[:, 2])), seg(p[:, 2], p[:, 0]))
    inside = (u >= 0) & (v >= 0) & (u + v <= 1)
    dist[inside] = 0.0
    k = int(np.argmin(dist))
    o = on_mold[tris[k]]
    return o[0] + u[k] * (o[1] - o[0]) + v[k] * (o[2] - o[0]), dist[k]


def layer_polys(msp, layer):
    return [Polygon(e.get_points("xy")) for e in msp.query(f'LWPOLYLINE[layer=="{layer}"]')]


def check_run(run):
    problems = []
    d = run["dir"]
    dia = run["pin_diameter"]
    r = 0.5 * dia
    half = run["half_thickness"]
    worst, tabs, sides = 0.0, [], []
    for mold in run["molds"]:
        mid, panels = mold["id"], mold["panels"]
        with open(f"{d}/molds/{mid}/holes.csv", newline="") as fh:
            rows = list(csv.reader(fh))
        if rows[0] != HEADER:
            problems.append(f"{mid}: holes.csv header {rows[0]}")
            continue
        holes = [
            dict(id=h[0], x=float(h[1]), y=float(h[2]), z=float(h[3]),
                 dia=float(h[4]), depth=float(h[5]), panels=h[6].split(";"))
            for h in rows[1:]
        ]
        bound = 2 + math.ceil(len(panels) / 4)
        if len(holes) > bound:
            problems.append(f"{mid}: {len(holes)} holes for {len(panels)} panels, more than {bound}")
        trims, trims3, outline = {}, {}, None
        for pid in panels:
            msp = ezdxf.readfile(f"{d}/molds/{mid}/setup/{pid}.dxf").modelspace()
            t = layer_polys(msp, "TRIM")
            if len(t) != 1:
                problems.append(f"{mid}/{pid}: {len(t)} trim outlines on its setup sheet")
                continue
            trims[pid] = t[0]
            outline = layer_polys(msp, "OUTLINE")[0]
            t3 = list(msp.query('POLYLINE[layer=="TRIM_3D"]'))
            if len(t3) != 1 or not t3[0].is_3d_polyline or not t3[0].is_closed:
                problems.append(f"{mid}/{pid}: {len(t3)} closed 3-D trim lines on its setup sheet")
                continue
            trims3[pid] = np.array([tuple(v.dxf.location) for v in t3[0].vertices])
        for h in holes:
            disc = Point(h["x"], h["y"]).buffer(h["dia"] / 2)
            for pid, t in trims.items():
                if disc.intersects(t):
                    problems.append(f"{mid}: hole {h['id']} lies under the trimmed part of {pid}")
            if outline is not None and not outline.contains(disc):
                problems.append(f"{mid}: hole {h['id']} is not inside the mold outline")
            if h["dia"] != dia:
                problems.append(f"{mid}: hole {h['id']} diameter {h['dia']}")
        # The milled top of the mold's blocks: their upward facets (the pin
        # holes' walls and the cut faces are vertical).
        blocks = sorted(glob.glob(f"{d}/molds/{mid}/{mid}-B*.stl"))
        if not blocks:
            problems.append(f"{mid}: no block STL in molds/{mid}/")
            continue
        mesh = trimesh.util.concatenate([trimesh.load(b) for b in blocks])
        up = mesh.face_normals[:, 2] > 0.5
        tops, top_normals = mesh.triangles[up], mesh.face_normals[up]
        centres = tops.mean(axis=1)
        for pid in panels:
            doc = ezdxf.readfile(f"{d}/cut/{pid}.dxf")
            msp = doc.modelspace()
            circles = list(msp.query('CIRCLE[layer=="DRILL"]'))
            if len(circles) != 2:
                problems.append(f"{pid}: {len(circles)} DRILL circles, want 2")
                continue
            marks = [p for p, e in zip(layer_polys(msp, "MARK"), msp.query('LWPOLYLINE[layer=="MARK"]')) if e.closed]
            if not marks or pid not in trims3:
                problems.append(f"{pid}: no trim line (closed MARK) on its cut file or no 3-D trim line")
                continue
            trim_flat = max(marks, key=lambda p: p.area)
            cut = layer_polys(msp, "CUT")[0]
            tabs.append(cut.area / trim_flat.buffer(0).area)
            trim3 = trims3[pid]
            rows_, cols_, flat, quads = read_obj_grid(f"{d}/panels/{pid}-flat.obj")
            _, _, on_mold, _ = read_obj_grid(f"{d}/panels/{pid}-on-mold.obj")
            loop = boundary_loop(rows_, cols_)
            if len(loop) != len(trim3):
                problems.append(f"{pid}: boundary {len(loop)} points, TRIM {len(trim3)}")
                continue
            # The cut file shows the part as seen from above on its mold:
            # the flat boundary and the trim line seen from above turn the
            # same way (not mirrored).
            def turn(xy):
                x, y = xy[:, 0], xy[:, 1]
                return float((x * np.roll(y, -1) - np.roll(x, -1) * y).sum())
            if turn(flat[loop]) * turn(trim3) <= 0:
                problems.append(f"{pid}: the cut file shows the part from its mold's side (mirrored)")
            sides.append(turn(flat[loop]) > 0)
            s, rot, t = umeyama(on_mold[loop], trim3)
            for c in circles:
                f = np.array([c.dxf.center.x, c.dxf.center.y])
                disc = Point(f).buffer(c.dxf.radius)
                if abs(c.dxf.radius - r) > 1e-9:
                    problems.append(f"{pid}: DRILL radius {c.dxf.radius}")
                if disc.intersects(trim_flat):
                    problems.append(f"{pid}: blank hole at {f} inside its trim outline")
                if not cut.contains(disc):
                    problems.append(f"{pid}: blank hole at {f} not inside its blank outline")
                p_model, _ = carry(f, flat, on_mold, quads)
                p = s * rot @ p_model + t
                # The facet nearest (by centre) and the foot on its plane:
                # the milled surface is smooth, its facets small.
                k = int(np.argmin(((centres - p) ** 2).sum(1)))
                n = top_normals[k]
                foot = p - np.dot(p - tops[k][0], n) * n
                mid_surface = foot + half * n
                near = min(holes, key=lambda h: math.hypot(h["x"] - mid_surface[0], h["y"] - mid_surface[1]))
                e = math.hypot(near["x"] - mid_surface[0], near["y"] - mid_surface[1])
                worst = max(worst, e)
                if e > run["tol"] or pid not in near["panels"]:
                    problems.append(
                        f"{pid}: blank hole {f} lands at {mid_surface[:2]}, {e:.3f} mm from "
                        f"mold hole {near['id']} (panels {near['panels'][:3]}...)"
                    )
        print(f"mold {mid}: {len(holes)} holes for {len(panels)} panels (bound {bound})")
    info = f"carried blank holes land within {worst:.4f} mm of their mold holes"
    if tabs:
        info += f"; blank area / trim area max {max(tabs):.3f}"
    info += f"; {len(sides)} parts seen from above"
    return problems, info


def main():
    manifest = json.load(open(sys.argv[1]))
    failed = 0
    for run in manifest["runs"]:
        try:
            problems, info = check_run(run)
        except Exception as e:
            problems, info = [f"{type(e).__name__}: {e}"], ""
        if problems:
            failed += 1
            print(f"FAIL {run['dir']}: " + "\n  ".join(problems[:20]))
        else:
            print(f"ok   {run['dir']}: {info}")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
