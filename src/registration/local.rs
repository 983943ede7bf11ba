//! Local registration: Algorithm 1 of the paper (§4) with the extension of
//! §5.1.1 (the design-side panel free to move, its boundary fixed), and
//! registration up to scale (§4).
//!
//! In: a panel `M` (quad grid, model units), a placed mold, optionally the
//! design surface `M` must stay close to, and [`RegistrationParams`].
//! Out: a [`PanelFit`] — the design-side panel `M`, the on-mold panel `M'`
//! isometric to it, the mold, [`FitMetrics`] and the energy history.
//!
//! The energy (10) is one list of engine terms: `λ_iso E_iso(M, M') +
//! λ_close^panel E_close^panel(M) + λ_close^mold E_close^mold(M') (9) +
//! λ_orth E_orth(w') (6) + λ_fair E_fair (3)` on each variable mesh. Every
//! outer iteration refreshes the foot points on the mold, builds `E_orth` at
//! the current `M'` (so `w' = x − v'`), takes one Levenberg–Marquardt step
//! of the engine and updates the weights. Our deviations from the paper's
//! recipe, each measured against the targets (tests/registration.rs):
//!
//! - "Update weights": the paper keeps them constant, but on unit-sized
//!   panels `λ_fair = 0.01` outweighs isometry (E_iso scales like L⁴,
//!   E_fair like L²), so the minimizer is not isometric (`docs/design.md`,
//!   "Deviations from the paper"). `λ_fair` and
//!   `λ_close^panel` decay ×0.1 per iteration to floors; fairness at its
//!   floor is dropped from the list (its second differences couple vertices
//!   two apart and double the Cholesky factor). While it is on, the solver
//!   majorizes those couplings (`lsq::Coupling::Faces`): the gradient is
//!   exact, the normal matrix keeps only vertices sharing a face. The mold,
//!   not fairness, fixes the shape here, so the fit is unchanged (same
//!   tests, same final energies to 3 digits) and the first rounds'
//!   factorizations are ~25% cheaper.
//! - Up to scale, the mold's size is the variable instead of `κ²` on the
//!   isometry ([`Registrar::register_up_to_scale`]).
//! - Two phases when the panel may move: first `M` is held fixed
//!   (`x = [v' + w']`) until that registration has settled; then `M` is
//!   released and only absorbs what the mold cannot fit. Released from the
//!   start it would soak up the large first steps and fairness's bias
//!   through the isometry term, and keep them.
//! - `M` moves along its design normals, `M = M₀ + h·n` (`x = [v' + w' | h]`,
//!   boundary `h = 0`): tangential moves would only reparametrize the same
//!   piece of design surface, and the coupled system has 4|V| unknowns
//!   instead of 6|V|. Its foot points on the design surface stay those of
//!   `M₀`. Fairness of `M` is fairness of its displacement `h·n`, which,
//!   unlike fairness of `M`, does not pull `M` off a curved design.
//! - Seams: `h = 0` also on the ring next to the boundary, so the moved
//!   surface leaves the seam tangentially (the normal slope of `h` there is
//!   zero to first order) and moving the design side makes no kink where the
//!   design has none. Measured on the wave roof cut 8 × 8 (δ_panel up to the
//!   10 mm bound): largest seam kink 0.43° with the ring fixed, 2.40° with
//!   the boundary alone (`kink_max_deg` is 2°).
//! - The δ_panel cap: after every step `h` is clamped to the bound
//!   (`delta_panel_max`), so the design side never ends farther than that
//!   from the design.
//! - Isometry: the checkerboard energy (1) holds face diagonals only; with
//!   fairness gone the edges drift in its null space, so L-err grew with
//!   more iterations on hard panels. The edge lengths between `M` and `M'`
//!   join it ([`EdgeLengthTerm::between`], weight `λ_edge`). Isometry first:
//!   while L-err is above `ISO_FIRST · l_err_max` and δ_mold well inside its
//!   bound, `λ_edge` rises and `λ_close^panel` falls — the δ budgets are
//!   spent before the isometry.
//! - Merit (`docs/design.md`, "Registration"): every iterate is judged by
//!   `max(L-err / l_err_max, δ_mold,max / δ_mold bound, δ_panel,max /
//!   δ_panel bound)`; the best settled iterate is returned (see [`rank`]),
//!   and a run whose merit rises three times with `M` free, or whose fit
//!   fails (merit > 1), is restarted with `M` fixed, the better fit kept.
//!   Convergence adds a merit-stagnation test to the energy and step tests.
//!
//! Panels are normalized (centre at the origin, bounding-box diagonal 1)
//! before optimizing and scaled back after, so the weights mean the same
//! for every panel. A [`Registrar`] keeps one engine [`Solver`] per problem
//! shape; between panels it keeps only sparsity patterns and their symbolic
//! factorizations (the damping is reset at the start of every panel), so a
//! result does not depend on which panels the solver saw before.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use crate::curvature::jets::{jets_on_grid, JetOptions};
use crate::curvature::panel::panel_curvature;
use crate::error::{Error, Result};
use crate::isometry::terms::close::PlaneTerm;
use crate::isometry::terms::edge::EdgeLengthTerm;
use crate::isometry::terms::fair::FairTerm;
use crate::isometry::terms::iso::IsoTerm;
use crate::isometry::terms::orth::OrthTerm;
use crate::lsq::{Coupling, GridVars, Options, Solver, Term, Timing, Weighted};
use crate::mesh::trimesh::SurfaceIndex;
use crate::mesh::Grid;
use crate::molds::{Mold, MoldKind, PlacedMold};
use crate::registration::along_normals::{moved, AlongNormals};
use crate::registration::global::place;
use crate::registration::metrics::{fit_metrics, FitMetrics};
use crate::Vec3;

/// Weights, iteration count and schedule of Algorithm 1 (energy (10)).
/// Defaults: the paper's weights (Fig. 17) with our weight-update schedule.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RegistrationParams {
    pub lambda_iso: f64,
    /// Starting weight of plain fairness (3) on every variable mesh.
    pub lambda_fair: f64,
    /// Starting weight of `M`'s closeness to the design surface.
    pub lambda_close_panel: f64,
    pub lambda_close_mold: f64,
    pub lambda_orth: f64,
    /// The regularizer `ε` of (9).
    pub epsilon: f64,
    /// Maximum outer iterations.
    pub iterations: usize,
    /// Stop once the energy (10) is at or below this (`E_reg,min`).
    pub energy_threshold: f64,
    /// Let the interior of the design-side panel `M` move (§5.1.1).
    pub move_panel: bool,
    /// After each outer iteration `λ_fair ← max(λ_fair·fair_decay, fair_floor)`
    /// (1 keeps the paper's constant weight).
    pub fair_decay: f64,
    pub fair_floor: f64,
    /// The same schedule for `λ_close^panel`.
    pub close_panel_decay: f64,
    pub close_panel_floor: f64,
    /// Converged when the weights have settled and the largest vertex
    /// update of an iteration is at most this (units of the panel diagonal),
    /// or the energy changed by less than 1e-4 relative; 0 disables both
    /// (all `iterations` run unless the energy threshold is met).
    pub step_tolerance: f64,
    /// With `move_panel`, the design side stays fixed until the on-mold
    /// panel first lies within this of the mold (units of the panel diagonal).
    pub panel_release: f64,
    /// Bound on the design-side panel's distance from the design surface
    /// (model units) when `move_panel`: while exceeded, `λ_close^panel`
    /// rises tenfold per iteration instead of decaying. Not a config key:
    /// the project config sets it from `[tolerance] delta_panel_max_mm`.
    #[serde(skip)]
    pub delta_panel_max: Option<f64>,
    /// The merit's L-err tolerance (`[tolerance] l_err_max`; not a config
    /// key here).
    #[serde(skip)]
    pub l_err_max: f64,
    /// The merit's bound on the on-mold panel's distance to the mold
    /// (model units; `[tolerance] delta_mold_max_mm`), `None`: left out of
    /// the merit. Not a config key here.
    #[serde(skip)]
    pub delta_mold_max: Option<f64>,
    /// Stop at the first settled iterate whose merit is at most this: a
    /// probe that only asks whether the panel fits a mold (the fewest-molds
    /// search) needs no more. Not a config key.
    #[serde(skip)]
    pub stop_at_merit: Option<f64>,
}

