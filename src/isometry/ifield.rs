//! i-velocity fields of a quad grid (paper §3.1).
//!
//! In: a grid `M`. Out: its space of i-velocity fields — the null space of
//! the matrix `C` of (4)/(6) — as
//! - the six r-velocity fields `w_i = c × v_i + c̄` (5), which always lie in it;
//! - [`IFieldSpace::project`], the orthogonal projection of any field onto it;
//! - [`IFieldSpace::basis`], an orthonormal set of the fairest i-fields.
//!
//! The sparse linear algebra under it (the matrix of a linear term, sparse
//! products, the Cholesky factor of `C Cᵀ`) is the engine's, in
//! [`crate::lsq::sparse`]; the fairest basis uses the eigen-solver of the
//! Killing fields ([`smallest_eigenpairs`]).
//!
//! Fields are flat vectors `[w0x, w0y, w0z, w1x, ...]` like the engine's
//! variables.

use crate::isometry::killing::smallest_eigenpairs;
use crate::isometry::terms::fair::FairTerm;
use crate::isometry::terms::orth::{orth_matrix, OrthTerm};
use crate::lsq::sparse::{
    add_to_diagonal, diagonal, dot, normal_matrix, sp_mul, sp_mul_t, SpdFactor,
};
use crate::lsq::Weighted;
use crate::mesh::Grid;
use crate::{Error, Result, Vec3};
use faer::sparse::SparseColMat;
use faer::Par;

/// The r-velocity field `w_i = c × v_i + c̄` of (5) on the vertices of `g`.
pub fn r_field(g: &Grid, c: Vec3, c_bar: Vec3) -> Vec<Vec3> {
    g.pts.iter().map(|v| c.cross(v) + c_bar).collect()
}

/// The six r-fields spanning the rigid motions: rotations about the three
/// axes through the centroid, then the three translations (flat vectors).
pub fn r_field_basis(g: &Grid) -> Vec<Vec<f64>> {
    let centre = g.pts.iter().sum::<Vec3>() / g.pts.len() as f64;
    let flat = |f: Vec<Vec3>| f.iter().flat_map(|w| [w.x, w.y, w.z]).collect();
    let axes = [Vec3::x(), Vec3::y(), Vec3::z()];
    let mut out: Vec<Vec<f64>> = axes
        .iter()
        .map(|&a| flat(r_field(g, a, -a.cross(&centre))))
        .collect();
    out.extend(axes.iter().map(|&a| flat(r_field(g, Vec3::zeros(), a))));
    out
}

/// The i-field space `ker C` of one grid (§3.1).
#[derive(Debug)]
pub struct IFieldSpace {
    rows: usize,
    cols: usize,
    grid: Grid,
    c: SparseColMat<usize, f64>,
    /// Cholesky of `C Cᵀ + δI`; `δ` regularizes the rank deficiency of `C`
    /// (flat or special grids) and is removed by iterated projection.
    cct: SpdFactor,
}

/// Projection sweeps: each multiplies the residual component along a
/// singular direction `s` of `C` by `δ/(s²+δ)`.
const PROJECTION_SWEEPS: usize = 3;

impl IFieldSpace {
    pub fn new(g: &Grid) -> Result<Self> {
        let c = orth_matrix(g);
        let ct = c
            .as_ref()
            .transpose()
            .to_col_major()
            .map_err(|e| Error::Numerical(format!("transpose of C: {e:?}")))?;
        let mut cct = faer::sparse::linalg::matmul::sparse_sparse_matmul(
            c.as_ref(),
            ct.as_ref(),
            1.0,
            Par::Seq,
        )
        .map_err(|e| Error::Numerical(format!("C Cᵀ: {e:?}")))?;
        let max_diag = diagonal(&cct).into_iter().fold(0.0f64, f64::max);
        let delta = 1e-12 * max_diag.max(f64::MIN_POSITIVE);
        add_to_diagonal(&mut cct, delta)?;
        Ok(IFieldSpace {
            rows: g.rows,
            cols: g.cols,
            cct: SpdFactor::new(&cct)?,
            grid: g.clone(),
            c,
        })
    }

    /// The matrix `C` of (6).
    pub fn matrix(&self) -> &SparseColMat<usize, f64> {
        &self.c
    }

    /// `C w`: the residuals of (4), three per face.
    pub fn residual(&self, w: &[f64]) -> Vec<f64> {
        sp_mul(&self.c, w)
    }

    /// The orthogonal projection of `w` onto `ker C`:
    /// `w − Cᵀ (C Cᵀ)⁻¹ C w`, as iterated regularized sweeps.
    pub fn project(&self, w: &[f64]) -> Vec<f64> {
        let mut p = w.to_vec();
        for _ in 0..PROJECTION_SWEEPS {
            let mut y = sp_mul(&self.c, &p);
            self.cct.solve_in_place(&mut y);
            for (pi, d) in p.iter_mut().zip(sp_mul_t(&self.c, &y)) {
                *pi -= d;
            }
        }
        p
    }

    /// `count` orthonormal i-fields, the fairest ones: the smallest
    /// eigenvectors of `CᵀC + ε M` (`M` the fairness form of (3), `C` of the
    /// normalized grid), projected
    /// exactly onto `ker C` and re-orthonormalized. The translations (zero
    /// fairness) come first; `count` should not exceed `dim ker C`
    /// (generically `3(rows+cols−1)`), beyond which the eigenvectors leave
    /// the i-field space and an error is returned.
    pub fn basis(&self, count: usize) -> Result<Vec<Vec<f64>>> {
        let n = 3 * self.rows * self.cols;
        let fair = FairTerm::new(self.rows, self.cols, 0);
        // the null space is invariant under similarities; normalizing makes
        // the relative weight of fairness independent of model units
        let unit = self.grid.normalized(&self.grid.normalization());
        let orth = OrthTerm::new(&unit, 0, None);
        let a = normal_matrix(
            &[
                Weighted::new(1.0, &orth),
                Weighted::new(FAIR_ORDERING, &fair),
            ],
            n,
        );
        let eig = smallest_eigenpairs(&a, count, None)?;
        let mut out: Vec<Vec<f64>> = Vec::with_capacity(count);
        for v in eig.vectors {
            let mut p = self.project(&v);
            for q in &out {
                let d = dot(&p, q);
                p.iter_mut().zip(q).for_each(|(a, b)| *a -= d * b);
            }
            let nrm = dot(&p, &p).sqrt();
            if nrm < 1e-8 {
                return Err(Error::Numerical(
                    "i-field basis: eigenvector left the i-field space".into(),
                ));
            }
            p.iter_mut().for_each(|a| *a /= nrm);
            out.push(p);
        }
        Ok(out)
    }
}

/// Weight of fairness relative to `CᵀC` (unit-sized grid) when ordering the
/// basis: a penalty formulation of "min wᵀMw on ker C" — small against the
/// `‖Cw‖² ~ h⁴` of smooth non-i-fields.
const FAIR_ORDERING: f64 = 1e-8;
