//! The run's joint seam stage (`[seams]`): after registration (and the
//! common mold pieces), before flattening, pins and nesting, so every later
//! output sees the final panels.
//!
//! In: the config, the analysis (grid layout), every panel's registration
//! and the design-surface query. Out: the registrations with the joint
//! step's panels (deviations recomputed, flat panels unrolled again), and
//! a [`JointRun`]: the seams before, the sweeps run, the windows kept, the
//! time.

use std::time::{Duration, Instant};

use crate::config::Config;
use crate::error::Result;
use crate::molds::MoldKind;
use crate::pipeline::analyze::Analysis;
use crate::pipeline::design_surface::DesignQuery;
use crate::pipeline::progress::Progress;
use crate::pipeline::register::{deviation, with_flattener, Registered};
use crate::pipeline::unroll::unroll_on_plane;
use crate::registration::joint::{Joint, JointParams};
use crate::registration::{DesignSurface, PanelFit};
use crate::report::seams::{seams, SeamOptions, Seams};

/// What the joint stage did.
pub struct JointRun {
    /// The seams of the registered panels before it.
    pub before: Seams,
    pub sweeps: usize,
    pub windows: usize,
    pub kept: usize,
    pub skipped: usize,
    /// Windows kinking less than this (degrees) were left alone.
    pub skip_below_deg: f64,
    pub time: Duration,
}

/// A sweep that lowers the largest jet kink by less than this fraction is
/// the last.
const SWEEP_GAIN: f64 = 0.01;

/// Windows whose seams kink less than this fraction of
/// `tolerance.kink_max_deg` (jet kink) are left alone.
const SKIP_FRACTION: f64 = 0.01;

/// Run the joint step when `[seams] optimize` asks for it (`None` when it
/// does not run).
pub fn optimize_seams(
    cfg: &Config,
    a: &Analysis,
    registered: &mut [Registered],
    query: &DesignQuery,
    progress: Progress,
    warnings: &mut Vec<String>,
) -> Result<Option<JointRun>> {
    if !cfg.optimize_seams() || a.panels.len() < 2 {
        return Ok(None);
    }
    let t = Instant::now();
    let fits: Vec<PanelFit> = registered.iter().map(|r| r.fit.clone()).collect();
    let ok: Vec<bool> = registered.iter().map(|r| r.error.is_none()).collect();
    let bases: Vec<crate::mesh::Grid> = a.panels.iter().map(|p| p.grid.clone()).collect();
    let at: Vec<(usize, usize)> = a
        .panels
        .iter()
        .map(|p| (p.row.unwrap_or(0), p.col.unwrap_or(0)))
        .collect();
    let surfaces: Vec<Box<dyn DesignSurface + '_>> =
        a.panels.iter().map(|p| query.for_panel(p)).collect();
    let d: Vec<&dyn DesignSurface> = surfaces.iter().map(|s| s.as_ref()).collect();
    let params = cfg.registration_params();
    let jp = JointParams {
        sweeps: cfg.seams.sweeps,
        window: cfg.seams.window,
        skip_below_deg: SKIP_FRACTION * cfg.tolerance.kink_max_deg,
        kink_tolerance_deg: cfg.tolerance.kink_max_deg,
    };
    let largest = |s: &Seams| s.kink_jet_max_deg.iter().copied().fold(0.0f64, f64::max);
    let designs: Vec<_> = fits.iter().map(|f| f.design.clone()).collect();
    let before = seams(&designs, &SeamOptions::default());
    // A layout the step cannot work on (neighbours without common seam
    // vertices) costs the step, not the job.
    let mut joint = match Joint::new(&fits, &bases, &at, &ok, &d, &params, jp) {
        Ok(j) => j,
        Err(e) => {
            warnings.push(format!("joint seam step skipped: {e}"));
            return Ok(None);
        }
    };
    let mut last = largest(&before);
    let mut sweeps = 0;
    let mut after_mean = before.kink_jet_mean_deg();
    while sweeps < jp.sweeps {
        let kept = joint.kept;
        joint.sweep()?;
        sweeps += 1;
        if joint.kept == kept {
            break;
        }
        let s = seams(&joint.designs(), &SeamOptions::default());
        let now = largest(&s);
        after_mean = s.kink_jet_mean_deg();
        let gain = now <= last * (1.0 - SWEEP_GAIN);
        last = now;
        if !gain {
            break;
        }
    }
    progress.line(&format!(
        "joint seams: jet kink max {:.3}° → {:.3}°, mean {:.4}° → {:.4}° ({sweeps} sweeps, {} of {} solved windows kept, {} with smaller kinks than {:.3}° left alone, {:.1} s)",
        largest(&before),
        last,
        before.kink_jet_mean_deg(),
        after_mean,
        joint.kept,
        joint.windows,
        joint.skipped,
        jp.skip_below_deg,
        t.elapsed().as_secs_f64()
    ));
    let (windows, kept, skipped) = (joint.windows, joint.kept, joint.skipped);
    let (new, moved) = joint.finish(&d);
    for (((r, f), m), (p, s)) in registered
        .iter_mut()
        .zip(new)
        .zip(moved)
        .zip(a.panels.iter().zip(&d))
    {
        if !m {
            continue;
        }
        // A flat panel's M' is the exact unrolling of its design side.
        r.fit = if f.mold.mold.kind() == MoldKind::Plane {
            let mut u = with_flattener(|fl| unroll_on_plane(&f, &p.grid, fl, *s));
            u.merit = params.merit(&u.metrics);
            u
        } else {
            f
        };
        r.deviation = deviation(&r.fit.design, *s);
    }
    Ok(Some(JointRun {
        before,
        sweeps,
        windows,
        kept,
        skipped,
        skip_below_deg: jp.skip_below_deg,
        time: t.elapsed(),
    }))
}
