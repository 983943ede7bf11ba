//! Discrete isometries of quad grids (paper §2, §3, §5.2.2), built on one
//! least-squares engine: a new optimization is a new list of terms.

pub mod bending;
pub mod engine;
pub mod ifield;
pub mod killing;
pub mod mapping;
pub mod metrics;
pub mod term;
pub mod terms;

pub use term::{Rows, Term, Weighted};
