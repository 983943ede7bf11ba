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
//! Jacobian row's entry pairs are mapped to slots of the CSC value array, so
//! assembly is a scatter-add with no sorting. The symbolic factorization
//! (fill-reducing ordering, elimination tree, supernodes) is computed once
//! per pattern; each iteration only refactors numerically into reused
//! storage. A [`Solver`] keeps all of that between calls, so outer-loop
//! drivers (Algorithm 1) and panels of the same size pay for it once.
//! Factorization and solve run with `Par::Seq`: parallelism belongs across
//! panels, and the result is then independent of the thread count.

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

/// `JᵀJ`'s pattern for one list of term patterns, with the scatter maps and
/// the symbolic Cholesky factorization.
struct Pattern {
    /// The term patterns this was built for (row pointers and columns of all terms).
    key_ptr: Vec<usize>,
    key_cols: Vec<usize>,
    /// Per Jacobian entry: its index in the row's list of distinct free columns.
    ent_local: Vec<u32>,
    /// Row `k`'s distinct free columns are `dist_col[dist_ptr[k]..dist_ptr[k+1]]`.
    dist_ptr: Vec<usize>,
    dist_col: Vec<u32>,
    /// Row `k`'s pair slots start at `slot_ptr[k]`: pairs `(p, q ≤ p)` in order.
    slot_ptr: Vec<usize>,
    slots: Vec<u32>,
    /// Lower-triangular CSC pattern of `JᵀJ` over free variables.
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    diag_slot: Vec<usize>,
    symbolic: SymbolicCholesky<usize>,
    l_values: Vec<f64>,
    mem: MemBuffer,
}

impl Pattern {
    fn matches(&self, rows: &Rows) -> bool {
        self.key_ptr == rows.ptr && self.key_cols == rows.cols
    }

