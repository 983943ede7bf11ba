//! The engine's solver: its state and configuration (`docs/design.md`,
//! "The least-squares engine").
//!
//! In: the number of variables, the fixed ones, and a driver's settings —
//! [`Options`], an elimination order or a [`GridVars`] grid with its
//! nested dissection, a [`Coupling`] rule. Out: a [`Solver`] whose
//! [`Solver::minimize`] and [`Solver::step`] (the LM loop, in `lm.rs`)
//! move `x` downhill, keeping patterns, symbolic factorizations and work
//! storage between calls so that outer loops (the paper's Algorithm 1)
//! and panels of the same size pay for them once.

use crate::error::Result;
use crate::lsq::coupling::{Coupling, GridVars};
use crate::lsq::pattern::Pattern;
use crate::lsq::{ordering, Options, Report, Rows, Weighted};

/// Gauss–Newton / Levenberg–Marquardt over terms; keeps the pattern, the
/// symbolic factorization and all work storage between calls.
pub struct Solver {
    pub(crate) n_vars: usize,
    pub(crate) fixed: Vec<bool>,
    pub(crate) opts: Options,
    /// Elimination order hint over full variables (`None`: AMD).
    pub(crate) order: Option<Vec<usize>>,
    /// Where grid vertices live among the variables (ordering, coupling).
    pub(crate) grid: Option<GridVars>,
    /// Which couplings the normal matrix keeps.
    pub(crate) coupling: Coupling,
    /// Recently used patterns, most recent first (a driver may alternate
    /// between term lists, e.g. with and without fairness).
    pub(crate) patterns: Vec<Pattern>,
    pub(crate) pattern_builds: usize,
    /// Damping at the end of the last call (for `continue_damping`).
    pub(crate) last_mu: Option<f64>,
    // Work storage.
    pub(crate) rows: Rows,
    pub(crate) trial: Rows,
    pub(crate) trial_res: Rows,
    pub(crate) row_w: Vec<f64>,
    pub(crate) jtj: Vec<f64>,
    /// `JᵀWJ + μI` as handed to the factorization (scratch).
    pub(crate) damped: Vec<f64>,
    pub(crate) grad: Vec<f64>,
    pub(crate) delta: Vec<f64>,
    pub(crate) x_trial: Vec<f64>,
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
        let order = ordering::grid_vars_order(grid, width);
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
}
