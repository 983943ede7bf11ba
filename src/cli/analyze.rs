//! `isopanel analyze CONFIG`: curvature analysis and mold clustering only
//! (analysis.json, analysis-curvature.ply, analysis-molds.ply). With
//! `clustering.method = "fewest"` the molds are found by registering the
//! panels, as `run` does, so this takes about as long as `run`'s registration.

use crate::config::Config;
use crate::pipeline::analyze::analyze_to_dir;
use crate::pipeline::progress::Progress;
use crate::Result;

/// `CONFIG [--out DIR] [--quiet]`, as every project command.
pub type Args = super::ProjectArgs;

pub fn run(args: Args) -> Result<i32> {
    let cfg = Config::load(&args.config)?;
    let progress = Progress::detect(args.quiet);
    let (a, dir) = analyze_to_dir(&cfg, args.out.dir.as_deref(), progress)?;
    if !args.quiet {
        println!(
            "{}: {} panels, {} mold{}",
            cfg.project.name,
            a.panels.len(),
            a.clustering.molds.len(),
            if a.clustering.molds.len() == 1 {
                ""
            } else {
                "s"
            }
        );
        for m in &a.clustering.molds {
            println!(
                "  {:<4} {:<12} K = {:+.6e}  {} panels",
                m.id,
                m.kind.as_str(),
                m.curvature,
                m.panels.len()
            );
        }
        if cfg.molds.family == crate::config::MoldFamily::Revolution {
            // The field-aligned panels and the bands of Ψ are `run`'s.
            println!(
                "  (molds.family = \"revolution\": this is the design's own split and clustering; \
                 `isopanel run` cuts the field-aligned panels and chooses the bands of Ψ)"
            );
        }
        println!("written to {}", dir.display());
    }
    Ok(0)
}
