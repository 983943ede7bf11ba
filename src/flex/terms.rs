//! Step 5 of §5.2.1: the terms of the least squares over the positions
//! `M_0 … M_T` of a flexible planar-quad mesh (paper §5.2.1, Fig. 11;
//! `docs/flex.md`).
//!
//! In: the grid size (`rows × cols`, `n` vertices), which positions a term
//! covers, and the mean edge `ē` of `M_0`. Out: [`crate::lsq::Term`]s over
//! the flat vector `x = [M_0 | M_1 | … | M_T]` (vertex `v` of position `k`
//! at `x[3(kn+v)..]`):
//! - [`RigidFaces`]: per face of `M_k` (`k ≥ 1`), its 6 vertex pairs (4
//!   edges, 2 diagonals), `(|v_a^k − v_b^k|² − |v_a^0 − v_b^0|²)/ē²`. Both
//!   `M_k` and `M_0` are variables: each position couples only to `M_0`,
//!   the arrow pattern (docs/flex.md, step 5).
//! - [`PlanarFaces`]: per face, `det[v1−v0, v2−v0, v3−v0]/ē³`, the volume
//!   of the tetrahedron of the four vertices. Chosen over Tang et al.'s
//!   auxiliary normals because it needs no extra unknowns and, with
//!   rigidity holding the face's shape, it vanishes only on planar faces;
//!   its Jacobian is exact and cheap (three cross products).
//! - [`DriveTerm`]: `⟨x_k − x_0, d⟩ − a_k` per driven position, the handle
//!   by which a net is pushed along its own flexion; only the non-zero
//!   entries of `d` enter the row, so a sparse `d` keeps the pattern sparse.
//!
//! Closeness (8) and the gauge are [`crate::isometry::terms::close`]'s
//! `PlaneTerm` and `PointTerm` with vertex indices `kn + v`.

use crate::lsq::{Rows, Term};
use crate::Vec3;

/// The 6 vertex pairs of a face `[v0, v1, v2, v3]`: 4 edges, 2 diagonals.
pub const FACE_PAIRS: [(usize, usize); 6] = [(0, 1), (1, 2), (2, 3), (3, 0), (0, 2), (1, 3)];

/// Faces of a `rows × cols` grid in [`crate::mesh::Grid::face`]'s order.
pub(crate) fn grid_faces(rows: usize, cols: usize) -> Vec<[usize; 4]> {
    let mut f = Vec::with_capacity(rows.saturating_sub(1) * cols.saturating_sub(1));
    for i in 0..rows.saturating_sub(1) {
        for j in 0..cols.saturating_sub(1) {
            let v0 = i * cols + j;
            f.push([v0, v0 + cols, v0 + cols + 1, v0 + 1]);
        }
    }
    f
}

#[inline]
fn point(x: &[f64], c: usize) -> Vec3 {
    Vec3::new(x[c], x[c + 1], x[c + 2])
}

/// Rigid faces: every face of `M_k` keeps the 6 distances of `M_0`'s.
#[derive(Clone, Debug)]
pub struct RigidFaces {
    faces: Vec<[usize; 4]>,
    n: usize,
    positions: Vec<usize>,
    /// `1/ē²`.
    inv: f64,
}

impl RigidFaces {
    /// Over the positions `positions` (each `≥ 1`) of `rows × cols` grids
    /// with `M_0`'s mean edge `mean_edge`.
    pub fn new(rows: usize, cols: usize, positions: Vec<usize>, mean_edge: f64) -> Self {
        RigidFaces {
            faces: grid_faces(rows, cols),
            n: rows * cols,
            positions,
            inv: 1.0 / (mean_edge * mean_edge),
        }
    }
}

impl Term for RigidFaces {
    fn name(&self) -> &str {
        "rigid"
    }

