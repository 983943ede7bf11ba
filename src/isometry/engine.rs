//! The one least-squares engine (`shared/DESIGN.md`, "The least-squares engine").
//!
//! In: a weighted list of [`Term`]s over a flat variable vector `x`, some of
//! whose entries are fixed. Out: `x` moved to (a local) minimizer of
//! `E(x) = Σ_t λ_t Σ_k r_{t,k}(x)²`, with a [`Report`] of energies and timings.
//!
//! Method: Gauss–Newton with Levenberg–Marquardt damping after Madsen,
//! Nielsen & Tingleff 2004, §3.2 (Algorithm 3.16): `μ0 = τ·max diag(JᵀJ)`,
//! gain ratio `ρ`, `μ ← μ·max(1/3, 1−(2ρ−1)³)` on acceptance, `μ ← μν, ν ← 2ν`
//! on rejection. Each step solves `(JᵀWJ + μI) δ = −JᵀWr` by faer's sparse
//! Cholesky.
//!
//! Speed: the sparsity pattern of `JᵀJ` is built once per term pattern; every
//! Jacobian row group's entry pairs are mapped to slots of the CSC value
//! array, so assembly is a scatter-add with no sorting. The fill-reducing
//! order (AMD, or a caller's nested dissection) is folded into the numbering
//! of the free variables, so no permutation happens per factorization. The
//! symbolic factorization (elimination tree, supernodes) is computed once per
//! pattern; each iteration only refactors numerically into reused storage. A
//! [`Solver`] keeps a few patterns between calls, so outer-loop drivers
//! (Algorithm 1) and panels of the same size pay for them once.
//! Factorization and solve run with `Par::Seq`: parallelism belongs across
//! panels, and the result is then independent of the thread count. A driver
//! on a quad grid may say where the vertices live ([`GridVars`]):
//! [`Solver::set_grid_nested_dissection`] then gives a nested-dissection
//! order, and [`Coupling::Faces`] majorizes couplings of vertices that share
//! no face (exact gradient, sparser normal matrix). The last trial point of
//! a call is evaluated without its Jacobian. Within one LM run (a driver's
//! sequence of [`Solver::step`]s), a factorization is reused while the
//! weighted Jacobian and `μ` have not moved ([`Options::reuse_factor`]):
//! near a stationary point that saves whole factorizations, and the normal
//! matrix is then not even assembled (one pass over the Jacobian gives the
//! gradient and the comparison).
//!
//! Fixed variables are removed from the system (their Jacobian entries are
//! dropped). A non-positive pivot (a numerically singular system) is treated
//! like a rejected step: `μ` is raised and the factorization repeated.

use std::time::{Duration, Instant};

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, SymbolicCholesky, SymmetricOrdering,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

use crate::error::{Error, Result};
use crate::isometry::{Rows, Term, Weighted};

/// Stopping rules and damping of [`Solver::minimize`].
#[derive(Clone, Debug)]
pub struct Options {
    /// Cap on accepted LM steps.
    pub max_iterations: usize,
    /// Stop once the weighted energy `E` is at or below this.
    pub energy_threshold: f64,
    /// Madsen's `τ`: initial damping `μ0 = τ·max diag(JᵀWJ)`.
    pub damping_factor: f64,
    /// Stop when `‖JᵀWr‖∞` is at or below this (a stationary point).
    pub gradient_tolerance: f64,
    /// Stop when `‖δ‖ ≤ tol·(‖x‖ + tol)` (no more progress possible).
    pub step_tolerance: f64,
    /// Start from the damping `μ` the previous call ended with (same
    /// pattern) instead of `μ0`, so that a driver's sequence of calls behaves
    /// like one LM run: `μ` keeps falling as the iterate converges.
    pub continue_damping: bool,
    /// Keep `μ ≥ c·max_k |w_k r_k|` at the start of a call (0 = off). The
    /// Gauss–Newton model drops `Σ w_k r_k ∇²r_k`, which for the quadratic
    /// residuals of (1) is of the size of the weighted residuals: at a
    /// minimum that keeps a residual, a smaller damping overshoots and the
    /// step is rejected (a damping tied to the residual is Fan & Yuan's
    /// choice for LM, 2005). Far from the minimum it only slows the descent
    /// (measured: the mapping's L-err after 10 rounds 5e-2 instead of
    /// 4.7e-4), so drivers turn it on once their energy has stalled.
    pub residual_damping: f64,
    /// Reuse the last numeric factorization of the same pattern while the
    /// weighted Jacobian `√W·J` differs from the factored linearization's
    /// by at most this, relative, in the Frobenius norm, and `μ` from the
    /// factored damping by at most 10% or, once per factorization, by one
    /// LM decrease (see [`REUSE_DAMPING`]; 0 = refactor every step). Near a
    /// stationary point the linearization barely changes from step to step
    /// (measured on registration's last rounds: 1.3e-5 to 4.1e-5), and a
    /// refactorization costs 6–9 triangular solves. The step then solves
    /// the factored system with the exact gradient `JᵀWr`; its predicted
    /// decrease is taken from the current Gauss–Newton model (`Σ w (Jδ)²`
    /// from the rows), so the gain ratio judges it as any other step, and a
    /// rejected reused step is retried with a fresh factorization at the
    /// same `μ` (never worse than not reusing, save one solve). The
    /// comparison is on `J`, not `JᵀWJ`, so that a reused step never
    /// assembles the normal matrix.
    pub reuse_factor: f64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            max_iterations: 100,
            energy_threshold: 0.0,
            damping_factor: 1e-6,
            gradient_tolerance: 1e-30,
            step_tolerance: 1e-15,
            continue_damping: false,
            residual_damping: 0.0,
            reuse_factor: REUSE_FACTOR,
        }
    }
}

/// Wall-clock time spent in the phases of the solver.
#[derive(Clone, Copy, Debug, Default)]
pub struct Timing {
    /// Term evaluation plus scatter-add of `JᵀWJ` and `JᵀWr`.
    pub assembly: Duration,
    /// Numeric Cholesky refactorizations.
    pub factorization: Duration,
    /// Triangular solves.
    pub solve: Duration,
    /// Pattern construction and symbolic factorization (once per pattern).
    pub symbolic: Duration,
    /// Number of numeric factorizations performed.
    pub factorizations: usize,
    /// Steps solved with an earlier factorization ([`Options::reuse_factor`]).
    pub reused: usize,
    /// Number of term evaluations (linearizations) performed.
    pub evaluations: usize,
}

impl Timing {
    /// Add another timing into this one.
    pub fn add(&mut self, o: &Timing) {
        self.assembly += o.assembly;
        self.factorization += o.factorization;
        self.solve += o.solve;
        self.symbolic += o.symbolic;
        self.factorizations += o.factorizations;
        self.reused += o.reused;
        self.evaluations += o.evaluations;
    }

    /// Total of all phases.
    pub fn total(&self) -> Duration {
        self.assembly + self.factorization + self.solve + self.symbolic
    }
}

/// What a solver call did.
#[derive(Clone, Debug, Default)]
pub struct Report {
    /// Accepted LM steps.
    pub iterations: usize,
    /// Weighted total energy `E`, before the first step and after each accepted one.
    pub energy: Vec<f64>,
    /// Per term `(name, Σ r²)` (unweighted), at the same instants as `energy`.
    pub terms: Vec<Vec<(String, f64)>>,
    /// Whether a stopping rule other than the iteration cap ended the run
    /// (energy threshold, stationary gradient, or no further progress).
    pub converged: bool,
    /// Rejected trial steps (damping raised).
    pub rejected: usize,
    pub timing: Timing,
}

