//! Step 2 of paneling with molds of rotational symmetry (paper §5.1.2,
//! Fig. 10b): the quad grid aligned with the near-Killing field — the net the
//! paper gets by mixed-integer quadrangulation, here by resampling the
//! design at square steps of its Killing coordinates (docs/rotational.md).
//!
//! In: the design grid, its [`RotationalField`] (step 1) and the number of
//! quads along τ. Out: an [`AlignedGrid`] whose row `i` is the parallel
//! `τ = tau0 + i·step` (a flow line of the field) and whose column `j` is the
//! orthogonal curve `φ = phi0 + j·step`, square steps; the metric there is
//! `|w|²(dφ² + dτ²)`, so each quad is close to a square.
//!
//! 1. Triangulate the design grid (each quad split along `v0–v2`) and
//!    compute `(φ, τ)` by [`killing_coords`].
//! 2. The crop and resampling by [`coord_grid`] with `(a, b) = (φ, τ)`: the largest
//!    inscribed rectangle of the image, square steps, nodes located and
//!    interpolated. `step` = τ-extent / `quads_along_tau` (or smaller, when
//!    at least so many quads are asked for along φ too); as many nodes as
//!    fit the other way, centred; each node's point on the triangulated
//!    design and its position in the design grid's fractional index space
//!    `(row, col)`, where a caller with a smooth design surface
//!    re-evaluates it.
//!
//! Orientation: `i` increases with τ and `j` with φ, and the aligned grid's
//! face normals `(v2−v0)×(v3−v1) ∥ ∂_i × ∂_j` point to the design's side.
//! [`killing_coords`] makes `(φ, τ)` positively oriented about the normal of
//! the triangles' winding, and `∂_τ × ∂_φ` is then *against* that normal; so
//! the design's triangles are handed over wound the other way (normal
//! against the design's), which makes `∂_τ × ∂_φ` — the aligned grid's face
//! normal — agree with the design's. (Equivalently: τ here is minus the τ of
//! the design's own winding.)

use std::path::Path;

use crate::mesh::Grid;
use crate::param::coord_grid::coord_grid;
use crate::param::killing_coords::killing_coords;
use crate::rotational::field::RotationalField;
use crate::{Error, Result};

/// The design resampled along its near-Killing field (module docs).
#[derive(Clone, Debug)]
pub struct AlignedGrid {
    /// Row `i` is the parallel `τ = tau0 + i·step`, column `j` the curve
    /// `φ = phi0 + j·step`; points on the triangulated design.
    pub grid: Grid,
    /// The square step in Killing coordinates.
    pub step: f64,
    /// φ of column 0.
    pub phi0: f64,
    /// τ of row 0.
    pub tau0: f64,
    /// Per node (row-major as `grid`), its position in the design grid's
    /// fractional index space `(row, col)`.
    pub params: Vec<[f64; 2]>,
}

/// The grid aligned with `field` on `design` (module docs), exactly
/// `quads_along_tau` quads along τ; messages name `file`.
pub fn aligned_grid(
    design: &Grid,
    field: &RotationalField,
    quads_along_tau: usize,
    file: &Path,
) -> Result<AlignedGrid> {
    aligned_grid_at_least(design, field, [quads_along_tau, 0], file)
}

/// [`aligned_grid`] with at least `quads[0]` quads along τ and `quads[1]`
/// along φ: the step is the larger one that gives both, and the other
/// direction holds as many as fit, centred.
pub fn aligned_grid_at_least(
    design: &Grid,
    field: &RotationalField,
    quads: [usize; 2],
    file: &Path,
) -> Result<AlignedGrid> {
    let quads_along_tau = quads[0];
    if quads_along_tau == 0 {
        return Err(Error::input(
            file,
            "the aligned grid needs at least one quad along τ (between two parallels); \
             ask for one or more panel rows",
        ));
    }
    if field.w.len() != design.vertex_count() {
        return Err(Error::input(
            file,
            format!(
                "the field has {} vectors for a grid of {} vertices; compute it on this grid",
                field.w.len(),
                design.vertex_count()
            ),
        ));
    }
    // wound against the design's normal: see "Orientation" in the module docs
    let tris: Vec<[usize; 3]> = design
        .triangles()
        .into_iter()
        .map(|t| [t[0], t[2], t[1]])
        .collect();
    let coords = killing_coords(&design.pts, &tris, &field.w, file)?;
    let cg = coord_grid(design, &tris, &coords, quads, file).map_err(|e| match e {
        Error::Input { file, msg } => Error::input(
            file,
            format!(
                "{msg} (gridding along the near-Killing field: the coordinates are its Killing \
                 coordinates (φ, τ); if the surface cannot be gridded so, use \
                 molds.family = \"constant-curvature\")"
            ),
        ),
        e => e,
    })?;
    Ok(AlignedGrid {
        grid: Grid {
            rows: cg.rows,
            cols: cg.cols,
            pts: cg.points,
        },
        step: cg.step,
        phi0: cg.origin[0],
        tau0: cg.origin[1],
        params: cg.params,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Vec3;

    /// A flat sheet with the constant field e_x: φ = x, τ = −y (up to
    /// constants), the image is the sheet itself, and the crop nearly all
    /// of it.
    #[test]
    fn flat_sheet_with_a_translation_field() {
        let design = Grid::from_fn(11, 11, (0.0, 1.0), (0.0, 2.0), |x, y| Vec3::new(x, y, 0.0));
        let field = RotationalField {
            w: vec![Vec3::x(); design.vertex_count()],
            eigenvalues: vec![],
            ratio: 0.0,
            dimension: 1,
        };
        let a = aligned_grid(&design, &field, 10, Path::new("sheet.obj")).expect("a grid");
        let m = &a.grid;
        // τ runs along −y over nearly the whole height (the crop loses about
        // a cell, 1/8 of an edge, on each side); φ along x, square steps
        assert_eq!(m.rows, 11);
        assert!(a.step * 10.0 > 2.0 * (1.0 - 0.02), "step {}", a.step);
        // the crop is a little less than half as wide as high: 4 steps, 5 columns
        assert_eq!(m.cols, 5);
        for i in 0..m.rows {
            for j in 0..m.cols {
                let p = m.at(i, j);
                let d = m.at(0, 0) + Vec3::new(j as f64 * a.step, -(i as f64) * a.step, 0.0);
                assert!((p - d).norm() < 1e-12, "{p:?} vs {d:?}");
                // fractional indices: row index follows x (design i), col y
                let rc = a.params[m.idx(i, j)];
                assert!((rc[0] - 10.0 * p.x).abs() < 1e-9 && (rc[1] - 5.0 * p.y).abs() < 1e-9);
            }
        }
        // normals on the design's side
        let n = m.face_normal(m.face(0, 0));
        assert!((n - Vec3::z()).norm() < 1e-12, "{n:?}");
    }
}
