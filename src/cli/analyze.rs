//! `isopanel analyze`.

use crate::{Error, Result};

#[derive(clap::Args, Debug)]
pub struct Args {}

pub fn run(_args: Args) -> Result<i32> {
    Err(Error::Usage("`isopanel analyze` is not built yet".into()))
}
