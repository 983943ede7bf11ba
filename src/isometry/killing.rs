//! Near-Killing vector fields (§3.2).
