//! Killing coordinates (φ, τ) of a near-Killing field on a triangulated disk
//! (paper §5.1.2; docs/rotational.md — the net the
//! paper gets from mixed-integer quadrangulation, here without MIQ).
//!
//! In: vertex positions, triangles, one field vector `w` per vertex. Out:
//! `(φ, τ)` per vertex, the minimizers of two cotangent-Poisson least-squares
//! problems, each with one pinned vertex:
//!
//! ```text
//! min Σ_T A_T |∇φ − w_T/|w_T|²|²        min Σ_T A_T |∇τ − (n_T × w_T)/|w_T|²|²
//! ```
//!
//! `w_T` is the tangent part of the mean of the three vertex vectors and
//! `n_T` the unit normal of `T` by its winding. Why: on a surface of
//! revolution, `ds² = dσ² + ρ(σ)² dφ²` with `w = ∂_φ`, both 1-forms are
//! closed, `w♭/|w|² = dφ` and `(n×w)♭/|w|² = dσ/ρ = dτ`, so the minimizers
//! are exact and `ds² = ρ²(dφ² + dτ²)`: conformal coordinates whose φ-lines
//! run across the parallels and τ-lines along them. For a near-Killing field
//! the least squares take the closest closed forms.
//!
//! Orientation: the differential of `(φ, τ)` takes the frame `(w, n×w)` —
//! positively oriented about `n` — to `(1, 0), (0, 1)`, so every triangle's
//! `(φ, τ)` image has positive signed area (by the triangle's winding) when
//! the map is good.
//!
//! Normal equations `L x = b` with `L_ab = Σ_T A_T ∇λ_a·∇λ_b` (the cotangent
//! Laplacian) over the vertices that triangles use; the pinned vertex (the
//! smallest such index, value 0) is removed, leaving `L` positive definite
//! on a connected mesh (sparse Cholesky, faer, both right-hand sides at
//! once). Vertices no triangle uses get `(0, 0)`.
//!
//! Refusals (`Error::Input`): a field that nearly vanishes somewhere
//! (`min|w|/max|w| < 0.05` over the vertex vectors and the `w_T`: an axis
//! point, where the coordinates are singular), a triangle whose image is flipped or degenerate, zero-area
//! triangles, a mesh in more than one piece.

use std::path::Path;

use crate::param::harmonic::signed_area2;
use crate::param::pinned::{pinned_solve, tri_frames};
use crate::{Error, Result, Vec3};

/// Smallest `min|w_T| / max|w_T|` accepted: below it the patch (nearly)
/// holds a zero of the field, an axis point of the rotation.
pub const MIN_FIELD_RATIO: f64 = 0.05;

