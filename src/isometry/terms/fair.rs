//! Fairness (3).
