//! The jobs workshop staff run: `analyze` and `run`, joining the pipeline
//! steps; `output` stages every job's files so nothing is left half-written.

pub mod analyze;
pub mod blocks;
pub mod cut_parts;
pub mod design_surface;
pub mod fewest;
pub mod joint;
pub mod manifest;
pub mod mold_solids;
pub mod nesting;
pub mod output;
pub mod pieces;
pub mod pins;
pub mod progress;
pub mod register;
pub mod rotational;
pub mod run;
pub mod survey;
pub mod unroll;