impl Default for RegistrationParams {
    fn default() -> Self {
        RegistrationParams {
            lambda_iso: 1.0,
            lambda_fair: 0.01,
            lambda_close_panel: 0.01,
            lambda_close_mold: 0.1,
            lambda_orth: 0.1,
            epsilon: 0.0,
            iterations: 30,
            energy_threshold: 1e-14,
            move_panel: true,
            fair_decay: 0.1,
            fair_floor: 1e-5,
            close_panel_decay: 0.1,
            close_panel_floor: 1e-6,
            step_tolerance: 1e-6,
            panel_release: 1e-4,
            delta_panel_max: None,
            l_err_max: 1e-3,
            delta_mold_max: None,
            stop_at_merit: None,
        }
    }
}

impl RegistrationParams {
    /// The merit of a fit's metrics (model units): `max(L-err / l_err_max,
    /// δ_mold,max / delta_mold_max, δ_panel,max / delta_panel_max)`, each
    /// δ term only when its bound is given; ≤ 1 within all tolerances.
    pub fn merit(&self, m: &FitMetrics) -> f64 {
        self.merit_of(m.l_err, m.delta_mold_max, m.delta_panel_max)
    }

    /// [`RegistrationParams::merit`] of the figures themselves (model units).
    pub fn merit_of(&self, l_err: f64, delta_mold_max: f64, delta_panel_max: f64) -> f64 {
        merit(
            l_err,
            delta_mold_max,
            delta_panel_max,
            &MeritTolerances::normalized(self, 1.0),
        )
    }

    /// The paper's recipe exactly: constant weights.
    pub fn paper() -> Self {
        RegistrationParams {
            fair_decay: 1.0,
            close_panel_decay: 1.0,
            ..Default::default()
        }
    }

    /// Refuse weights the optimization cannot use, naming the key.
    pub fn validate(&self) -> std::result::Result<(), (String, String)> {
        let nonneg = [
            ("lambda_iso", self.lambda_iso),
            ("lambda_fair", self.lambda_fair),
            ("lambda_close_panel", self.lambda_close_panel),
            ("lambda_close_mold", self.lambda_close_mold),
            ("lambda_orth", self.lambda_orth),
            ("epsilon", self.epsilon),
            ("energy_threshold", self.energy_threshold),
            ("fair_floor", self.fair_floor),
            ("close_panel_floor", self.close_panel_floor),
            ("step_tolerance", self.step_tolerance),
            ("panel_release", self.panel_release),
        ];
        for (k, v) in nonneg {
            if !(v.is_finite() && v >= 0.0) {
                return Err((k.into(), format!("must be a finite number ≥ 0, got {v}")));
            }
        }
        for (k, v) in [
            ("fair_decay", self.fair_decay),
            ("close_panel_decay", self.close_panel_decay),
        ] {
            if !(v.is_finite() && v > 0.0 && v <= 1.0) {
                return Err((k.into(), format!("must be in (0, 1], got {v}")));
            }
        }
        if self.lambda_iso.is_nan() || self.lambda_iso <= 0.0 {
            return Err(("lambda_iso".into(), "must be > 0".into()));
        }
        if self.lambda_close_mold.is_nan() || self.lambda_close_mold <= 0.0 {
            return Err(("lambda_close_mold".into(), "must be > 0".into()));
        }
        for (k, t) in [
            ("delta_panel_max", self.delta_panel_max),
            ("delta_mold_max", self.delta_mold_max),
            ("l_err_max", Some(self.l_err_max)),
        ] {
            if let Some(t) = t {
                if !(t.is_finite() && t > 0.0) {
                    return Err((k.into(), format!("must be > 0, got {t}")));
                }
            }
        }
        if self.iterations == 0 {
            return Err(("iterations".into(), "must be at least 1".into()));
        }
        Ok(())
    }
}

/// Closest points on the surface the design-side panel must stay near
/// (model units): foot point and unit normal.
pub trait DesignSurface: Sync {
    fn foot(&self, p: &Vec3) -> (Vec3, Vec3);

    /// The distance of `p` to the surface.
    fn distance(&self, p: &Vec3) -> f64 {
        (self.foot(p).0 - p).norm()
    }

    /// [`DesignSurface::distance`] given a point `near` on the surface (the
    /// foot of a nearby point): surfaces with a spatial index search only
    /// within `|p − near|`.
    fn distance_near(&self, p: &Vec3, near: &Vec3) -> f64 {
        let _ = near;
        self.distance(p)
    }
}

/// A triangle mesh: the exact closest point, with the normal interpolated
/// from vertex normals (the tangent plane of the smooth surface the mesh
/// samples, also where the foot is a mesh vertex).
impl DesignSurface for SurfaceIndex {
    fn foot(&self, p: &Vec3) -> (Vec3, Vec3) {
        let (f, n) = self.closest_smooth_normal(p);
        (f.point, n)
    }

    fn distance_near(&self, p: &Vec3, near: &Vec3) -> f64 {
        self.closest_near(p, near).distance
    }
}

/// A placed analytic surface is a design surface too (e.g. an exact sphere).
impl DesignSurface for PlacedMold {
    fn foot(&self, p: &Vec3) -> (Vec3, Vec3) {
        let f = self.closest(p);
        (f.point, f.normal)
    }
}

/// Where the time of a registration went.
#[derive(Clone, Copy, Debug, Default)]
pub struct RegistrationTiming {
    /// Closest points on the mold and the design surface.
    pub closest: Duration,
    /// The engine: assembly, factorization, solve, symbolic.
    pub engine: Timing,
    /// Everything, including term construction and metrics.
    pub total: Duration,
}

