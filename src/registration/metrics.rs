//! Per-panel registration metrics.
