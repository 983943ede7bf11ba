//! What an engine call did (`docs/design.md`, "The least-squares engine").
//!
//! In: the LM loop's counters and clocks. Out: a [`Report`] — the weighted
//! energy and each term's energy before the first step and after every
//! accepted one, whether a stopping rule ended the run — and its
//! [`Timing`] by phase. Drivers with outer loops (Algorithm 1 of the
//! paper's §4) concatenate the reports of their calls with
//! [`Report::append`].

use std::time::Duration;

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
