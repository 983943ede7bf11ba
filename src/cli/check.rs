//! `isopanel check CONFIG`: validate a project config and print it resolved
//! (TOML, every default filled, absolute paths).

use std::path::PathBuf;

use crate::config::Config;
use crate::Result;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Project config (TOML).
    pub config: PathBuf,
}

pub fn run(args: Args) -> Result<i32> {
    let cfg = Config::load(&args.config)?;
    print!("{}", cfg.to_toml());
    Ok(0)
}
