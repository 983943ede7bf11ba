//! Isometric bending guided by trajectories (paper §5.2.2, Fig. 6).
//!
//! In: a quad grid `M`, handle vertices with prescribed polyline
//! trajectories, and [`BendOptions`]. Out: one [`Frame`] per step — the bent
//! grid, its isometry errors to `M` (L-err and the largest relative
//! face-diagonal error) and how far the handles are from their trajectory
//! points.
//!
//! Each step `k = 1..steps` moves every handle's target to arc-length
//! fraction `k/steps` of its trajectory and then
//! 1. computes an i-velocity field `w` whose handle vectors point along the
//!    trajectories (to the new targets): the engine minimizes
//!    `λ_orth E_orth(w) + λ_fair E_fair(w) + λ_handle Σ_h |w_h − (p_h − v_h)|²`
//!    over `w` ([`OrthTerm`] at the current mesh, so `E_orth` is (6);
//!    [`FairTerm`] on the field, which keeps out the checkerboard i-fields
//!    `(−1)^{i+j} t` that (4) cannot see), and sets `v ← v + w`;
//! 2. restores isometry to the ORIGINAL mesh `M` with the engine (§2):
//!    [`IsoTerm`] to `M`, fairness (3) of the correction `x − (v+w)` with a
//!    decaying weight, tangential fairness (§2.2.2) between `M` and the
//!    current mesh with a small constant weight, and [`PointTerm`]
//!    closeness of the handles to their trajectory points.
//!
//! Why the two regularizers: E_iso only sees face diagonals, and the
//! discrete isometries near `v+w` include zig-zags (the two diagonal
//! sublattices sliding against each other) that keep the diagonals and
//! change the edges. Unregularized restoration falls into them (measured:
//! L-err 1e-3–1e-2 at diagonal errors of 1e-7); the correction's fairness
//! keeps each correction smooth, tangential fairness to `M` stops zig-zags
//! accumulating over the frames.
//!
//! Measured limits: handle *sets* that drive a smooth bending (an edge held,
//! an edge moved) keep L-err ~1e-7; single point handles concentrate the
//! bending around the handle vertex, where the edge error is largest —
//! L-err ≈ 7e-5 with 16 steps on a 17×17 grid, growing with step size.
//!
//! The i-field step is the linear predictor, the restoration the corrector;
//! their composition follows the curve of isometric configurations of `M`.
//! Work is done on `M`'s normalization (unit bounding-box diagonal) so the
//! weights mean the same for every model size. The `isopanel bend` job
//! file and its outputs are the CLI's (`cli/bend/spec.rs`): this module
//! takes and returns plain data.

use crate::isometry::metrics::{diag_err, l_err};
use crate::isometry::terms::close::PointTerm;
use crate::isometry::terms::fair::FairTerm;
use crate::isometry::terms::iso::IsoTerm;
use crate::isometry::terms::orth::OrthTerm;
use crate::isometry::terms::tangential_fair::TangentialFairTerm;
use crate::lsq::{Options, Rows, Solver, Term, Weighted};
use crate::mesh::Grid;
use crate::{Error, Result, Vec3};

/// A handle vertex and the polyline it runs along. The path starts at the
/// handle's position in `M`; a first point at that position is not repeated.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    pub handle: usize,
    pub points: Vec<Vec3>,
}

/// An arc-length parametrized polyline.
#[derive(Clone, Debug)]
struct Polyline {
    pts: Vec<Vec3>,
    /// Cumulative lengths, `cum[0] = 0`.
    cum: Vec<f64>,
}

impl Polyline {
    fn new(start: Vec3, points: &[Vec3], tol: f64) -> Polyline {
        let mut pts = vec![start];
        for p in points {
            if (p - pts[pts.len() - 1]).norm() > tol {
                pts.push(*p);
            }
        }
        let mut cum = vec![0.0];
        for w in pts.windows(2) {
            cum.push(cum[cum.len() - 1] + (w[1] - w[0]).norm());
        }
        Polyline { pts, cum }
    }

    fn length(&self) -> f64 {
        self.cum[self.cum.len() - 1]
    }

    /// The point at arc-length fraction `s ∈ [0, 1]`.
    fn at(&self, s: f64) -> Vec3 {
        let len = self.length();
        if len == 0.0 {
            return self.pts[0];
        }
        let t = (s.clamp(0.0, 1.0)) * len;
        let k = self
            .cum
            .partition_point(|&c| c <= t)
            .clamp(1, self.pts.len() - 1);
        let (a, b) = (self.cum[k - 1], self.cum[k]);
        let f = if b > a { (t - a) / (b - a) } else { 1.0 };
        self.pts[k - 1] + f * (self.pts[k] - self.pts[k - 1])
    }

