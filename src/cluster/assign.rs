//! Flat / positive / negative split and mold assignment (§5.1.1).