/// One registered panel (model units).
#[derive(Clone, Debug)]
pub struct PanelFit {
    /// `M`: the design-side panel (moved off the design surface a little
    /// when `move_panel`; boundary as given).
    pub design: Grid,
    /// `M'`: the panel bent onto the mold, isometric to `M`.
    pub on_mold: Grid,
    pub mold: PlacedMold,
    pub metrics: FitMetrics,
    /// Energy (10) (normalized units) before the first step and after each.
    pub energy: Vec<f64>,
    /// Unweighted energy of each term after the last step (normalized units).
    pub terms: Vec<(String, f64)>,
    pub timing: RegistrationTiming,
    /// The merit of this fit, `max(L-err / l_err_max, δ_mold,max /
    /// delta_mold_max, δ_panel,max / delta_panel_max)` over the tolerances
    /// the parameters carry ([`RegistrationParams::merit`]); ≤ 1 within all.
    pub merit: f64,
    /// The merit after each outer iteration of Algorithm 1 (its figures in
    /// normalized units, δ_panel as the largest normal offset `|h|`), of
    /// the run this fit came from (after a restart: the restarted run's).
    pub merit_history: Vec<f64>,
    /// The merit of the first settled iterate: the first one whose step
    /// ran with fairness dropped (at its floor; from the first step with
    /// the paper's constant weights) and, when the design side may move,
    /// with it released. The returned fit is the best settled iterate, so
    /// `merit ≤ merit_first_settled` up to δ_panel's first-order estimate
    /// (exact when no δ_panel bound is given). When no iterate settled
    /// (too few iterations), the last iterate's merit.
    pub merit_first_settled: f64,
    /// The design side was free, and the merit grew for three consecutive
    /// settled iterations (each rise failing or less isometric) or the fit
    /// failed (merit > 1): the registration was restarted with the design
    /// side fixed, and this is the better of the two fits.
    pub restarted: bool,
}

/// What a solver is built for: grid size and variable layout.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Layout {
    /// `x = M'`, `M` fixed.
    Fixed,
    /// `x = [M' | h]`, `M = M₀ + h·n` moving along the design normals,
    /// boundary of `M` fixed.
    MovePanel,
    /// `x = [M' | s]`, `M` fixed, the mold's size `s` free (up to scale).
    Scale,
    /// `x = M'`, `M` fixed, its edge lengths held as well as the
    /// checkerboard's (the refinement on a common mold piece).
    Refine,
}

/// Reusable engine solvers, one per grid size and variable layout. Give
/// each thread its own (e.g. rayon `map_init`); results do not depend on
/// the solver's history.
#[derive(Default)]
pub struct Registrar {
    /// Keyed by grid size, layout, and whether fairness is in the list
    /// (each a different sparsity pattern).
    solvers: BTreeMap<(usize, usize, Layout, bool), Solver>,
}

/// Register `panel` to `mold` (Algorithm 1); `design` is the surface the
/// design side must stay near (`None`: the panel's own start shape).
pub fn register(
    panel: &Grid,
    mold: &PlacedMold,
    design: Option<&SurfaceIndex>,
    p: &RegistrationParams,
) -> Result<PanelFit> {
    Registrar::new().register(panel, mold, design, p)
}

/// [`register`] against any [`DesignSurface`] (e.g. an analytic one).
pub fn register_to(
    panel: &Grid,
    mold: &PlacedMold,
    design: Option<&dyn DesignSurface>,
    p: &RegistrationParams,
) -> Result<PanelFit> {
    Registrar::new().register_to(panel, mold, design, p)
}

/// Register `panel` to the unit mold of `kind` isometrically up to scale
/// (§4); returns the fit and the best-fitting Gaussian curvature `K` (model units).
pub fn register_up_to_scale(
    panel: &Grid,
    kind: MoldKind,
    p: &RegistrationParams,
) -> Result<(PanelFit, f64)> {
    Registrar::new().register_up_to_scale(panel, kind, p)
}

fn check_params(p: &RegistrationParams) -> Result<()> {
    p.validate()
        .map_err(|(k, msg)| Error::Usage(format!("registration parameter `{k}`: {msg}")))
}

fn check_panel(panel: &Grid) -> Result<()> {
    if panel.pts.iter().any(|p| !p.iter().all(|c| c.is_finite())) {
        return Err(Error::Numerical("panel has non-finite coordinates".into()));
    }
    if panel.bbox_diagonal().is_nan() || panel.bbox_diagonal() <= 0.0 {
        return Err(Error::Numerical("panel is a single point".into()));
    }
    Ok(())
}

impl Registrar {
    pub fn new() -> Self {
        Registrar::default()
    }

    /// Per solver built so far: `(description with the Mflop of one
    /// factorization, free variables, nonzeros of the lower triangle of
    /// JᵀJ, nonzeros of its Cholesky factor)`.
    pub fn solver_sizes(&self) -> Vec<(String, usize, usize, usize)> {
        self.solvers
            .iter()
            .filter_map(|((r, c, l, faired), s)| {
                let fair = if *faired {
                    "with fairness"
                } else {
                    "fairness dropped"
                };
                let (_, flops) = s.factor_stats()?;
                s.nnz().map(|(a, f)| {
                    let what = format!("{r}x{c} {l:?} {fair}, {:.1} Mflop", flops / 1e6);
                    (what, s.n_free(), a, f)
                })
            })
            .collect()
    }

    /// Restart every solver's damping at `μ0`.
    fn reset_damping(&mut self) {
        self.solvers.values_mut().for_each(Solver::reset_damping);
    }

    fn solver(&mut self, rows: usize, cols: usize, layout: Layout, faired: bool) -> &mut Solver {
        self.solvers
            .entry((rows, cols, layout, faired))
            .or_insert_with(|| {
                let n = rows * cols;
                let mut grid = GridVars::coords(rows, cols, 0);
                let mut s = match layout {
                    Layout::Fixed | Layout::Refine => Solver::new(3 * n, &[]),
                    Layout::Scale => Solver::new(3 * n + 1, &[]),
                    Layout::MovePanel => {
                        // [M' | h]: one normal offset per vertex of M, the
                        // boundary's fixed.
                        // The ring next to the boundary is fixed too, so the
                        // moved surface leaves the seam tangentially (see
                        // the module docs, "Seams").
                        let fixed: Vec<usize> = (0..n)
                            .filter(|&k| {
                                let (i, j) = (k / cols, k % cols);
                                i <= 1 || j <= 1 || i + 2 >= rows || j + 2 >= cols
                            })
                            .map(|k| 3 * n + k)
                            .collect();
                        grid.blocks.push((3 * n, 1));
                        Solver::new(4 * n, &fixed)
                    }
                };
                s.set_grid(Some(grid));
                // Only vertices sharing a face couple (fairness, while on, is
                // majorized below): a nested-dissection order with
                // one-line separators. Measured against AMD (10 iterations,
                // 32×32): panel fixed 29.9 → 27.7 ms, panel free
                // 51 → 47 ms, with about as many factor entries (222k vs
                // 219k on M', 377k vs 378k on [M' | h]) in larger supernodes.
                s.set_grid_nested_dissection(1);
                if layout == Layout::Scale {
                    // The mold's size is a shallow valley: one size step
                    // costs the energy ~1e-7 of what the closeness term's
                    // stiffness suggests, so `μ0 = 1e-6·max diag` (Madsen's
                    // τ for a good start) stalls it. Measured on a sphere
                    // piece started at 0.8·K: τ = 1e-6 leaves K where it
                    // started, 1e-9 moves it 20% of the way in 10
                    // iterations, 1e-12 lands within 0.07% in 3.
                    s.set_options(Options {
                        damping_factor: 1e-12,
                        ..Options::default()
                    });
                }
                // While fairness is on, its couplings of vertices two apart
                // are majorized (see `Coupling`): the mold, not fairness,
                // fixes the shape here.
                if faired {
                    s.set_coupling(Coupling::Faces);
                }
                s
            })
    }

