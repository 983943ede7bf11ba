//! The final joint optimization against kinks at seams (paper §5.1.1, last
//! step: "a final round of global optimization … panels together with their
//! immediate neighbourhood"; §6, Fig. 14).
//!
//! In: every panel's registration ([`PanelFit`]: design side `M_p`, on-mold
//! panel `M'_p`, placed mold), its design grid `M₀_p` and design normals,
//! its place in a grid layout, and the registration weights. Out: the same
//! fits with `M_p` and `M'_p` optimized together across seams; molds stay
//! where they are (each `M'_p` is tied to `M_p` only intrinsically).
//!
//! The energy of a window of neighbouring panels is one list of engine
//! terms (no new solver):
//! `Σ_p [λ_iso E_iso(M_p, M'_p) + λ_edge E_edge(M_p, M'_p) + λ_mold E_close^mold(M'_p)
//! + λ_orth E_orth + λ_fair E_fair(M'_p)] + λ_panel E_close^panel(M) + λ_seam E_fair(M − M₀)`,
//! the last on the polylines of the union grid, so its second differences
//! straddle the seams; without them the joint solve kinks more than the
//! local one. As in the local registration (`registration::local`), `M`
//! moves along its design normals (`M = M₀ + h·n`), and its fairness is
//! that of the displacement, which does not pull it off a curved design.
//! The step polishes fits that are already close: isometry and mold
//! closeness weigh as hard constraints, the seams' fairness is what moves
//! (see `HARD`); fairness of `M'` and closeness to the design keep the
//! local step's final weights (the paper's constant ones with
//! `fair_decay = close_panel_decay = 1`).
//!
//! Solver: block Gauss–Seidel over windows of `window × window` panels in
//! `window²` colour classes of disjoint windows, anchored at
//! `(window·r + a, window·c + b)`. Within a class the windows run in
//! parallel on the state at the class's start and are applied in window
//! order, so the result does not depend on the thread count. A window's
//! outer boundary and a halo of its neighbours' next vertices are fixed;
//! its inner seams are free. A window's result is kept only if none of its
//! panels goes from passing to failing or fails worse than before, the jet
//! kink of its inner seams does not rise, and the face-normal kink of its
//! seams does not cross `kink_max_deg` (or rise above it).
//!
//! Grid layouts only: neighbours must share their seam vertices. (In groups
//! mode they do not after resampling; refused until seams are resampled at
//! common points.)

mod terms;
pub mod window;

use std::cell::RefCell;
use std::collections::BTreeMap;

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::lsq::Solver;
use crate::mesh::Grid;
use crate::registration::local::{DesignSurface, PanelFit, RegistrationParams};
use crate::registration::metrics::fit_metrics;
use crate::report::seams::{seams, SeamOptions};
use crate::Vec3;
use window::{HaloIn, PanelIn, Union, Weights};

/// `[seams]` of the project config: the joint step's switches.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointParams {
    pub sweeps: usize,
    /// Panels per window side.
    pub window: usize,
    /// A window whose seams' jet kinks are all at most this (degrees) is
    /// left alone: nothing there for a shop to see (the run passes 1% of
    /// `tolerance.kink_max_deg`).
    pub skip_below_deg: f64,
    /// The face-normal kink tolerance (`tolerance.kink_max_deg`).
    pub kink_tolerance_deg: f64,
}

impl Default for JointParams {
    fn default() -> Self {
        JointParams {
            sweeps: 2,
            window: 2,
            skip_below_deg: 0.02,
            kink_tolerance_deg: 2.0,
        }
    }
}

/// Outer iterations of one window solve.
const WINDOW_ITERATIONS: usize = 12;

/// The joint step polishes fits that are already close, so isometry (edge
/// lengths) and mold closeness weigh like hard constraints — at the local
/// step's isometry-first cap — and the seams' fairness is what moves.
/// Measured on the two-panel case of tests/joint.rs at the default weights
/// (mean jet kink 1.39° after the local step): with the local step's own
/// weights the joint step raised it to 3.2°; with these, 0.016°, and
/// L-err, δ_mold and δ_panel all fell.
const HARD: f64 = 1e3;

/// Weight of the seams' fairness, times `lambda_fair`, and the factor by
/// which a window retries when its result would break a tolerance.
const SEAM_FAIR: f64 = 10.0;
const SEAM_FAIR_RETRY: f64 = 0.1;
const SEAM_FAIR_TRIES: usize = 3;