    fn end(&self) -> Vec3 {
        self.pts[self.pts.len() - 1]
    }
}

/// Weights and schedule of [`bend`] (normalized units: `M` has unit
/// bounding-box diagonal).
#[derive(Clone, Debug)]
pub struct BendOptions {
    /// Number of steps (frames after the start).
    pub steps: usize,
    /// i-field step: weight of the orthogonality energy (6).
    pub lambda_orth: f64,
    /// i-field step: weight of the fairness (3) of the field `w`.
    pub lambda_fair_field: f64,
    /// i-field step: weight of the handle velocity targets.
    pub lambda_handle: f64,
    /// Restoration: LM iterations per step.
    pub restore_iterations: usize,
    /// Restoration: initial weight of the fairness of the correction.
    pub restore_lambda_fair: f64,
    /// Restoration: factor applied to that weight after each LM iteration.
    pub restore_decay: f64,
    /// Restoration: floor of the decayed weight.
    pub restore_lambda_fair_min: f64,
    /// Restoration: weight of the handles' closeness to their points.
    pub restore_lambda_close: f64,
    /// Restoration: weight of tangential fairness between `M` and the
    /// current mesh (refreshed every iteration; vanishes on smooth isometric
    /// pairs, penalizes the sliding of the two diagonal sublattices).
    pub restore_lambda_tang: f64,
}

impl Default for BendOptions {
    fn default() -> Self {
        BendOptions {
            steps: 10,
            lambda_orth: 100.0,
            lambda_fair_field: 1e-4,
            lambda_handle: 1.0,
            restore_iterations: 60,
            restore_lambda_fair: 1e-6,
            restore_decay: 0.7,
            restore_lambda_fair_min: 1e-9,
            restore_lambda_close: 1.0,
            restore_lambda_tang: 1e-4,
        }
    }
}

/// One frame of the bending.
#[derive(Clone, Debug)]
pub struct Frame {
    /// The bent grid (model units).
    pub grid: Grid,
    /// `‖L' − L‖/‖L‖` of the edge lengths against `M`.
    pub l_err: f64,
    /// Largest relative face-diagonal length error against `M`.
    pub diag_err: f64,
    /// Largest distance of a handle from its trajectory point (model units).
    pub handle_error: f64,
    /// Largest distance of a handle from its trajectory point after the
    /// i-field step, before restoration (model units).
    pub predictor_handle_error: f64,
    /// L-err of the mesh after the i-field step, before restoration.
    pub predictor_l_err: f64,
    /// Outer iterations of the restoration.
    pub iterations: usize,
}

/// Bend `m` so the handles follow their trajectories (module docs). Returns
/// `steps + 1` frames; frame 0 is `m` itself.
pub fn bend(m: &Grid, trajectories: &[Trajectory], o: &BendOptions) -> Result<Vec<Frame>> {
    let n = m.vertex_count();
    if o.steps == 0 {
        return Err(Error::Usage("bend: `steps` must be at least 1".into()));
    }
    if trajectories.is_empty() {
        return Err(Error::Usage(
            "bend: give at least one handle with a trajectory".into(),
        ));
    }
    let mut seen = vec![false; n];
    for t in trajectories {
        if t.handle >= n {
            return Err(Error::Usage(format!(
                "bend: handle vertex {} out of range (grid has {n} vertices)",
                t.handle
            )));
        }
        if std::mem::replace(&mut seen[t.handle], true) {
            return Err(Error::Usage(format!(
                "bend: vertex {} has two trajectories",
                t.handle
            )));
        }
        if t.points.is_empty() {
            return Err(Error::Usage(format!(
                "bend: the trajectory of vertex {} has no points",
                t.handle
            )));
        }
    }

    let norm = m.normalization();
    let mn = m.normalized(&norm);
    let paths: Vec<Polyline> = trajectories
        .iter()
        .map(|t| {
            let pts: Vec<Vec3> = t.points.iter().map(|p| norm.forward(p)).collect();
            Polyline::new(mn.pts[t.handle], &pts, 1e-12)
        })
        .collect();
    let targets_at = |s: f64| -> Vec<(usize, Vec3)> {
        trajectories
            .iter()
            .zip(&paths)
            .map(|(t, p)| (t.handle, p.at(s)))
            .collect()
    };
    let handle_error = |g: &Grid, targets: &[(usize, Vec3)]| {
        targets
            .iter()
            .map(|(v, p)| (g.pts[*v] - p).norm())
            .fold(0.0f64, f64::max)
    };

    let mut frames = vec![Frame {
        grid: m.clone(),
        l_err: 0.0,
        diag_err: 0.0,
        handle_error: 0.0,
        predictor_handle_error: 0.0,
        predictor_l_err: 0.0,
        iterations: 0,
    }];
    let fair = FairTerm::new(m.rows, m.cols, 0);
    // handle velocity targets p_h − v_h (pattern fixed, values per step)
    let mut handles = PointTerm::new(targets_at(0.0), 0);
    let mut field_solver = Solver::new(3 * n, &[]);
    let mut restore_solver = Solver::new(3 * n, &[]);
    let iso = IsoTerm::to_reference(&mn, 0);
    // the i-field step is linear least squares: a few LM steps solve it
    let field_opts = Options {
        max_iterations: 3,
        ..Options::default()
    };
    let mut v = mn.clone();
    for k in 1..=o.steps {
        let targets = targets_at(k as f64 / o.steps as f64);
        // 1. i-field step tangent to the trajectories: x = w, starting at 0
        let mut w = vec![0.0; 3 * n];
        let orth = OrthTerm::new(&v, 0, None);
        handles.set_targets(targets.iter().map(|(h, p)| (*h, p - v.pts[*h])).collect());
        let terms = [
            Weighted::new(o.lambda_orth, &orth),
            Weighted::new(o.lambda_fair_field, &fair),
            Weighted::new(o.lambda_handle, &handles),
        ];
        field_solver.minimize(&terms, &mut w, &field_opts)?;
        let x: Vec<f64> = v.to_flat().iter().zip(&w).map(|(a, b)| a + b).collect();
        let predicted = v.with_flat(&x);
        let predictor_err = handle_error(&predicted, &targets);
        // 2. restore isometry to the original mesh
        let (restored, iterations) = restore(
            &mut restore_solver,
            &iso,
            &mn,
            &fair,
            &predicted,
            &targets,
            o,
        )?;
        let out = restored.map(|p| norm.inverse(p));
        frames.push(Frame {
            l_err: l_err(m, &out),
            diag_err: diag_err(m, &out),
            handle_error: handle_error(&restored, &targets) * norm.scale,
            predictor_handle_error: predictor_err * norm.scale,
            predictor_l_err: l_err(&mn, &predicted),
            iterations,
            grid: out,
        });
        v = restored;
    }
    Ok(frames)
}

