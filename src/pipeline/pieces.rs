//! The common-pieces stage: every curved panel's on-mold panel `M'` moved
//! onto its mold's one compact piece, then the discrete isometry restored
//! (`docs/design.md`, "Molds" and "Registration"; paper §5.1.1).
//!
//! In: the registered fits (Algorithm 1 on each panel's own placement of
//! its mold), the mold clusters, `[fabrication]` and the registration
//! parameters. Out: per panel the fit on the common piece ([`Moved`]): `M'`
//! carried by an isometry of the mold ([`crate::molds::common_piece`]) and,
//! for the pseudosphere, a few Algorithm 1 iterations from there with the
//! design side fixed ([`Registrar::refine_from`]): the surface map is exact,
//! the grid's chords change by ~1e-6 relative, which the refinement removes.
//!
//! The mold's placement is replaced so that `world = placement · canonical`
//! still holds and the moved `M'` lies next to its design panel: a sphere
//! panel's rotation is undone by its placement (world `M'` unchanged); a
//! pseudosphere panel is placed by the rigid motion matching the
//! hyperbolic move at its centre ([`rigid_at_centre`]), so `M'` is centred
//! on the design panel with the same tangent plane, bent as the common piece
//! bends it. The design side `M`, and so the seams, δ_panel and the
//! deviation maps, are untouched.
//!
//! Panels run in parallel (rayon), each independently; the per-mold choice
//! of the piece is made first, in mold order, so results do not depend on
//! the thread count.

use std::cell::RefCell;
use std::time::{Duration, Instant};

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};
use rayon::prelude::*;

use crate::config::Fabrication;
use crate::mesh::Grid;
use crate::molds::common_piece::{
    pseudosphere_moves, rigid_at_centre, sphere_moves, PieceClearance,
};
use crate::molds::hyperbolic::{move_points, Mobius};
use crate::molds::{Mold, MoldKind, PlacedMold};
use crate::pipeline::analyze::Analysis;
use crate::pipeline::mold_solids::rim_floor;
use crate::registration::{PanelFit, Registrar, RegistrationParams};

thread_local! {
    /// One refinement solver set per worker thread (fixed design layout only).
    static REFINER: RefCell<Registrar> = RefCell::new(Registrar::new());
}

/// One panel after the stage.
pub struct Moved {
    pub fit: PanelFit,
    /// Why the panel could not be put on its mold's common piece (its fit is
    /// then the registered one, marked not converged).
    pub error: Option<String>,
    pub time: Duration,
}

/// What to do with one panel.
enum Plan {
    /// Flat, or its registration failed: keep as is.
    Keep,
    /// A rotation about the sphere's centre.
    Sphere(UnitQuaternion<f64>),
    /// A hyperbolic move of the upper nappe; `flip`: the panel was on the
    /// lower nappe (half-turn about `x` first).
    Pseudosphere {
        scale: f64,
        flip: bool,
        canonical: Grid,
        mobius: Mobius,
        x_ref: f64,
    },
    /// The mold's piece could not be chosen.
    Fail(String),
}

/// The half-turn `(x, y, z) ↦ (x, −y, −z)`: maps the pseudosphere about the
/// `y` axis onto itself, lower nappe onto upper, as a proper motion.
fn half_turn() -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
}

/// Move every curved panel onto its mold's common piece (see module docs).
/// `ok[i]`: panel `i` registered (a failed one keeps its stand-in fit).
pub fn onto_common_pieces(
    a: &Analysis,
    fits: &[&PanelFit],
    ok: &[bool],
    fab: &Fabrication,
    mm: f64,
    params: &RegistrationParams,
) -> Vec<Moved> {
    let mut plans: Vec<Plan> = (0..fits.len()).map(|_| Plan::Keep).collect();
    for cluster in &a.clustering.molds {
        let members: Vec<usize> = cluster.panels.iter().copied().filter(|&i| ok[i]).collect();
        let of_mold: Vec<&PanelFit> = members.iter().map(|&i| fits[i]).collect();
        for (&i, plan) in
            members
                .iter()
                .zip(plan_mold(cluster.kind, &cluster.id, &of_mold, fab, mm))
        {
            plans[i] = plan;
        }
    }
    run_plans(fits, plans, params)
}

/// The panels `fits` of one mold of kind `kind` onto its common piece:
/// [`onto_common_pieces`] for a single mold.
pub fn onto_piece(
    kind: MoldKind,
    fits: &[&PanelFit],
    fab: &Fabrication,
    mm: f64,
    params: &RegistrationParams,
) -> Vec<Moved> {
    run_plans(fits, plan_mold(kind, "", fits, fab, mm), params)
}

fn run_plans(fits: &[&PanelFit], plans: Vec<Plan>, params: &RegistrationParams) -> Vec<Moved> {
    plans
        .into_par_iter()
        .enumerate()
        .map(|(i, plan)| {
            let t = Instant::now();
            let (fit, error) = move_one(fits[i], plan, params);
            Moved {
                fit,
                error,
                time: t.elapsed(),
            }
        })
        .collect()
}

