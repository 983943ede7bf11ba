//! Discrete isometries of quad grids (paper §2, §3, §5.2.2): the paper's
//! energy terms, isometric mapping, i-fields, Killing fields and bending.
//! Every optimization here is a list of terms for the least-squares engine
//! of [`crate::lsq`].

pub mod bending;
pub mod ifield;
pub mod killing;
pub mod mapping;
pub mod metrics;
pub mod terms;
