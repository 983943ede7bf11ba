//! `isopanel run CONFIG`: the whole job of a project config (molds, cut
//! files, panels, report; see `pipeline::run`). Exit status 0 when every
//! panel passes, 1 when some fail (all outputs still written), 2 for bad
//! input or config.

use crate::config::Config;
use crate::pipeline::progress::Progress;
use crate::pipeline::run::{run as run_job, RunOptions};
use crate::report::html::num;
use crate::Result;

/// `CONFIG [--out DIR] [--quiet]`, as every project command.
pub type Args = super::ProjectArgs;

pub fn run(args: Args) -> Result<i32> {
    let cfg = Config::load(&args.config)?;
    let progress = Progress::detect(args.quiet);
    let outcome = run_job(
        &cfg,
        &RunOptions {
            out: args.out.dir,
            progress,
        },
    )?;
    let s = &outcome.report.summary;
    if !args.quiet {
        let kinds = if s.revolution > 0 {
            format!("{} on a surface of revolution", s.revolution)
        } else {
            format!(
                "{} flat, {} sphere, {} pseudosphere",
                s.flat, s.positive, s.negative
            )
        };
        println!(
            "{}: {} panels on {} molds ({kinds}); {} pass, {} fail",
            cfg.project.name,
            s.panels,
            s.molds,
            s.panels - s.failed,
            s.failed
        );
        println!(
            "  δ_panel avg {} mm ({:.3e} normalized), max {} mm ({:.3e}); δ_mold avg {} mm ({:.3e}), max {} mm ({:.3e})",
            num(s.delta_panel_avg),
            s.delta_panel_avg_rel,
            num(s.delta_panel_max),
            s.delta_panel_max_rel,
            num(s.delta_mold_avg),
            s.delta_mold_avg_rel,
            num(s.delta_mold_max),
            s.delta_mold_max_rel,
        );
        // With the joint seam step, the kinks as "before → after" it.
        let kink = |before: Option<f64>, after: f64| match before {
            Some(b) => format!("{b:.3}° → {after:.3}°"),
            None => format!("{after:.3}°"),
        };
        let joint = outcome.report.joint_seams.as_ref();
        println!(
            "  L-err {:.3e}, kink {} (jet {}), gap {:.3} mm",
            s.l_err,
            kink(joint.map(|j| j.before.kink_max_deg), s.kink_max_deg),
            kink(joint.map(|j| j.before.kink_jet_max_deg), s.kink_jet_max_deg),
            s.gap_max_mm
        );
        if let Some(n) = &outcome.report.nesting {
            println!("  {}", crate::pipeline::nesting::summary_line(n));
        }
        for p in outcome.report.panels.iter().filter(|p| !p.pass).take(10) {
            let why = match (p.cause, p.split) {
                (Some(c), Some(k)) => format!(" — {}, split {k}×{k}", c.as_str()),
                (Some(c), None) => format!(" — {}", c.as_str()),
                _ => String::new(),
            };
            println!(
                "  FAIL {} ({}): {}{why}",
                p.id,
                p.mold,
                p.failures.join(", ")
            );
        }
        if s.failed > 10 {
            println!("  ... and {} more (see report.html)", s.failed - 10);
        }
        if let Some(hint) = &s.suggestion {
            println!("  suggestion: {hint}");
        }
        println!("written to {}", outcome.dir.display());
    }
    Ok(outcome.exit_code())
}
