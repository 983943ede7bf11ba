//! Steps 4–5 of §5.2.1: the least squares over all positions `M_0 … M_T`
//! of a flexible planar-quad mesh (paper §5.2.1, Fig. 11; `docs/flex.md`).
//!
//! In: [`FlexProblem`] — initial positions (same grid size), optional
//! tangent planes of Φ (for `M_0`) and Φ′ (for `M_T`), whether `M_0` is
//! fixed, an optional [`Drive`]; and [`FlexOptions`]. Out: [`FlexPath`] —
//! the positions with rigid planar faces, a report per stage, and
//! [`residual`] = `max(rigidity_max, planarity_max)`.
//!
//! Stages (all on the shared engine, in `M_0`'s normalized units):
//! 1. unless `fix_first`: `M_0` alone — planarity, closeness (8) to Φ,
//!    gauge `ε|M_0 − M_0^init|²`; then a *restore* (below) of planarity.
//!    A net planar and on Φ already has zero gradient and does not move.
//! 2. `M_0` fixed, all `M_k` (`k ≥ 1`) at once (they are decoupled, one
//!    block each in `JᵀJ`): rigidity to `M_0`, planarity, closeness of
//!    `M_T` to Φ′, the drive, gauge `ε|M_k − M_k^init|²`; then the restore.
//! 3. only if `M_0` is free and the residual is still above `tolerance`
//!    or the restore left Φ′ (a rigid copy of `M_0` satisfies it too), from
//!    stage 2's first solve:
//!    all positions free (the arrow: each `M_k` coupled only to `M_0`,
//!    AMD orders it), the same terms with rigid faces, closeness and the
//!    gauge weighted up (see `JOINT_RIGID`), then the joint restore. The
//!    restore is kept only if it stays near Φ′ and moves step by step
//!    ([`gradual`]); otherwise the first solve's compromise is the answer:
//!    a net that is not exactly flexible (the freeform case, as in the
//!    paper's Fig. 11) keeps a small residual rather than jump.
//!
//! The *restore* minimizes rigidity + planarity (+ drive) with a proximal
//! gauge `10⁻¹²|x − x_cur|²` to the current point, repeated from the new
//! point until the residual is at most `10⁻³·tolerance` (one round past
//! the tolerance is cheap and lands on the constraint set to rounding) or
//! stops falling (or falls by less than half far above the tolerance: a
//! net that does not flex), within a budget of `3 × iterations` steps per
//! stage (the damping carries over between rounds). The fixed point lies on the constraint set, so
//! the closeness trade-off of the stage before does not stay in the
//! residual.
//!
//! Gauge of a drive without Φ′: the rigidity and planarity rows leave each
//! `M_k` free to move rigidly, and a sparse drive could then be met by a
//! rigid motion instead of a flex. So the face that moves least in the
//! initial positions is *anchored*: each `M_k^init` is first fitted
//! rigidly to `M_0` on it, then that face's vertices are fixed at `M_0`'s.

use crate::flex::metrics::{mean_edge, planarity, procrustes_rel, rigidity_max};
use crate::flex::terms::{grid_faces, DriveTerm, PlanarFaces, RigidFaces};
use crate::isometry::terms::close::{PlaneTerm, PointTerm};
use crate::isometry::terms::fair::FairTerm;
use crate::lsq::{Options, Solver, Term, Weighted};
use crate::mesh::Grid;
use crate::registration::global::rigid_fit;
use crate::{Error, Result, Vec3};
use nalgebra::Point3;

/// Weights (normalized units, residuals dimensionless) and stopping rules.
#[derive(Clone, Debug)]
pub struct FlexOptions {
    pub lambda_rigid: f64,
    pub lambda_planar: f64,
    pub lambda_close: f64,
    /// Fairness `Σ|v_i − 2v_j + v_k|²` on the free positions in the first
    /// solve of each stage (not in the restores); 0 turns it off.
    pub lambda_fair: f64,
    /// Gauge `ε|M_k − M_k^init|²`.
    pub epsilon: f64,
    /// Cap on accepted LM steps per solve.
    pub iterations: usize,
    /// Target of [`residual`].
    pub tolerance: f64,
}

