//! Mold assignment (paper §5.1.1, "Clustering"): flat / K>0 / K<0 split,
//! exact 1-D k-means on the panels' mean Gaussian curvature, tolerance merge.
//!
//! [`kmeans1d`]: the deterministic exact 1-D k-means; [`assign`]: panels → molds.

pub mod assign;
pub mod kmeans1d;

pub use assign::{assign, ClusterParams, Clustering, MoldCluster};
pub use kmeans1d::{kmeans_1d, KMeans1d};
