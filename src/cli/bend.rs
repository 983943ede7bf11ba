//! `isopanel bend`.

use crate::{Error, Result};

#[derive(clap::Args, Debug)]
pub struct Args {}

pub fn run(_args: Args) -> Result<i32> {
    Err(Error::Usage("`isopanel bend` is not built yet".into()))
}