    /// [`register`] with this registrar's solvers.
    pub fn register(
        &mut self,
        panel: &Grid,
        mold: &PlacedMold,
        design: Option<&SurfaceIndex>,
        p: &RegistrationParams,
    ) -> Result<PanelFit> {
        self.register_to(panel, mold, design.map(|d| d as &dyn DesignSurface), p)
    }

    /// [`register_to`] with this registrar's solvers.
    pub fn register_to(
        &mut self,
        panel: &Grid,
        mold: &PlacedMold,
        design: Option<&dyn DesignSurface>,
        p: &RegistrationParams,
    ) -> Result<PanelFit> {
        let t_all = Instant::now();
        check_params(p)?;
        check_panel(panel)?;
        let nz = panel.normalization();
        let m0 = panel.normalized(&nz);
        let mold_n = mold.normalized(&nz);
        let start;
        let design: &dyn DesignSurface = match design {
            Some(d) => d,
            None => {
                start = SurfaceIndex::from_grid(panel);
                &start
            }
        };
        let foot = |q: &Vec3| {
            let (f, n) = design.foot(&nz.inverse(q));
            (nz.forward(&f), n)
        };
        let layout = if p.move_panel {
            Layout::MovePanel
        } else {
            Layout::Fixed
        };
        let tol = MeritTolerances::normalized(p, nz.scale);
        let out = algorithm1(self, &m0, None, &mold_n, layout, &foot, &tol, p)?;
        let broken_off = out.restart;
        let first = self.finish(panel, mold, design, &nz, out, p, t_all);
        // The merit grew with the design side free, or the fit fails: the
        // same registration with it fixed, and the better of the two.
        if !(layout == Layout::MovePanel && (broken_off || first.merit > 1.0)) {
            return Ok(first);
        }
        let out = algorithm1(self, &m0, None, &mold_n, Layout::Fixed, &foot, &tol, p)?;
        let second = self.finish(panel, mold, design, &nz, out, p, t_all);
        let converged_second = second.metrics.converged;
        let r = |f: &PanelFit| rank(f.merit, f.metrics.l_err, p.l_err_max);
        let second_better = r(&second) < r(&first);
        let mut best = if second_better { second } else { first };
        best.restarted = true;
        best.metrics.iterations = best.merit_history.len();
        // A first run broken off by the restart rule has no convergence of
        // its own: the procedure ends when the restarted run does.
        if broken_off {
            best.metrics.converged = converged_second;
        }
        Ok(best)
    }

    /// The fit in model units from Algorithm 1's normalized result.
    #[allow(clippy::too_many_arguments)]
    fn finish(
        &self,
        panel: &Grid,
        mold: &PlacedMold,
        design: &dyn DesignSurface,
        nz: &crate::mesh::Normalization,
        out: Alg1,
        p: &RegistrationParams,
        t_all: Instant,
    ) -> PanelFit {
        // Unmoved, the design side is the input exactly (no round trip).
        let m = match &out.m {
            Some(m) => m.map(|q| nz.inverse(q)),
            None => panel.clone(),
        };
        let mp = out.mp.map(|q| nz.inverse(q));
        // A moved design vertex is near its start's foot (found once by
        // Algorithm 1), which bounds the search for its own.
        let feet: Vec<Vec3> = out.design_feet.iter().map(|f| nz.inverse(f)).collect();
        let dist = |k: usize, q: &Vec3| match feet.get(k) {
            Some(f) => design.distance_near(q, f),
            None => design.distance(q),
        };
        let metrics = fit_metrics(&m, &mp, mold, &dist, out.iterations, out.converged);
        let mut fit = out.into_fit(m, mp, mold.clone(), metrics, t_all);
        fit.merit = p.merit(&fit.metrics);
        fit
    }

    /// Algorithm 1 with the design side `panel` fixed and `M'` starting
    /// from `start`, an on-mold grid of the same size (e.g. a registered
    /// panel carried by an isometry of its mold onto another part of it,
    /// `docs/design.md`, "Registration"), instead of `v' ← v`. The same
    /// engine and terms as [`Registrar::register_to`] in its fixed-design
    /// layout; the start is already smooth, so fairness starts at its
    /// floor (and so is dropped). The returned metrics' δ_panel is 0 (no
    /// design surface is consulted): the caller keeps the one of the
    /// registration `start` came from, whose design side this is.
    pub fn refine_from(
        &mut self,
        panel: &Grid,
        start: &Grid,
        mold: &PlacedMold,
        p: &RegistrationParams,
    ) -> Result<PanelFit> {
        let t_all = Instant::now();
        check_params(p)?;
        check_panel(panel)?;
        check_panel(start)?;
        if (start.rows, start.cols) != (panel.rows, panel.cols) {
            return Err(Error::Usage(format!(
                "the start of M' is a {}x{} grid, the panel {}x{}",
                start.rows, start.cols, panel.rows, panel.cols
            )));
        }
        let p = RegistrationParams {
            move_panel: false,
            lambda_fair: p.fair_floor,
            ..p.clone()
        };
        let nz = panel.normalization();
        let m0 = panel.normalized(&nz);
        let s0 = start.normalized(&nz);
        let mold_n = mold.normalized(&nz);
        let none = |q: &Vec3| (*q, Vec3::z());
        let out = algorithm1(
            self,
            &m0,
            Some(&s0),
            &mold_n,
            Layout::Refine,
            &none,
            &MeritTolerances::normalized(&p, nz.scale),
            &p,
        )?;
        let mp = out.mp.map(|q| nz.inverse(q));
        let zero = |_: usize, _: &Vec3| 0.0;
        let metrics = fit_metrics(panel, &mp, mold, &zero, out.iterations, out.converged);
        let mut fit = out.into_fit(panel.clone(), mp, mold.clone(), metrics, t_all);
        fit.merit = p.merit(&fit.metrics);
        Ok(fit)
    }