    fn eval(&self, x: &[f64], out: &mut Rows) {
        let w = self.inv;
        let mut e = [(0usize, 0.0f64); 12];
        for &k in &self.positions {
            let o = 3 * k * self.n;
            for f in &self.faces {
                for &(a, b) in &FACE_PAIRS {
                    let (ca, cb) = (3 * f[a], 3 * f[b]);
                    let dk = point(x, o + ca) - point(x, o + cb);
                    let d0 = point(x, ca) - point(x, cb);
                    for d in 0..3 {
                        e[d] = (o + ca + d, 2.0 * w * dk[d]);
                        e[3 + d] = (o + cb + d, -2.0 * w * dk[d]);
                        e[6 + d] = (ca + d, -2.0 * w * d0[d]);
                        e[9 + d] = (cb + d, 2.0 * w * d0[d]);
                    }
                    out.push(w * (dk.norm_squared() - d0.norm_squared()), &e);
                }
            }
        }
    }
}

/// Planar faces: the volume `det[v1−v0, v2−v0, v3−v0]/ē³` of each face.
#[derive(Clone, Debug)]
pub struct PlanarFaces {
    faces: Vec<[usize; 4]>,
    n: usize,
    positions: Vec<usize>,
    /// `1/ē³`.
    inv: f64,
}

impl PlanarFaces {
    /// Over the positions `positions` (any, `0` included).
    pub fn new(rows: usize, cols: usize, positions: Vec<usize>, mean_edge: f64) -> Self {
        PlanarFaces {
            faces: grid_faces(rows, cols),
            n: rows * cols,
            positions,
            inv: 1.0 / mean_edge.powi(3),
        }
    }
}

/// `det[v1−v0, v2−v0, v3−v0]` and its gradients with respect to `v0..v3`.
pub(crate) fn face_volume(p: [Vec3; 4]) -> (f64, [Vec3; 4]) {
    let (a, b, c) = (p[1] - p[0], p[2] - p[0], p[3] - p[0]);
    let (ga, gb, gc) = (b.cross(&c), c.cross(&a), a.cross(&b));
    (a.dot(&ga), [-(ga + gb + gc), ga, gb, gc])
}

impl Term for PlanarFaces {
    fn name(&self) -> &str {
        "planar"
    }

    fn eval(&self, x: &[f64], out: &mut Rows) {
        let w = self.inv;
        let mut e = [(0usize, 0.0f64); 12];
        for &k in &self.positions {
            let o = 3 * k * self.n;
            for f in &self.faces {
                let p = [0, 1, 2, 3].map(|q| point(x, o + 3 * f[q]));
                let (vol, g) = face_volume(p);
                for q in 0..4 {
                    for d in 0..3 {
                        e[3 * q + d] = (o + 3 * f[q] + d, w * g[q][d]);
                    }
                }
                out.push(w * vol, &e);
            }
        }
    }
}

/// The drive `⟨x_k − x_0, d⟩ − a_k`, one row per driven position.
#[derive(Clone, Debug)]
pub struct DriveTerm {
    /// The non-zero entries of `d` over one position's `3n` coordinates.
    entries: Vec<(usize, f64)>,
    n: usize,
    /// `(k, a_k)`, `k ≥ 1`.
    targets: Vec<(usize, f64)>,
}

impl DriveTerm {
    /// `direction`: `3n` entries (zeros are dropped from the rows);
    /// `targets`: `(k, a_k)` in the units of `x`.
    pub fn new(n: usize, direction: &[f64], targets: Vec<(usize, f64)>) -> Self {
        DriveTerm {
            entries: direction
                .iter()
                .enumerate()
                .filter(|(_, d)| **d != 0.0)
                .map(|(i, d)| (i, *d))
                .collect(),
            n,
            targets,
        }
    }
}

impl Term for DriveTerm {
    fn name(&self) -> &str {
        "drive"
    }

    fn eval(&self, x: &[f64], out: &mut Rows) {
        let mut e = Vec::with_capacity(2 * self.entries.len());
        for &(k, a) in &self.targets {
            let o = 3 * k * self.n;
            e.clear();
            let mut r = -a;
            for &(i, d) in &self.entries {
                r += (x[o + i] - x[i]) * d;
                e.push((o + i, d));
                e.push((i, -d));
            }
            out.push(r, &e);
        }
    }
}
