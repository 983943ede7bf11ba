//! Command-line interface: argument parsing (clap) and dispatch to the
//! library. Each subcommand lives in its own file with its `Args` and a
//! `run` that returns the process exit status.

use clap::{Parser, Subcommand};

pub mod analyze;
pub mod bend;
pub mod check;
pub mod killing;
pub mod register;
pub mod run;
pub mod sample;

#[derive(Parser, Debug)]
#[command(
    name = "isopanel",
    version,
    about = "Cut a freeform skin into panels bent isometrically onto flat, spherical and pseudospherical molds; write mold STL, cut DXF and a tolerance report."
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run the whole job of a project config: molds, cut files, report.
    Run(run::Args),
    /// Curvature analysis and mold clustering only (analysis.json, PLY).
    Analyze(analyze::Args),
    /// Validate a project config and print it with every default resolved.
    Check(check::Args),
    /// List or write the built-in sample design surfaces.
    Sample(sample::Args),
    /// Near-Killing vector fields of a quad grid (paper §3.2).
    Killing(killing::Args),
    /// Isometric bending of a quad grid guided by trajectories (paper §5.2.2).
    Bend(bend::Args),
    /// Isometrically register one panel to a mold (paper §4).
    Register(register::Args),
}

/// The arguments of the commands that run a project config.
#[derive(clap::Args, Debug)]
pub struct ProjectArgs {
    /// Project config (TOML).
    pub config: std::path::PathBuf,
    /// Write into DIR instead of the config's `project.output`.
    #[arg(long, value_name = "DIR")]
    pub out: Option<std::path::PathBuf>,
    /// Print nothing but errors: no progress, no summary.
    #[arg(long)]
    pub quiet: bool,
}

/// Parse `std::env::args`, run, and return the exit status. Errors are
/// printed once, on stderr, as `isopanel: <message>`.
pub fn main() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return code;
        }
    };
    let result = match cli.command {
        Command::Run(a) => run::run(a),
        Command::Analyze(a) => analyze::run(a),
        Command::Check(a) => check::run(a),
        Command::Sample(a) => sample::run(a),
        Command::Killing(a) => killing::run(a),
        Command::Bend(a) => bend::run(a),
        Command::Register(a) => register::run(a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("isopanel: {e}");
            e.exit_code()
        }
    }
}