impl Default for FlexOptions {
    fn default() -> Self {
        FlexOptions {
            lambda_rigid: 1.0,
            lambda_planar: 1.0,
            lambda_close: 0.1,
            lambda_fair: 0.0,
            epsilon: 1e-4,
            iterations: 100,
            tolerance: 1e-10,
        }
    }
}

/// Push the net along a direction: `⟨M_k − M_0, direction⟩ = amounts[k−1]`
/// (the input's length units).
#[derive(Clone, Debug)]
pub struct Drive {
    /// `3n` entries, unit length; zeros are left out of the rows.
    pub direction: Vec<f64>,
    /// One per `k = 1..=T`.
    pub amounts: Vec<f64>,
}

/// What [`solve_path`] solves.
#[derive(Clone, Copy, Debug)]
pub struct FlexProblem<'a> {
    /// `T + 1` initial positions, same `rows × cols`, `T ≥ 1`.
    pub init: &'a [Grid],
    /// Per vertex `(foot, unit normal)`: `M_0` near Φ.
    pub start_planes: Option<&'a [(Vec3, Vec3)]>,
    /// Per vertex `(foot, unit normal)`: `M_T` near Φ′.
    pub end_planes: Option<&'a [(Vec3, Vec3)]>,
    /// `M_0` stays `init[0]`.
    pub fix_first: bool,
    pub drive: Option<&'a Drive>,
}

/// One stage's solves: accepted LM steps and the residual after it.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct StageReport {
    pub name: String,
    pub iterations: usize,
    pub residual: f64,
}

/// The solved positions (input units), per-stage reports, final [`residual`].
#[derive(Clone, Debug)]
pub struct FlexPath {
    pub positions: Vec<Grid>,
    pub stages: Vec<StageReport>,
    pub residual: f64,
}

/// Step 4, the paper's "crude method": `M_k = (1 − k/T) M + (k/T) M′`,
/// `k = 0…T` (`M` and `M′` of one size).
pub fn interpolated(m: &Grid, m2: &Grid, steps: usize) -> Vec<Grid> {
    let t = steps.max(1) as f64;
    (0..=steps)
        .map(|k| {
            let s = k as f64 / t;
            let pts = m.pts.iter().zip(&m2.pts);
            Grid::new(
                m.rows,
                m.cols,
                pts.map(|(a, b)| a * (1.0 - s) + b * s).collect(),
            )
        })
        .collect()
}

/// `max(rigidity_max, planarity_max)` of a path: 0 on an exactly flexing
/// planar-quad path. NaN for non-finite grids.
pub fn residual(path: &[Grid]) -> f64 {
    let mut r = rigidity_max(path);
    for g in path {
        let p = planarity(g).1;
        r = if p.is_nan() || r.is_nan() {
            f64::NAN
        } else {
            r.max(p)
        };
    }
    r
}

/// The problem in normalized units, with what every stage needs.
struct Setup {
    rows: usize,
    cols: usize,
    n: usize,
    t: usize,
    mean_edge: f64,
    start: Option<Vec<(usize, Vec3, Vec3)>>,
    end: Option<Vec<(usize, Vec3, Vec3)>>,
    drive: Option<DriveTerm>,
    /// Vertices of the anchored face (see the module docs).
    anchor: Option<[usize; 4]>,
}

/// Weight of the restore's proximal gauge. The joint problem from a net
/// that is not exactly flexible is overdetermined with a rank-deficient
/// Jacobian, and the gauge's pull stays in the residual: measured on a
/// rotational 9×9 net with 1e-4 noise, the joint restore ends at 5.3e-11
/// with 1e-8, 1.7e-11 with 1e-10, 7.4e-13 with 1e-12; exact cases reach
/// 1e-15 with any of them.
const PROXIMAL: f64 = 1e-12;

/// Cap on a stage's restore steps, in multiples of [`FlexOptions::iterations`].
const RESTORE_BUDGET: usize = 3;

