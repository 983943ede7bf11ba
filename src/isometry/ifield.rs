//! i-velocity fields of a quad grid (paper §3.1).
//!
//! In: a grid `M`. Out: its space of i-velocity fields — the null space of
//! the matrix `C` of (4)/(6) — as
//! - the six r-velocity fields `w_i = c × v_i + c̄` (5), which always lie in it;
//! - [`IFieldSpace::project`], the orthogonal projection of any field onto it;
//! - [`IFieldSpace::basis`], an orthonormal set of the fairest i-fields.
//!
//! The sparse linear algebra shared with the Killing fields of §3.2 lives
//! here too: [`linear_jacobian`] and [`normal_matrix`] turn linear
//! [`Term`]s into sparse matrices (`J`, `Σ λ JᵀJ`), and [`SpdFactor`] is a
//! sequential sparse Cholesky factorization (faer, AMD ordering).
//!
//! Fields are flat vectors `[w0x, w0y, w0z, w1x, ...]` like the engine's
//! variables.

use crate::isometry::terms::orth::orth_matrix;
use crate::isometry::{Rows, Term, Weighted};
use crate::mesh::Grid;
use crate::{Error, Result, Vec3};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, LltRef, SymbolicCholesky, SymmetricOrdering,
};
use faer::sparse::{SparseColMat, Triplet};
use faer::{Conj, MatMut, Par, Side};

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

/// The Jacobian of a term at `x = 0` as a sparse `rows × n_vars` matrix —
/// the matrix of a linear term (duplicate entries summed).
pub fn linear_jacobian(term: &dyn Term, n_vars: usize) -> SparseColMat<usize, f64> {
    let mut rows = Rows::new();
    term.eval(&vec![0.0; n_vars], &mut rows);
    let mut t = Vec::with_capacity(rows.cols.len());
    for r in 0..rows.len() {
        for k in rows.ptr[r]..rows.ptr[r + 1] {
            t.push(Triplet::new(r, rows.cols[k], rows.vals[k]));
        }
    }
    SparseColMat::try_new_from_triplets(rows.len(), n_vars, &t)
        .expect("term Jacobian entries are in range")
}

/// `Σ_t λ_t J_tᵀ J_t` over linear terms (Jacobians at `x = 0`), stored with
/// both triangles: the quadratic form of the energy `Σ λ_t ‖J_t x‖²`.
pub fn normal_matrix(terms: &[Weighted], n_vars: usize) -> SparseColMat<usize, f64> {
    // J with rows scaled by √λ, then K = JᵀJ by sparse product (cheaper than
    // expanding every row's outer product into triplets)
    let zero = vec![0.0; n_vars];
    let mut t = Vec::new();
    let mut rows = Rows::new();
    let mut row0 = 0;
    for w in terms {
        rows.clear();
        w.term.eval(&zero, &mut rows);
        let s = w.weight.sqrt();
        for r in 0..rows.len() {
            for k in rows.ptr[r]..rows.ptr[r + 1] {
                t.push(Triplet::new(row0 + r, rows.cols[k], s * rows.vals[k]));
            }
        }
        row0 += rows.len();
    }
    let j = SparseColMat::try_new_from_triplets(row0, n_vars, &t)
        .expect("term Jacobian entries are in range");
    let jt = j
        .as_ref()
        .transpose()
        .to_col_major()
        .expect("transpose of a valid matrix");
    faer::sparse::linalg::matmul::sparse_sparse_matmul(jt.as_ref(), j.as_ref(), 1.0, Par::Seq)
        .expect("product of valid matrices")
}

/// `y = A x` for a sparse column-major matrix.
pub fn sp_mul(a: &SparseColMat<usize, f64>, x: &[f64]) -> Vec<f64> {
    let a = a.as_ref();
    let (cp, ri, v) = (a.symbolic().col_ptr(), a.symbolic().row_idx(), a.val());
    let mut y = vec![0.0; a.nrows()];
    for (j, &xj) in x.iter().enumerate().take(a.ncols()) {
        for k in cp[j]..cp[j + 1] {
            y[ri[k]] += v[k] * xj;
        }
    }
    y
}

/// `y = Aᵀ x` for a sparse column-major matrix.
pub fn sp_mul_t(a: &SparseColMat<usize, f64>, x: &[f64]) -> Vec<f64> {
    let a = a.as_ref();
    let (cp, ri, v) = (a.symbolic().col_ptr(), a.symbolic().row_idx(), a.val());
    (0..a.ncols())
        .map(|j| (cp[j]..cp[j + 1]).map(|k| v[k] * x[ri[k]]).sum())
        .collect()
}

/// Sparse Cholesky factorization `A = LLᵀ` of a symmetric positive definite
/// matrix (lower triangle read), sequential so results do not depend on the
/// thread count.
#[derive(Debug)]
pub struct SpdFactor {
    symbolic: SymbolicCholesky<usize>,
    values: Vec<f64>,
}

