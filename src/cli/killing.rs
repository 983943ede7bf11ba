//! `isopanel killing MESH.obj [--count N] [-o/--out DIR]`: near-Killing vector
//! fields of a quad-grid OBJ (paper §3.2); prints the eigenvalues and the
//! dimension estimate, writes `DIR/killing.json` and `DIR/killing.vtk`.

pub mod output;

use crate::isometry::killing::{killing_fields, KillingOptions, Tangency};
use crate::mesh::io::read_obj_grid;
use crate::{Error, Result};
use output::write_outputs;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Quad-grid OBJ (one structured grid of quads).
    pub mesh: PathBuf,
    /// Number of smallest eigenpairs to compute (at least 2; 4 or more to
    /// see a three-dimensional Killing space; more cost time on large grids).
    #[arg(long, default_value_t = 4)]
    pub count: usize,
    #[command(flatten)]
    pub out: super::OutDir,
    /// Tangency by vertex normals (the paper's nnᵀ) instead of the face form of Remark 4.
    #[arg(long)]
    pub vertex_normals: bool,
    /// Weight of the orthogonality energy CᵀC.
    #[arg(long)]
    pub lambda_orth: Option<f64>,
    /// Weight of the fairness energy M.
    #[arg(long)]
    pub lambda_fair: Option<f64>,
    /// Smallest eigenvalue gap ω_{k+1}/ω_k that counts as "far below".
    #[arg(long)]
    pub gap_ratio: Option<f64>,
}

/// Set `into` from a flag, refusing values outside `[min, max]` (beyond
/// them the energies overflow or the eigenvalues are noise).
fn in_range(v: Option<f64>, flag: &str, (min, max): (f64, f64), into: &mut f64) -> Result<()> {
    if let Some(x) = v {
        if !(x >= min && x <= max) {
            return Err(Error::Usage(format!(
                "--{flag} {x} is out of range; use a number from {min:e} to {max:e}"
            )));
        }
        *into = x;
    }
    Ok(())
}

pub fn run(args: Args) -> Result<i32> {
    let mut o = KillingOptions {
        count: args.count,
        ..Default::default()
    };
    if args.count < 2 {
        return Err(Error::Usage(
            "--count must be at least 2 (the dimension is read from gaps between eigenvalues)"
                .into(),
        ));
    }
    if args.vertex_normals {
        o.tangency = Tangency::Vertex;
    }
    const WEIGHT: (f64, f64) = (1e-12, 1e6);
    in_range(args.lambda_orth, "lambda-orth", WEIGHT, &mut o.lambda_orth)?;
    in_range(args.lambda_fair, "lambda-fair", WEIGHT, &mut o.lambda_fair)?;
    in_range(args.gap_ratio, "gap-ratio", (1.0, 1e12), &mut o.gap_ratio)?;
    super::require_obj(&args.mesh, "killing")?;
    let g = read_obj_grid(&args.mesh)?;
    if args.count > 3 * g.vertex_count() {
        return Err(Error::Usage(format!(
            "--count {} exceeds the 3·{} unknowns of the grid",
            args.count,
            g.vertex_count()
        )));
    }
    let k = killing_fields(&g, &o)?;
    let name = args.mesh.display().to_string();
    println!(
        "{name}: {}×{} grid, {} unknowns",
        g.rows,
        g.cols,
        3 * g.vertex_count()
    );
    println!("smallest eigenvalues of K (unit-sized grid):");
    for (i, w) in k.eigenvalues.iter().enumerate() {
        match k.gaps.get(i) {
            Some(r) => println!("  ω{:<2} = {w:.6e}   ω{}/ω{} = {r:.4}", i + 1, i + 2, i + 1),
            None => println!("  ω{:<2} = {w:.6e}", i + 1),
        }
    }
    println!(
        "estimated dim 𝒦 = {} (3 if ω4/ω3 ≥ {r}, else 1 if ω2/ω1 ≥ {r}, else 0)",
        k.dimension,
        r = o.gap_ratio
    );
    let (json, vtk) = write_outputs(
        args.out.dir.as_deref().unwrap_or(std::path::Path::new(".")),
        &name,
        &g,
        &o,
        &k,
    )?;
    println!("wrote {} and {}", json.display(), vtk.display());
    Ok(0)
}
