//! Least-distortion flattening of an on-mold panel into a sheet blank.
