//! Assigning a mold to every panel (paper §5.1.1, "clustering").

pub mod assign;
pub mod kmeans1d;
