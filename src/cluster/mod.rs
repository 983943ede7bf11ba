//! Mold assignment (paper §5.1.1, "Clustering", and §5.1's goal of the
//! fewest molds): flat / K>0 / K<0 split, then either the fewest molds that
//! meet the tolerances or the paper's exact 1-D k-means on mean K.
//!
//! [`assign`]: panels → molds (the split, k-means, building a
//! [`Clustering`] from groups); [`kmeans1d`]: the deterministic exact 1-D
//! k-means; [`feasible`]: a panel's interval of workable mold curvatures;
//! [`cover`]: the fewest curvatures that serve every interval.

pub mod assign;
pub mod cover;
pub mod feasible;
pub mod kmeans1d;

pub use assign::{assign, ClusterMethod, ClusterParams, Clustering, MoldCluster};
pub use kmeans1d::{kmeans_1d, KMeans1d};