impl Report {
    /// The last recorded unweighted energy of the term called `name`.
    pub fn final_term(&self, name: &str) -> Option<f64> {
        self.terms
            .last()?
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, e)| *e)
    }

    /// The recorded history of the unweighted energy of term `name`.
    pub fn term_history(&self, name: &str) -> Vec<f64> {
        self.terms
            .iter()
            .filter_map(|t| t.iter().find(|(n, _)| n == name).map(|(_, e)| *e))
            .collect()
    }

    /// Append another report (e.g. the next outer iteration): histories are
    /// concatenated without repeating the shared start point.
    pub fn append(&mut self, o: &Report) {
        let skip = usize::from(!self.energy.is_empty());
        self.energy.extend(o.energy.iter().skip(skip));
        self.terms.extend(o.terms.iter().skip(skip).cloned());
        self.iterations += o.iterations;
        self.rejected += o.rejected;
        self.converged = o.converged;
        self.timing.add(&o.timing);
    }
}

const NONE: u32 = u32::MAX;

/// Where the vertices of a `rows × cols` grid live in the variable vector:
/// block `(offset, stride)` gives vertex `k` the variables
/// `offset + stride·k .. offset + stride·(k+1)` (e.g. the coordinates of
/// `M'`, or one normal offset per vertex of `M`). It gives the engine a
/// nested-dissection order ([`Solver::set_grid_nested_dissection`]) and
/// tells [`Coupling::Faces`] which vertices share a face.
#[derive(Clone, Debug, PartialEq)]
pub struct GridVars {
    pub rows: usize,
    pub cols: usize,
    pub blocks: Vec<(usize, usize)>,
}

impl GridVars {
    /// The three coordinates of each vertex, from variable `offset` on.
    pub fn coords(rows: usize, cols: usize, offset: usize) -> GridVars {
        GridVars {
            rows,
            cols,
            blocks: vec![(offset, 3)],
        }
    }

    /// The grid vertex variable `v` belongs to, if any.
    fn vertex(&self, v: usize) -> Option<usize> {
        let n = self.rows * self.cols;
        self.blocks
            .iter()
            .find(|&&(o, s)| v >= o && v < o + s * n)
            .map(|&(o, s)| (v - o) / s)
    }

    fn share_face(&self, a: usize, b: usize) -> bool {
        match (self.vertex(a), self.vertex(b)) {
            (Some(p), Some(q)) => {
                let c = self.cols;
                (p / c).abs_diff(q / c) <= 1 && (p % c).abs_diff(q % c) <= 1
            }
            _ => true,
        }
    }
}

/// Which pairs of variables keep their entry in the damped normal matrix.
///
/// A pair that is dropped is *majorized*: its entry `h_pq` is removed and
/// `|h_pq|` added to both diagonal entries, which adds the positive
/// semidefinite `[[|h|, −h], [−h, |h|]]`. The model Hessian then bounds
/// `JᵀWJ` from above, so every step minimizes a majorizing quadratic, the
/// gain ratio still governs the damping, and the gradient `JᵀWr` is exact
/// (minimizers are unchanged). Fairness triples (3) couple vertices two
/// apart, which widens every separator of the grid: on a 32×32 grid they
/// double the Cholesky factor and triple its flops.
///
/// The price is slower progress in smooth modes that only fairness
/// stiffens (the majorizer grows like ω², fairness like ω⁴): on the
/// isometric mapping, whose bending shape fairness selects, L-err after 10
/// rounds rises from 4.7e-4 to 5e-2, so the mapping keeps `All`.
/// Registration, where the mold fixes the shape and fairness only steadies
/// the first rounds, uses `Faces`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Coupling {
    /// Every pair the Jacobian couples keeps its entry (exact Gauss–Newton).
    #[default]
    All,
    /// Only variables of vertices sharing a face of the [`GridVars`] grid
    /// keep their entry; variables outside the grid keep all of theirs.
    Faces,
}

/// The solver's grid and coupling rule, as pattern construction sees them.
struct Layout<'a> {
    grid: Option<&'a GridVars>,
    coupling: Coupling,
}

impl Layout<'_> {
    #[inline]
    fn keeps(&self, a: usize, b: usize) -> bool {
        match (self.coupling, self.grid) {
            (Coupling::Faces, Some(g)) => g.share_face(a, b),
            _ => true,
        }
    }
}

/// Rows are grouped for assembly: a run of consecutive rows whose free
/// columns are all columns of one of its rows (e.g. the three residuals of
/// one face, or the three coordinates of one tangential-fairness triple),
/// and later runs whose columns all lie in such a group's union (the same
/// face's orthogonality rows). A group accumulates its dense block
/// `Σ w g gᵀ` locally and scatters it once, so the pattern is unchanged and
/// the scatter traffic drops; each row's outer product touches only its
/// own columns of the union.
const GROUP_LOOKAHEAD: usize = 8;
const GROUP_MAX_COLS: usize = 32;

/// Default of [`Options::reuse_factor`]: above the step-to-step change of
/// `√W·J` in registration's settled rounds (≤ 4.1e-5 on the benchmark
/// panel), far below that of a mapping whose shape is still forming (its
/// normal matrix changes by ≥ 9e-3), where a stale factor would only cost
/// rejected steps.
const REUSE_FACTOR: f64 = 1e-4;

/// A reused factorization's damping may differ from the step's `μ` by at
/// most this fraction. The Frobenius norm does not see `μ` where it
/// matters, in the near-null space of `JᵀWJ` that the damping governs:
/// there a step at a stale, 3× larger `μ` creeps (measured on a wave-roof
/// panel: the energy stalled 1% above the fresh run's and the panel missed
/// convergence). LM moves `μ` by factors of 1/3 to 2, so this admits only
/// rounds where the damping holds still, e.g. at the residual floor of
/// [`Options::residual_damping`] — with one exception: a factorization may
/// serve one step at its own damping after LM lowered `μ` (by at most 3×).
/// That step is an LM step whose damping falls one round later; the next
/// refactors, so `μ` still falls at least 3× every two steps and cannot
/// creep. Measured: registration's benchmark panel 5 factorizations
/// instead of 6 (design side fixed: 6 instead of 8), the same final energy
/// to 7 digits; wave roof 1899 instead of 2158, L-err 5.6650e-6 as before
/// and every panel in as many iterations.
const REUSE_DAMPING: f64 = 0.1;

/// The most an accepted LM step lowers `μ` by (Madsen et al. 2004 §3.2:
/// `μ·max(1/3, 1 − (2ρ − 1)³)`); [`Solver::kept_damping`] relies on it.
const MAX_DAMPING_DECREASE: f64 = 3.0;

/// How many patterns a solver keeps.
const MAX_PATTERNS: usize = 4;

/// Supernode amalgamation thresholds (faer's defaults).
const RELAX: &[(usize, f64)] = &[(4, 1.0), (16, 0.8), (48, 0.1), (usize::MAX, 0.05)];

