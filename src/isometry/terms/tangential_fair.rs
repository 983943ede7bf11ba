//! Tangential fairness, paper §2.2.2 (`E_fair^tang`).
//!
//! In: a fixed reference grid `M`, the current variable grid `M'` (at a
//! variable offset). Out: per consecutive triple `(i, j, k)` the 3-vector
//! residual `dψ_j(Δ_ijk^tang) − Δ'^tang_ijk`, where
//! `Δ^tang = Δ − ⟨n_j, Δ⟩ n_j` is the tangential part of the second
//! difference (a discrete covariant derivative) and
//! `dψ_j = M'_j M_jᵀ (M_j M_jᵀ)⁻¹` is the least-squares linear map taking the
//! edges `v_j − v_k` at `v_j` and the normal `n_j` of `M` to those of `M'`.
//! Isometries preserve covariant derivatives, so unlike plain fairness (3)
//! this term vanishes on smooth isometric pairs even when `M'` is curved.
//!
//! Linearization: `n'_j` and `dψ_j` are held fixed and recomputed by
//! [`TangentialFairTerm::refresh`] after each outer iteration, so the residual
//! is linear in `M'`: `t_ijk − P'_j Δ'_ijk` with `P'_j = I − n'_j n'_jᵀ`.

use nalgebra::Matrix3;

use crate::isometry::terms::fair::grid_triples;
use crate::lsq::{Rows, Term};
use crate::mesh::Grid;
use crate::Vec3;

/// `E_fair^tang` between a fixed `M` and the variable `M'` at `offset`.
#[derive(Clone, Debug)]
pub struct TangentialFairTerm {
    rows: usize,
    cols: usize,
    offset: usize,
    triples: Vec<[usize; 3]>,
    reference: Grid,
    ref_normals: Vec<Vec3>,
    /// `Δ^tang` of `M` per triple.
    ref_tang: Vec<Vec3>,
    /// `dψ_j(Δ^tang)` per triple (refreshed).
    target: Vec<Vec3>,
    /// `P'_j = I − n'_j n'_jᵀ` per vertex (refreshed).
    proj: Vec<Matrix3<f64>>,
}

/// Grid neighbours of vertex `k` (2 to 4 of them).
fn neighbours(rows: usize, cols: usize, k: usize) -> impl Iterator<Item = usize> {
    let (i, j) = (k / cols, k % cols);
    let mut n = [usize::MAX; 4];
    if i > 0 {
        n[0] = k - cols;
    }
    if i + 1 < rows {
        n[1] = k + cols;
    }
    if j > 0 {
        n[2] = k - 1;
    }
    if j + 1 < cols {
        n[3] = k + 1;
    }
    n.into_iter().filter(|&v| v != usize::MAX)
}

impl TangentialFairTerm {
    /// `reference` is `M`; `current` is the present `M'` (for normals and `dψ`).
    pub fn new(reference: &Grid, current: &Grid, offset: usize) -> Self {
        assert_eq!(
            (reference.rows, reference.cols),
            (current.rows, current.cols),
            "M and M' must have the same grid size"
        );
        let triples = grid_triples(reference.rows, reference.cols);
        let ref_normals = reference.vertex_normals();
        let p = &reference.pts;
        let ref_tang = triples
            .iter()
            .map(|t| {
                let d = p[t[0]] - 2.0 * p[t[1]] + p[t[2]];
                let n = ref_normals[t[1]];
                d - n * n.dot(&d)
            })
            .collect();
        let mut s = TangentialFairTerm {
            rows: reference.rows,
            cols: reference.cols,
            offset,
            triples,
            reference: reference.clone(),
            ref_normals,
            ref_tang,
            target: Vec::new(),
            proj: Vec::new(),
        };
        s.refresh(current);
        s
    }