fn check(p: &FlexProblem, o: &FlexOptions) -> Result<()> {
    let bad = |m: String| Err(Error::input("flex problem", m));
    let init = p.init;
    if init.len() < 2 {
        return bad(format!(
            "needs at least 2 positions (T ≥ 1), got {}",
            init.len()
        ));
    }
    let (rows, cols) = (init[0].rows, init[0].cols);
    if rows < 2 || cols < 2 {
        return bad("positions need at least 2×2 vertices".into());
    }
    for (k, g) in init.iter().enumerate() {
        if g.rows != rows || g.cols != cols || g.pts.len() != rows * cols {
            return bad(format!(
                "position {k} is not a {rows}×{cols} grid like position 0"
            ));
        }
        if !g.pts.iter().all(|q| q.iter().all(|c| c.is_finite())) {
            return bad(format!("position {k} has non-finite vertices"));
        }
    }
    let n = rows * cols;
    for (name, pl) in [("start", p.start_planes), ("end", p.end_planes)] {
        if let Some(pl) = pl {
            if pl.len() != n {
                return bad(format!(
                    "{name} planes: {} given, one per vertex ({n}) needed",
                    pl.len()
                ));
            }
            if !pl
                .iter()
                .all(|(f, nr)| f.iter().chain(nr.iter()).all(|c| c.is_finite()) && nr.norm() > 0.0)
            {
                return bad(format!(
                    "{name} planes must have finite feet and non-zero normals"
                ));
            }
        }
    }
    if let Some(d) = p.drive {
        if d.direction.len() != 3 * n || d.amounts.len() != init.len() - 1 {
            return bad(format!(
                "drive needs {} direction entries and {} amounts, got {} and {}",
                3 * n,
                init.len() - 1,
                d.direction.len(),
                d.amounts.len()
            ));
        }
        if !d.direction.iter().chain(&d.amounts).all(|c| c.is_finite())
            || d.direction.iter().all(|c| *c == 0.0)
        {
            return bad("drive must be finite with a non-zero direction".into());
        }
    }
    let w = [
        o.lambda_rigid,
        o.lambda_planar,
        o.lambda_close,
        o.lambda_fair,
        o.epsilon,
        o.tolerance,
    ];
    if w.iter().any(|v| !v.is_finite() || *v < 0.0) || o.epsilon == 0.0 {
        return Err(Error::input(
            "flex options",
            "weights and tolerance must be finite and non-negative, epsilon positive",
        ));
    }
    Ok(())
}

/// The face whose vertices move least from `init[0]` over all positions.
fn least_moving_face(init: &[Grid]) -> [usize; 4] {
    let faces = grid_faces(init[0].rows, init[0].cols);
    let moved = |f: &[usize; 4]| {
        init[1..]
            .iter()
            .flat_map(|g| f.iter().map(move |&v| (g.pts[v] - init[0].pts[v]).norm()))
            .fold(0.0, f64::max)
    };
    let mut best = (f64::INFINITY, faces[0]);
    for f in &faces {
        let m = moved(f);
        if m < best.0 {
            best = (m, *f);
        }
    }
    best.1
}