/// Row groups and their column unions over some numbering of the free
/// variables, and the lower-triangular CSC pattern of `JᵀJ` they induce.
struct Structure {
    /// Per Jacobian entry: position in its group's union, or `NONE` if fixed.
    ent_local: Vec<u32>,
    /// Per Jacobian entry: its free column, or `NONE` if fixed.
    ent_col: Vec<u32>,
    /// Group `g` owns rows `grp_rows[grp_row[g]..grp_row[g+1]]`, union
    /// columns `union_col[grp_col[g]..grp_col[g+1]]`, slots from `grp_slot[g]`.
    grp_rows: Vec<u32>,
    grp_row: Vec<usize>,
    grp_col: Vec<usize>,
    grp_slot: Vec<usize>,
    union_col: Vec<u32>,
    /// Per group, the lower-triangle pairs `(p, q ≤ p)` of its union.
    slots: Vec<u32>,
    col_ptr: Vec<u32>,
    row_idx: Vec<u32>,
    diag_slot: Vec<usize>,
    /// Slots with the `DECOUPLED` bit index this table: the diagonal slots
    /// of the pair's two variables, which receive `|h_pq|` each.
    decoupled: Vec<(u32, u32)>,
}

/// `a ⊆ b` for sorted, deduplicated lists.
fn is_subset(a: &[u32], b: &[u32]) -> bool {
    let mut j = 0;
    a.iter().all(|x| {
        while j < b.len() && b[j] < *x {
            j += 1;
        }
        j < b.len() && b[j] == *x
    })
}

/// Marks a slot of a decoupled pair (see [`Coupling`]).
const DECOUPLED: u32 = 1 << 31;

impl Structure {
    /// `full[c]`: the full variable of numbered free variable `c`, for the
    /// layout's coupling rule.
    fn build(
        rows: &Rows,
        reduced: &[u32],
        n_free: usize,
        layout: &Layout,
        full: &[usize],
    ) -> Result<Structure> {
        let n_rows = rows.len();
        // Distinct free columns per row.
        let mut rcols: Vec<Vec<u32>> = Vec::with_capacity(n_rows);
        for k in 0..n_rows {
            let mut d: Vec<u32> = rows.cols[rows.ptr[k]..rows.ptr[k + 1]]
                .iter()
                .map(|&c| reduced[c])
                .filter(|&c| c != NONE)
                .collect();
            d.sort_unstable();
            d.dedup();
            rcols.push(d);
        }
        // Greedy grouping of consecutive rows with a short lookahead.
        let mut runs: Vec<(usize, usize, Vec<u32>)> = Vec::new();
        let mut k = 0;
        let mut uni: Vec<u32> = Vec::new();
        while k < n_rows {
            let mut best = k;
            uni.clear();
            uni.extend_from_slice(&rcols[k]);
            let mut widest = rcols[k].len();
            for (i, r) in rcols[k + 1..(k + GROUP_LOOKAHEAD).min(n_rows)]
                .iter()
                .enumerate()
            {
                let e = k + 1 + i;
                uni.extend_from_slice(r);
                uni.sort_unstable();
                uni.dedup();
                if uni.len() > GROUP_MAX_COLS {
                    break;
                }
                widest = widest.max(r.len());
                if widest == uni.len() {
                    best = e;
                }
            }
            let mut u: Vec<u32> = rcols[k..=best].concat();
            u.sort_unstable();
            u.dedup();
            runs.push((k, best + 1, u));
            k = best + 1;
        }
        // Runs whose columns all lie in an earlier group's union join that
        // group (e.g. a face's orthogonality rows join its isometry rows,
        // a vertex triple's plain-fairness rows its tangential ones): one
        // dense block and one scatter instead of two.
        let mut hosts_of: std::collections::HashMap<u32, Vec<usize>> =
            std::collections::HashMap::new();
        let mut members: Vec<Vec<usize>> = Vec::new(); // group → its runs
        let mut unions: Vec<Vec<u32>> = Vec::new();
        for (r, (_, _, u)) in runs.iter().enumerate() {
            let host = u.first().and_then(|c| {
                hosts_of.get(c).and_then(|hs| {
                    hs.iter()
                        .copied()
                        .filter(|&h| is_subset(u, &unions[h]))
                        .min_by_key(|&h| unions[h].len())
                })
            });
            match host {
                Some(h) => members[h].push(r),
                None => {
                    let g = unions.len();
                    for &c in u {
                        hosts_of.entry(c).or_default().push(g);
                    }
                    unions.push(u.clone());
                    members.push(vec![r]);
                }
            }
        }
        drop(hosts_of);
        let mut grp_rows: Vec<u32> = Vec::with_capacity(n_rows);
        let mut grp_row = vec![0];
        let mut grp_col = vec![0];
        let mut union_col: Vec<u32> = Vec::new();
        let mut ent_local = vec![NONE; rows.cols.len()];
        for (u, runs_of) in unions.iter().zip(&members) {
            for &r in runs_of {
                let (r0, r1, _) = runs[r];
                for row in r0..r1 {
                    grp_rows.push(row as u32);
                    for e in rows.ptr[row]..rows.ptr[row + 1] {
                        let c = reduced[rows.cols[e]];
                        if c != NONE {
                            ent_local[e] = u.binary_search(&c).expect("column in union") as u32;
                        }
                    }
                }
            }
            grp_row.push(grp_rows.len());
            union_col.extend_from_slice(u);
            grp_col.push(union_col.len());
        }
        drop(rcols);
        let n_groups = grp_row.len() - 1;

        // Lower-triangle pattern, plus the whole diagonal (damping).
        let mut col_rows: Vec<Vec<usize>> = (0..n_free).map(|c| vec![c]).collect();
        for g in 0..n_groups {
            let u = &union_col[grp_col[g]..grp_col[g + 1]];
            for p in 0..u.len() {
                for &q in &u[..=p] {
                    // u is sorted: u[p] ≥ q.
                    if layout.keeps(full[u[p] as usize], full[q as usize]) {
                        col_rows[q as usize].push(u[p] as usize);
                    }
                }
            }
        }
        let total: usize = col_rows.iter().map(|l| l.len()).sum();
        if total >= (i32::MAX as usize) / 2 {
            return Err(Error::Numerical("normal-equation pattern too large".into()));
        }
        let mut col_ptr: Vec<u32> = Vec::with_capacity(n_free + 1);
        let mut row_idx: Vec<u32> = Vec::new();
        col_ptr.push(0);
        for list in &mut col_rows {
            list.sort_unstable();
            list.dedup();
            row_idx.extend(list.iter().map(|&r| r as u32));
            col_ptr.push(row_idx.len() as u32);
        }
        drop(col_rows);
        let find = |r: usize, c: usize| -> u32 {
            let (a, b) = (col_ptr[c] as usize, col_ptr[c + 1] as usize);
            (a + row_idx[a..b]
                .binary_search(&(r as u32))
                .expect("slot in pattern")) as u32
        };
        let mut grp_slot = Vec::with_capacity(n_groups + 1);
        let mut slots = Vec::new();
        let mut decoupled = Vec::new();
        for g in 0..n_groups {
            grp_slot.push(slots.len());
            let u = &union_col[grp_col[g]..grp_col[g + 1]];
            for p in 0..u.len() {
                for &q in &u[..=p] {
                    let (a, b) = (u[p] as usize, q as usize);
                    if layout.keeps(full[a], full[b]) {
                        slots.push(find(a, b));
                    } else {
                        slots.push(DECOUPLED | decoupled.len() as u32);
                        decoupled.push((find(a, a), find(b, b)));
                    }
                }
            }
        }
        grp_slot.push(slots.len());
        let diag_slot = (0..n_free).map(|c| find(c, c) as usize).collect();
        let ent_col = rows.cols.iter().map(|&c| reduced[c]).collect();
        Ok(Structure {
            ent_local,
            ent_col,
            grp_rows,
            grp_row,
            grp_col,
            grp_slot,
            union_col,
            slots,
            col_ptr,
            row_idx,
            diag_slot,
            decoupled,
        })
    }