    /// [`register_up_to_scale`] with this registrar's solvers.
    ///
    /// The paper registers `M'` to the unit mold isometrically up to the
    /// factor `κ` (`E_iso^κ`, `κ²` a variable), so `K = ±κ²`. We solve the
    /// same problem with the scale on the other side: `M'` stays isometric
    /// to `M` (unit-sized, as the weights are meant) and the mold's size
    /// `s` is the variable — the mold of the panel's estimated curvature
    /// `K0` (normalized units) placed by global registration, then scaled
    /// by `s` about its origin through the closeness term (8), so that
    /// `K = K0/s²`. Both describe one family of solutions (scale `M'` by
    /// `1/s` and the mold to unit size); here the path from a poor start is
    /// a rigid motion of `M'` plus a bending, with no growth of `M'` across
    /// the mold. The size direction is a shallow valley, so this layout's
    /// solver starts with a small damping (see [`Registrar`]'s solvers).
    /// Measured from 20–25% off: the paper's form with Madsen's `τ = 1e-6`
    /// moved `K` by 1–3% in 10 iterations; this one lands within 0.07% in
    /// 3–4 (tests/registration.rs).
    pub fn register_up_to_scale(
        &mut self,
        panel: &Grid,
        kind: MoldKind,
        p: &RegistrationParams,
    ) -> Result<(PanelFit, f64)> {
        check_panel(panel)?;
        let nz = panel.normalization();
        let m0 = panel.normalized(&nz);
        let pc = panel_curvature(&m0, &jets_on_grid(&m0, &JetOptions::default()));
        // A start curvature of a sane size (normalized units: curvature
        // radius between ~0.1 and 100 panel diagonals).
        let k0 = if pc.k_mean.is_finite() {
            pc.k_mean.abs().clamp(1e-4, 1e2)
        } else {
            1.0
        };
        self.register_up_to_scale_from(panel, kind, k0 / (nz.scale * nz.scale), p)
    }

    /// [`Registrar::register_up_to_scale`] from a given start curvature
    /// `|K0|` (model units) instead of the panel's jet estimate.
    pub fn register_up_to_scale_from(
        &mut self,
        panel: &Grid,
        kind: MoldKind,
        k_start: f64,
        p: &RegistrationParams,
    ) -> Result<(PanelFit, f64)> {
        let t_all = Instant::now();
        check_params(p)?;
        check_panel(panel)?;
        if kind == MoldKind::Plane {
            return Err(Error::Usage(
                "registration up to scale needs a sphere or pseudosphere (the plane has no scale)"
                    .into(),
            ));
        }
        if !(k_start.is_finite() && k_start != 0.0) {
            return Err(Error::Usage(format!(
                "start curvature must be finite and non-zero, got {k_start}"
            )));
        }
        let nz = panel.normalization();
        let m0 = panel.normalized(&nz);
        let pc = panel_curvature(&m0, &jets_on_grid(&m0, &JetOptions::default()));
        let k0 = k_start.abs() * nz.scale * nz.scale;
        let mold_n = place(&m0, &pc, &Mold::with_curvature(kind, k0));
        let none = |q: &Vec3| (*q, Vec3::z());
        let tol = MeritTolerances::normalized(p, nz.scale);
        let out = algorithm1(self, &m0, None, &mold_n, Layout::Scale, &none, &tol, p)?;
        let s = out.mold_scale;
        if !(s.is_finite() && s > 0.0) {
            return Err(Error::Numerical(format!(
                "registration up to scale found no positive mold size (factor {s})"
            )));
        }
        // K = κ² of the paper for M' isometric to M on the mold of size s.
        let k_norm = mold_n.mold.gaussian_curvature() / (s * s);
        let k_model = k_norm / (nz.scale * nz.scale);
        let mold_fit = mold_n.resized(s).denormalized(&nz);
        let mp = out.mp.map(|q| nz.inverse(q));
        let zero = |_: usize, _: &Vec3| 0.0;
        let metrics = fit_metrics(panel, &mp, &mold_fit, &zero, out.iterations, out.converged);
        let mut fit = out.into_fit(panel.clone(), mp, mold_fit, metrics, t_all);
        fit.merit = p.merit(&fit.metrics);
        Ok((fit, k_model))
    }
}

/// A term evaluated on the displacement `x − origin` (same Jacobian): e.g.
/// fairness (3) of the design-side panel's change `M − M₀` rather than of
/// `M` itself, which vanishes at the start and so does not pull `M` off a
/// curved design surface.
struct Displacement<'a> {
    term: &'a dyn Term,
    origin: Vec<f64>,
    name: String,
}

impl Term for Displacement<'_> {
    fn name(&self) -> &str {
        &self.name
    }

    fn eval(&self, x: &[f64], out: &mut crate::lsq::Rows) {
        let shifted: Vec<f64> = x.iter().zip(&self.origin).map(|(a, b)| a - b).collect();
        self.term.eval(&shifted, out);
    }
}

/// Result of Algorithm 1 in normalized coordinates.
struct Alg1 {
    /// The moved design side, `None` when it never moved.
    m: Option<Grid>,
    mp: Grid,
    /// The mold's size factor `s` of the up-to-scale layout (1 otherwise):
    /// `M'` lies on the mold scaled by `s` about its origin.
    mold_scale: f64,
    /// Foot points of `M₀` on the design surface (when the design side
    /// may move; empty otherwise).
    design_feet: Vec<Vec3>,
    energy: Vec<f64>,
    terms: Vec<(String, f64)>,
    iterations: usize,
    converged: bool,
    timing: RegistrationTiming,
    /// The merit after each iteration (figures in normalized units, δ_panel
    /// as the largest offset `|h|`).
    merit_history: Vec<f64>,
    merit_first_settled: f64,
    /// The merit grew for three consecutive settled iterations with the
    /// design side free: the caller restarts with it fixed.
    restart: bool,
}

impl Alg1 {
    /// The fit of `design` and `on_mold` on `mold`, with this run's energy
    /// history and timing (total since `t_all`).
    fn into_fit(
        self,
        design: Grid,
        on_mold: Grid,
        mold: PlacedMold,
        metrics: FitMetrics,
        t_all: Instant,
    ) -> PanelFit {
        let mut timing = self.timing;
        timing.total = t_all.elapsed();
        PanelFit {
            design,
            on_mold,
            mold,
            metrics,
            energy: self.energy,
            terms: self.terms,
            timing,
            merit: f64::NAN,
            merit_history: self.merit_history,
            merit_first_settled: self.merit_first_settled,
            restarted: false,
        }
    }
}

/// `(vertex, foot, normal)` for a [`PlaneTerm`], all feet at the origin.
fn blank_feet(vertices: impl Iterator<Item = usize>) -> Vec<(usize, Vec3, Vec3)> {
    vertices.map(|k| (k, Vec3::zeros(), Vec3::z())).collect()
}

#[inline]
fn vertex(x: &[f64], offset: usize, k: usize) -> Vec3 {
    let b = offset + 3 * k;
    Vec3::new(x[b], x[b + 1], x[b + 2])
}

/// Once the weights have settled, an iteration that changes the energy (10)
/// by less than this fraction ends the run as converged: what still moves
/// then is a slow drift along a nearly flat valley (the design side easing
/// towards a slightly better fit), not a better answer.
const ENERGY_PLATEAU: f64 = 1e-4;

/// Once settled, two iterations in a row that improve the ranked figure
/// (L-err within the tolerances, the merit otherwise) by less than this
/// fraction end the run as converged: the design side may still drift
/// along a flat valley, but the fit no longer gets better.
const MERIT_PLATEAU: f64 = 2e-2;

/// `a ≤ b` up to the rounding of repeated decay factors.
fn at_or_below(a: f64, b: f64) -> bool {
    a <= b * (1.0 + 1e-9)
}

/// The design side is released once the last update of the fixed-design
/// phase is below this (units of the panel diagonal).
const RELEASE_STEP: f64 = 1e-5;