    /// Recompute the normals `n'_j` of `M'` and the maps `dψ_j` from the
    /// current `M'` (the paper updates them after each round).
    pub fn refresh(&mut self, current: &Grid) {
        let np = current.vertex_normals();
        let (p, q) = (&self.reference.pts, &current.pts);
        let psi: Vec<Matrix3<f64>> = (0..p.len())
            .map(|j| {
                // dψ M = M' in least squares: dψ = (M' Mᵀ)(M Mᵀ)⁻¹.
                let mut mmt = self.ref_normals[j] * self.ref_normals[j].transpose();
                let mut mpmt = np[j] * self.ref_normals[j].transpose();
                for k in neighbours(self.rows, self.cols, j) {
                    let e = p[j] - p[k];
                    let ep = q[j] - q[k];
                    mmt += e * e.transpose();
                    mpmt += ep * e.transpose();
                }
                match mmt.try_inverse() {
                    Some(inv) => mpmt * inv,
                    None => Matrix3::identity(),
                }
            })
            .collect();
        self.target = self
            .triples
            .iter()
            .zip(&self.ref_tang)
            .map(|(t, d)| psi[t[1]] * d)
            .collect();
        self.proj = np
            .iter()
            .map(|n| Matrix3::identity() - n * n.transpose())
            .collect();
    }

    /// Refresh from the variable vector instead of a grid.
    pub fn refresh_from(&mut self, x: &[f64]) {
        let g = self.reference.with_flat(&x[self.offset..]);
        self.refresh(&g);
    }
}

impl Term for TangentialFairTerm {
    fn name(&self) -> &str {
        "fair_tang"
    }

    fn eval(&self, x: &[f64], out: &mut Rows) {
        let o = self.offset;
        let mut e = [(0usize, 0.0f64); 9];
        for (t, tg) in self.triples.iter().zip(&self.target) {
            let v = |k: usize| {
                let b = o + 3 * k;
                Vec3::new(x[b], x[b + 1], x[b + 2])
            };
            let d = v(t[0]) - 2.0 * v(t[1]) + v(t[2]);
            let pj = &self.proj[t[1]];
            let r = tg - pj * d;
            for c in 0..3 {
                for dd in 0..3 {
                    let m = -pj[(c, dd)];
                    e[dd] = (o + 3 * t[0] + dd, m);
                    e[3 + dd] = (o + 3 * t[1] + dd, -2.0 * m);
                    e[6 + dd] = (o + 3 * t[2] + dd, m);
                }
                out.push(r[c], &e);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lsq::jacobian_fd_error;

    fn cyl(r: f64) -> Grid {
        // Unrolls to [0,1]×[0,1]; radius r.
        Grid::from_fn(6, 7, (0.0, 1.0), (0.0, 1.0), |u, v| {
            Vec3::new(r * (u / r).sin(), v, r * (1.0 - (u / r).cos()))
        })
    }

    #[test]
    fn jacobian_matches_fd() {
        let m = cyl(1e6);
        let mp = cyl(0.8).map(|p| p + Vec3::new(0.01 * p.y * p.y, 0.0, 0.0));
        let t = TangentialFairTerm::new(&m, &mp, 0);
        assert!(jacobian_fd_error(&t, &mp.to_flat(), 1e-6) < 1e-8);
    }

    #[test]
    fn small_on_isometric_curved_pairs() {
        // Flat M and a cylinder M' isometric to it: tangential fairness is
        // orders of magnitude below plain fairness of M'.
        let m = Grid::from_fn(6, 7, (0.0, 1.0), (0.0, 1.0), |u, v| Vec3::new(u, v, 0.0));
        let mp = cyl(0.8);
        let t = TangentialFairTerm::new(&m, &mp, 0);
        let mut r = Rows::new();
        t.eval(&mp.to_flat(), &mut r);
        let et = r.energy_from(0);
        let mut r2 = Rows::new();
        crate::isometry::terms::fair::FairTerm::new(6, 7, 0).eval(&mp.to_flat(), &mut r2);
        let ef = r2.energy_from(0);
        assert!(et < 1e-3 * ef, "tang {et} plain {ef}");
    }
}