    fn symbolic(&self, n: usize) -> SymbolicSparseColMatRef<'_, u32> {
        debug_assert_eq!(self.col_ptr.len(), n + 1);
        // SAFETY: built by `Structure::build`: `col_ptr` is non-decreasing
        // from 0 to `row_idx.len()`, every column's row indices are sorted,
        // unique and below `n` (checked once in `Pattern::build`).
        unsafe { SymbolicSparseColMatRef::new_unchecked(n, n, &self.col_ptr, None, &self.row_idx) }
    }

    /// `g = JᵀWr`, and the change of `√W·J` from `kept` (a copy made by
    /// [`Structure::weighted_jacobian`] for the same pattern): returns
    /// `(‖√W J − kept‖², ‖√W J‖²)` over the free entries. One pass over the
    /// rows, none over the normal matrix.
    fn gradient_and_change(
        &self,
        rows: &Rows,
        weights: &[f64],
        kept: &[f64],
        g: &mut [f64],
    ) -> (f64, f64) {
        g.iter_mut().for_each(|v| *v = 0.0);
        let (mut diff, mut norm) = (0.0f64, 0.0f64);
        for row in 0..rows.len() {
            let w = weights[row];
            let (wr, sw) = (w * rows.res[row], w.sqrt());
            let (mut d_row, mut n_row) = (0.0, 0.0);
            for e in rows.ptr[row]..rows.ptr[row + 1] {
                let c = self.ent_col[e];
                if c != NONE {
                    let v = rows.vals[e];
                    g[c as usize] += wr * v;
                    let (a, k) = (sw * v, kept[e]);
                    d_row += (a - k) * (a - k);
                    n_row += a * a;
                }
            }
            diff += d_row;
            norm += n_row;
        }
        (diff, norm)
    }

    /// `out[e] = √w·J_e` per Jacobian entry (0 on fixed columns).
    fn weighted_jacobian(&self, rows: &Rows, weights: &[f64], out: &mut Vec<f64>) {
        out.clear();
        out.resize(rows.vals.len(), 0.0);
        for row in 0..rows.len() {
            let sw = weights[row].sqrt();
            for e in rows.ptr[row]..rows.ptr[row + 1] {
                if self.ent_col[e] != NONE {
                    out[e] = sw * rows.vals[e];
                }
            }
        }
    }

    /// `δᵀJᵀWJδ = Σ_k w_k (J_k δ)²`, the Gauss–Newton model's curvature
    /// along `δ` (over free columns).
    fn model_curvature(&self, rows: &Rows, weights: &[f64], delta: &[f64]) -> f64 {
        (0..rows.len())
            .map(|row| {
                let jd: f64 = (rows.ptr[row]..rows.ptr[row + 1])
                    .filter(|&e| self.ent_col[e] != NONE)
                    .map(|e| rows.vals[e] * delta[self.ent_col[e] as usize])
                    .sum();
                weights[row] * jd * jd
            })
            .sum()
    }

    /// Scatter-add `JᵀWJ` into `a` and `JᵀWr` into `g` (both zeroed first).
    ///
    /// Each group's rows are gathered into a dense `m × u` block `G` over
    /// the group's union of columns; `GᵀWG` is formed by a small dense kernel
    /// ([`group_block`]) and its lower triangle scattered to the group's
    /// slots.
    fn assemble(&self, rows: &Rows, weights: &[f64], a: &mut [f64], g: &mut [f64]) {
        a.iter_mut().for_each(|v| *v = 0.0);
        g.iter_mut().for_each(|v| *v = 0.0);
        let mut blk = GroupBlock::new();
        let kernel = group_kernel();
        for grp in 0..self.grp_row.len() - 1 {
            let cols = &self.union_col[self.grp_col[grp]..self.grp_col[grp + 1]];
            let u = cols.len();
            if u == 0 {
                continue;
            }
            blk.start(u);
            let mut any = false;
            for &row in &self.grp_rows[self.grp_row[grp]..self.grp_row[grp + 1]] {
                let row = row as usize;
                let w = weights[row];
                if w == 0.0 {
                    continue;
                }
                any = true;
                if blk.m == BLOCK_ROWS {
                    kernel(&mut blk);
                }
                let gr = blk.next_row(w, w * rows.res[row]);
                for e in rows.ptr[row]..rows.ptr[row + 1] {
                    let l = self.ent_local[e];
                    if l != NONE {
                        gr[l as usize] += rows.vals[e];
                    }
                }
            }
            if !any {
                continue;
            }
            kernel(&mut blk);
            for (&c, &v) in cols.iter().zip(&blk.gsum[..u]) {
                g[c as usize] += v;
            }
            let mut slots = self.slots[self.grp_slot[grp]..].iter();
            for p in 0..u {
                for &v in &blk.h[p * u..=p * u + p] {
                    let slot = *slots.next().expect("one slot per pair");
                    if slot & DECOUPLED == 0 {
                        a[slot as usize] += v;
                    } else {
                        let (sp, sq) = self.decoupled[(slot & !DECOUPLED) as usize];
                        a[sp as usize] += v.abs();
                        a[sq as usize] += v.abs();
                    }
                }
            }
        }
    }
}

/// Rows of a [`GroupBlock`] between two kernel calls.
const BLOCK_ROWS: usize = 16;

/// One row group's Jacobian rows as a dense block over its union of `u`
/// columns, and the accumulated `h = GᵀWG` (full `u × u`, row-major) and
/// `gsum = GᵀWr`.
struct GroupBlock {
    u: usize,
    m: usize,
    g: [f64; BLOCK_ROWS * GROUP_MAX_COLS],
    w: [f64; BLOCK_ROWS],
    wr: [f64; BLOCK_ROWS],
    h: [f64; GROUP_MAX_COLS * GROUP_MAX_COLS],
    gsum: [f64; GROUP_MAX_COLS],
}

impl GroupBlock {
    fn new() -> Box<GroupBlock> {
        Box::new(GroupBlock {
            u: 0,
            m: 0,
            g: [0.0; BLOCK_ROWS * GROUP_MAX_COLS],
            w: [0.0; BLOCK_ROWS],
            wr: [0.0; BLOCK_ROWS],
            h: [0.0; GROUP_MAX_COLS * GROUP_MAX_COLS],
            gsum: [0.0; GROUP_MAX_COLS],
        })
    }

    fn start(&mut self, u: usize) {
        self.u = u;
        self.m = 0;
        self.h[..u * u].iter_mut().for_each(|v| *v = 0.0);
        self.gsum[..u].iter_mut().for_each(|v| *v = 0.0);
    }