/// The joint step's state over a grid layout.
pub struct Joint<'a> {
    bases: &'a [Grid],
    normals: Vec<Vec<Vec3>>,
    /// Current normal offsets of each design side.
    h: Vec<Vec<f64>>,
    on_mold: Vec<Grid>,
    /// Panels a kept window changed.
    moved: Vec<bool>,
    fits: &'a [PanelFit],
    ok: &'a [bool],
    /// `(row, col) → panel`.
    at: BTreeMap<(usize, usize), usize>,
    rows: usize,
    cols: usize,
    weights: Weights,
    params: &'a RegistrationParams,
    jp: JointParams,
    /// Windows solved, kept, and left alone for their small kinks, so far.
    pub windows: usize,
    pub kept: usize,
    pub skipped: usize,
}

/// A window's shape: panels per side, and which sides have a halo.
type Shape = (usize, usize, [bool; 4]);

thread_local! {
    /// Window solvers by shape (patterns and symbolic factors are kept;
    /// results do not depend on what a solver saw before).
    static SOLVERS: RefCell<BTreeMap<Shape, Solver>> = const { RefCell::new(BTreeMap::new()) };
}

impl<'a> Joint<'a> {
    /// The joint step over `fits`; `bases[p]` is panel `p`'s design grid
    /// (on the design surface), `at[p]` its `(row, col)` in the layout, `ok[p]`
    /// whether it registered (a window with a panel that did not is left
    /// alone).
    pub fn new(
        fits: &'a [PanelFit],
        bases: &'a [Grid],
        at: &[(usize, usize)],
        ok: &'a [bool],
        design: &[&dyn DesignSurface],
        params: &'a RegistrationParams,
        jp: JointParams,
    ) -> Result<Self> {
        let n = fits.len();
        assert!(bases.len() == n && at.len() == n && ok.len() == n && design.len() == n);
        if n == 0 {
            return Err(Error::Usage("the joint seam step needs panels".into()));
        }
        if jp.window < 1 || jp.sweeps < 1 {
            return Err(Error::Usage(
                "`seams.window` and `seams.sweeps` must be at least 1".into(),
            ));
        }
        let map: BTreeMap<(usize, usize), usize> =
            at.iter().enumerate().map(|(p, &rc)| (rc, p)).collect();
        let rows = at.iter().map(|a| a.0 + 1).max().unwrap_or(0);
        let cols = at.iter().map(|a| a.1 + 1).max().unwrap_or(0);
        if map.len() != n || rows * cols != n {
            return Err(Error::Usage(
                "the joint seam step needs a full grid layout of panels".into(),
            ));
        }
        let (nr, nc) = (bases[0].rows, bases[0].cols);
        if bases.iter().any(|b| (b.rows, b.cols) != (nr, nc)) || nr < 3 || nc < 3 {
            return Err(Error::Usage(
                "the joint seam step needs panels of one grid size, at least 3 × 3".into(),
            ));
        }
        // Neighbours must share their seam vertices.
        for (&(r, c), &p) in &map {
            let tol = 1e-9 * bases[p].bbox_diagonal();
            let same = |q: usize,
                        mine: &dyn Fn(usize) -> usize,
                        theirs: &dyn Fn(usize) -> usize,
                        len: usize| {
                (0..len).all(|t| (bases[p].pts[mine(t)] - bases[q].pts[theirs(t)]).norm() <= tol)
            };
            if let Some(&q) = map.get(&(r + 1, c)) {
                if !same(q, &|j| (nr - 1) * nc + j, &|j| j, nc) {
                    return Err(seams_differ(p, q));
                }
            }
            if let Some(&q) = map.get(&(r, c + 1)) {
                if !same(q, &|i| i * nc + nc - 1, &|i| i * nc, nr) {
                    return Err(seams_differ(p, q));
                }
            }
        }
        let normals: Vec<Vec<Vec3>> = bases
            .par_iter()
            .zip(design)
            .map(|(b, d)| b.pts.iter().map(|q| d.foot(q).1).collect())
            .collect();
        let h = fits
            .iter()
            .zip(bases)
            .zip(&normals)
            .map(|((f, b), ns)| {
                (0..b.pts.len())
                    .map(|k| (f.design.pts[k] - b.pts[k]).dot(&ns[k]))
                    .collect()
            })
            .collect();
        let constant =
            |decay: f64, start: f64, floor: f64| if decay >= 1.0 { start } else { floor };
        let lf = constant(params.fair_decay, params.lambda_fair, params.fair_floor);
        let weights = Weights {
            iso: params.lambda_iso,
            edge: HARD * params.lambda_iso,
            mold: HARD * params.lambda_close_mold,
            orth: params.lambda_orth,
            // Fairness of M' at its floor is dropped, as in the local step.
            fair_mold_side: if params.fair_decay >= 1.0 { lf } else { 0.0 },
            fair_seams: SEAM_FAIR * params.lambda_fair,
            close_panel: constant(
                params.close_panel_decay,
                params.lambda_close_panel,
                params.close_panel_floor,
            ),
            epsilon: params.epsilon,
            iterations: WINDOW_ITERATIONS,
            step_tolerance: params.step_tolerance,
        };
        Ok(Joint {
            bases,
            normals,
            h,
            on_mold: fits.iter().map(|f| f.on_mold.clone()).collect(),
            moved: vec![false; n],
            fits,
            ok,
            at: map,
            rows,
            cols,
            weights,
            params,
            jp,
            windows: 0,
            kept: 0,
            skipped: 0,
        })
    }