/// Solve for the positions (see the module docs for the stages).
///
/// Errors: malformed problems (sizes, non-finite values, bad options,
/// degenerate `M_0`) are [`Error::Input`]; solver failures are
/// [`Error::Numerical`].
pub fn solve_path(p: &FlexProblem, o: &FlexOptions) -> Result<FlexPath> {
    check(p, o)?;
    let norm = p.init[0].normalization();
    let mut init: Vec<Grid> = p.init.iter().map(|g| g.normalized(&norm)).collect();
    let (rows, cols) = (init[0].rows, init[0].cols);
    let n = rows * cols;
    let t = init.len() - 1;
    let e = mean_edge(&init[0]);
    if e.is_nan() || e <= 1e-12 {
        return Err(Error::input(
            "flex problem",
            "position 0 has zero-size faces; give a non-degenerate grid",
        ));
    }
    let planes = |pl: Option<&[(Vec3, Vec3)]>| {
        pl.map(|pl| {
            pl.iter()
                .enumerate()
                .map(|(v, (f, nr))| (v, norm.forward(f), nr.normalize()))
                .collect::<Vec<_>>()
        })
    };
    let anchor = match (p.drive, p.end_planes) {
        (Some(_), None) => Some(least_moving_face(&init)),
        _ => None,
    };
    if let Some(f) = anchor {
        let a0: Vec<Vec3> = f.iter().map(|&v| init[0].pts[v]).collect();
        let m0 = init[0].clone();
        for g in init.iter_mut().skip(1) {
            let ak: Vec<Vec3> = f.iter().map(|&v| g.pts[v]).collect();
            let iso = rigid_fit(&ak, &a0);
            *g = g.map(|q| iso.transform_point(&Point3::from(*q)).coords);
            for &v in &f {
                g.pts[v] = m0.pts[v];
            }
        }
    }
    let drive = p.drive.map(|d| {
        let targets = (1..=t)
            .map(|k| (k, d.amounts[k - 1] / norm.scale))
            .collect();
        DriveTerm::new(n, &d.direction, targets)
    });
    let s = Setup {
        rows,
        cols,
        n,
        t,
        mean_edge: e,
        start: planes(p.start_planes),
        end: planes(p.end_planes),
        drive,
        anchor,
    };

    let mut x: Vec<f64> = init.iter().flat_map(|g| g.to_flat()).collect();
    let x_init = x.clone();
    let mut stages = Vec::new();
    let plain = Weights {
        rigid: o.lambda_rigid,
        close: o.lambda_close,
        gauge: o.epsilon,
    };
    if !p.fix_first {
        stages.push(stage(&s, o, plain, &[0], &x_init, &mut x, "start")?.0);
    }
    let later: Vec<usize> = (1..=t).collect();
    let (report, compromise) = stage(&s, o, plain, &later, &x_init, &mut x, "positions")?;
    // The restore may reach the constraint set only by leaving Φ′: a rigid
    // copy of a non-flexible M_0 is on it too (measured: with fairness on,
    // a 9×9 rotational net with 1e-4 noise ended with residual 2e-14 at
    // Procrustes 3e-11 from M_0, 3e-2 off Φ′). Then M_0 must move too.
    let left_end = end_distance(&s, &x) > 10.0 * end_distance(&s, &compromise) + 1e-6;
    let stalled = report.residual > o.tolerance;
    stages.push(report);
    if !p.fix_first && (stalled || left_end) {
        // From the first solve's compromise, not from the restored point.
        x.copy_from_slice(&compromise);
        let all: Vec<usize> = (0..=t).collect();
        let joint = Weights {
            rigid: JOINT_RIGID * o.lambda_rigid,
            close: JOINT_CLOSE * o.lambda_close,
            gauge: JOINT_GAUGE * o.epsilon,
        };
        let (mut report, compromise) = stage(&s, o, joint, &all, &x_init, &mut x, "joint")?;
        // Once more: a net that is not exactly flexible reaches the
        // constraint set only away from Φ′ or by a jump to another rigid
        // state (measured on the shipped freeform bending: `M_1 … M_3`
        // rigid copies of `M_0`, `M_T` off by itself); then the compromise
        // is the answer. A nearly flexible one lands close (the 9×9
        // rotational net with 1e-4 noise: exact, 1.4e-5 off Φ′).
        let near = end_distance(&s, &x) <= KEEP_END * end_distance(&s, &compromise) + END_SLACK;
        if !(near && gradual(&to_grids(&s, &x, |q| *q))) {
            x.copy_from_slice(&compromise);
            report.residual = residual(&to_grids(&s, &x, |q| *q));
            report.name = "joint (compromise kept)".into();
        }
        stages.push(report);
    }

    let mut positions = to_grids(&s, &x, |q| norm.inverse(q));
    if p.fix_first {
        // Exactly the given M_0, not its normalized round trip.
        positions[0] = p.init[0].clone();
    }
    let res = residual(&positions);
    Ok(FlexPath {
        positions,
        stages,
        residual: res,
    })
}

/// The weights of one stage's first solve.
#[derive(Clone, Copy, Debug)]
struct Weights {
    rigid: f64,
    close: f64,
    gauge: f64,
}