    /// A zeroed row of `G` with weight `w` and weighted residual `wr`.
    fn next_row(&mut self, w: f64, wr: f64) -> &mut [f64] {
        let (m, u) = (self.m, self.u);
        self.w[m] = w;
        self.wr[m] = wr;
        self.m += 1;
        let row = &mut self.g[m * u..(m + 1) * u];
        row.iter_mut().for_each(|v| *v = 0.0);
        row
    }
}

/// `h += GᵀWG`, `gsum += GᵀWr` over the block's rows, which it then empties.
#[inline(always)]
fn group_block(b: &mut GroupBlock) {
    match b.u {
        3 => block_n::<3>(b),
        4 => block_n::<4>(b),
        6 => block_n::<6>(b),
        9 => block_n::<9>(b),
        12 => block_n::<12>(b),
        16 => block_n::<16>(b),
        _ => block_any(b),
    }
    b.m = 0;
}

/// [`group_block`] for a union of `N` columns: each row `p` of `h` is
/// accumulated in registers over the block's rows and stored once.
#[inline(always)]
fn block_n<const N: usize>(b: &mut GroupBlock) {
    let m = b.m;
    for p in 0..N {
        let mut acc = [0.0f64; N];
        let mut gp = 0.0;
        for r in 0..m {
            let row: &[f64; N] = b.g[r * N..r * N + N].try_into().expect("N columns");
            let a = b.w[r] * row[p];
            gp += b.wr[r] * row[p];
            for q in 0..N {
                acc[q] += a * row[q];
            }
        }
        b.gsum[p] += gp;
        let out: &mut [f64; N] = (&mut b.h[p * N..p * N + N]).try_into().expect("N columns");
        for q in 0..N {
            out[q] += acc[q];
        }
    }
}

#[inline(always)]
fn block_any(b: &mut GroupBlock) {
    let (m, u) = (b.m, b.u);
    for p in 0..u {
        for r in 0..m {
            let row = &b.g[r * u..(r + 1) * u];
            let a = b.w[r] * row[p];
            b.gsum[p] += b.wr[r] * row[p];
            for (hq, &gq) in b.h[p * u..(p + 1) * u].iter_mut().zip(row) {
                *hq += a * gq;
            }
        }
    }
}

/// The group kernel for this CPU: [`group_block`] compiled for AVX2 where
/// the CPU has it (the crate's baseline is SSE2). No fused multiply-adds
/// are formed either way, so both give the same bits.
fn group_kernel() -> fn(&mut GroupBlock) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            return |b| {
                // SAFETY: the CPU supports AVX2 (checked above).
                unsafe { group_block_avx2(b) }
            };
        }
    }
    |b| group_block(b)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn group_block_avx2(b: &mut GroupBlock) {
    group_block(b)
}

/// Everything that depends on one list of term patterns: the elimination
/// order (folded into the numbering of the free variables, so no
/// permutation happens per factorization), the structure, the symbolic
/// Cholesky factorization and its storage.
struct Pattern {
    /// The term patterns this was built for (row pointers and columns).
    key_ptr: Vec<usize>,
    key_cols: Vec<usize>,
    coupling: Coupling,
    /// Position in elimination order → full variable.
    free: Vec<usize>,
    st: Structure,
    symbolic: SymbolicCholesky<u32>,
    l_values: Vec<f64>,
    /// Its `μ`, when `l_values` hold its factorization for this solver's
    /// current problem ([`Options::reuse_factor`]).
    factored: Option<f64>,
    /// `√W·J` per Jacobian entry of the linearization factored.
    jac: Vec<f64>,
    /// The factorization served a step at its damping after LM had
    /// lowered `μ` (once per factorization).
    held: bool,
    /// `max diag(JᵀWJ)` of the last matrix assembled (the damping's scale
    /// when a kept factorization spares the assembly).
    max_diag: f64,
    mem: MemBuffer,
}

impl Pattern {
    fn matches(&self, rows: &Rows, coupling: Coupling) -> bool {
        self.coupling == coupling && self.key_ptr == rows.ptr && self.key_cols == rows.cols
    }

    /// `fixed[v]`: variable `v` is fixed. `order`: optional elimination
    /// order over full variables (missing free ones go last); AMD otherwise.
    fn build(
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
                let mut fwd = vec![0u32; n_free];
                let mut inv = vec![0u32; n_free];
                let nnz = st.row_idx.len();
                let mut mem =
                    MemBuffer::new(faer::sparse::linalg::amd::order_scratch::<u32>(n_free, nnz));
                faer::sparse::linalg::amd::order(
                    &mut fwd,
                    &mut inv,
                    st.symbolic(n_free),
                    faer::sparse::linalg::amd::Control::default(),
                    MemStack::new(&mut mem),
                )
                .map_err(|e| Error::Numerical(format!("AMD ordering failed: {e:?}")))?;
                fwd.into_iter().map(|f| f as usize).collect()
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

/// Gauss–Newton / Levenberg–Marquardt over terms; keeps the pattern, the
/// symbolic factorization and all work storage between calls.
pub struct Solver {
    n_vars: usize,
    fixed: Vec<bool>,
    opts: Options,
    /// Elimination order hint over full variables (`None`: AMD).
    order: Option<Vec<usize>>,
    /// Where grid vertices live among the variables (ordering, coupling).
    grid: Option<GridVars>,
    /// Which couplings the normal matrix keeps.
    coupling: Coupling,
    /// Recently used patterns, most recent first (a driver may alternate
    /// between term lists, e.g. with and without fairness).
    patterns: Vec<Pattern>,
    pattern_builds: usize,
    /// Damping at the end of the last call (for `continue_damping`).
    last_mu: Option<f64>,
    // Work storage.
    rows: Rows,
    trial: Rows,
    trial_res: Rows,
    row_w: Vec<f64>,
    jtj: Vec<f64>,
    /// `JᵀWJ + μI` as handed to the factorization (scratch).
    damped: Vec<f64>,
    grad: Vec<f64>,
    delta: Vec<f64>,
    x_trial: Vec<f64>,
}

/// Where [`Solver::evaluate`] writes.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Buffer {
    /// The linearization point.
    Current,
    /// A trial point that becomes the next linearization if accepted.
    Trial,
    /// A trial point after which no linearization follows in this call
    /// (a driver's single step): residuals only, ~20% of an evaluation saved.
    TrialResiduals,
}

/// One linearization: weighted energy and per-term energies.
struct Eval {
    energy: f64,
    terms: Vec<(String, f64)>,
}

impl Solver {
    /// A solver over `n_vars` variables of which those listed in `fixed` keep
    /// their values.
    pub fn new(n_vars: usize, fixed: &[usize]) -> Solver {
        let mut s = Solver {
            n_vars,
            fixed: vec![false; n_vars],
            opts: Options::default(),
            order: None,
            grid: None,
            coupling: Coupling::All,
            patterns: Vec::new(),
            pattern_builds: 0,
            last_mu: None,
            rows: Rows::new(),
            trial: Rows::new(),
            trial_res: Rows::residuals_only(),
            row_w: Vec::new(),
            jtj: Vec::new(),
            damped: Vec::new(),
            grad: Vec::new(),
            delta: Vec::new(),
            x_trial: Vec::new(),
        };
        s.set_fixed(fixed);
        s
    }