    /// The current design sides `M_p = M₀_p + h_p·n_p`.
    pub fn designs(&self) -> Vec<Grid> {
        (0..self.fits.len()).map(|p| self.design(p)).collect()
    }

    fn design(&self, p: usize) -> Grid {
        window::design_side(&self.bases[p], &self.normals[p], &self.h[p])
    }

    /// The panels sharing a seam with the window, outside it.
    fn neighbours(&self, (r0, r1, c0, c1): (usize, usize, usize, usize)) -> Vec<usize> {
        let mut v = Vec::new();
        for c in c0..c1 {
            if r0 > 0 {
                v.push(self.at[&(r0 - 1, c)]);
            }
            if r1 < self.rows {
                v.push(self.at[&(r1, c)]);
            }
        }
        for r in r0..r1 {
            if c0 > 0 {
                v.push(self.at[&(r, c0 - 1)]);
            }
            if c1 < self.cols {
                v.push(self.at[&(r, c1)]);
            }
        }
        v
    }

    /// One sweep: every colour class in turn.
    pub fn sweep(&mut self) -> Result<()> {
        let w = self.jp.window;
        // On a layout narrower than a window, clipped classes repeat.
        let mut seen = std::collections::BTreeSet::new();
        for a in 0..w {
            for b in 0..w {
                let wins = self.windows_of(a, b);
                if seen.insert(wins.clone()) {
                    self.class(wins)?;
                }
            }
        }
        Ok(())
    }

    /// The windows of colour class `(a, b)`: row blocks `[w·k + a − w, …)`
    /// clipped to the layout, so every panel is in one window per class.
    fn windows_of(&self, a: usize, b: usize) -> Vec<(usize, usize, usize, usize)> {
        let w = self.jp.window;
        let starts = |off: usize, len: usize| -> Vec<(usize, usize)> {
            let mut v = Vec::new();
            let mut s = off as isize - if off > 0 { w as isize } else { 0 };
            while s < len as isize {
                let lo = s.max(0) as usize;
                let hi = ((s + w as isize) as usize).min(len);
                if hi > lo {
                    v.push((lo, hi));
                }
                s += w as isize;
            }
            v
        };
        let mut out = Vec::new();
        for &(r0, r1) in &starts(a, self.rows) {
            for &(c0, c1) in &starts(b, self.cols) {
                // A single panel has no inner seam.
                if (r1 - r0) * (c1 - c0) >= 2 {
                    out.push((r0, r1, c0, c1));
                }
            }
        }
        out
    }

    fn class(&mut self, wins: Vec<(usize, usize, usize, usize)>) -> Result<()> {
        // The jet kink of every seam at the class's start, once for all its
        // windows: most are left alone on it, without a seam check of their own.
        let start: BTreeMap<(usize, usize), f64> = seams(&self.designs(), &SeamOptions::default())
            .seams
            .iter()
            .map(|e| ((e.a, e.b), e.kink_jet_max_deg))
            .collect();
        let this = &*self;
        let results: Vec<Window> = wins
            .par_iter()
            .map(|&win| this.solve_window(win, &start))
            .collect::<Result<_>>()?;
        for r in results.into_iter() {
            if let Window::Small = r {
                self.skipped += 1;
                continue;
            }
            self.windows += 1;
            if let Window::Kept(r) = r {
                self.kept += 1;
                for (p, out) in r {
                    self.h[p] = out.h;
                    self.on_mold[p] = out.on_mold;
                    self.moved[p] = true;
                }
            }
        }
        Ok(())
    }