/// The move of every panel of one mold: the piece is chosen from all of them.
fn plan_mold(
    kind: MoldKind,
    id: &str,
    fits: &[&PanelFit],
    fab: &Fabrication,
    mm: f64,
) -> Vec<Plan> {
    if fits.is_empty() {
        return Vec::new();
    }
    let canonical = |f: &PanelFit| f.on_mold.map(|p| f.mold.to_canonical(p));
    match kind {
        // Rotational panels are placed on their band's piece when Ψ is built.
        MoldKind::Plane | MoldKind::Revolution => fits.iter().map(|_| Plan::Keep).collect(),
        MoldKind::Sphere => {
            let grids: Vec<Grid> = fits.iter().map(|f| canonical(f)).collect();
            sphere_moves(&grids).into_iter().map(Plan::Sphere).collect()
        }
        MoldKind::Pseudosphere => {
            let scale = fits[0].mold.mold.size();
            let upper: Vec<(bool, Grid)> = fits
                .iter()
                .map(|f| {
                    let g = canonical(f);
                    if g.centre().y < 0.0 {
                        let h = half_turn();
                        (true, g.map(|p| h * p))
                    } else {
                        (false, g)
                    }
                })
                .collect();
            let grids: Vec<Grid> = upper.iter().map(|(_, g)| g.clone()).collect();
            let clearance = PieceClearance::for_solid(
                scale,
                fab.mold_margin_mm / mm,
                rim_floor(scale * mm, 0.5 * fab.panel_thickness_mm),
            );
            match pseudosphere_moves(scale, &grids, clearance) {
                Ok(mv) => upper
                    .into_iter()
                    .zip(mv.moves)
                    .zip(mv.x_refs)
                    .map(|(((flip, canonical), mobius), x_ref)| Plan::Pseudosphere {
                        scale,
                        flip,
                        canonical,
                        mobius,
                        x_ref,
                    })
                    .collect(),
                Err(e) => {
                    // The moves fail where the panels are too large for the
                    // pseudosphere (across its rim, or around its axis): a
                    // limit of the layout, not a bug.
                    let why = match e {
                        crate::Error::Numerical(m) => format!(
                            "{m}; use smaller panels (more layout.rows and layout.cols) \
                             or more negative molds (clustering.negative_molds)"
                        ),
                        other => other.to_string(),
                    };
                    fits.iter()
                        .map(|_| Plan::Fail(format!("mold {id}: no common piece: {why}")))
                        .collect()
                }
            }
        }
    }
}

/// The fit kept, marked failing.
fn failed(fit: &PanelFit, why: String) -> (PanelFit, Option<String>) {
    let mut fit = fit.clone();
    fit.metrics.converged = false;
    (fit, Some(why))
}

fn move_one(fit: &PanelFit, plan: Plan, params: &RegistrationParams) -> (PanelFit, Option<String>) {
    match plan {
        Plan::Keep => (fit.clone(), None),
        Plan::Fail(why) => failed(fit, why),
        Plan::Sphere(r) => {
            // A symmetry: the placement absorbs it, world M' is unchanged.
            let mut out = fit.clone();
            out.mold.placement =
                fit.mold.placement * Isometry3::from_parts(Default::default(), r.inverse());
            (out, None)
        }
        Plan::Pseudosphere {
            scale,
            flip,
            canonical,
            mobius,
            x_ref,
        } => {
            let moved = match move_points(scale, &canonical.pts, &mobius, x_ref) {
                Ok(m) => m,
                Err(e) => return failed(fit, e.to_string()),
            };
            let base = if flip {
                fit.mold.placement * Isometry3::from_parts(Default::default(), half_turn())
            } else {
                fit.mold.placement
            };
            let h = rigid_at_centre(scale, &mobius, &canonical.centre(), x_ref);
            let placed = PlacedMold::new(Mold::Pseudosphere { scale }, base * h.inverse());
            let start = Grid::new(
                canonical.rows,
                canonical.cols,
                moved
                    .iter()
                    .map(|q| placed.placement.transform_point(&Point3::from(*q)).coords)
                    .collect(),
            );
            let refined = crate::lsq::with_cache(&REFINER, Registrar::new, |r| {
                r.refine_from(&fit.design, &start, &placed, params)
            });
            match refined {
                Ok(mut out) => {
                    let (m0, m1) = (&fit.metrics, &mut out.metrics);
                    m1.delta_panel_max = m0.delta_panel_max;
                    m1.delta_panel_avg = m0.delta_panel_avg;
                    m1.delta_panel_max_rel = m0.delta_panel_max_rel;
                    m1.delta_panel_avg_rel = m0.delta_panel_avg_rel;
                    m1.iterations += m0.iterations;
                    m1.converged = m1.converged && m0.converged;
                    out.merit = params.merit(m1);
                    let mut history = fit.merit_history.clone();
                    history.extend(out.merit_history.iter().copied());
                    out.merit_history = history;
                    out.merit_first_settled = fit.merit_first_settled;
                    out.timing.total += fit.timing.total;
                    let mut energy = fit.energy.clone();
                    energy.extend(out.energy.iter().copied());
                    out.energy = energy;
                    (out, None)
                }
                Err(e) => failed(fit, format!("refinement on the common piece failed: {e}")),
            }
        }
    }
}
