//! The contract every energy term of the least-squares engine fulfils
//! (`shared/DESIGN.md`, "The least-squares engine").
//!
//! A term owns whatever data it needs (reference grid, foot points, normals)
//! and, given the full variable vector `x`, appends its residuals `r_k` and
//! their Jacobian rows `∂r_k/∂x` to a [`Rows`] buffer. The energy of a term
//! is `Σ r_k²`; the engine minimizes `Σ_terms weight · Σ r_k²`.
//!
//! The pattern contract: a term must push the same number of rows, each with
//! the same column list in the same order, at every evaluation (values may
//! be zero). The engine builds `JᵀJ`'s sparsity pattern and its symbolic
//! Cholesky factorization once and reuses them for every iteration; a term
//! that changes its pattern must be rebuilt as a new term.

/// Residuals and sparse Jacobian rows, appended by terms.
///
/// A buffer made by [`Rows::residuals_only`] keeps only the residuals
/// (the engine's trial points need just the energy): `push` drops the
/// entries, so `ptr`, `cols` and `vals` stay empty.
#[derive(Default, Debug, Clone)]
pub struct Rows {
    /// One residual per row.
    pub res: Vec<f64>,
    /// Row `k` owns `cols[ptr[k]..ptr[k+1]]` and `vals[...]` (same range).
    pub ptr: Vec<usize>,
    pub cols: Vec<usize>,
    pub vals: Vec<f64>,
    /// Residuals only (see the type's docs).
    pub no_jacobian: bool,
}

impl Rows {
    pub fn new() -> Self {
        Rows {
            ptr: vec![0],
            ..Default::default()
        }
    }

    /// A buffer that keeps residuals only.
    pub fn residuals_only() -> Self {
        Rows {
            no_jacobian: true,
            ..Rows::new()
        }
    }

    /// Empty the buffer, keeping its allocations.
    pub fn clear(&mut self) {
        self.res.clear();
        self.cols.clear();
        self.vals.clear();
        self.ptr.clear();
        self.ptr.push(0);
    }

    /// Append one residual with its Jacobian entries `(variable, ∂r/∂x)`.
    /// A variable may appear more than once in a row; entries are summed.
    #[inline]
    pub fn push(&mut self, residual: f64, entries: &[(usize, f64)]) {
        self.res.push(residual);
        if self.no_jacobian {
            return;
        }
        self.cols.extend(entries.iter().map(|e| e.0));
        self.vals.extend(entries.iter().map(|e| e.1));
        self.ptr.push(self.cols.len());
    }

    pub fn len(&self) -> usize {
        self.res.len()
    }

    pub fn is_empty(&self) -> bool {
        self.res.is_empty()
    }

    /// `Σ r²` of the rows from `start` on.
    pub fn energy_from(&self, start: usize) -> f64 {
        self.res[start..].iter().map(|r| r * r).sum()
    }
}

/// One energy term: residuals and their Jacobian over the engine's variables.
pub trait Term: Send + Sync {
    /// Short name for energy histories, e.g. `"iso"`, `"fair"`, `"close_mold"`.
    fn name(&self) -> &str;

    /// Append this term's residuals and Jacobian rows at `x` to `out`.
    /// Must honour the pattern contract of the module docs.
    fn eval(&self, x: &[f64], out: &mut Rows);
}

/// A term with its weight `λ` in the energy `Σ λ_t E_t`.
pub struct Weighted<'a> {
    pub weight: f64,
    pub term: &'a dyn Term,
}

impl<'a> Weighted<'a> {
    pub fn new(weight: f64, term: &'a dyn Term) -> Self {
        Weighted { weight, term }
    }
}
