//! `isopanel bend SPEC.toml`: isometric bending of a quad-grid OBJ guided by
//! handle trajectories (paper §5.2.2); writes one OBJ per frame and
//! `frames.json` with per-frame L-err and face-diagonal error.

pub mod spec;

use crate::Result;
use spec::{run as run_spec, BendSpec};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The bend job (TOML): `mesh`, `output`, `steps`, `[[handles]]` with
    /// `vertex` (OBJ vertex number) or `ij` and a `trajectory` polyline.
    pub spec: PathBuf,
    #[command(flatten)]
    pub out: super::OutDir,
}

pub fn run(args: Args) -> Result<i32> {
    let mut spec = BendSpec::load(&args.spec)?;
    if let Some(out) = args.out.dir {
        spec.output = out;
    }
    let (json, _) = run_spec(&spec)?;
    println!(
        "{}: {}×{} grid, {} handles, {} steps",
        json.mesh,
        json.rows,
        json.cols,
        json.handles.len(),
        json.steps
    );
    println!("frame      L-err   diag-err  handle-err");
    for f in &json.frames {
        println!(
            "{:5}  {:9.3e}  {:9.3e}  {:9.3e}",
            f.frame, f.l_err, f.diag_err, f.handle_error
        );
    }
    let end = json.end_distance.iter().fold(0.0f64, |a, &b| a.max(b));
    println!(
        "max L-err {:.3e}, max diagonal error {:.3e}; handles end within {:.3e} of their trajectory ends",
        json.max_l_err, json.max_diag_err, end
    );
    println!(
        "wrote {} frames and frames.json to {}",
        json.frames.len(),
        spec.output.display()
    );
    Ok(0)
}