    /// Solve one window (see [`Window`] for what can become of it).
    /// `start`: each seam's jet kink at the class's start.
    fn solve_window(
        &self,
        (r0, r1, c0, c1): (usize, usize, usize, usize),
        start: &BTreeMap<(usize, usize), f64>,
    ) -> Result<Window> {
        let cells: Vec<(usize, usize)> = (r0..r1)
            .flat_map(|r| (c0..c1).map(move |c| (r, c)))
            .collect();
        let ids: Vec<usize> = cells.iter().map(|rc| self.at[rc]).collect();
        let inner_kink = start
            .iter()
            .filter(|((a, b), _)| ids.contains(a) && ids.contains(b))
            .fold(0.0f64, |m, (_, &k)| m.max(k));
        if inner_kink <= self.jp.skip_below_deg {
            return Ok(Window::Small);
        }
        if ids.iter().any(|&p| !self.ok[p]) {
            return Ok(Window::Left);
        }
        let panels: Vec<PanelIn> = cells
            .iter()
            .zip(&ids)
            .map(|(&(r, c), &p)| PanelIn {
                at: (r - r0, c - c0),
                base: &self.bases[p],
                normals: &self.normals[p],
                h: &self.h[p],
                on_mold: &self.on_mold[p],
                mold: &self.fits[p].mold,
            })
            .collect();
        // The kinks of the window's seams: the jet kink of its inner seams
        // (the ones it frees), the face-normal angle also of the seams with
        // its neighbours (the faces next to its boundary move with it).
        let around: Vec<Grid> = self
            .neighbours((r0, r1, c0, c1))
            .into_iter()
            .map(|q| self.design(q))
            .collect();
        let kink_of = |hs: &[&[f64]]| {
            let mut d: Vec<Grid> = panels
                .iter()
                .zip(hs)
                .map(|(p, h)| window::design_side(p.base, p.normals, h))
                .collect();
            d.extend(around.iter().cloned());
            let s = seams(&d, &SeamOptions::default());
            let n = panels.len();
            let max = |inner: bool, f: &dyn Fn(&crate::report::seams::Seam) -> f64| {
                s.seams
                    .iter()
                    .filter(|e| e.a < n && (!inner || e.b < n))
                    .map(f)
                    .fold(0.0f64, f64::max)
            };
            (
                max(true, &|e| e.kink_jet_max_deg),
                max(false, &|e| e.kink_max_deg),
            )
        };
        let before: Vec<&[f64]> = panels.iter().map(|p| p.h).collect();
        let kink_before = kink_of(&before);
        let (nr, nc) = (self.bases[0].rows, self.bases[0].cols);
        let union = Union::new(r1 - r0, c1 - c0, nr, nc);
        let halo = self.halo(&union, (r0, r1, c0, c1));
        let sides = [r0 > 0, r1 < self.rows, c0 > 0, c1 < self.cols];
        let ats: Vec<(usize, usize)> = panels.iter().map(|p| p.at).collect();
        let present = window::present(&union, &ats, &halo);
        let delta = self.params.delta_panel_max;
        let merit_before: Vec<f64> = panels
            .iter()
            .map(|p| self.merit(p, p.h, p.on_mold))
            .collect();
        let mut w = self.weights;
        for _ in 0..SEAM_FAIR_TRIES {
            let out = crate::lsq::with_cache(&SOLVERS, BTreeMap::new, |s| {
                let solver = s
                    .entry((r1 - r0, c1 - c0, sides))
                    .or_insert_with(|| window::solver_for(panels.len(), &union, &present));
                window::solve(&panels, &halo, &union, &w, delta, solver)
            })?;
            // Kept only if no panel goes from passing to failing or fails
            // worse, and the window's seams kink no more than before.
            let figures_ok =
                panels
                    .iter()
                    .zip(&out)
                    .zip(&merit_before)
                    .all(|((pin, o), &before)| {
                        let after = self.merit(pin, &o.h, &o.on_mold);
                        after <= 1.0 || after <= before
                    });
            if figures_ok {
                let after: Vec<&[f64]> = out.iter().map(|o| o.h.as_slice()).collect();
                let kink_after = kink_of(&after);
                // The kink itself may not rise on the freed seams (those
                // with the neighbours are freed by another class's
                // windows); the face-normal angle, which the `kink_max_deg`
                // tolerance judges, may not cross that tolerance or rise
                // above it. (It is mostly the faces' discretization angle
                // and turns by a few thousandths of a degree either way as
                // the faces next to a seam move: measured on the wave roof
                // cut 3 × 3, 1.151° → 1.157° while the jet kink there fell
                // 0.716° → 0.032°.)
                let face_ok = kink_after.1 <= self.jp.kink_tolerance_deg.max(kink_before.1);
                if kink_after.0 <= kink_before.0 && face_ok {
                    return Ok(Window::Kept(ids.into_iter().zip(out).collect()));
                }
                // Less isometric fits were not the trouble: weaker
                // fairness will not lower the kink either.
                return Ok(Window::Left);
            }
            // Too much fairness for the tolerances: less.
            w.fair_seams *= SEAM_FAIR_RETRY;
        }
        Ok(Window::Left)
    }

