//! Tangential fairness (§2.2.2).
