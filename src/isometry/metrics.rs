//! Isometry error measures: L-err, face-diagonal error.