impl SpdFactor {
    /// Factorize `a`; fails with [`Error::Numerical`] when `a` is not
    /// numerically positive definite.
    pub fn new(a: &SparseColMat<usize, f64>) -> Result<Self> {
        SpdFactor::with_order(a, None)
    }

    /// [`SpdFactor::new`] eliminating the variables in `order` (a
    /// permutation: `order[k]` is eliminated `k`-th) instead of AMD's —
    /// e.g. a nested dissection of a grid.
    pub fn with_order(a: &SparseColMat<usize, f64>, order: Option<&[usize]>) -> Result<Self> {
        let inverse: Vec<usize> = match order {
            Some(o) => {
                let mut inv = vec![usize::MAX; o.len()];
                for (k, &v) in o.iter().enumerate() {
                    if v >= o.len() || inv[v] != usize::MAX {
                        return Err(Error::Numerical(
                            "elimination order is not a permutation".into(),
                        ));
                    }
                    inv[v] = k;
                }
                inv
            }
            None => Vec::new(),
        };
        let ordering = match order {
            Some(o) if o.len() == a.nrows() => {
                SymmetricOrdering::Custom(faer::perm::PermRef::new_checked(o, &inverse, o.len()))
            }
            Some(_) => {
                return Err(Error::Numerical(
                    "elimination order has the wrong size".into(),
                ))
            }
            None => SymmetricOrdering::Amd,
        };
        let symbolic =
            factorize_symbolic_cholesky(a.symbolic(), Side::Lower, ordering, Default::default())
                .map_err(|e| Error::Numerical(format!("symbolic Cholesky: {e:?}")))?;
        let mut values = vec![0.0; symbolic.len_val()];
        let mut mem = MemBuffer::new(
            symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()),
        );
        symbolic
            .factorize_numeric_llt(
                &mut values,
                a.as_ref(),
                Side::Lower,
                LltRegularization::default(),
                Par::Seq,
                MemStack::new(&mut mem),
                Default::default(),
            )
            .map_err(|e| Error::Numerical(format!("sparse Cholesky: {e:?}")))?;
        Ok(SpdFactor { symbolic, values })
    }

    pub fn dim(&self) -> usize {
        self.symbolic.nrows()
    }

    /// Overwrite the columns of `rhs` (`dim × k`) with `A⁻¹ rhs`.
    pub fn solve_mat_in_place(&self, rhs: MatMut<'_, f64>) {
        let mut mem = MemBuffer::new(
            self.symbolic
                .solve_in_place_scratch::<f64>(rhs.ncols(), Par::Seq),
        );
        LltRef::new(&self.symbolic, &self.values).solve_in_place_with_conj(
            Conj::No,
            rhs,
            Par::Seq,
            MemStack::new(&mut mem),
        );
    }

    /// Overwrite `b` with `A⁻¹ b`.
    pub fn solve_in_place(&self, b: &mut [f64]) {
        let n = b.len();
        self.solve_mat_in_place(MatMut::from_column_major_slice_mut(b, n, 1));
    }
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
        let fair = crate::isometry::terms::fair::FairTerm::new(self.rows, self.cols, 0);
        // the null space is invariant under similarities; normalizing makes
        // the relative weight of fairness independent of model units
        let unit = self.grid.normalized(&self.grid.normalization());
        let orth = crate::isometry::terms::orth::OrthTerm::new(&unit, 0, None);
        let a = normal_matrix(
            &[
                Weighted::new(1.0, &orth),
                Weighted::new(FAIR_ORDERING, &fair),
            ],
            n,
        );
        let eig = crate::isometry::killing::smallest_eigenpairs(&a, count, None)?;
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

pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The diagonal of a square sparse matrix.
pub(crate) fn diagonal(a: &SparseColMat<usize, f64>) -> Vec<f64> {
    let a = a.as_ref();
    let (cp, ri, v) = (a.symbolic().col_ptr(), a.symbolic().row_idx(), a.val());
    (0..a.ncols())
        .map(|j| {
            (cp[j]..cp[j + 1])
                .filter(|&k| ri[k] == j)
                .map(|k| v[k])
                .sum()
        })
        .collect()
}

/// `A + s I` in place; the diagonal must be structurally present.
pub(crate) fn add_to_diagonal(a: &mut SparseColMat<usize, f64>, s: f64) -> Result<()> {
    let n = a.ncols();
    let (cp, ri) = {
        let sym = a.symbolic();
        (sym.col_ptr().to_vec(), sym.row_idx().to_vec())
    };
    let v = a.val_mut();
    for j in 0..n {
        let k = (cp[j]..cp[j + 1])
            .find(|&k| ri[k] == j)
            .ok_or_else(|| Error::Numerical(format!("structurally zero diagonal at {j}")))?;
        v[k] += s;
    }
    Ok(())
}
