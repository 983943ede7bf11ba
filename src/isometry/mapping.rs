//! Isometric mapping of a quad grid, paper §2 (§2.2.3).
//!
//! In: a reference grid `M`, a start grid for `M'`, position targets for some
//! vertices of `M'`, vertices of `M'` to keep fixed, and [`MappingOptions`].
//! Out: `M'` minimizing `λ_iso E_iso + λ_fair E_fair^(tang) + λ_close E_close`
//! with its [`Report`] (one entry per outer iteration).
//!
//! Outer loop (the paper's rounds): refresh the tangential-fairness normals
//! and `dψ_j` from the current `M'`, take LM steps (the damping continues
//! across rounds), then "update weights" as Algorithm 1 allows. Fairness is
//! needed early (it keeps the net smooth while the shape forms) but biases
//! the isometry (on unit-sized panels E_iso ∝ L⁴, E_fair ∝ L²), so once a
//! round moved no vertex more than `settle_tolerance` the weights decay
//! (×0.1 by default) and a term is dropped when its weight falls below
//! `lambda_fair_min`; the final iterate is then isometric to working
//! precision (`docs/design.md`, "Deviations from the paper").
//!
//! Measured on bending a flat 32×32 grid by pulling two opposite corners
//! 0.1 together (tests/isometry.rs): tangential fairness alone lets the net
//! zig-zag in the normal direction (it only sees tangential second
//! differences) and ends at L-err ~1e-2; decaying without waiting for the
//! shape to settle crumples it (L-err ~1e-3, |K| ~ H²); dropping fairness
//! before E_iso has converged (at λ ≥ 1e-6) leaves L-err ≥ 2e-4. The default
//! schedule (tangential + plain smoothing 0.01, settle 1e-2, decay 0.1, drop
//! below 1e-9) reaches L-err 6.3e-5, diagonal error 3e-10 in 25 rounds.
//!
//! Grids are normalized by the reference's normalization (centre at the
//! origin, bounding-box diagonal 1) before optimizing and scaled back after,
//! so the weights mean the same for every panel size.

use crate::error::{Error, Result};
use crate::isometry::terms::close::PointTerm;
use crate::isometry::terms::fair::FairTerm;
use crate::isometry::terms::iso::IsoTerm;
use crate::isometry::terms::tangential_fair::TangentialFairTerm;
use crate::lsq::{Options, Report, Solver, Term, Weighted};
use crate::mesh::Grid;
use crate::Vec3;

/// Which fairness regularizes `M'`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Fairness {
    /// `E_fair^tang` of §2.2.2: vanishes on smooth isometric pairs.
    #[default]
    Tangential,
    /// `E_fair` of (3): second differences of `M'`.
    Plain,
}

/// Weights and schedule of [`isometric_map`].
#[derive(Clone, Debug)]
pub struct MappingOptions {
    pub fairness: Fairness,
    pub lambda_iso: f64,
    /// Initial fairness weight (paper: 0.01 on unit-sized grids).
    pub lambda_fair: f64,
    /// Factor applied to `λ_fair` after each outer iteration (1 = constant).
    pub decay: f64,
    /// Once a decayed fairness weight falls below this, its term is dropped
    /// from the energy (it no longer changes the result, and without its
    /// couplings of vertices two apart the factorization is several times
    /// cheaper). 0 keeps the terms forever.
    pub lambda_fair_min: f64,
    /// With tangential fairness: an additional plain-fairness weight for the
    /// first rounds (tangential fairness does not see normal zig-zags, so a
    /// start far from the result needs plain smoothing while the shape forms).
    pub lambda_smooth: f64,
    /// Decay factor of `lambda_smooth` per outer iteration.
    pub smooth_decay: f64,
    /// Decay the fairness weights only after an outer iteration that moved
    /// no vertex farther than this (normalized units, i.e. a fraction of the
    /// reference's bounding-box diagonal): fairness must hold while the
    /// shape forms and may go once it has settled. 0 = always decay.
    pub settle_tolerance: f64,
    /// Weight of the position targets.
    pub lambda_close: f64,
    /// Outer iterations (rounds).
    pub iterations: usize,
    /// Accepted LM steps per outer iteration.
    pub steps_per_iteration: usize,
    /// Stop early once the weighted energy is at or below this.
    pub energy_threshold: f64,
    /// Work on the reference's normalization (unit bounding-box diagonal).
    pub normalize: bool,
}

impl Default for MappingOptions {
    fn default() -> Self {
        MappingOptions {
            fairness: Fairness::Tangential,
            lambda_iso: 1.0,
            lambda_fair: 0.01,
            decay: 0.1,
            lambda_fair_min: 1e-9,
            lambda_smooth: 0.01,
            smooth_decay: 0.1,
            settle_tolerance: 1e-2,
            lambda_close: 1.0,
            iterations: 10,
            steps_per_iteration: 1,
            energy_threshold: 0.0,
            normalize: true,
        }
    }
}