    fn build(
        rows: &Rows,
        reduced: &[u32],
        n_free: usize,
        order: Option<&[usize]>,
    ) -> Result<Pattern> {
        let n_rows = rows.len();
        let mut ent_local = vec![NONE; rows.cols.len()];
        let mut dist_ptr = Vec::with_capacity(n_rows + 1);
        let mut dist_col: Vec<u32> = Vec::with_capacity(rows.cols.len());
        dist_ptr.push(0);
        for k in 0..n_rows {
            let start = dist_col.len();
            for e in rows.ptr[k]..rows.ptr[k + 1] {
                let c = reduced[rows.cols[e]];
                if c == NONE {
                    continue;
                }
                let local = match dist_col[start..].iter().position(|&d| d == c) {
                    Some(p) => p,
                    None => {
                        dist_col.push(c);
                        dist_col.len() - 1 - start
                    }
                };
                ent_local[e] = local as u32;
            }
            dist_ptr.push(dist_col.len());
        }

        // Column sets of the lower triangle (row ≥ col), plus the full diagonal
        // so that damping always has a slot.
        let mut col_rows: Vec<Vec<usize>> = (0..n_free).map(|c| vec![c]).collect();
        for k in 0..n_rows {
            let d = &dist_col[dist_ptr[k]..dist_ptr[k + 1]];
            for p in 0..d.len() {
                for q in 0..=p {
                    let (a, b) = (d[p] as usize, d[q] as usize);
                    col_rows[a.min(b)].push(a.max(b));
                }
            }
        }
        let mut col_ptr = Vec::with_capacity(n_free + 1);
        let mut row_idx = Vec::new();
        col_ptr.push(0);
        for list in &mut col_rows {
            list.sort_unstable();
            list.dedup();
            row_idx.extend_from_slice(list);
            col_ptr.push(row_idx.len());
        }
        drop(col_rows);
        if row_idx.len() >= NONE as usize {
            return Err(Error::Numerical("normal-equation pattern too large".into()));
        }
        let find = |r: usize, c: usize| -> u32 {
            let s = &row_idx[col_ptr[c]..col_ptr[c + 1]];
            (col_ptr[c] + s.binary_search(&r).expect("slot in pattern")) as u32
        };
        let mut slot_ptr = Vec::with_capacity(n_rows + 1);
        let mut slots = Vec::new();
        for k in 0..n_rows {
            slot_ptr.push(slots.len());
            let d = &dist_col[dist_ptr[k]..dist_ptr[k + 1]];
            for p in 0..d.len() {
                for q in 0..=p {
                    let (a, b) = (d[p] as usize, d[q] as usize);
                    slots.push(find(a.max(b), a.min(b)));
                }
            }
        }
        slot_ptr.push(slots.len());
        let diag_slot = (0..n_free).map(|c| find(c, c) as usize).collect();

        let sym = SymbolicSparseColMatRef::new_checked(n_free, n_free, &col_ptr, None, &row_idx);
        // A caller-given elimination order (full variable indices, e.g. a
        // nested dissection of the grid), restricted to the free variables.
        let perm = order.map(|o| {
            let mut fwd: Vec<usize> = o
                .iter()
                .filter(|&&v| v < reduced.len() && reduced[v] != NONE)
                .map(|&v| reduced[v] as usize)
                .collect();
            let mut seen = vec![false; n_free];
            fwd.retain(|&v| !std::mem::replace(&mut seen[v], true));
            fwd.extend((0..n_free).filter(|&v| !seen[v]));
            let mut inv = vec![0usize; n_free];
            for (i, &v) in fwd.iter().enumerate() {
                inv[v] = i;
            }
            (fwd, inv)
        });
        let ordering = match &perm {
            Some((fwd, inv)) => {
                SymmetricOrdering::Custom(faer::perm::PermRef::new_checked(fwd, inv, n_free))
            }
            None => SymmetricOrdering::Amd,
        };
        let symbolic = factorize_symbolic_cholesky(
            sym,
            Side::Lower,
            ordering,
            CholeskySymbolicParams {
                supernodal_flop_ratio_threshold: supernodal_threshold(),
                supernodal_params: faer::sparse::linalg::SymbolicSupernodalParams {
                    relax: Some(relax()),
                },
                ..Default::default()
            },
        )
        .map_err(|e| Error::Numerical(format!("symbolic Cholesky failed: {e:?}")))?;
        let req = StackReq::any_of(&[
            symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()),
            symbolic.solve_in_place_scratch::<f64>(1, Par::Seq),
        ]);
        let mem = MemBuffer::new(req);
        let l_values = vec![0.0; symbolic.len_val()];
        Ok(Pattern {
            key_ptr: rows.ptr.clone(),
            key_cols: rows.cols.clone(),
            ent_local,
            dist_ptr,
            dist_col,
            slot_ptr,
            slots,
            col_ptr,
            row_idx,
            diag_slot,
            symbolic,
            l_values,
            mem,
        })
    }

    /// Scatter-add `JᵀWJ` into `a` and `JᵀWr` into `g` (both zeroed first).
    fn assemble(&self, rows: &Rows, weights: &[f64], a: &mut [f64], g: &mut [f64]) {
        a.iter_mut().for_each(|v| *v = 0.0);
        g.iter_mut().for_each(|v| *v = 0.0);
        let mut loc = [0.0f64; 64];
        let mut big: Vec<f64> = Vec::new();
        for (k, &w) in weights.iter().enumerate() {
            let (d0, d1) = (self.dist_ptr[k], self.dist_ptr[k + 1]);
            let d = d1 - d0;
            if d == 0 || w == 0.0 {
                continue;
            }
            let buf: &mut [f64] = if d <= loc.len() {
                &mut loc[..d]
            } else {
                big.resize(d, 0.0);
                &mut big[..]
            };
            buf.iter_mut().for_each(|v| *v = 0.0);
            for e in rows.ptr[k]..rows.ptr[k + 1] {
                let l = self.ent_local[e];
                if l != NONE {
                    buf[l as usize] += rows.vals[e];
                }
            }
            let wr = w * rows.res[k];
            let cols = &self.dist_col[d0..d1];
            let mut s = self.slot_ptr[k];
            for p in 0..d {
                let wp = w * buf[p];
                g[cols[p] as usize] += wr * buf[p];
                for &bq in &buf[..=p] {
                    a[self.slots[s] as usize] += wp * bq;
                    s += 1;
                }
            }
        }
    }
}

