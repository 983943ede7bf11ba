//! `isopanel run CONFIG`: the whole job of a project config. For now this is
//! the analysis (curvature and mold clustering); molds, registration, cut
//! files and the report join it in `pipeline::run`.

use std::path::PathBuf;

use crate::Result;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Project config (TOML).
    pub config: PathBuf,
    /// Write into DIR instead of the config's `project.output`.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// No progress bars or summary.
    #[arg(long)]
    pub quiet: bool,
}

pub fn run(args: Args) -> Result<i32> {
    crate::cli::analyze::run(crate::cli::analyze::Args {
        config: args.config,
        out: args.out,
        quiet: args.quiet,
    })
}