    /// The merit of panel `p` with offsets `h` and on-mold panel `on_mold`.
    fn merit(&self, p: &PanelIn, h: &[f64], on_mold: &Grid) -> f64 {
        let (l, dm, dp) = window::figures(p.base, p.normals, h, on_mold, p.mold);
        self.params.merit_of(l, dm, dp)
    }

    /// The fixed ring just outside the window: each neighbour panel's
    /// vertices one row or column in from the shared seam.
    fn halo(&self, u: &Union, (r0, r1, c0, c1): (usize, usize, usize, usize)) -> Vec<HaloIn> {
        let (nr, nc) = (self.bases[0].rows, self.bases[0].cols);
        let mut v = Vec::new();
        let mut push = |p: usize, k: usize, at: (usize, usize)| {
            v.push(HaloIn {
                at,
                base: self.bases[p].pts[k],
                normal: self.normals[p][k],
                h: self.h[p][k],
            });
        };
        for c in c0..c1 {
            let col = |j: usize| 1 + (c - c0) * (nc - 1) + j;
            if r0 > 0 {
                let p = self.at[&(r0 - 1, c)];
                (0..nc).for_each(|j| push(p, (nr - 2) * nc + j, (0, col(j))));
            }
            if r1 < self.rows {
                let p = self.at[&(r1, c)];
                (0..nc).for_each(|j| push(p, nc + j, (u.rows - 1, col(j))));
            }
        }
        for r in r0..r1 {
            let row = |i: usize| 1 + (r - r0) * (nr - 1) + i;
            if c0 > 0 {
                let p = self.at[&(r, c0 - 1)];
                (0..nr).for_each(|i| push(p, i * nc + nc - 2, (row(i), 0)));
            }
            if c1 < self.cols {
                let p = self.at[&(r, c1)];
                (0..nr).for_each(|i| push(p, i * nc + 1, (row(i), u.cols - 1)));
            }
        }
        v
    }

    /// The fits with the joint step's panels, and which changed (metrics
    /// of a changed panel recomputed against its `design` surface, merit
    /// from `params`).
    pub fn finish(self, design: &[&dyn DesignSurface]) -> (Vec<PanelFit>, Vec<bool>) {
        let designs = self.designs();
        let p = self.params;
        let fits = self
            .fits
            .par_iter()
            .zip(designs)
            .zip(self.on_mold)
            .zip(&self.moved)
            .zip(design)
            .map(|((((f, m), mp), &moved), design)| {
                let mut f = f.clone();
                if !moved {
                    return f;
                }
                let dist = |_: usize, q: &Vec3| design.distance(q);
                let it = f.metrics.iterations;
                let conv = f.metrics.converged;
                f.metrics = fit_metrics(&m, &mp, &f.mold, &dist, it, conv);
                f.merit = p.merit(&f.metrics);
                f.design = m;
                f.on_mold = mp;
                f
            })
            .collect();
        (fits, self.moved)
    }
}

/// What became of one window.
enum Window {
    /// Its seams kink less than `skip_below_deg`: not solved.
    Small,
    /// Solved and kept: the new offsets and on-mold panels.
    Kept(Vec<(usize, window::PanelOut)>),
    /// Left as it was (a panel without a registration, or the solve
    /// would have broken a tolerance or raised a kink).
    Left,
}

fn seams_differ(p: usize, q: usize) -> Error {
    Error::Usage(format!(
        "panels {p} and {q} do not share their seam vertices: the joint seam step needs a grid layout (set `[seams] optimize = false`)"
    ))
}
