//! Stopping rules, damping and factorization reuse of the LM engine
//! (`docs/design.md`, "The least-squares engine").
//!
//! In: nothing (defaults) or a driver's settings. Out: the [`Options`] a
//! [`Solver`](crate::lsq::Solver) call runs with. The damping follows Madsen, Nielsen &
//! Tingleff 2004, §3.2 with `τ = 1e-6`, the value of the paper's §6
//! ("Implementation and Properties of the Optimization"); the residual
//! floor and the reuse tolerance are this engine's additions, explained on
//! their fields.

/// Stopping rules and damping of a solver call
/// ([`Solver::minimize`](crate::lsq::Solver::minimize)).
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
    /// LM decrease (see `REUSE_DAMPING` in the LM loop; 0 = refactor every
    /// step). Near a stationary point the linearization barely changes from
    /// step to step (measured on registration's last rounds: 1.3e-5 to
    /// 4.1e-5), and a refactorization costs 6–9 triangular solves. The step then solves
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

/// Default of [`Options::reuse_factor`]: above the step-to-step change of
/// `√W·J` in registration's settled rounds (≤ 4.1e-5 on the benchmark
/// panel), far below that of a mapping whose shape is still forming (its
/// normal matrix changes by ≥ 9e-3), where a stale factor would only cost
/// rejected steps.
const REUSE_FACTOR: f64 = 1e-4;
