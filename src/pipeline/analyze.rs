//! isopanel analyze.
