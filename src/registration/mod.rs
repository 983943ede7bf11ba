//! Isometric registration of panels to molds (paper §4, §5.1.1).

pub mod global;
pub mod local;
pub mod metrics;
