//! i-velocity fields (§3.1).