/// `(φ, τ)` per vertex (module docs); messages name `file`.
pub fn killing_coords(
    pts: &[Vec3],
    tris: &[[usize; 3]],
    w: &[Vec3],
    file: &Path,
) -> Result<Vec<[f64; 2]>> {
    let n = pts.len();
    let frames = tri_frames(pts, tris, w, "vector field", file)?;
    // per triangle the two target 1-forms w_T/|w_T|² and (n_T × w_T)/|w_T|²
    let mut targets = Vec::with_capacity(tris.len());
    let (mut wmin, mut wmax) = (f64::INFINITY, 0.0f64);
    for (t, d) in tris.iter().zip(&frames) {
        let nrm = d.normal;
        let wm = (w[t[0]] + w[t[1]] + w[t[2]]) / 3.0;
        let wt = wm - nrm * wm.dot(&nrm);
        let l2 = wt.norm_squared();
        wmin = wmin.min(l2.sqrt());
        wmax = wmax.max(l2.sqrt());
        targets.push(if l2 > 0.0 {
            [wt / l2, nrm.cross(&wt) / l2]
        } else {
            [Vec3::zeros(); 2]
        });
    }
    // the vertex vectors too: an axis point on a vertex averages away in w_T
    for v in tris.iter().flatten() {
        wmin = wmin.min(w[*v].norm());
        wmax = wmax.max(w[*v].norm());
    }
    if wmax <= 0.0 || wmin < MIN_FIELD_RATIO * wmax {
        return Err(Error::input(
            file,
            format!(
                "the near-Killing field nearly vanishes in the patch (min|w|/max|w| = {:.3}, \
                 below {MIN_FIELD_RATIO}): the patch holds an axis point of the rotation, where \
                 parallels shrink to a point; cut the axis point out of the surface, or use \
                 molds.family = \"constant-curvature\"",
                if wmax > 0.0 { wmin / wmax } else { 0.0 }
            ),
        ));
    }
    let out = pinned_solve(
        n,
        tris,
        &frames,
        None,
        &targets,
        file,
        "the surface is not one connected piece (or has needle faces), so its Killing \
         coordinates are undetermined; weld it into one piece",
    )?;
    if out.iter().any(|c| !(c[0].is_finite() && c[1].is_finite())) {
        return Err(Error::input(
            file,
            "the Killing coordinates came out non-finite; remove needle or degenerate faces",
        ));
    }
    let bad: Vec<usize> = (0..tris.len())
        .filter(|&k| signed_area2(&out, &tris[k]) <= 0.0)
        .collect();
    if let Some(&k) = bad.first() {
        return Err(Error::input(
            file,
            format!(
                "the Killing coordinates (φ, τ) fold over: {} of {} triangles have a flipped or \
                 degenerate image (first: triangle {}, vertices {}, {}, {}); the near-Killing field \
                 is too far from a Killing field here (or the faces are inconsistently oriented), so \
                 the surface is not close to isometric to a surface of revolution; use \
                 molds.family = \"constant-curvature\"",
                bad.len(),
                tris.len(),
                k + 1,
                tris[k][0] + 1,
                tris[k][1] + 1,
                tris[k][2] + 1
            ),
        ));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::Grid;

    fn file() -> &'static Path {
        Path::new("t.obj")
    }

    /// A flat annular sector r ∈ [1, 2], θ ∈ [0, 1], with the rotation field
    /// ∂_θ = (−y, x, 0): exact coordinates φ = θ, τ = −ln r (+ constants).
    fn sector(n: usize) -> (Grid, Vec<Vec3>) {
        let g = Grid::from_fn(n, n, (1.0, 2.0), (0.0, 1.0), |r, t| {
            Vec3::new(r * t.cos(), r * t.sin(), 0.0)
        });
        // Grid::triangles wind like its faces: normal ∂_i × ∂_j = r̂ × θ̂ = +z
        let w = g.pts.iter().map(|p| Vec3::new(-p.y, p.x, 0.0)).collect();
        (g, w)
    }

    fn max_error(g: &Grid, c: &[[f64; 2]]) -> f64 {
        let k0 = 0;
        let p0 = g.pts[k0];
        let (r0, t0) = (p0.xy().norm(), p0.y.atan2(p0.x));
        g.pts
            .iter()
            .zip(c)
            .map(|(p, c)| {
                let (r, t) = (p.xy().norm(), p.y.atan2(p.x));
                ((c[0] - (t - t0)).abs()).max((c[1] + (r / r0).ln()).abs())
            })
            .fold(0.0, f64::max)
    }

    #[test]
    fn sector_has_angle_and_log_radius_as_coordinates() {
        let (g, w) = sector(17);
        let c = killing_coords(&g.pts, &g.triangles(), &w, file()).expect("good field");
        let e17 = max_error(&g, &c);
        let (g, w) = sector(33);
        let c = killing_coords(&g.pts, &g.triangles(), &w, file()).expect("good field");
        let e33 = max_error(&g, &c);
        eprintln!("sector: max coordinate error {e17:.2e} (n=17), {e33:.2e} (n=33)");
        // measured 6.2e-3 (n=17), 1.85e-3 (n=33)
        assert!(e33 < 4e-3, "{e33}");
        // second order: halving h divides the error by about four
        assert!(e33 < 0.4 * e17, "{e17} {e33}");
        // pinned vertex: the smallest index, at the origin of (φ, τ)
        assert_eq!(c[0], [0.0, 0.0]);
    }

    #[test]
    fn axis_point_is_refused() {
        // a flat square around the centre of the rotation
        let g = Grid::from_fn(9, 9, (-1.0, 1.0), (-1.0, 1.0), |x, y| Vec3::new(x, y, 0.0));
        let w: Vec<Vec3> = g.pts.iter().map(|p| Vec3::new(-p.y, p.x, 0.0)).collect();
        let e = killing_coords(&g.pts, &g.triangles(), &w, file()).unwrap_err();
        assert_eq!(e.exit_code(), 2);
        let msg = e.to_string();
        eprintln!("{msg}");
        assert!(
            msg.contains("axis point") && msg.contains("min|w|/max|w|"),
            "{msg}"
        );
    }

    #[test]
    fn flipped_image_is_refused() {
        let (g, w) = sector(9);
        let mut tris = g.triangles();
        tris[20].swap(1, 2); // one face wound the other way: its image flips
        let e = killing_coords(&g.pts, &tris, &w, file()).unwrap_err();
        assert_eq!(e.exit_code(), 2);
        let msg = e.to_string();
        eprintln!("{msg}");
        assert!(
            msg.contains("fold over") && msg.contains("triangle 21"),
            "{msg}"
        );
    }

    #[test]
    fn bad_inputs_are_input_errors() {
        let (g, w) = sector(5);
        let tris = g.triangles();
        for e in [
            killing_coords(&g.pts, &tris, &w[1..], file()).unwrap_err(),
            killing_coords(&g.pts, &[[0, 1, 99]], &w, file()).unwrap_err(),
            killing_coords(&g.pts, &[], &w, file()).unwrap_err(),
            killing_coords(&g.pts, &[[0, 0, 1]], &w, file()).unwrap_err(),
            killing_coords(&g.pts, &tris, &vec![Vec3::zeros(); w.len()], file()).unwrap_err(),
        ] {
            assert_eq!(e.exit_code(), 2, "{e}");
        }
    }
}