/// The design side is released at this iteration at the latest (or at half
/// the iterations, if fewer): a fixed count, so that a run with more
/// iterations repeats the first ones of a shorter run exactly.
const RELEASE_BY: usize = 5;

/// The offsets `h` are clamped to this fraction of the δ_panel bound (a
/// margin for the foot points' curvature).
pub const PANEL_CAP: f64 = 0.995;

/// Isometry first: while L-err exceeds `ISO_FIRST · l_err_max` and δ_mold
/// is below `ISO_FIRST_MOLD` of its bound, the edge-length weight rises
/// fourfold per iteration, up to `EDGE_WEIGHT_MAX · λ_iso`, and, while
/// δ_panel is below half its bound, `λ_close^panel` falls 100-fold, down to
/// `PANEL_WEIGHT_MIN`.
const ISO_FIRST: f64 = 0.03;
const ISO_FIRST_MOLD: f64 = 0.1;
const EDGE_WEIGHT_MAX: f64 = 1e3;
/// See `MERIT_PLATEAU`.
const ISO_DONE: f64 = 0.01;
const PANEL_WEIGHT_MIN: f64 = 1e-12;

/// Algorithm 1 on a normalized panel `m0`, `M'` starting from `start`
/// (normalized, same grid size) or from `m0` itself ("v' ← v").
///
/// `layout` is `Fixed`, `Scale`, or `MovePanel`; with `MovePanel` the design
/// side is held fixed (the `Fixed` layout) until that registration has
/// settled — `M'` within `p.panel_release` of the mold, fairness at its
/// floor, the last update small — or half the iterations are spent; then
/// it is released. Released earlier, `M` would take up part of the large
/// first steps that bend `M'` onto the mold, and the fairness bias of `M'`,
/// through the isometry term, and keep them: `M` moves only to absorb a
/// genuine misfit between panel and mold.
/// `tol`: the merit's tolerances (normalized units); its `panel` bound on
/// `M`'s distance to the design surface is enforced by raising
/// `λ_close^panel` while exceeded and by clamping the offsets `h` to it.
#[allow(clippy::too_many_arguments)]
fn algorithm1(
    registrar: &mut Registrar,
    m0: &Grid,
    start: Option<&Grid>,
    mold: &PlacedMold,
    layout: Layout,
    panel_foot: &dyn Fn(&Vec3) -> (Vec3, Vec3),
    tol: &MeritTolerances,
    p: &RegistrationParams,
) -> Result<Alg1> {
    let panel_tolerance = tol.panel;
    let (rows, cols) = (m0.rows, m0.cols);
    let n = m0.vertex_count();
    // Within one registration the damping carries over from step to step
    // (like one LM run); across panels it must not, or a result would
    // depend on the panel the solver saw before.
    registrar.reset_damping();
    // x = [M'], [M' | h] or [M' | s]: M' at 0, the second block at 3n.
    // The M-terms see the full vector [M' | M] through `AlongNormals`.
    let off_m = 3 * n;
    let mut x = start.unwrap_or(m0).to_flat();
    if layout == Layout::Scale {
        x.push(1.0);
    }
    let mut phase = if layout == Layout::MovePanel {
        Layout::Fixed
    } else {
        layout
    };
    let interior: Vec<usize> = (0..n).filter(|&k| !m0.is_boundary(k)).collect();

    let iso_fixed = IsoTerm::to_reference(m0, 0);
    let edges = EdgeLengthTerm::spatial(m0, 0);
    let iso_between = IsoTerm::between(rows, cols, off_m, 0);
    let edges_between = EdgeLengthTerm::between(rows, cols, off_m, 0);
    let fair_mp = FairTerm::new(rows, cols, 0);
    let fair_m_plain = FairTerm::new(rows, cols, off_m);
    let mut m0_full = vec![0.0; 3 * n];
    m0_full.extend(m0.to_flat());
    let fair_m_disp = Displacement {
        term: &fair_m_plain,
        origin: m0_full,
        name: "fair_panel".into(),
    };
    let mut close_mold = PlaneTerm::new(blank_feet(0..n), 0, p.epsilon).named("close_mold");
    if layout == Layout::Scale {
        close_mold = close_mold.with_scale(off_m, mold.placement.translation.vector, 1.0);
    }
    let mut close_panel =
        PlaneTerm::new(blank_feet(interior.iter().copied()), off_m, 0.0).named("close_panel");
    // The design normals along which M moves (only when it may move).
    // Foot points of M₀ on the design surface, found once: they give the
    // normals and stay M's foot points (see the module docs).
    let tc = Instant::now();
    let design_feet: Vec<(Vec3, Vec3)> = if layout == Layout::MovePanel {
        m0.pts.iter().map(panel_foot).collect()
    } else {
        Vec::new()
    };
    let normals: Vec<Vec3> = design_feet.iter().map(|f| f.1).collect();
    let t_design_feet = tc.elapsed();
    // M's terms see [M' | M₀ + h·n], one offset per vertex at 3n.
    let identity: Vec<usize> = (0..n).collect();
    let along = |inner| AlongNormals {
        inner,
        mp_offset: 0,
        h_offset: off_m,
        index: &identity,
        base: &m0.pts,
        normals: &normals,
    };
    let iso_between_n = along(&iso_between);
    let edges_between_n = along(&edges_between);
    let fair_m = along(&fair_m_disp);

    let mut timing = RegistrationTiming {
        closest: t_design_feet,
        ..Default::default()
    };
    let mut energy = Vec::new();
    let mut terms_last = Vec::new();
    let (mut lf, mut lp) = (p.lambda_fair, p.lambda_close_panel);
    // Weight of the edge-length isometry; raised while the fit is less
    // isometric than the mold closeness it buys (see `ISO_FIRST`).
    let mut l_edge = p.lambda_iso;
    let mut merit_history = Vec::new();
    let mut merit_first_settled = None;
    // The best settled iterate by `rank`: (rank, x, phase).
    let mut best: Option<(f64, Vec<f64>, Layout)> = None;
    let mut rises = 0usize;
    let (mut last_key, mut last_l_err) = (f64::INFINITY, f64::INFINITY);
    let (mut last_figure, mut slow) = (f64::INFINITY, 0usize);
    // The adaptive weights may still change (see `ISO_FIRST`).
    let mut adapting = true;
    let mut restart = false;
    let mut iterations = 0;
    let mut converged = false;
    let mut before = x.clone();
    let mut panel_feet_found = false;
    let mut last_moved = f64::INFINITY;
    let mut last_energy = f64::INFINITY;
    // The energy changed by less than `ENERGY_PLATEAU` in the last round.
    let mut stalled = false;
    while iterations < p.iterations {
        // Closest points v* on the mold for M'.
        let tc = Instant::now();
        let mut mold_worst = 0.0f64;
        // Up to scale, the mold at its current size `s`.
        let s_mold = if layout == Layout::Scale {
            x[off_m]
        } else {
            1.0
        };
        let cur_mold = mold.resized(s_mold);
        close_mold.set_feet_at(
            (0..n)
                .map(|k| {
                    let f = cur_mold.closest(&vertex(&x, 0, k));
                    mold_worst = mold_worst.max(f.signed_distance.abs());
                    (k, f.point, f.normal)
                })
                .collect(),
            s_mold,
        );
        let fair_at_floor = at_or_below(lf, p.fair_floor);
        // Release M once the fixed-design registration has settled (fairness
        // gone, the last update small, M' on the mold): it then moves only
        // to absorb what the mold cannot fit.
        let settled_fixed = fair_at_floor && last_moved <= RELEASE_STEP;
        if phase == Layout::Fixed
            && layout == Layout::MovePanel
            && ((mold_worst <= p.panel_release && settled_fixed)
                || iterations >= RELEASE_BY.min(p.iterations / 2))
        {
            phase = Layout::MovePanel;
            x.extend(std::iter::repeat_n(0.0, n));
            before = x.clone();
        }
        let moving = phase == Layout::MovePanel;
        // Closest points on the design surface for M. M moves along the
        // design normals, which keeps the foot points where they were at the
        // start (to first order in the surface's curvature): found once.
        let mut panel_within = true;
        if moving {
            if !panel_feet_found {
                close_panel.set_feet(
                    interior
                        .iter()
                        .map(|&k| (k, design_feet[k].0, design_feet[k].1))
                        .collect(),
                );
                panel_feet_found = true;
            }
            let m = moved(&m0.pts, &normals, &x[off_m..]);
            let worst = close_panel
                .feet()
                .iter()
                .map(|(k, f, nrm)| (m[*k] - f).dot(nrm).abs())
                .fold(0.0f64, f64::max);
            if let Some(tol) = panel_tolerance {
                panel_within = worst <= tol;
                if worst > 0.9 * tol {
                    lp = (lp * 10.0).min(p.lambda_close_panel.max(lp));
                }
            }
        }
        timing.closest += tc.elapsed();

        // E_orth(w') at the current M', w' = x − v' (6).
        let orth = OrthTerm::new(&m0.with_flat(&x[..3 * n]), 0, Some(x[..3 * n].to_vec()));
        // Up to scale, plain fairness of M' would flatten it and so bias the
        // mold's size: smooth the update w' instead.
        let fair_update = Displacement {
            term: &fair_mp,
            origin: x.clone(),
            name: "fair_update".into(),
        };
        let (iso, fair_mp_term): (&dyn Term, &dyn Term) = match phase {
            Layout::Fixed | Layout::Refine => (&iso_fixed, &fair_mp),
            Layout::MovePanel => (&iso_between_n, &fair_mp),
            Layout::Scale => (&iso_fixed, &fair_update),
        };
        // Fairness at its floor has done its work: dropped, it no longer
        // widens the normal equations' stencil (second differences couple
        // vertices two apart), which makes factorizations much cheaper.
        let faired = !fair_at_floor;
        let mut list = vec![
            Weighted::new(p.lambda_iso, iso),
            Weighted::new(p.lambda_close_mold, &close_mold),
            Weighted::new(p.lambda_orth, &orth),
        ];
        if faired {
            list.push(Weighted::new(lf, fair_mp_term));
        }
        match phase {
            Layout::Refine | Layout::Fixed => list.push(Weighted::new(l_edge, &edges)),
            Layout::MovePanel => list.push(Weighted::new(l_edge, &edges_between_n)),
            Layout::Scale => {}
        }
        // (Not through `along`: its one borrow lifetime would outlive the
        // feet refresh above.)
        let close_panel_n = AlongNormals {
            inner: &close_panel,
            ..along(&iso_between)
        };
        if moving {
            list.push(Weighted::new(lp, &close_panel_n));
            if faired {
                list.push(Weighted::new(lf, &fair_m));
            }
        }
        before.copy_from_slice(&x);
        let solver = registrar.solver(rows, cols, phase, faired);
        if layout != Layout::Scale {
            // At the stationary point the Gauss–Newton model overshoots by
            // about the residual (see `Options::residual_damping`). The
            // design side is released only once M' has settled (or half the
            // iterations are spent), so its phase starts near that point:
            // with the damping at the residual floor, not falling 3× per
            // step, its later steps reuse the first one's factorization
            // (`Options::reuse_factor`). Measured on the benchmark panel:
            // 1 factorization in that phase instead of 3,
            // the same final energy to 7 digits. Not earlier (say once
            // fairness is dropped): on a panel that fits its mold exactly
            // the floor slows the descent to a linear rate (measured: a
            // flat vault panel then misses the energy threshold in 10
            // iterations, 1.6e-11 against 1e-14), and the benchmark panel
            // saved only one factorization.
            solver.set_residual_damping(if stalled || moving { 1.0 } else { 0.0 });
        }
        let rep = solver.step(&list, &mut x)?;
        // The δ_panel cap: M = M₀ + h·n stays within the bound (|h| bounds
        // the distance to the design surface to first order).
        if let (true, Some(t)) = (moving, panel_tolerance) {
            for h in &mut x[off_m..off_m + n] {
                *h = h.clamp(-PANEL_CAP * t, PANEL_CAP * t);
            }
        }
        timing.engine.add(&rep.timing);
        if energy.is_empty() {
            energy.push(rep.energy[0]);
        }
        let e = *rep.energy.last().expect("the engine records the energy");
        energy.push(e);
        terms_last = rep.terms.last().cloned().unwrap_or_default();
        iterations += 1;

        // Largest vertex update of this iteration (M' and M).
        let moved_mp = (0..n)
            .map(|k| (vertex(&x, 0, k) - vertex(&before, 0, k)).norm())
            .fold(0.0f64, f64::max);
        let moved_m = x[3 * n..]
            .iter()
            .zip(&before[3 * n..])
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f64, f64::max);
        let moved = if layout == Layout::Scale {
            moved_mp
        } else {
            moved_mp.max(moved_m)
        };
        last_moved = moved;

        // The merit of this iterate; settled once the step ran with
        // fairness dropped (or constant, the paper's weights) and, when the
        // design side may move, with it released.
        let fig = figures(
            m0,
            &normals,
            &x,
            moving,
            &mold.resized(if layout == Layout::Scale {
                x[off_m]
            } else {
                1.0
            }),
            tol,
        );
        merit_history.push(fig.merit);
        let ready = (p.fair_decay >= 1.0 || !faired) && (layout != Layout::MovePanel || moving);
        let mut raised = false;
        if ready && adapting {
            // Isometry first: while the fit is much less isometric than
            // the δ budgets it leaves unspent, trade them for isometry —
            // more weight on the edge lengths, less on the design side's
            // closeness (its bound is kept by the clamp above).
            let mold_room = tol
                .mold
                .is_some_and(|tm| fig.delta_mold < ISO_FIRST_MOLD * tm);
            // (Up to scale has no edge term: the mold's size is the variable.)
            if fig.l_err > ISO_FIRST * tol.l_err_max && mold_room && layout != Layout::Scale {
                if l_edge < EDGE_WEIGHT_MAX * p.lambda_iso {
                    l_edge = (l_edge * 4.0).min(EDGE_WEIGHT_MAX * p.lambda_iso);
                    raised = true;
                }
                if let (true, Some(t)) = (moving, panel_tolerance) {
                    if fig.delta_panel < 0.5 * t && lp > PANEL_WEIGHT_MIN {
                        lp = (lp * 0.01).max(PANEL_WEIGHT_MIN);
                        raised = true;
                    }
                }
            }
            adapting = raised;
        }
        let key = rank(fig.merit, fig.l_err, tol.l_err_max);
        last_key = key;
        if ready && !adapting {
            merit_first_settled.get_or_insert(fig.merit);
            // A rise: the merit grew, and the iterate fails or became less
            // isometric (a passing fit spending δ budget on isometry is
            // not one).
            let grew = merit_history.len() >= 2
                && fig.merit > merit_history[merit_history.len() - 2] * (1.0 + 1e-9)
                && (fig.merit > 1.0 || fig.l_err > last_l_err * (1.0 + 1e-9));
            if best.as_ref().is_none_or(|b| key < b.0) {
                best = Some((key, x.clone(), phase));
            }
            rises = if grew { rises + 1 } else { 0 };
            if rises >= 3 && moving {
                restart = true;
                break;
            }
            if p.stop_at_merit.is_some_and(|t| fig.merit <= t) {
                converged = true;
                break;
            }
        }
        last_l_err = fig.l_err;
        // Merit stagnation: settled, and the figure the ranking prefers
        // (L-err within the tolerances, the merit otherwise) improved by
        // less than `MERIT_PLATEAU` in each of the last two iterations.
        // Within the tolerances, L-err below `ISO_DONE · l_err_max` is
        // isometric enough: a design side still drifting to gain more does
        // not keep the run going.
        let figure = if fig.merit <= 1.0 {
            (fig.l_err / tol.l_err_max).max(ISO_DONE)
        } else {
            fig.merit
        };
        slow = if ready && !adapting && figure > last_figure * (1.0 - MERIT_PLATEAU) {
            slow + 1
        } else {
            0
        };
        last_figure = figure;
        // (Not while the merit is rising towards a restart.)
        let merit_plateau = p.step_tolerance > 0.0 && slow >= 2 && rises == 0;
        let fair_settled = p.fair_decay >= 1.0 || fair_at_floor;
        let panel_settled = layout != Layout::MovePanel
            || (moving
                && (p.close_panel_decay >= 1.0
                    || at_or_below(lp, p.close_panel_floor)
                    || (panel_tolerance.is_some() && panel_within)));
        stalled = (last_energy - e).abs() <= ENERGY_PLATEAU * e;
        let plateau = p.step_tolerance > 0.0 && stalled;
        last_energy = e;
        if e <= p.energy_threshold
            || (!raised && fair_settled && panel_settled && (moved <= p.step_tolerance || plateau))
            || (!raised && merit_plateau)
        {
            converged = true;
            break;
        }
        // Update weights (Alg. 1).
        lf = (lf * p.fair_decay).max(p.fair_floor.min(lf));
        if panel_within {
            lp = (lp * p.close_panel_decay).max(p.close_panel_floor.min(lp));
        }
    }
    // Return the best settled iterate (Algorithm 1 keeps the best it saw).
    let last_merit = merit_history.last().copied().unwrap_or(f64::INFINITY);
    if let Some((k, bx, bphase)) = best {
        if k < last_key || restart {
            x = bx;
            phase = bphase;
        }
        // At the cap, a fit within all tolerances that has met the
        // isometry-first target has converged: what the last iterations
        // still did was trade unspent δ budget for isometry beyond it.
        if !converged && !restart && k <= ISO_FIRST - 1.0 {
            converged = true;
        }
    }
    let merit_first_settled = merit_first_settled.unwrap_or(last_merit);
    if !x.iter().all(|v| v.is_finite()) {
        return Err(Error::Numerical(
            "registration diverged (non-finite vertices)".into(),
        ));
    }
    Ok(Alg1 {
        mp: m0.with_flat(&x[..3 * n]),
        m: (phase == Layout::MovePanel)
            .then(|| Grid::new(rows, cols, moved(&m0.pts, &normals, &x[off_m..]))),
        mold_scale: if layout == Layout::Scale {
            x[off_m]
        } else {
            1.0
        },
        design_feet: design_feet.iter().map(|f| f.0).collect(),
        energy,
        terms: terms_last,
        iterations,
        converged,
        timing,
        merit_history,
        merit_first_settled,
        restart,
    })
}

