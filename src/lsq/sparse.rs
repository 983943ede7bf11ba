//! Sparse matrices from linear terms, and the sparse linear algebra on them
//! (`docs/design.md`, "The least-squares engine").
//!
//! In: linear [`Term`]s (their Jacobian at `x = 0` is their matrix) or
//! sparse column-major matrices. Out: the matrix `J` of a term
//! ([`linear_jacobian`]), the quadratic form `Σ λ JᵀJ` of weighted terms
//! ([`normal_matrix`]), products `A x`, `Aᵀ x`, and a sequential sparse
//! Cholesky factorization ([`SpdFactor`], faer, AMD or a caller's order).
//! The i-fields (paper §3.1, the matrix `C` of (6)) and the Killing fields
//! (§3.2.2, the matrix `K` of (7)) are built and solved with these: their
//! energies are linear terms of the same [`Term`] contract the LM engine
//! minimizes. Sequential throughout, so results do not depend on the
//! thread count.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, LltRef, SymbolicCholesky, SymmetricOrdering,
};
use faer::sparse::{SparseColMat, Triplet};
use faer::{Conj, MatMut, Par, Side};

use crate::lsq::{Rows, Term, Weighted};
use crate::{Error, Result};

/// The Jacobian of a term at `x = 0` as a sparse `rows × n_vars` matrix —
/// the matrix of a linear term (duplicate entries summed).
pub(crate) fn linear_jacobian(term: &dyn Term, n_vars: usize) -> SparseColMat<usize, f64> {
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
pub(crate) fn normal_matrix(terms: &[Weighted], n_vars: usize) -> SparseColMat<usize, f64> {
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
pub(crate) struct SpdFactor {
    symbolic: SymbolicCholesky<usize>,
    values: Vec<f64>,
}

impl SpdFactor {
    /// Factorize `a`; fails with [`Error::Numerical`] when `a` is not
    /// numerically positive definite.
    pub(crate) fn new(a: &SparseColMat<usize, f64>) -> Result<Self> {
        SpdFactor::with_order(a, None)
    }

    /// [`SpdFactor::new`] eliminating the variables in `order` (a
    /// permutation: `order[k]` is eliminated `k`-th) instead of AMD's —
    /// e.g. a nested dissection of a grid.
    pub(crate) fn with_order(
        a: &SparseColMat<usize, f64>,
        order: Option<&[usize]>,
    ) -> Result<Self> {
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

    pub(crate) fn dim(&self) -> usize {
        self.symbolic.nrows()
    }

    /// Overwrite the columns of `rhs` (`dim × k`) with `A⁻¹ rhs`.
    pub(crate) fn solve_mat_in_place(&self, rhs: MatMut<'_, f64>) {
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
    pub(crate) fn solve_in_place(&self, b: &mut [f64]) {
        let n = b.len();
        self.solve_mat_in_place(MatMut::from_column_major_slice_mut(b, n, 1));
    }
}

/// `aᵀb` of two vectors of the same length.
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
