//! The jobs workshop staff run: `analyze` and `run`, joining the pipeline steps.

pub mod analyze;
pub mod output;
pub mod run;
