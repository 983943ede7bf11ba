//! Isometric mapping (§2).