    /// Change the set of fixed variables (drops the pattern if it changed).
    pub fn set_fixed(&mut self, fixed: &[usize]) {
        let mut mask = vec![false; self.n_vars];
        for &f in fixed {
            assert!(f < self.n_vars, "fixed variable {f} out of range");
            mask[f] = true;
        }
        if mask != self.fixed {
            self.patterns.clear();
            self.fixed = mask;
        }
    }

    /// The options used by [`Solver::step`] (damping factor, tolerances).
    pub fn set_options(&mut self, opts: Options) {
        self.opts = opts;
    }

    /// [`Options::residual_damping`] of [`Solver::step`].
    pub fn set_residual_damping(&mut self, c: f64) {
        self.opts.residual_damping = c;
    }

    /// Eliminate variables in this order (full variable indices; missing
    /// ones go last) instead of AMD's. Drops the current pattern.
    pub fn set_ordering(&mut self, order: Option<Vec<usize>>) {
        self.order = order;
        self.patterns.clear();
    }

    /// Tell the engine where grid vertices live (see [`GridVars`]), for
    /// [`Solver::set_grid_nested_dissection`] and [`Coupling::Faces`].
    /// Drops the patterns if it changed.
    pub fn set_grid(&mut self, grid: Option<GridVars>) {
        if grid != self.grid {
            self.grid = grid;
            self.patterns.clear();
        }
    }

    /// Keep only some couplings in the normal matrix (see [`Coupling`];
    /// `Faces` needs [`Solver::set_grid`]). Patterns are kept per rule, so
    /// a driver may switch between rules.
    pub fn set_coupling(&mut self, coupling: Coupling) {
        self.coupling = coupling;
    }

    /// Eliminate in a nested-dissection order of the [`GridVars`] grid
    /// (set by [`Solver::set_grid`]) instead of AMD's: vertex by vertex, each
    /// vertex's variables in every block; variables outside the grid (e.g.
    /// `κ²`) go last. Separators are `width` grid lines wide: 1 when only
    /// vertices sharing a face couple, 2 when fairness triples couple
    /// vertices two apart. Measured on 32×32 grids: with fairness (mapping),
    /// AMD 49 Mflop per factorization, this order (width 2) 68 Mflop at
    /// similar speed, so the mapping keeps AMD; on registration's face-only
    /// patterns this order (width 1) has 4% more factor entries than AMD
    /// but larger supernodes, and the panel-free registration is 6% faster.
    pub fn set_grid_nested_dissection(&mut self, width: usize) {
        let grid = self
            .grid
            .as_ref()
            .expect("set_grid before set_grid_nested_dissection");
        let verts = grid_nested_dissection(grid.rows, grid.cols, width);
        let per: usize = grid.blocks.iter().map(|&(_, s)| s).sum();
        let mut order = Vec::with_capacity(per * verts.len());
        for v in verts {
            for &(o, s) in &grid.blocks {
                order.extend(o + s * v..o + s * (v + 1));
            }
        }
        self.set_ordering(Some(order));
    }

    pub fn n_vars(&self) -> usize {
        self.n_vars
    }

    /// Number of free (unfixed) variables.
    pub fn n_free(&self) -> usize {
        self.fixed.iter().filter(|&&f| !f).count()
    }

    /// How many times a pattern and symbolic factorization were built.
    pub fn pattern_builds(&self) -> usize {
        self.pattern_builds
    }

    /// Nonzeros of the lower triangle of `JᵀJ` and of the Cholesky factor,
    /// once a pattern exists.
    pub fn nnz(&self) -> Option<(usize, usize)> {
        self.patterns
            .first()
            .map(|p| (p.st.row_idx.len(), p.symbolic.len_val()))
    }

    /// Size of the factorization once a pattern exists: supernode count (0
    /// for a simplicial factorization) and the floating-point operations of
    /// one numeric factorization (`w³/3 + p·w² + p²·w` per supernode of `w`
    /// columns and `p` rows below it; NaN when simplicial).
    pub fn factor_stats(&self) -> Option<(usize, f64)> {
        use faer::sparse::linalg::cholesky::SymbolicCholeskyRaw;
        let p = self.patterns.first()?;
        Some(match p.symbolic.raw() {
            SymbolicCholeskyRaw::Supernodal(sn) => {
                let mut flops = 0.0;
                for s in 0..sn.n_supernodes() {
                    let w = (sn.supernode_end()[s] - sn.supernode_begin()[s]) as f64;
                    let r = sn.supernode(s).pattern().len() as f64;
                    flops += w * w * w / 3.0 + r * w * w + r * r * w;
                }
                (sn.n_supernodes(), flops)
            }
            SymbolicCholeskyRaw::Simplicial(_) => (0, f64::NAN),
        })
    }

    /// One accepted LM step (none if `x` is already stationary). Outer-loop
    /// drivers call this between refreshes of foot points, normals or
    /// weights; the damping continues from the previous step (same pattern),
    /// starting at `μ0` on the first. [`Solver::reset_damping`] restarts it.
    pub fn step(&mut self, terms: &[Weighted], x: &mut [f64]) -> Result<Report> {
        let mut o = self.opts.clone();
        o.max_iterations = 1;
        o.continue_damping = true;
        self.run(terms, x, &o)
    }

    /// Forget the damping of previous calls (next call starts at `μ0`).
    ///
    /// Also forgets the kept factorizations: a driver that resets the
    /// damping between independent problems (panels) gets results that do
    /// not depend on the problems solved before.
    pub fn reset_damping(&mut self) {
        self.last_mu = None;
        for p in &mut self.patterns {
            p.factored = None;
        }
    }

    /// Iterate LM steps until the energy threshold, a stationary point, or
    /// `opts.max_iterations` accepted steps.
    pub fn minimize(
        &mut self,
        terms: &[Weighted],
        x: &mut [f64],
        opts: &Options,
    ) -> Result<Report> {
        self.run(terms, x, opts)
    }

    /// Evaluate all terms at `x` into one of the buffers; returns the
    /// weighted energy and per-term energies, and sets the row weights.
    fn evaluate(&mut self, terms: &[Weighted], x: &[f64], into: Buffer) -> Eval {
        let out = match into {
            Buffer::Current => &mut self.rows,
            Buffer::Trial => &mut self.trial,
            Buffer::TrialResiduals => &mut self.trial_res,
        };
        out.clear();
        self.row_w.clear();
        let mut energy = 0.0;
        let mut per = Vec::with_capacity(terms.len());
        for t in terms {
            let start = out.len();
            t.term.eval(x, out);
            let e = out.energy_from(start);
            self.row_w.resize(out.len(), t.weight);
            energy += t.weight * e;
            per.push((t.term.name().to_string(), e));
        }
        Eval { energy, terms: per }
    }