/// Find `M'` isometric to `reference`, starting at `start`, with the given
/// position targets; `fixed` vertices keep their `start` positions.
pub fn isometric_map(
    reference: &Grid,
    start: &Grid,
    targets: &[(usize, Vec3)],
    fixed: &[usize],
    o: &MappingOptions,
) -> Result<(Grid, Report)> {
    let mut solver = Solver::new(3 * reference.vertex_count(), &fixed_vars(fixed));
    isometric_map_with(&mut solver, reference, start, targets, fixed, o)
}

fn fixed_vars(fixed: &[usize]) -> Vec<usize> {
    let mut v: Vec<usize> = fixed
        .iter()
        .flat_map(|&k| [3 * k, 3 * k + 1, 3 * k + 2])
        .collect();
    v.sort_unstable();
    v.dedup();
    v
}

/// [`isometric_map`] reusing a [`Solver`] (its pattern and symbolic
/// factorization survive across calls on grids of the same size).
pub fn isometric_map_with(
    solver: &mut Solver,
    reference: &Grid,
    start: &Grid,
    targets: &[(usize, Vec3)],
    fixed: &[usize],
    o: &MappingOptions,
) -> Result<(Grid, Report)> {
    if (reference.rows, reference.cols) != (start.rows, start.cols) {
        return Err(Error::Usage(format!(
            "isometric mapping: reference is {}×{} but start is {}×{}",
            reference.rows, reference.cols, start.rows, start.cols
        )));
    }
    let n = reference.vertex_count();
    if let Some(&(v, _)) = targets.iter().find(|(v, _)| *v >= n) {
        return Err(Error::Usage(format!(
            "isometric mapping: target vertex {v} out of range (grid has {n} vertices)"
        )));
    }
    if let Some(&v) = fixed.iter().find(|&&v| v >= n) {
        return Err(Error::Usage(format!(
            "isometric mapping: fixed vertex {v} out of range (grid has {n} vertices)"
        )));
    }
    if solver.n_vars() != 3 * n {
        *solver = Solver::new(3 * n, &[]);
    }
    solver.set_fixed(&fixed_vars(fixed));
    solver.reset_damping();

    let norm = if o.normalize {
        reference.normalization()
    } else {
        crate::mesh::grid::Normalization {
            center: Vec3::zeros(),
            scale: 1.0,
        }
    };
    let m = reference.normalized(&norm);
    let mut x = start.normalized(&norm).to_flat();
    let t_norm: Vec<(usize, Vec3)> = targets.iter().map(|(v, p)| (*v, norm.forward(p))).collect();

    let iso = IsoTerm::to_reference(&m, 0);
    let close = PointTerm::new(t_norm, 0);
    let plain = FairTerm::new(m.rows, m.cols, 0);
    let mut tang = match o.fairness {
        Fairness::Tangential => Some(TangentialFairTerm::new(&m, &m.with_flat(&x), 0)),
        Fairness::Plain => None,
    };

    let step_opts = Options {
        max_iterations: o.steps_per_iteration.max(1),
        energy_threshold: o.energy_threshold,
        continue_damping: true,
        ..Options::default()
    };
    let mut report = Report::default();
    let mut lambda_fair = o.lambda_fair;
    let mut lambda_smooth = if tang.is_some() { o.lambda_smooth } else { 0.0 };
    for _ in 0..o.iterations {
        if let Some(t) = tang.as_mut() {
            t.refresh_from(&x);
        }
        let fair: &dyn Term = match &tang {
            Some(t) => t,
            None => &plain,
        };
        let mut terms = vec![Weighted::new(o.lambda_iso, &iso)];
        if lambda_fair > 0.0 {
            terms.push(Weighted::new(lambda_fair, fair));
        }
        if !targets.is_empty() {
            terms.push(Weighted::new(o.lambda_close, &close));
        }
        if tang.is_some() && lambda_smooth > 0.0 {
            terms.push(Weighted::new(lambda_smooth, &plain));
        }
        let before = x.clone();
        let r = solver.minimize(&terms, &mut x, &step_opts)?;
        report.append(&r);
        let moved = before
            .chunks(3)
            .zip(x.chunks(3))
            .map(|(a, b)| {
                let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
                (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
            })
            .fold(0.0, f64::max);
        let done = *r.energy.last().unwrap_or(&f64::INFINITY) <= o.energy_threshold;
        if moved <= o.settle_tolerance {
            let decayed = |l: f64, d: f64| {
                if l * d < o.lambda_fair_min {
                    0.0
                } else {
                    l * d
                }
            };
            lambda_fair = decayed(lambda_fair, o.decay);
            lambda_smooth = decayed(lambda_smooth, o.smooth_decay);
        }
        if done {
            break;
        }
    }
    let mut out = m.with_flat(&x).map(|p| norm.inverse(p));
    // Fixed vertices come back bit-exact (no normalization round-off).
    for &k in fixed {
        out.pts[k] = start.pts[k];
    }
    Ok((out, report))
}
