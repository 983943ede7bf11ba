//! Deterministic 1-D k-means.
