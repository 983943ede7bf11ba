//! `isopanel check CONFIG`: validate a project config and print it resolved
//! (TOML, every default filled, absolute paths), then what the design
//! surface is and what the layout will make of it
//! ([`crate::pipeline::survey`]) as `#` comment lines, so the output stays a
//! valid config. Warnings (an implausible size for `project.units`) go to
//! stderr. A surface the layout cannot use is refused (exit 2) as `run`
//! would refuse it.

use std::path::PathBuf;

use crate::config::Config;
use crate::pipeline::survey::survey;
use crate::Result;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Project config (TOML).
    pub config: PathBuf,
}

pub fn run(args: Args) -> Result<i32> {
    let cfg = Config::load(&args.config)?;
    // everything is read before anything is printed: a refusal prints one message only
    let s = survey(&cfg)?;
    print!("{}", cfg.to_toml());
    println!("\n# the design surface, as `isopanel check` reads it:");
    for l in &s.lines {
        println!("# {l}");
    }
    for w in &s.warnings {
        println!("# warning: {w}");
        eprintln!("isopanel: warning: {w}");
    }
    Ok(0)
}
