//! isopanel run.
