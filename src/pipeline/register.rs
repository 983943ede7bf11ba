//! The registration stage: every panel onto its mold (paper §4 and §5.1.1;
//! `docs/design.md`, "Registration").
//!
//! In: the analysis (panels and their curvature), one mold per panel, the
//! design surface and the registration parameters. Out: per panel a
//! [`Registered`] — global placement then Algorithm 1 with the design side
//! free ([`Registrar`]), a flat panel's fit made the exact unrolling, the
//! signed deviation of `M` from the design — in panel order.
//!
//! [`probe`] is the same registration judged only by its merit, for the
//! fewest-molds search (`super::fewest`), which registers a panel onto many
//! trial molds: it reuses the thread's solvers (their patterns and symbolic
//! factorizations), and its merit also holds the largest face-diagonal
//! error against `l_err_max`. Edge lengths alone do not make a grid rigid:
//! on a mold far from the panel's own curvature the grid can keep its edges
//! and shear (measured on a wave-roof panel on a mold of 20× its K: L-err
//! 2e-5, diagonals off by 4e-3), so a mold chosen for a panel must keep its
//! diagonals too.

use std::cell::RefCell;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::{Duration, Instant};

use rayon::prelude::*;

use crate::config::Config;
use crate::curvature::panel::PanelCurvature;
use crate::fabricate::flatten::Flattener;
use crate::mesh::layout::Panel;
use crate::mesh::Grid;
use crate::molds::{Mold, MoldKind, PlacedMold};
use crate::pipeline::analyze::Analysis;
use crate::pipeline::design_surface::DesignQuery;
use crate::pipeline::progress::Progress;
use crate::pipeline::unroll::unroll_on_plane;
use crate::registration::metrics::fit_metrics;
use crate::registration::{place, DesignSurface, PanelFit, Registrar, RegistrationParams};

thread_local! {
    /// One registration solver set per worker thread, kept across panels
    /// (and runs): it keeps only sparsity patterns and symbolic
    /// factorizations, so results do not depend on what it solved before.
    static REGISTRAR: RefCell<Registrar> = RefCell::new(Registrar::new());
    /// Likewise one flattening solver per worker thread.
    static FLATTENER: RefCell<Flattener> = RefCell::new(Flattener::new());
}

/// Run `f` with this thread's flattening solver.
pub fn with_flattener<R>(f: impl FnOnce(&mut Flattener) -> R) -> R {
    crate::lsq::with_cache(&FLATTENER, Flattener::new, f)
}

/// Run `f` with this thread's registration solvers.
pub fn with_registrar<R>(f: impl FnOnce(&mut Registrar) -> R) -> R {
    crate::lsq::with_cache(&REGISTRAR, Registrar::new, f)
}

/// One registered panel.
pub struct Registered {
    pub fit: PanelFit,
    /// Signed distance of every vertex of `M` to the design surface (model units).
    pub deviation: Vec<f64>,
    /// Why the registration failed, if it did.
    pub error: Option<String>,
    /// Curved panels: the blank's flat pattern (mm), or why the on-mold
    /// panel could not be flattened.
    pub flat: Option<std::result::Result<Grid, String>>,
    /// Time of the global placement and of the flattening / unrolling.
    pub placing: Duration,
    pub flattening: Duration,
}

/// The merit [`probe`] judges a fit by: the fit's merit (L-err, δ_mold,
/// δ_panel against their tolerances) and the largest face-diagonal error
/// against `l_err_max` (see the module docs); NaN when it failed.
pub fn probe_merit(fit: &PanelFit, params: &RegistrationParams) -> f64 {
    fit.merit.max(fit.metrics.diag_err / params.l_err_max)
}

/// Algorithm 1 of `panel` from the placement `placed`, catching a solver
/// panic; `Err` says why it failed.
fn fit_placed(
    panel: &Grid,
    placed: &PlacedMold,
    surface: &dyn DesignSurface,
    params: &RegistrationParams,
) -> std::result::Result<PanelFit, String> {
    let attempt = catch_unwind(AssertUnwindSafe(|| {
        with_registrar(|registrar| registrar.register_to(panel, placed, Some(surface), params))
    }));
    match attempt {
        Ok(Ok(fit)) => Ok(fit),
        Ok(Err(e)) => Err(e.to_string()),
        Err(panic) => {
            // A panicked solver may hold a half-updated state.
            with_registrar(|r| *r = Registrar::new());
            let msg = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "panic".into());
            Err(format!("internal error: {msg}"))
        }
    }
}

