//! Per-panel curvature summaries (area-weighted).