    fn run(&mut self, terms: &[Weighted], x: &mut [f64], o: &Options) -> Result<Report> {
        assert_eq!(x.len(), self.n_vars, "variable vector length");
        let mut rep = Report::default();
        let mut t = Timing::default();

        let t0 = Instant::now();
        let mut cur = self.evaluate(terms, x, Buffer::Current);
        t.evaluations += 1;
        let t_eval = t0.elapsed();
        if !cur.energy.is_finite() {
            return Err(Error::Numerical(
                "energy is not finite at the start point".into(),
            ));
        }

        let ts = Instant::now();
        let hit = self
            .patterns
            .iter()
            .position(|p| p.matches(&self.rows, self.coupling));
        // Same pattern as the previous call: the damping may continue.
        let rebuild = hit != Some(0);
        match hit {
            Some(0) => {}
            Some(i) => {
                let p = self.patterns.remove(i);
                self.patterns.insert(0, p);
            }
            None => {
                let layout = Layout {
                    grid: self.grid.as_ref(),
                    coupling: self.coupling,
                };
                let p = Pattern::build(&self.rows, &self.fixed, self.order.as_deref(), &layout)?;
                self.pattern_builds += 1;
                self.patterns.insert(0, p);
                self.patterns.truncate(MAX_PATTERNS);
            }
        }
        if !o.continue_damping {
            // A new LM run: factorizations of earlier runs are not reused
            // (a result must not depend on what the solver saw before).
            self.patterns.iter_mut().for_each(|p| p.factored = None);
        }
        {
            let p = &self.patterns[0];
            self.jtj.resize(p.st.row_idx.len(), 0.0);
            self.damped.resize(p.st.row_idx.len(), 0.0);
            self.grad.resize(p.free.len(), 0.0);
            self.delta.resize(p.free.len(), 0.0);
        }
        t.symbolic += ts.elapsed();
        let nf = self.grad.len();

        let ta = Instant::now();
        // Within one LM run a kept factorization may serve this step: then
        // the normal matrix is assembled only if it turns out not to. `μ`
        // continues from the previous call, so it is known before the matrix.
        let continued = o.continue_damping && !rebuild && self.last_mu.is_some();
        let may_keep = o.reuse_factor > 0.0 && continued && self.patterns[0].factored.is_some();
        if !may_keep {
            self.assemble_current();
        }
        t.assembly += t_eval + ta.elapsed();

        rep.energy.push(cur.energy);
        rep.terms.push(cur.terms.clone());

        // With a kept factorization, the scale of the matrix last assembled.
        let max_diag = self.patterns[0].max_diag;
        let mut mu = o.damping_factor * max_diag;
        if mu.is_nan() || mu <= 0.0 {
            mu = o.damping_factor.max(f64::MIN_POSITIVE);
        }
        if let (true, false, Some(m)) = (o.continue_damping, rebuild, self.last_mu) {
            // Never below what round-off allows relative to the matrix.
            mu = m.max(1e-3 * f64::EPSILON * max_diag);
        }
        if o.residual_damping > 0.0 {
            let wr = self
                .rows
                .res
                .iter()
                .zip(&self.row_w)
                .map(|(r, w)| (w * r).abs())
                .fold(0.0f64, f64::max);
            mu = mu.max(o.residual_damping * wr);
        }
        let ta = Instant::now();
        let mut change = None;
        if may_keep {
            change = self.linearize(self.kept_damping(mu).is_some());
        }
        t.assembly += ta.elapsed();
        let mut nu = 2.0f64;

        'outer: while rep.iterations < o.max_iterations {
            if cur.energy <= o.energy_threshold {
                rep.converged = true;
                break;
            }
            if rep.iterations > 0 {
                // Linearize at the accepted point (lazily: a driver's single
                // step never needs it).
                let ta = Instant::now();
                let may_keep = o.reuse_factor > 0.0 && self.kept_damping(mu).is_some();
                change = self.linearize(may_keep);
                t.assembly += ta.elapsed();
            }
            let gmax = self.grad.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            if gmax <= o.gradient_tolerance || nf == 0 {
                rep.converged = true;
                break;
            }
            // A reused factor gets one chance per linearization.
            let mut may_reuse = o.reuse_factor > 0.0;
            loop {
                // Factor JᵀWJ + μI, or keep the factor of a linearization
                // that differs from this one by at most `reuse_factor`.
                let close = may_reuse && change.is_some_and(|c| c <= o.reuse_factor);
                let kept = close.then(|| self.kept_damping(mu)).flatten();
                let reused = kept.is_some();
                if let Some(mu_kept) = kept.filter(|&m| m != mu) {
                    self.patterns[0].held = true;
                    mu = mu_kept;
                }
                may_reuse = false;
                if !reused && change.is_some() {
                    // The kept factor does not fit: the matrix is needed.
                    let ta = Instant::now();
                    self.assemble_current();
                    change = None;
                    t.assembly += ta.elapsed();
                }
                let tf = Instant::now();
                let factored = reused || self.factor(mu);
                if reused {
                    t.reused += 1;
                } else {
                    t.factorization += tf.elapsed();
                    t.factorizations += 1;
                }
                if !factored {
                    rep.rejected += 1;
                    mu *= nu;
                    nu *= 2.0;
                    if !mu.is_finite() || nu > 1e30 {
                        break 'outer;
                    }
                    continue;
                }
                let tsv = Instant::now();
                self.solve();
                t.solve += tsv.elapsed();

                let free = &self.patterns[0].free;
                let hnorm = self.delta.iter().map(|v| v * v).sum::<f64>().sqrt();
                let xnorm = free.iter().map(|&i| x[i] * x[i]).sum::<f64>().sqrt();
                if hnorm <= o.step_tolerance * (xnorm + o.step_tolerance) {
                    rep.converged = true;
                    break 'outer;
                }
                // Decrease of the Gauss–Newton model `E + 2gᵀδ + δᵀJᵀWJδ`;
                // with a fresh factor `(JᵀWJ + μI)δ = −g` makes it δ·(μδ − g).
                let pred: f64 = if reused {
                    let p = &self.patterns[0];
                    let curv = p.st.model_curvature(&self.rows, &self.row_w, &self.delta);
                    let gd: f64 = self.delta.iter().zip(&self.grad).map(|(h, g)| h * g).sum();
                    -2.0 * gd - curv
                } else {
                    self.delta
                        .iter()
                        .zip(&self.grad)
                        .map(|(h, g)| h * (mu * h - g))
                        .sum()
                };

                let ta = Instant::now();
                self.x_trial.clear();
                self.x_trial.extend_from_slice(x);
                for (k, &i) in free.iter().enumerate() {
                    self.x_trial[i] += self.delta[k];
                }
                let xt = std::mem::take(&mut self.x_trial);
                // The last step this call may take needs no Jacobian there.
                let last = rep.iterations + 1 >= o.max_iterations;
                let into = if last {
                    Buffer::TrialResiduals
                } else {
                    Buffer::Trial
                };
                let trial = self.evaluate(terms, &xt, into);
                self.x_trial = xt;
                t.evaluations += 1;
                t.assembly += ta.elapsed();

                let rho = if pred > 0.0 {
                    (cur.energy - trial.energy) / pred
                } else {
                    -1.0
                };
                if trial.energy.is_finite() && rho > 0.0 {
                    x.copy_from_slice(&self.x_trial);
                    if !last {
                        std::mem::swap(&mut self.rows, &mut self.trial);
                    }
                    cur = trial;
                    mu *= (1.0 / MAX_DAMPING_DECREASE).max(1.0 - (2.0 * rho - 1.0).powi(3));
                    nu = 2.0;
                    rep.iterations += 1;
                    rep.energy.push(cur.energy);
                    rep.terms.push(cur.terms.clone());
                    break;
                }
                if reused {
                    // The stale factor's step failed: retry with a fresh
                    // factorization at the same damping.
                    continue;
                }
                rep.rejected += 1;
                mu *= nu;
                nu *= 2.0;
                if !mu.is_finite() || nu > 1e30 {
                    // No decrease possible at any damping: stationary to
                    // working precision.
                    rep.converged = true;
                    break 'outer;
                }
            }
        }
        if rep.iterations >= o.max_iterations && cur.energy <= o.energy_threshold {
            rep.converged = true;
        }
        rep.timing = t;
        self.last_mu = Some(mu);
        Ok(rep)
    }

