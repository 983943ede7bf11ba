//! `isopanel sample`: list the built-in design surfaces, or write one as an
//! OBJ quad grid (`mesh::samples`).

use crate::mesh::io::{write_obj_grid_with, ObjWriteOptions};
use crate::mesh::samples;
use crate::{Error, Result};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// List the samples (name and description).
    #[arg(long)]
    pub list: bool,
    /// Sample to write (see --list).
    pub name: Option<String>,
    /// Output OBJ file [default: NAME.obj].
    #[arg(
        short = 'o',
        long = "output",
        visible_alias = "out",
        value_name = "FILE"
    )]
    pub output: Option<PathBuf>,
}

fn unknown(name: &str) -> Error {
    Error::Usage(format!(
        "unknown sample `{name}`; the samples are: {}",
        samples::names().join(", ")
    ))
}

pub fn run(args: Args) -> Result<i32> {
    if args.list {
        let width = samples::names().iter().map(|n| n.len()).max().unwrap_or(0);
        for s in samples::list() {
            println!("{:width$}  {}", s.name, s.description);
        }
        return Ok(0);
    }
    let Some(name) = args.name else {
        return Err(Error::Usage(format!(
            "give a sample name or --list; the samples are: {}",
            samples::names().join(", ")
        )));
    };
    let info = samples::list()
        .into_iter()
        .find(|s| s.name == name)
        .ok_or_else(|| unknown(&name))?;
    let grid = samples::sample_grid(&name).ok_or_else(|| unknown(&name))?;
    let out = args
        .output
        .unwrap_or_else(|| PathBuf::from(format!("{name}.obj")));
    let opts = ObjWriteOptions {
        header: vec![
            format!("isopanel sample {name}: {}", info.description),
            "units: m".into(),
        ],
        ..Default::default()
    };
    write_obj_grid_with(&out, &grid, &opts)?;
    println!(
        "wrote {} ({} x {} vertices)",
        out.display(),
        grid.rows,
        grid.cols
    );
    Ok(0)
}