/// Tolerances of the merit in normalized units (`None`: left out).
#[derive(Clone, Copy, Debug)]
struct MeritTolerances {
    l_err_max: f64,
    mold: Option<f64>,
    panel: Option<f64>,
}

impl MeritTolerances {
    /// `p`'s tolerances divided by the normalization's scale.
    fn normalized(p: &RegistrationParams, scale: f64) -> Self {
        MeritTolerances {
            l_err_max: p.l_err_max,
            mold: p.delta_mold_max.map(|t| t / scale),
            panel: p.delta_panel_max.map(|t| t / scale),
        }
    }
}

/// The order in which Algorithm 1 prefers its iterates: an iterate within
/// all tolerances (merit ≤ 1) before any that is not; among those within,
/// the more isometric (isometry first: the δ budgets are there to be
/// spent); among the others, the lower merit.
fn rank(merit: f64, l_err: f64, l_err_max: f64) -> f64 {
    if merit <= 1.0 {
        l_err / l_err_max - 1.0
    } else {
        merit
    }
}

/// The figures of one iterate (normalized units) and its merit.
struct Figures {
    l_err: f64,
    delta_mold: f64,
    delta_panel: f64,
    merit: f64,
}

/// `max(L-err / l_err_max, δ_mold,max / tol_mold, δ_panel,max / tol_panel)`
/// over the tolerances given.
fn merit(l_err: f64, delta_mold: f64, delta_panel: f64, tol: &MeritTolerances) -> f64 {
    let mut m = l_err / tol.l_err_max;
    if let Some(t) = tol.mold {
        m = m.max(delta_mold / t);
    }
    if let Some(t) = tol.panel {
        m = m.max(delta_panel / t);
    }
    if m.is_nan() {
        f64::INFINITY
    } else {
        m
    }
}

/// The figures of the iterate `x` (δ_panel as the largest offset `|h|`,
/// the distance to the design surface to first order).
fn figures(
    m0: &Grid,
    normals: &[Vec3],
    x: &[f64],
    moving: bool,
    mold: &PlacedMold,
    tol: &MeritTolerances,
) -> Figures {
    let n = m0.vertex_count();
    let mp = m0.with_flat(&x[..3 * n]);
    let (l_err, delta_panel) = if moving {
        let m = Grid::new(m0.rows, m0.cols, moved(&m0.pts, normals, &x[3 * n..]));
        let h = x[3 * n..4 * n].iter().fold(0.0f64, |a, v| a.max(v.abs()));
        (crate::isometry::metrics::l_err(&m, &mp), h)
    } else {
        (crate::isometry::metrics::l_err(m0, &mp), 0.0)
    };
    let delta_mold = mp
        .pts
        .iter()
        .map(|q| mold.closest(q).signed_distance.abs())
        .fold(0.0f64, f64::max);
    Figures {
        l_err,
        delta_mold,
        delta_panel,
        merit: merit(l_err, delta_mold, delta_panel, tol),
    }
}
