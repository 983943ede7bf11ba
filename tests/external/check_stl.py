"""Check isopanel mold STL files with trimesh, an independent mesh library.

Usage: python check_stl.py MANIFEST.json

The manifest is a JSON object {"stl": [entry, ...]}; each entry:
  path          the STL file (binary, mm)
  sphere_radius optional: the milled sphere radius (mold radius -/+ half the
                panel thickness); the top-surface vertices (all with z > 0)
                must lie at that distance from one common centre within `tol`
  tol           default 0.01 (mm)

Checks every file: it loads, is watertight, consistently wound, encloses a
positive volume, its lowest point is z = 0 and the faces there (the base)
face down. Prints one line per file and exits 1 if any check failed.
"""

import json
import sys

import numpy as np
import trimesh


def fit_sphere(p):
    """Least-squares sphere: algebraic fit, then Gauss-Newton on |p - c| - r."""
    a = np.hstack([2.0 * p, np.ones((len(p), 1))])
    b = (p * p).sum(axis=1)
    sol, *_ = np.linalg.lstsq(a, b, rcond=None)
    c = sol[:3]
    r = np.sqrt(sol[3] + c @ c)
    for _ in range(20):
        d = p - c
        n = np.linalg.norm(d, axis=1)
        res = n - r
        jac = np.hstack([-d / n[:, None], -np.ones((len(p), 1))])
        step, *_ = np.linalg.lstsq(jac, -res, rcond=None)
        c = c + step[:3]
        r = r + step[3]
        if np.abs(step).max() < 1e-12 * max(1.0, r):
            break
    return c, r


def check(entry):
    problems = []
    mesh = trimesh.load(entry["path"], force="mesh")
    if not mesh.is_watertight:
        problems.append("not watertight")
    if not mesh.is_winding_consistent:
        problems.append("winding not consistent")
    vol = float(mesh.volume)
    if not vol > 0:
        problems.append(f"volume {vol} not positive (normals inward?)")
    zmin = float(mesh.bounds[0][2])
    if abs(zmin) > 1e-6:
        problems.append(f"lowest point z = {zmin}, want 0 (base)")
    base = np.all(np.abs(mesh.vertices[mesh.faces][:, :, 2]) < 1e-6, axis=1)
    if not base.any():
        problems.append("no base faces at z = 0")
    elif mesh.face_normals[base][:, 2].max() > -0.999:
        problems.append("base faces do not all face down")
    info = f"{len(mesh.faces)} faces, volume {vol:.6g} mm^3"
    if "sphere_radius" in entry:
        tol = entry.get("tol", 0.01)
        top = mesh.vertices[mesh.vertices[:, 2] > 1e-6]
        c, r = fit_sphere(np.asarray(top, dtype=float))
        dev = np.abs(np.linalg.norm(top - c, axis=1) - entry["sphere_radius"])
        info += f", {len(top)} top vertices, fitted radius {r:.5f} mm, max |d - R| {dev.max():.2e} mm"
        if dev.max() > tol:
            problems.append(
                f"top vertices deviate {dev.max():.4f} mm from radius {entry['sphere_radius']} (tol {tol})"
            )
    return problems, info


def main():
    manifest = json.load(open(sys.argv[1]))
    failed = 0
    for entry in manifest["stl"]:
        try:
            problems, info = check(entry)
        except Exception as e:  # unreadable file: a failure, not a crash
            problems, info = [f"{type(e).__name__}: {e}"], ""
        if problems:
            failed += 1
            print(f"FAIL {entry['path']}: " + "; ".join(problems))
        else:
            print(f"ok   {entry['path']}: {info}")
    print(f"trimesh {trimesh.__version__} checked {len(manifest['stl'])} files, {failed} bad")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
