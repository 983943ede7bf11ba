//! A coordinate whose level sets follow a direction field on a triangulated
//! disk (docs/flex.md, step 3: the conjugate nets of paper §5.2.1, made
//! without mixed-integer quadrangulation).
//!
//! In: vertex positions, triangles, one tangent direction per vertex (3-D,
//! any length, one consistent sign over the mesh), a weight `ε > 0`. Out: a
//! value `t` per vertex, the minimizer of
//!
//! ```text
//! min Σ_T A_T [ (∇t·ξ̂_T)² + ε |∇t − ξ̂_T^⊥|² ],    ξ̂_T^⊥ = n_T × ξ̂_T,
//! ```
//!
//! with one pinned vertex (the smallest index a triangle uses, `t = 0`).
//! `ξ̂_T` is the unit tangent part of the mean of the three vertex
//! directions, `n_T` the unit normal of `T` by its winding. Why: the first
//! term makes `t` constant along `ξ̂` (its level sets follow the field); it
//! leaves the size of `∇t` free, which the second, weak term sets to one
//! across the field, so that the level sets `t = c` are evenly spaced in 3-D
//! length and a square step in two such coordinates gives near-square
//! faces. Where `ξ̂^⊥` is a gradient (a constant field on a plane, the
//! parameter lines of a translation surface x = a(u) + b(v) along `u`) the
//! minimum is zero and `t` exact; otherwise the first term wins by `1/ε`
//! and the spacing drifts where the field's curves converge.
//!
//! The sign of `ξ̂` matters only through `ξ̂^⊥`: flipping it at some
//! vertices would cancel the mean (`crate::flex::smooth` hands over one
//! consistent sign). `t` increases along `n × ξ̂`.
//!
//! Work is on the 3-D triangulation, as `killing_coords`: `∇λ_k` are the
//! gradients of the barycentric coordinates in each triangle's plane, the
//! normal equations `L t = b` have `L_ab = Σ_T A_T [(∇λ_a·ξ̂)(∇λ_b·ξ̂) +
//! ε ∇λ_a·∇λ_b]` and `b_a = ε Σ_T A_T ∇λ_a·ξ̂^⊥`; with the pin `L` is
//! positive definite on a connected mesh (sparse Cholesky,
//! `crate::lsq::sparse`). Vertices no triangle uses get 0.
//!
//! Refusals (`Error::Input`): mismatched sizes, non-finite input, `ε` not
//! positive, zero-area triangles, a direction that vanishes or is normal
//! to the surface, two directions of one triangle more than 90° apart
//! (inconsistent signs), a mesh in more than one piece.

use std::path::Path;

use crate::param::pinned::{pinned_solve, tri_frames};
use crate::{Error, Result, Vec3};

/// A triangle's mean direction shorter than this fraction of the mean of
/// its three directions' lengths counts as vanishing.
const MIN_DIRECTION: f64 = 0.05;

/// `t` per vertex (module docs); messages name `file`.
pub fn direction_coord(
    pts: &[Vec3],
    tris: &[[usize; 3]],
    dirs: &[Vec3],
    eps: f64,
    file: &Path,
) -> Result<Vec<f64>> {
    if !(eps > 0.0 && eps.is_finite()) {
        return Err(Error::input(
            file,
            format!("the spacing weight ε = {eps} must be positive and finite"),
        ));
    }
    let frames = tri_frames(pts, tris, dirs, "direction field", file)?;
    // per triangle the metric ξ̂ξ̂ᵀ + εI and the target ε ξ̂^⊥
    let mut metric = Vec::with_capacity(tris.len());
    let mut targets = Vec::with_capacity(tris.len());
    for (k, (t, fr)) in tris.iter().zip(&frames).enumerate() {
        let nrm = fr.normal;
        let d = t.map(|v| dirs[v]);
        let mean = (d[0] + d[1] + d[2]) / 3.0;
        let xi = mean - nrm * mean.dot(&nrm);
        let scale = (d[0].norm() + d[1].norm() + d[2].norm()) / 3.0;
        // a smooth field turns far less than 90° across one triangle: an
        // obtuse pair is a sign flip, which would cancel in the mean
        let opposite = (0..3).any(|a| d[a].dot(&d[(a + 1) % 3]) < 0.0);
        if scale <= 0.0 || opposite || xi.norm() < MIN_DIRECTION * scale {
            return Err(Error::input(
                file,
                format!(
                    "the direction field vanishes on triangle {} (vertices {}, {}, {}): its \
                     directions are zero, normal to the surface, or of opposite signs; give a \
                     nonzero tangent direction per vertex with one consistent sign",
                    k + 1,
                    t[0] + 1,
                    t[1] + 1,
                    t[2] + 1
                ),
            ));
        }
        let xi = xi.normalize();
        metric.push(xi * xi.transpose() + nalgebra::Matrix3::identity() * eps);
        targets.push([nrm.cross(&xi) * eps]);
    }
    let out: Vec<f64> = pinned_solve(
        pts.len(),
        tris,
        &frames,
        Some(&metric),
        &targets,
        file,
        "the surface is not one connected piece (or has needle faces), so a coordinate \
         along the directions is undetermined; weld it into one piece",
    )?
    .into_iter()
    .map(|[t]| t)
    .collect();
    if out.iter().any(|t| !t.is_finite()) {
        return Err(Error::input(
            file,
            "the coordinate along the directions came out non-finite; remove needle or \
             degenerate faces",
        ));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::Grid;

    #[test]
    fn bad_inputs_are_input_errors() {
        let g = Grid::from_fn(5, 5, (0.0, 1.0), (0.0, 1.0), |x, y| Vec3::new(x, y, 0.0));
        let tris = g.triangles();
        let d = vec![Vec3::x(); g.vertex_count()];
        let f = Path::new("t.obj");
        let mut flipped = d.clone();
        for k in (0..flipped.len()).step_by(2) {
            flipped[k] = -Vec3::x();
        }
        for e in [
            direction_coord(&g.pts, &tris, &d[1..], 1e-3, f).unwrap_err(),
            direction_coord(&g.pts, &tris, &d, 0.0, f).unwrap_err(),
            direction_coord(&g.pts, &tris, &d, f64::NAN, f).unwrap_err(),
            direction_coord(&g.pts, &[], &d, 1e-3, f).unwrap_err(),
            direction_coord(&g.pts, &[[0, 1, 99]], &d, 1e-3, f).unwrap_err(),
            direction_coord(&g.pts, &[[0, 0, 1]], &d, 1e-3, f).unwrap_err(),
            direction_coord(&g.pts, &tris, &vec![Vec3::zeros(); d.len()], 1e-3, f).unwrap_err(),
            direction_coord(&g.pts, &tris, &vec![Vec3::z(); d.len()], 1e-3, f).unwrap_err(),
            direction_coord(&g.pts, &tris, &flipped, 1e-3, f).unwrap_err(),
        ] {
            assert_eq!(e.exit_code(), 2, "{e}");
        }
    }
}