/// The [`probe_merit`] of registering `panel` onto `mold` (NaN if the
/// registration fails).
pub fn probe(
    panel: &Grid,
    pc: &PanelCurvature,
    mold: &Mold,
    surface: &dyn DesignSurface,
    params: &RegistrationParams,
) -> f64 {
    match fit_placed(panel, &place(panel, pc, mold), surface, params) {
        Ok(fit) => probe_merit(&fit, params),
        Err(_) => f64::NAN,
    }
}

/// Signed distance of every vertex of `m` to the design surface.
pub fn deviation(m: &Grid, surface: &dyn DesignSurface) -> Vec<f64> {
    m.pts
        .iter()
        .map(|p| {
            let (f, n) = surface.foot(p);
            (p - f).dot(&n)
        })
        .collect()
}

/// Register one panel onto `mold`: the run's registration of it.
pub fn register_panel(
    panel: &Panel,
    pc: &PanelCurvature,
    mold: &Mold,
    surface: &dyn DesignSurface,
    params: &RegistrationParams,
) -> Registered {
    let t_place = Instant::now();
    let placed = place(&panel.grid, pc, mold);
    register_placed(&panel.grid, placed, t_place.elapsed(), surface, params)
}

/// Register `panel` from the placement `placed` (found in `placing`): the
/// run's registration of it once its mold is placed (the rotational
/// paneling places its own).
pub fn register_placed(
    panel: &Grid,
    placed: PlacedMold,
    placing: Duration,
    surface: &dyn DesignSurface,
    params: &RegistrationParams,
) -> Registered {
    let (fit, error) = match fit_placed(panel, &placed, surface, params) {
        Ok(fit) => (fit, None),
        Err(e) => (unbent(panel, &placed, surface), Some(e)),
    };
    let t_flat = Instant::now();
    // A flat panel's M' is its cut pattern: make it the exact unrolling.
    let fit = match (placed.mold.kind(), &error) {
        (MoldKind::Plane, None) => {
            let mut fit = with_flattener(|f| unroll_on_plane(&fit, panel, f, surface));
            // The merit of the fit kept (the unrolling may be it).
            fit.merit = params.merit(&fit.metrics);
            fit
        }
        _ => fit,
    };
    let deviation = deviation(&fit.design, surface);
    Registered {
        fit,
        deviation,
        error,
        flat: None,
        placing,
        flattening: t_flat.elapsed(),
    }
}

/// [`register_panel`] for the panels `which` (all when `None`) onto
/// `molds[panel_mold[i]]`, in parallel, results in the order of `which`.
pub fn register_panels(
    cfg: &Config,
    a: &Analysis,
    panel_mold: &[usize],
    molds: &[Mold],
    query: &DesignQuery,
    which: &[usize],
    progress: Progress,
) -> Vec<Registered> {
    let params = cfg.registration_params();
    let stage = progress.stage("registration", which.len());
    let out = which
        .par_iter()
        .map(|&i| {
            let panel = &a.panels[i];
            let surface = query.for_panel(panel);
            let r = register_panel(
                panel,
                &a.per_panel[i].curvature,
                &molds[panel_mold[i]],
                surface.as_ref(),
                &params,
            );
            stage.inc();
            r
        })
        .collect();
    stage.finish();
    out
}

/// The stand-in fit of a panel whose registration failed: the design panel
/// itself as `M'` on the globally placed mold, not converged.
fn unbent(panel: &Grid, mold: &PlacedMold, design: &dyn DesignSurface) -> PanelFit {
    let dist = |_: usize, q: &crate::Vec3| design.distance(q);
    PanelFit {
        design: panel.clone(),
        on_mold: panel.clone(),
        mold: mold.clone(),
        metrics: fit_metrics(panel, panel, mold, &dist, 0, false),
        energy: Vec::new(),
        terms: Vec::new(),
        timing: Default::default(),
        merit: f64::NAN,
        merit_history: Vec::new(),
        merit_first_settled: f64::NAN,
        restarted: false,
    }
}