/// The joint stage's weights against the options': rigid faces 1000×,
/// closeness 100×, the gauge to the interpolated positions 100×. Its first
/// solve is the answer when the restore has to leave Φ′, so it must keep
/// the faces rigid, and the gauge must hold the intermediate positions
/// near the interpolation: with the options' gauge they fall back towards
/// rigid copies of `M_0` and `M_T` jumps. Measured on the shipped freeform
/// bending (Procrustes of `M_1 … M_4` to `M_0`): gauge 1×
/// 1.3/1.4/2.0/13.2 e-3, 100× 3.1/6.6/9.6/13.2 e-3; then rigidity 2.0e-6,
/// planarity avg 7.2e-5, `M_T` 6.3e-4 off Φ′ (closeness 10×: 1.2e-3).
const JOINT_RIGID: f64 = 1000.0;
const JOINT_CLOSE: f64 = 100.0;
const JOINT_GAUGE: f64 = 100.0;
/// The joint restore is kept if it ends at most this many times farther
/// from Φ′ than the compromise it started from, plus `END_SLACK` (of the
/// diagonal), and moves step by step ([`gradual`]).
const KEEP_END: f64 = 2.0;
const END_SLACK: f64 = 1e-4;

/// Whether every `M_k` has moved `k/T` of the way to `M_T` (Procrustes
/// distances to `M_0`) within a quarter: a flexion, not a jump between
/// two rigid states of the net.
fn gradual(path: &[Grid]) -> bool {
    let t = path.len() - 1;
    let last = procrustes_rel(&path[0], &path[t]);
    if !(last > 0.0) {
        return true;
    }
    (1..t).all(|k| (procrustes_rel(&path[0], &path[k]) / last - k as f64 / t as f64).abs() <= 0.25)
}

fn to_grids(s: &Setup, x: &[f64], f: impl Fn(&Vec3) -> Vec3) -> Vec<Grid> {
    (0..=s.t)
        .map(|k| {
            let pts = (0..s.n)
                .map(|v| {
                    let c = 3 * (k * s.n + v);
                    f(&Vec3::new(x[c], x[c + 1], x[c + 2]))
                })
                .collect();
            Grid {
                rows: s.rows,
                cols: s.cols,
                pts,
            }
        })
        .collect()
}

/// Largest distance of `M_T` to the planes of Φ′ (0 without them).
fn end_distance(s: &Setup, x: &[f64]) -> f64 {
    let Some(end) = &s.end else { return 0.0 };
    let o = 3 * s.t * s.n;
    end.iter()
        .map(|(v, f, nr)| {
            let c = o + 3 * v;
            (Vec3::new(x[c], x[c + 1], x[c + 2]) - f).dot(nr).abs()
        })
        .fold(0.0, f64::max)
}

