//! The jobs workshop staff run: `analyze` and `run`, joining the pipeline
//! steps; `output` stages every job's files so nothing is left half-written.

pub mod analyze;
pub mod output;
pub mod run;