/// Gauss–Newton / Levenberg–Marquardt over terms; keeps the pattern, the
/// symbolic factorization and all work storage between calls.
pub struct Solver {
    n_vars: usize,
    /// Full variable index → free index, or `NONE` when fixed.
    reduced: Vec<u32>,
    /// Free index → full variable index.
    free: Vec<usize>,
    opts: Options,
    /// Elimination order hint over full variables (`None`: AMD).
    order: Option<Vec<usize>>,
    pattern: Option<Pattern>,
    pattern_builds: usize,
    /// Damping at the end of the last call (for `continue_damping`).
    last_mu: Option<f64>,
    // Work storage.
    rows: Rows,
    trial: Rows,
    row_w: Vec<f64>,
    term_start: Vec<usize>,
    jtj: Vec<f64>,
    damped: Vec<f64>,
    grad: Vec<f64>,
    delta: Vec<f64>,
    x_trial: Vec<f64>,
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
            reduced: Vec::new(),
            free: Vec::new(),
            opts: Options::default(),
            order: None,
            pattern: None,
            pattern_builds: 0,
            last_mu: None,
            rows: Rows::new(),
            trial: Rows::new(),
            row_w: Vec::new(),
            term_start: Vec::new(),
            jtj: Vec::new(),
            damped: Vec::new(),
            grad: Vec::new(),
            delta: Vec::new(),
            x_trial: Vec::new(),
        };
        s.set_fixed(fixed);
        s
    }

    /// Change the set of fixed variables (rebuilds the pattern if it changed).
    pub fn set_fixed(&mut self, fixed: &[usize]) {
        let mut reduced = vec![0u32; self.n_vars];
        for &f in fixed {
            assert!(f < self.n_vars, "fixed variable {f} out of range");
            reduced[f] = NONE;
        }
        let mut free = Vec::with_capacity(self.n_vars);
        for (i, r) in reduced.iter_mut().enumerate() {
            if *r != NONE {
                *r = free.len() as u32;
                free.push(i);
            }
        }
        if reduced != self.reduced {
            self.pattern = None;
        }
        self.reduced = reduced;
        self.free = free;
    }

    /// The options used by [`Solver::step`] (damping factor, tolerances).
    pub fn set_options(&mut self, opts: Options) {
        self.opts = opts;
    }

    /// Eliminate variables in this order (full variable indices; missing
    /// ones go last) instead of AMD's. Drops the current pattern.
    pub fn set_ordering(&mut self, order: Option<Vec<usize>>) {
        self.order = order;
        self.pattern = None;
    }

    /// Use a nested-dissection order of a `rows × cols` vertex grid whose
    /// copies (e.g. `M` and `M'`) sit at the variable offsets `grids`;
    /// variables outside the grids (e.g. `κ²`) are eliminated last.
    /// Separators are `width` grid lines wide (2 when fairness triples couple
    /// vertices two apart).
    pub fn set_grid_ordering(&mut self, rows: usize, cols: usize, grids: &[usize], width: usize) {
        let verts = grid_nested_dissection(rows, cols, width);
        let mut order = Vec::with_capacity(3 * verts.len() * grids.len());
        for v in verts {
            for &g in grids {
                order.extend([g + 3 * v, g + 3 * v + 1, g + 3 * v + 2]);
            }
        }
        self.set_ordering(Some(order));
    }

    pub fn n_vars(&self) -> usize {
        self.n_vars
    }

    /// Number of free (unfixed) variables.
    pub fn n_free(&self) -> usize {
        self.free.len()
    }

    /// How many times a pattern and symbolic factorization were built.
    pub fn pattern_builds(&self) -> usize {
        self.pattern_builds
    }

    /// Nonzeros of the lower triangle of `JᵀJ` and of the Cholesky factor,
    /// once a pattern exists.
    pub fn nnz(&self) -> Option<(usize, usize)> {
        self.pattern
            .as_ref()
            .map(|p| (p.row_idx.len(), p.symbolic.len_val()))
    }

    /// Size of the factorization once a pattern exists: supernode count and
    /// the floating-point operations of one numeric factorization
    /// (`w³/3 + p·w² + p²·w` per supernode of `w` columns and `p` rows below).
    pub fn factor_stats(&self) -> Option<(usize, f64)> {
        use faer::sparse::linalg::cholesky::SymbolicCholeskyRaw;
        let p = self.pattern.as_ref()?;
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
    pub fn reset_damping(&mut self) {
        self.last_mu = None;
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

    /// Evaluate all terms at `x` into `out`; returns the weighted energy and
    /// per-term energies. Fills `term_start` and `row_w` as a side effect.
    fn evaluate(&mut self, terms: &[Weighted], x: &[f64], into_trial: bool) -> Eval {
        let out = if into_trial {
            &mut self.trial
        } else {
            &mut self.rows
        };
        out.clear();
        self.term_start.clear();
        self.row_w.clear();
        let mut energy = 0.0;
        let mut per = Vec::with_capacity(terms.len());
        for t in terms {
            let start = out.len();
            self.term_start.push(start);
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
        let mut cur = self.evaluate(terms, x, false);
        t.evaluations += 1;
        let t_eval = t0.elapsed();
        if !cur.energy.is_finite() {
            return Err(Error::Numerical(
                "energy is not finite at the start point".into(),
            ));
        }

        let ts = Instant::now();
        let rebuild = match &self.pattern {
            Some(p) => !p.matches(&self.rows),
            None => true,
        };
        if rebuild {
            self.pattern = None;
            let p = Pattern::build(
                &self.rows,
                &self.reduced,
                self.free.len(),
                self.order.as_deref(),
            )?;
            self.pattern_builds += 1;
            self.jtj = vec![0.0; p.row_idx.len()];
            self.damped = vec![0.0; p.row_idx.len()];
            self.pattern = Some(p);
        }
        t.symbolic += ts.elapsed();
        let nf = self.free.len();
        self.grad.resize(nf, 0.0);
        self.delta.resize(nf, 0.0);

        let ta = Instant::now();
        self.assemble_current();
        t.assembly += t_eval + ta.elapsed();

        rep.energy.push(cur.energy);
        rep.terms.push(cur.terms.clone());

        let max_diag = {
            let p = self.pattern.as_ref().unwrap();
            p.diag_slot
                .iter()
                .map(|&s| self.jtj[s])
                .fold(0.0f64, f64::max)
        };
        let mut mu = o.damping_factor * max_diag;
        if !(mu > 0.0) {
            mu = o.damping_factor.max(f64::MIN_POSITIVE);
        }
        if let (true, false, Some(m)) = (o.continue_damping, rebuild, self.last_mu) {
            // Never below what round-off allows relative to the matrix.
            mu = m.max(1e-3 * f64::EPSILON * max_diag);
        }
        let mut nu = 2.0f64;

        'outer: while rep.iterations < o.max_iterations {
            if cur.energy <= o.energy_threshold {
                rep.converged = true;
                break;
            }
            let gmax = self.grad.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            if gmax <= o.gradient_tolerance || nf == 0 {
                rep.converged = true;
                break;
            }
            loop {
                // Factor JᵀWJ + μI.
                let tf = Instant::now();
                let factored = self.factor(mu);
                t.factorization += tf.elapsed();
                t.factorizations += 1;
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

                let hnorm = self.delta.iter().map(|v| v * v).sum::<f64>().sqrt();
                let xnorm = self.free.iter().map(|&i| x[i] * x[i]).sum::<f64>().sqrt();
                if hnorm <= o.step_tolerance * (xnorm + o.step_tolerance) {
                    rep.converged = true;
                    break 'outer;
                }
                let pred: f64 = self
                    .delta
                    .iter()
                    .zip(&self.grad)
                    .map(|(h, g)| h * (mu * h - g))
                    .sum();

                let ta = Instant::now();
                self.x_trial.clear();
                self.x_trial.extend_from_slice(x);
                for (k, &i) in self.free.iter().enumerate() {
                    self.x_trial[i] += self.delta[k];
                }
                let xt = std::mem::take(&mut self.x_trial);
                let trial = self.evaluate(terms, &xt, true);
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
                    std::mem::swap(&mut self.rows, &mut self.trial);
                    cur = trial;
                    let ta = Instant::now();
                    self.assemble_current();
                    t.assembly += ta.elapsed();
                    mu *= (1.0f64 / 3.0).max(1.0 - (2.0 * rho - 1.0).powi(3));
                    nu = 2.0;
                    rep.iterations += 1;
                    rep.energy.push(cur.energy);
                    rep.terms.push(cur.terms.clone());
                    break;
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
        let p = self.pattern.as_ref().expect("pattern");
        p.assemble(&self.rows, &self.row_w, &mut self.jtj, &mut self.grad);
    }

    /// Numeric Cholesky of `JᵀWJ + μI` into the pattern's storage; `false`
    /// on a non-positive pivot.
    fn factor(&mut self, mu: f64) -> bool {
        let p = self.pattern.as_mut().expect("pattern");
        self.damped.copy_from_slice(&self.jtj);
        for &s in &p.diag_slot {
            self.damped[s] += mu;
        }
        let n = self.free.len();
        let sym = SymbolicSparseColMatRef::new_checked(n, n, &p.col_ptr, None, &p.row_idx);
        let a = SparseColMatRef::new(sym, &self.damped);
        let stack = MemStack::new(&mut p.mem);
        p.symbolic
            .factorize_numeric_llt(
                &mut p.l_values,
                a,
                Side::Lower,
                LltRegularization::default(),
                Par::Seq,
                stack,
                Default::default(),
            )
            .is_ok()
    }

    /// `δ = −(JᵀWJ + μI)⁻¹ JᵀWr` with the current factor.
    fn solve(&mut self) {
        let p = self.pattern.as_mut().expect("pattern");
        for (d, g) in self.delta.iter_mut().zip(&self.grad) {
            *d = -g;
        }
        let n = self.free.len();
        let llt =
            faer::sparse::linalg::cholesky::LltRef::<'_, usize, f64>::new(&p.symbolic, &p.l_values);
        let rhs = MatMut::from_column_major_slice_mut(&mut self.delta, n, 1);
        let stack = MemStack::new(&mut p.mem);
        llt.solve_in_place_with_conj(Conj::No, rhs, Par::Seq, stack);
    }
}

fn relax() -> &'static [(usize, f64)] {
    match std::env::var("ISO_RELAX").ok().as_deref() {
        Some("0") => &[(1, 0.0)],
        Some("1") => &[(4, 1.0), (16, 0.8), (48, 0.1), (usize::MAX, 0.05)],
        Some("2") => &[(8, 1.0), (32, 0.8), (96, 0.2), (usize::MAX, 0.1)],
        Some("3") => &[(16, 1.0), (64, 0.8), (192, 0.3), (usize::MAX, 0.15)],
        Some("4") => &[(24, 1.0), (96, 0.8), (256, 0.4), (usize::MAX, 0.2)],
        _ => &[(4, 1.0), (16, 0.8), (48, 0.1), (usize::MAX, 0.05)],
    }
}

fn supernodal_threshold() -> faer::sparse::linalg::SupernodalThreshold {
    match std::env::var("ISO_SN").ok().as_deref() {
        Some("simp") => faer::sparse::linalg::SupernodalThreshold::FORCE_SIMPLICIAL,
        Some("super") => faer::sparse::linalg::SupernodalThreshold::FORCE_SUPERNODAL,
        _ => faer::sparse::linalg::SupernodalThreshold::AUTO,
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