/// A linear term evaluated at `x − origin`: for [`FairTerm`] the second
/// differences of the displacement from `origin`.
struct Displacement<'a> {
    term: &'a dyn Term,
    origin: Vec<f64>,
}

impl Term for Displacement<'_> {
    fn name(&self) -> &str {
        "fair_correction"
    }

    fn eval(&self, x: &[f64], out: &mut Rows) {
        let y: Vec<f64> = x.iter().zip(&self.origin).map(|(a, b)| a - b).collect();
        self.term.eval(&y, out);
    }
}

/// Restore isometry to the original mesh (`iso`) from `start`, keeping the
/// handles at `targets`, regularized by the fairness of the correction
/// `x − start` with a decaying weight: the correction of the i-field step's
/// second-order error is smooth, while the discrete isometries near `start`
/// include non-smooth ones (zig-zags that keep the face diagonals and
/// change the edges) that unregularized steps fall into.
fn restore(
    solver: &mut Solver,
    iso: &IsoTerm,
    reference: &Grid,
    fair: &FairTerm,
    start: &Grid,
    targets: &[(usize, Vec3)],
    o: &BendOptions,
) -> Result<(Grid, usize)> {
    let mut x = start.to_flat();
    let correction = Displacement {
        term: fair,
        origin: x.clone(),
    };
    let close = PointTerm::new(targets.to_vec(), 0);
    let mut tang = TangentialFairTerm::new(reference, start, 0);
    let one = Options {
        max_iterations: 1,
        ..Options::default()
    };
    let mut lambda = o.restore_lambda_fair;
    let mut iterations = 0;
    for _ in 0..o.restore_iterations {
        tang.refresh_from(&x);
        let terms = [
            Weighted::new(1.0, iso),
            Weighted::new(lambda, &correction),
            Weighted::new(o.restore_lambda_tang, &tang),
            Weighted::new(o.restore_lambda_close, &close),
        ];
        let r = solver.minimize(&terms, &mut x, &one)?;
        iterations += r.iterations;
        if r.converged {
            break; // stationary: no further progress at this weight
        }
        lambda = (lambda * o.restore_decay).max(o.restore_lambda_fair_min);
    }
    Ok((start.with_flat(&x), iterations))
}

/// The end points of the trajectories (model units), in handle order —
/// where the handles of the last frame should be.
pub fn trajectory_ends(m: &Grid, trajectories: &[Trajectory]) -> Vec<Vec3> {
    trajectories
        .iter()
        .map(|t| Polyline::new(m.pts[t.handle], &t.points, 0.0).end())
        .collect()
}
