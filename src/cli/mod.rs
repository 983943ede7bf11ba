//! Command-line interface: argument parsing (clap) and dispatch to the
//! library. Each subcommand lives in its own file with its `Args` and a
//! `run` that returns the process exit status.

use clap::{Parser, Subcommand};

pub mod analyze;
pub mod bend;
pub mod check;
pub mod flex;
pub mod killing;
pub mod ratio;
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
    /// Extremal ratios of normal curvatures under an isometric bending (paper Remark 6).
    Ratio(ratio::Args),
    /// A flexible quad mesh with planar faces from an isometric bending (paper §5.2.1).
    Flex(flex::Args),
}

/// The arguments of the commands that run a project config.
#[derive(clap::Args, Debug)]
pub struct ProjectArgs {
    /// Project config (TOML).
    pub config: std::path::PathBuf,
    #[command(flatten)]
    pub out: OutDir,
    /// Print nothing but errors: no progress, no summary.
    #[arg(long)]
    pub quiet: bool,
}

/// `-o/--out DIR` (alias `--output`), the one output flag of every command
/// that writes a folder.
#[derive(clap::Args, Debug)]
pub struct OutDir {
    /// Write into DIR [default: for `run` and `analyze` the config's
    /// `project.output`, for `bend` the spec's `output`, for `killing` the
    /// current folder; `flex` and `ratio` need it].
    #[arg(
        short = 'o',
        long = "out",
        visible_alias = "output",
        value_name = "DIR"
    )]
    pub dir: Option<std::path::PathBuf>,
}

/// Refuse a `path` that is not an `.obj` file before reading it: the
/// commands on quad grids (`command` names the one asking) read OBJ only.
pub(crate) fn require_obj(path: &std::path::Path, command: &str) -> crate::Result<()> {
    let is_obj = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("obj"));
    if is_obj {
        Ok(())
    } else {
        Err(crate::Error::input(
            path,
            format!(
                "`isopanel {command}` reads quad-grid OBJ files (.obj); export the grid as OBJ"
            ),
        ))
    }
}

/// Parse `std::env::args`, run, and return the exit status. Errors are
/// printed once, on stderr, as `isopanel: <message>`, with control
/// characters escaped (messages echo file content, keys and values). Exit
/// statuses: 0 done and every panel passes; 1 done, some panels fail; 2 bad
/// input, config, arguments or output folder; 3 internal error (a bug,
/// panics included); 130 and 143 interrupted by SIGINT and SIGTERM.
pub fn main() -> i32 {
    if let Err(e) = crate::pipeline::output::install_signal_handler() {
        eprintln!("isopanel: warning: cannot handle SIGINT/SIGTERM ({e}); an interrupted run may leave a temporary directory next to its output");
    }
    let code = match std::panic::catch_unwind(dispatch) {
        Ok(code) => code,
        Err(panic) => {
            let msg = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "panic".into());
            report(&crate::Error::Numerical(msg));
            3
        }
    };
    if code >= 2 && crate::pipeline::output::interrupted() {
        // The signal handler is cleaning up and exits with its own status.
        loop {
            std::thread::park();
        }
    }
    code
}

/// Print an error once, on stderr, as `isopanel: <message>`.
fn report(e: &crate::Error) {
    if crate::pipeline::output::interrupted() {
        return;
    }
    eprintln!("isopanel: {}", printable(&e.to_string()));
}

/// `s` with control characters escaped (`\n`, `\u{1b}`), so echoed input
/// cannot break the one-line message or drive the terminal.
pub fn printable(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        if c.is_control() {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    out
}

fn dispatch() -> i32 {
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
        Command::Ratio(a) => ratio::run(a),
        Command::Flex(a) => flex::run(a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            report(&e);
            e.exit_code()
        }
    }
}
