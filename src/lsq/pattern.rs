//! Everything that depends on one term pattern: the elimination order,
//! the [`Structure`] and the symbolic Cholesky factorization with its
//! storage (`docs/design.md`, "The least-squares engine").
//!
//! In: one evaluation's [`Rows`] (their pattern), the fixed variables, an
//! optional caller's order (else AMD) and the coupling [`Layout`]. Out: a
//! [`Pattern`] whose free variables are numbered in elimination order (so
//! no permutation happens per factorization) and whose symbolic analysis
//! (elimination tree, supernodes) every numeric refactorization of that
//! pattern reuses. A solver keeps a few patterns, so outer-loop drivers
//! (the paper's Algorithm 1) and panels of the same size pay for them once.

use faer::dyn_stack::{MemBuffer, StackReq};
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, SymbolicCholesky, SymmetricOrdering,
};
use faer::sparse::SymbolicSparseColMatRef;
use faer::{Par, Side};

use crate::error::{Error, Result};
use crate::lsq::coupling::{Coupling, Layout};
use crate::lsq::structure::{Structure, NONE};
use crate::lsq::{ordering, Rows};

/// Supernode amalgamation thresholds (faer's defaults).
const RELAX: &[(usize, f64)] = &[(4, 1.0), (16, 0.8), (48, 0.1), (usize::MAX, 0.05)];

/// Everything that depends on one list of term patterns: the elimination
/// order (folded into the numbering of the free variables, so no
/// permutation happens per factorization), the structure, the symbolic
/// Cholesky factorization and its storage.
pub(crate) struct Pattern {
    /// The term patterns this was built for (row pointers and columns).
    pub(crate) key_ptr: Vec<usize>,
    pub(crate) key_cols: Vec<usize>,
    pub(crate) coupling: Coupling,
    /// Position in elimination order → full variable.
    pub(crate) free: Vec<usize>,
    pub(crate) st: Structure,
    pub(crate) symbolic: SymbolicCholesky<u32>,
    pub(crate) l_values: Vec<f64>,
    /// Its `μ`, when `l_values` hold its factorization for this solver's
    /// current problem ([`Options::reuse_factor`](crate::lsq::Options::reuse_factor)).
    pub(crate) factored: Option<f64>,
    /// `√W·J` per Jacobian entry of the linearization factored.
    pub(crate) jac: Vec<f64>,
    /// The factorization served a step at its damping after LM had
    /// lowered `μ` (once per factorization).
    pub(crate) held: bool,
    /// `max diag(JᵀWJ)` of the last matrix assembled (the damping's scale
    /// when a kept factorization spares the assembly).
    pub(crate) max_diag: f64,
    pub(crate) mem: MemBuffer,
}

impl Pattern {
    pub(crate) fn matches(&self, rows: &Rows, coupling: Coupling) -> bool {
        self.coupling == coupling && self.key_ptr == rows.ptr && self.key_cols == rows.cols
    }

    /// `fixed[v]`: variable `v` is fixed. `order`: optional elimination
    /// order over full variables (missing free ones go last); AMD otherwise.
    pub(crate) fn build(
        rows: &Rows,
        fixed: &[bool],
        order: Option<&[usize]>,
        layout: &Layout,
    ) -> Result<Pattern> {
        let n_vars = fixed.len();
        let mut natural = vec![NONE; n_vars];
        let mut natural_full = Vec::with_capacity(n_vars);
        let mut n_free = 0usize;
        for (v, &f) in fixed.iter().enumerate() {
            if !f {
                natural[v] = n_free as u32;
                natural_full.push(v);
                n_free += 1;
            }
        }
        // Elimination order over natural free indices.
        let fwd: Vec<usize> = match order {
            Some(o) => {
                let mut seen = vec![false; n_free];
                let mut fwd: Vec<usize> = Vec::with_capacity(n_free);
                for &v in o {
                    if v < n_vars && natural[v] != NONE {
                        let f = natural[v] as usize;
                        if !std::mem::replace(&mut seen[f], true) {
                            fwd.push(f);
                        }
                    }
                }
                fwd.extend((0..n_free).filter(|&f| !seen[f]));
                fwd
            }
            None => {
                let st = Structure::build(rows, &natural, n_free, layout, &natural_full)?;
                ordering::amd(n_free, st.symbolic(n_free))?
            }
        };
        let mut inv = vec![0u32; n_free];
        for (i, &f) in fwd.iter().enumerate() {
            inv[f] = i as u32;
        }
        let reduced: Vec<u32> = natural
            .iter()
            .map(|&f| if f == NONE { NONE } else { inv[f as usize] })
            .collect();
        let mut free = vec![0usize; n_free];
        for (v, &r) in reduced.iter().enumerate() {
            if r != NONE {
                free[r as usize] = v;
            }
        }
        let st = Structure::build(rows, &reduced, n_free, layout, &free)?;
        // Validate the pattern once; per-iteration views skip the checks.
        let _ =
            SymbolicSparseColMatRef::new_checked(n_free, n_free, &st.col_ptr, None, &st.row_idx);
        // faer's symbolic analysis reads the upper triangle whenever no
        // ordering is requested, whatever `side` says: hand it the
        // transposed pattern (the numeric factorization takes the lower one).
        let (up_ptr, up_idx) = transpose_pattern(n_free, &st.col_ptr, &st.row_idx);
        let symbolic = factorize_symbolic_cholesky(
            SymbolicSparseColMatRef::new_checked(n_free, n_free, &up_ptr, None, &up_idx),
            Side::Upper,
            SymmetricOrdering::Identity,
            CholeskySymbolicParams {
                supernodal_params: faer::sparse::linalg::SymbolicSupernodalParams {
                    relax: Some(RELAX),
                },
                // With a caller's order faer's automatic choice can pick the
                // simplicial factorization (few flops per factor entry): for
                // the nested-dissection order of a face-coupled 32×32 grid
                // (172k entries) it ran 25% slower than supernodal.
                supernodal_flop_ratio_threshold: if order.is_some() {
                    faer::sparse::linalg::SupernodalThreshold::FORCE_SUPERNODAL
                } else {
                    faer::sparse::linalg::SupernodalThreshold::AUTO
                },
                ..Default::default()
            },
        )
        .map_err(|e| Error::Numerical(format!("symbolic Cholesky failed: {e:?}")))?;
        let req = StackReq::any_of(&[
            symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()),
            symbolic.solve_in_place_scratch::<f64>(1, Par::Seq),
        ]);
        Ok(Pattern {
            key_ptr: rows.ptr.clone(),
            key_cols: rows.cols.clone(),
            coupling: layout.coupling,
            free,
            l_values: vec![0.0; symbolic.len_val()],
            factored: None,
            jac: Vec::new(),
            held: false,
            max_diag: 0.0,
            mem: MemBuffer::new(req),
            st,
            symbolic,
        })
    }
}

/// The CSC pattern of the transpose of an `n × n` CSC pattern.
fn transpose_pattern(n: usize, col_ptr: &[u32], row_idx: &[u32]) -> (Vec<u32>, Vec<u32>) {
    let mut count = vec![0u32; n + 1];
    for &r in row_idx {
        count[r as usize + 1] += 1;
    }
    for i in 0..n {
        count[i + 1] += count[i];
    }
    let mut next = count.clone();
    let mut idx = vec![0u32; row_idx.len()];
    for c in 0..n {
        for &r in &row_idx[col_ptr[c] as usize..col_ptr[c + 1] as usize] {
            idx[next[r as usize] as usize] = c as u32;
            next[r as usize] += 1;
        }
    }
    (count, idx)
}