    fn assemble_current(&mut self) {
        let p = &mut self.patterns[0];
        p.st.assemble(&self.rows, &self.row_w, &mut self.jtj, &mut self.grad);
        p.max_diag =
            p.st.diag_slot
                .iter()
                .map(|&s| self.jtj[s])
                .fold(0.0f64, f64::max);
    }

    /// Linearize at the current rows: the gradient `JᵀWr` always, the
    /// normal matrix `JᵀWJ` unless `may_keep` (a kept factorization might
    /// still serve). Returns, when the matrix was deferred, the relative
    /// change `‖√W J − √W J_f‖_F / ‖√W J‖_F` from the factored
    /// linearization `J_f`.
    fn linearize(&mut self, may_keep: bool) -> Option<f64> {
        if !may_keep {
            self.assemble_current();
            return None;
        }
        let p = &self.patterns[0];
        let (diff, norm) =
            p.st.gradient_and_change(&self.rows, &self.row_w, &p.jac, &mut self.grad);
        Some(if norm > 0.0 {
            (diff / norm).sqrt()
        } else {
            f64::INFINITY
        })
    }

    /// The damping a step at `μ` runs at with the pattern's kept
    /// factorization, if it may: `μ` itself when the factored damping is
    /// within [`REUSE_DAMPING`] of it; the factored damping when that is one
    /// LM decrease above `μ` and not yet held there.
    fn kept_damping(&self, mu: f64) -> Option<f64> {
        let p = &self.patterns[0];
        let mu_f = p.factored?;
        if (mu - mu_f).abs() <= REUSE_DAMPING * mu {
            Some(mu)
        } else if !p.held && mu_f > mu && mu_f <= MAX_DAMPING_DECREASE * (1.0 + REUSE_DAMPING) * mu
        {
            Some(mu_f)
        } else {
            None
        }
    }

    /// Numeric Cholesky of `JᵀWJ + μI` into the pattern's storage; `false`
    /// on a non-positive pivot.
    fn factor(&mut self, mu: f64) -> bool {
        let p = &mut self.patterns[0];
        self.damped.copy_from_slice(&self.jtj);
        for &s in &p.st.diag_slot {
            self.damped[s] += mu;
        }
        let n = p.free.len();
        let a = SparseColMatRef::new(p.st.symbolic(n), &self.damped);
        let stack = MemStack::new(&mut p.mem);
        let ok = p
            .symbolic
            .factorize_numeric_llt(
                &mut p.l_values,
                a,
                Side::Lower,
                LltRegularization::default(),
                Par::Seq,
                stack,
                Default::default(),
            )
            .is_ok();
        p.factored = ok.then_some(mu);
        p.held = false;
        if ok {
            p.st.weighted_jacobian(&self.rows, &self.row_w, &mut p.jac);
        }
        ok
    }

    /// `δ = −(JᵀWJ + μI)⁻¹ JᵀWr` with the current factor.
    fn solve(&mut self) {
        let p = &mut self.patterns[0];
        for (d, g) in self.delta.iter_mut().zip(&self.grad) {
            *d = -g;
        }
        let n = p.free.len();
        let llt =
            faer::sparse::linalg::cholesky::LltRef::<'_, u32, f64>::new(&p.symbolic, &p.l_values);
        let rhs = MatMut::from_column_major_slice_mut(&mut self.delta, n, 1);
        let stack = MemStack::new(&mut p.mem);
        llt.solve_in_place_with_conj(Conj::No, rhs, Par::Seq, stack);
    }
}

/// Nested-dissection order of the vertices of a `rows × cols` grid: split
/// the longer side by a separator of `width` grid lines, order both halves
/// recursively, then the separator (George 1973).
pub fn grid_nested_dissection(rows: usize, cols: usize, width: usize) -> Vec<usize> {
    fn rec(
        i0: usize,
        i1: usize,
        j0: usize,
        j1: usize,
        w: usize,
        cols: usize,
        out: &mut Vec<usize>,
    ) {
        let (h, b) = (i1 - i0, j1 - j0);
        if h == 0 || b == 0 {
            return;
        }
        if h.max(b) <= 2 * w + 1 {
            for i in i0..i1 {
                for j in j0..j1 {
                    out.push(i * cols + j);
                }
            }
            return;
        }
        if h >= b {
            let s = i0 + (h - w) / 2;
            rec(i0, s, j0, j1, w, cols, out);
            rec(s + w, i1, j0, j1, w, cols, out);
            for i in s..s + w {
                for j in j0..j1 {
                    out.push(i * cols + j);
                }
            }
        } else {
            let s = j0 + (b - w) / 2;
            rec(i0, i1, j0, s, w, cols, out);
            rec(i0, i1, s + w, j1, w, cols, out);
            for i in i0..i1 {
                for j in s..s + w {
                    out.push(i * cols + j);
                }
            }
        }
    }
    let mut out = Vec::with_capacity(rows * cols);
    rec(0, rows, 0, cols, width.max(1), cols, &mut out);
    out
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

#[cfg(test)]
mod tests {
    use super::*;

    /// r = (x0 − 1, 10(x1 − x0²)): Rosenbrock as least squares.
    struct Rosen;
    impl Term for Rosen {
        fn name(&self) -> &str {
            "rosen"
        }
        fn eval(&self, x: &[f64], out: &mut Rows) {
            out.push(x[0] - 1.0, &[(0, 1.0)]);
            out.push(10.0 * (x[1] - x[0] * x[0]), &[(0, -20.0 * x[0]), (1, 10.0)]);
        }
    }

    #[test]
    fn rosenbrock_converges() {
        let mut s = Solver::new(2, &[]);
        let mut x = vec![-1.2, 1.0];
        let r = s
            .minimize(&[Weighted::new(1.0, &Rosen)], &mut x, &Options::default())
            .unwrap();
        assert!(
            (x[0] - 1.0).abs() < 1e-10 && (x[1] - 1.0).abs() < 1e-10,
            "{x:?}"
        );
        assert!(r.converged);
        assert!(*r.energy.last().unwrap() < 1e-20);
        assert_eq!(s.pattern_builds(), 1);
        // Energies decrease monotonically.
        assert!(r.energy.windows(2).all(|w| w[1] < w[0]));
    }

    #[test]
    fn fixed_variables_keep_their_values() {
        let mut s = Solver::new(2, &[1]);
        let mut x = vec![3.0, 4.0];
        s.minimize(&[Weighted::new(1.0, &Rosen)], &mut x, &Options::default())
            .unwrap();
        assert_eq!(x[1], 4.0);
        // Minimizer of (x0−1)² + 100(4 − x0²)² is near x0 = 2.
        assert!((x[0] - 2.0).abs() < 0.01, "{x:?}");
    }

    #[test]
    fn fd_check_of_rosenbrock() {
        assert!(jacobian_fd_error(&Rosen, &[0.3, -0.7], 1e-6) < 1e-8);
    }
}
