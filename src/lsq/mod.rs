//! The one sparse least-squares engine (`docs/design.md`, "The least-squares
//! engine"): isometric mapping (paper §2.2.3), registration (§4, Algorithm
//! 1), bending (§5.2.2), flattening and every later optimization are lists
//! of [`Term`]s handed to one [`Solver`].
//!
//! In: a weighted list of terms over a flat variable vector `x`, some of
//! whose entries are fixed. Out: `x` moved to (a local) minimizer of
//! `E(x) = Σ_t λ_t Σ_k r_{t,k}(x)²`, with a [`Report`] of energies and
//! timings. Method: Levenberg–Marquardt after Madsen, Nielsen & Tingleff
//! 2004, §3.2, as the paper's §6 ("Implementation and Properties of the
//! Optimization") prescribes; each step is one sparse Cholesky solve.
//!
//! One job per file, in the order data flows through a step:
//!
//! | file | what it does |
//! |---|---|
//! | `term.rs` | the contract a term fulfils: residuals and Jacobian rows ([`Rows`]) |
//! | `options.rs` | stopping rules, damping and reuse tolerance ([`Options`]) |
//! | `report.rs` | what a call did: energies, timings ([`Report`], [`Timing`]) |
//! | `coupling.rs` | where grid vertices live ([`GridVars`]), which couplings the normal matrix keeps ([`Coupling`]) |
//! | `ordering.rs` | fill-reducing elimination orders (AMD, grid nested dissection) |
//! | `structure.rs` | row groups and the `JᵀJ` pattern; scatter-add assembly |
//! | `kernel.rs` | the dense per-group kernel `GᵀWG` |
//! | `pattern.rs` | one term pattern's numbering, structure and symbolic Cholesky |
//! | `solver.rs` | the [`Solver`]'s state and configuration |
//! | `lm.rs` | the LM loop and its factorization-reuse rules |
//! | [`sparse`] | sparse helpers for linear terms: `J`, `Σ λ JᵀJ`, `A x`, SPD factor |
//!
//! The public API is what this module re-exports, plus [`sparse::sp_mul`]
//! and [`sparse::sp_mul_t`]; everything else is the engine's own.
//!
//! Factorization and solve run sequentially (`Par::Seq`): parallelism
//! belongs across panels, and results are then independent of the thread
//! count.

mod coupling;
mod kernel;
mod lm;
mod options;
pub(crate) mod ordering;
mod pattern;
mod report;
mod solver;
pub mod sparse;
mod structure;
mod term;

/// Run `f` with this thread's cached value of `key` (a solver kept for its
/// patterns and symbolic factorizations), or with a `fresh` one when the
/// cache is in use already: a rayon task stolen inside that borrow (a
/// parallel loop within a registration, on the same worker thread) asks
/// again. The caches hold no numerical state, so the result is the same.
pub fn with_cache<T, R>(
    key: &'static std::thread::LocalKey<std::cell::RefCell<T>>,
    fresh: impl FnOnce() -> T,
    f: impl FnOnce(&mut T) -> R,
) -> R {
    key.with(|cell| match cell.try_borrow_mut() {
        Ok(mut v) => f(&mut v),
        Err(_) => f(&mut fresh()),
    })
}

pub use coupling::{Coupling, GridVars};
pub use options::Options;
pub use report::{Report, Timing};
pub use solver::Solver;
pub use term::{jacobian_fd_error, Rows, Term, Weighted};

#[cfg(test)]
mod tests {
    use std::cell::RefCell;

    thread_local! {
        static CACHE: RefCell<Vec<u32>> = const { RefCell::new(Vec::new()) };
    }

    #[test]
    fn a_cache_in_use_lends_a_fresh_value() {
        // The inner call (a task stolen inside the outer borrow) gets a
        // fresh value instead of panicking; the outer one keeps the cache.
        let inner = super::with_cache(&CACHE, Vec::new, |outer| {
            outer.push(1);
            super::with_cache(&CACHE, Vec::new, |fresh| {
                fresh.push(2);
                fresh.clone()
            })
        });
        assert_eq!(inner, vec![2]);
        assert_eq!(CACHE.with_borrow(|c| c.clone()), vec![1]);
    }
}
