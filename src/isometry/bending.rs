//! Isometric bending guided by trajectories (§5.2.2).
