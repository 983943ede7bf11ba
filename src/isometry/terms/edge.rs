//! Edge lengths: `r_e = |v_a − v_b|² − |v_a' − v_b'|²` over every grid edge
//! of a reference mesh `M` and the variable mesh `M'` (`Grid::edges` order).
//!
//! The paper's isometry energy (§2.2.1, (1)) is the checkerboard one: it
//! holds the face diagonals and their angle, not the edges, so an edge may
//! drift while `E_iso` vanishes (what L-err measures lags the diagonals,
//! `docs/design.md`, "Deviations from the paper"). This term holds the
//! edges themselves where a fit must be isometric edge by edge: the
//! flattening of blanks, the refinement on a common mold piece, and
//! Algorithm 1 itself ([`EdgeLengthTerm::between`] when the design side
//! moves too; `docs/design.md`, "Registration").

use crate::lsq::{Rows, Term};
use crate::mesh::Grid;

/// Squared edge lengths of a reference grid against the variable grid at `offset`.
#[derive(Clone, Debug)]
pub struct EdgeLengthTerm {
    edges: Vec<(usize, usize)>,
    squared: Vec<f64>,
    offset: usize,
    /// Where the reference grid lives among the variables when it is
    /// variable too (then `squared` is unused).
    reference_offset: Option<usize>,
    /// Only `x`, `y` get Jacobian entries (a flattening holds `z` at 0).
    planar: bool,
}

impl EdgeLengthTerm {
    fn with(reference: &Grid, offset: usize, planar: bool) -> Self {
        let edges = reference.edges();
        let squared = edges
            .iter()
            .map(|&(a, b)| (reference.pts[a] - reference.pts[b]).norm_squared())
            .collect();
        EdgeLengthTerm {
            edges,
            squared,
            offset,
            reference_offset: None,
            planar,
        }
    }

    /// Both meshes variable: `M` at `offset_m`, `M'` at `offset_mp`, grids
    /// of `rows × cols` vertices (the registration with the design side free).
    pub fn between(rows: usize, cols: usize, offset_m: usize, offset_mp: usize) -> Self {
        let shape = Grid::new(rows, cols, vec![crate::Vec3::zeros(); rows * cols]);
        let edges = shape.edges();
        EdgeLengthTerm {
            squared: vec![0.0; edges.len()],
            edges,
            offset: offset_mp,
            reference_offset: Some(offset_m),
            planar: false,
        }
    }

    /// For a variable mesh in 3-D.
    pub fn spatial(reference: &Grid, offset: usize) -> Self {
        Self::with(reference, offset, false)
    }

    /// For a variable mesh in the plane `z = 0`.
    pub fn planar(reference: &Grid, offset: usize) -> Self {
        Self::with(reference, offset, true)
    }
}

impl Term for EdgeLengthTerm {
    fn name(&self) -> &str {
        "edge"
    }

    fn eval(&self, x: &[f64], out: &mut Rows) {
        let o = self.offset;
        for (&(a, b), &l2) in self.edges.iter().zip(&self.squared) {
            let (ia, ib) = (o + 3 * a, o + 3 * b);
            let (dx, dy, dz) = (x[ia] - x[ib], x[ia + 1] - x[ib + 1], x[ia + 2] - x[ib + 2]);
            if let Some(om) = self.reference_offset {
                let (ja, jb) = (om + 3 * a, om + 3 * b);
                let (ex, ey, ez) = (x[ja] - x[jb], x[ja + 1] - x[jb + 1], x[ja + 2] - x[jb + 2]);
                let r = (ex * ex + ey * ey + ez * ez) - (dx * dx + dy * dy + dz * dz);
                out.push(
                    r,
                    &[
                        (ja, 2.0 * ex),
                        (ja + 1, 2.0 * ey),
                        (ja + 2, 2.0 * ez),
                        (jb, -2.0 * ex),
                        (jb + 1, -2.0 * ey),
                        (jb + 2, -2.0 * ez),
                        (ia, -2.0 * dx),
                        (ia + 1, -2.0 * dy),
                        (ia + 2, -2.0 * dz),
                        (ib, 2.0 * dx),
                        (ib + 1, 2.0 * dy),
                        (ib + 2, 2.0 * dz),
                    ],
                );
                continue;
            }
            let r = l2 - (dx * dx + dy * dy + dz * dz);
            if self.planar {
                out.push(
                    r,
                    &[
                        (ia, -2.0 * dx),
                        (ia + 1, -2.0 * dy),
                        (ib, 2.0 * dx),
                        (ib + 1, 2.0 * dy),
                    ],
                );
            } else {
                out.push(
                    r,
                    &[
                        (ia, -2.0 * dx),
                        (ia + 1, -2.0 * dy),
                        (ia + 2, -2.0 * dz),
                        (ib, 2.0 * dx),
                        (ib + 1, 2.0 * dy),
                        (ib + 2, 2.0 * dz),
                    ],
                );
            }
        }
    }
}
