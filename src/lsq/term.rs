//! The contract every energy term of the least-squares engine fulfils
//! (`docs/design.md`, "The least-squares engine"; the paper's energies of
//! §2.2, §3 and §4 are all sums of squares of this kind).
//!
//! In: the full variable vector `x`. Out: the term's residuals `r_k` and
//! their Jacobian rows `∂r_k/∂x`, appended to a [`Rows`] buffer. A term owns
//! whatever data it needs (reference grid, foot points, normals); its
//! energy is `Σ r_k²`, and the engine minimizes `Σ_terms weight · Σ r_k²`.
//! [`jacobian_fd_error`] checks a term's Jacobian against finite
//! differences.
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
///
/// Terms write through [`Rows::push`] and read through [`Rows::residuals`]
/// and [`Rows::row`]; the flat arrays are the engine's (and the crate's
/// terms', which rewrite columns in place).
#[derive(Default, Debug, Clone)]
pub struct Rows {
    /// One residual per row.
    pub(crate) res: Vec<f64>,
    /// Row `k` owns `cols[ptr[k]..ptr[k+1]]` and `vals[...]` (same range).
    pub(crate) ptr: Vec<usize>,
    pub(crate) cols: Vec<usize>,
    pub(crate) vals: Vec<f64>,
    /// Residuals only (see the type's docs).
    pub(crate) no_jacobian: bool,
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

    /// Room for `rows` rows and `entries` Jacobian entries beyond the
    /// current ones.
    pub(crate) fn reserve(&mut self, rows: usize, entries: usize) {
        self.res.reserve(rows);
        if !self.no_jacobian {
            self.ptr.reserve(rows);
            self.cols.reserve(entries);
            self.vals.reserve(entries);
        }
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

    /// The residuals, one per row.
    pub fn residuals(&self) -> &[f64] {
        &self.res
    }

    /// Row `k`'s Jacobian entries: variables and values, as pushed (empty
    /// in a residuals-only buffer).
    pub fn row(&self, k: usize) -> (&[usize], &[f64]) {
        match (self.ptr.get(k), self.ptr.get(k + 1)) {
            (Some(&a), Some(&b)) => (&self.cols[a..b], &self.vals[a..b]),
            _ => (&[], &[]),
        }
    }

    /// Number of Jacobian entries over all rows (0 in a residuals-only
    /// buffer).
    pub fn entries(&self) -> usize {
        self.cols.len()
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

/// Largest absolute difference between a term's analytic Jacobian and
/// central finite differences at `x`, relative to `max(1, max |J|)`.
/// A test aid for every term (also terms outside this module).
pub fn jacobian_fd_error(term: &dyn Term, x: &[f64], h: f64) -> f64 {
    let mut rows = Rows::new();
    term.eval(x, &mut rows);
    let m = rows.len();
    let n = x.len();
    let mut dense = vec![0.0; m * n];
    for k in 0..m {
        for e in rows.ptr[k]..rows.ptr[k + 1] {
            dense[k * n + rows.cols[e]] += rows.vals[e];
        }
    }
    let scale = dense.iter().fold(1.0f64, |a, v| a.max(v.abs()));
    let mut xp = x.to_vec();
    let mut err = 0.0f64;
    let (mut rp, mut rm) = (Rows::new(), Rows::new());
    for i in 0..n {
        xp[i] = x[i] + h;
        rp.clear();
        term.eval(&xp, &mut rp);
        xp[i] = x[i] - h;
        rm.clear();
        term.eval(&xp, &mut rm);
        xp[i] = x[i];
        assert_eq!(rp.len(), m, "term changed its row count");
        for k in 0..m {
            let fd = (rp.res[k] - rm.res[k]) / (2.0 * h);
            err = err.max((fd - dense[k * n + i]).abs());
        }
    }
    err / scale
}