/// One stage over the free positions `free`: the first solve, then the
/// restore rounds. Returns the report and the point after the first solve.
fn stage(
    s: &Setup,
    o: &FlexOptions,
    w: Weights,
    free: &[usize],
    x_init: &[f64],
    x: &mut [f64],
    name: &str,
) -> Result<(StageReport, Vec<f64>)> {
    let n = s.n;
    let is_free = |k: usize| free.contains(&k);
    // Fixed variables: the positions not solved for, and the anchored face.
    let mut fixed = Vec::new();
    for k in 0..=s.t {
        if !is_free(k) {
            fixed.extend(3 * k * n..3 * (k + 1) * n);
        } else if let Some(f) = s.anchor {
            for &v in &f {
                fixed.extend(3 * (k * n + v)..3 * (k * n + v) + 3);
            }
        }
    }
    let rigid_k: Vec<usize> = free.iter().copied().filter(|&k| k >= 1).collect();
    // Rigidity couples M_k to M_0: with M_0 free alone there is none.
    let rigid = RigidFaces::new(s.rows, s.cols, rigid_k.clone(), s.mean_edge);
    let planar = PlanarFaces::new(s.rows, s.cols, free.to_vec(), s.mean_edge);
    let start = s
        .start
        .as_ref()
        .filter(|_| is_free(0))
        .map(|f| PlaneTerm::new(f.clone(), 0, 0.0).named("close_start"));
    let end = s
        .end
        .as_ref()
        .filter(|_| is_free(s.t))
        .map(|f| PlaneTerm::new(f.clone(), 3 * s.t * n, 0.0).named("close_end"));
    let drive = s.drive.as_ref().filter(|_| !rigid_k.is_empty());
    let gauge_targets = |y: &[f64]| -> Vec<(usize, Vec3)> {
        free.iter()
            .flat_map(|&k| (0..n).map(move |v| k * n + v))
            .map(|v| (v, Vec3::new(y[3 * v], y[3 * v + 1], y[3 * v + 2])))
            .collect()
    };
    let gauge = PointTerm::new(gauge_targets(x_init), 0);
    let fair: Vec<FairTerm> = if o.lambda_fair > 0.0 {
        free.iter()
            .map(|&k| FairTerm::new(s.rows, s.cols, 3 * k * n))
            .collect()
    } else {
        Vec::new()
    };

    let mut solver = Solver::new(x.len(), &fixed);
    let opts = Options {
        max_iterations: o.iterations,
        ..Options::default()
    };
    let mut iterations = 0;
    {
        let mut terms: Vec<Weighted> = Vec::new();
        if !rigid_k.is_empty() {
            terms.push(Weighted::new(w.rigid, &rigid));
        }
        terms.push(Weighted::new(o.lambda_planar, &planar));
        if let Some(t) = &start {
            terms.push(Weighted::new(w.close, t));
        }
        if let Some(t) = &end {
            terms.push(Weighted::new(w.close, t));
        }
        if let Some(d) = drive {
            terms.push(Weighted::new(w.rigid, d as &dyn Term));
        }
        for f in &fair {
            terms.push(Weighted::new(o.lambda_fair, f));
        }
        terms.push(Weighted::new(w.gauge, &gauge));
        iterations += solver.minimize(&terms, x, &opts)?.iterations;
    }
    check_finite(x)?;
    let compromise = x.to_vec();

    // Restore onto the constraint set: proximal rounds.
    // The stage's own residual: M_0 and the free later positions.
    let current = |x: &[f64]| {
        let g = to_grids(s, x, |q| *q);
        let mut part = vec![g[0].clone()];
        part.extend(rigid_k.iter().map(|&k| g[k].clone()));
        residual(&part)
    };
    let mut res = current(x);
    let mut prox = PointTerm::new(gauge_targets(x), 0);
    // The damping carries over between rounds, so that they act as one LM
    // run that keeps lowering μ (measured on the 33×33 joint case: 3.6e-10
    // after 600 restore steps instead of 1.0e-9 with a reset per round).
    let restore_opts = Options {
        continue_damping: true,
        ..opts.clone()
    };
    let mut restore_iterations = 0;
    for _ in 0..20 {
        // A budget: far from an exactly flexible net the restore only
        // creeps along a valley (33×33 joint case: the residual halves per
        // 100 steps), and each step is a factorization.
        if restore_iterations >= RESTORE_BUDGET * o.iterations {
            break;
        }
        // Past the tolerance one more round is cheap and lands on the
        // constraint set to rounding (quadratic convergence).
        if res <= 1e-3 * o.tolerance {
            break;
        }
        prox.set_targets(gauge_targets(x));
        let mut terms: Vec<Weighted> = Vec::new();
        if !rigid_k.is_empty() {
            terms.push(Weighted::new(1.0, &rigid));
        }
        terms.push(Weighted::new(1.0, &planar));
        if let Some(d) = drive {
            terms.push(Weighted::new(1.0, d as &dyn Term));
        }
        terms.push(Weighted::new(PROXIMAL, &prox));
        let mut y = x.to_vec();
        restore_iterations += solver.minimize(&terms, &mut y, &restore_opts)?.iterations;
        check_finite(&y)?;
        let r = current(&y);
        if r.is_nan() || r >= res {
            break;
        }
        let slow = r > 0.5 * res;
        x.copy_from_slice(&y);
        res = r;
        if slow && res > 1e3 * o.tolerance {
            // A residual that stalls far above the target is not a
            // flexible mesh's: the constraint set is not reached.
            break;
        }
    }
    Ok((
        StageReport {
            name: name.to_string(),
            iterations: iterations + restore_iterations,
            residual: res,
        },
        compromise,
    ))
}

fn check_finite(x: &[f64]) -> Result<()> {
    if x.iter().all(|c| c.is_finite()) {
        Ok(())
    } else {
        Err(Error::Numerical(
            "flex solve: the solver left non-finite values".into(),
        ))
    }
}
