//! Step 3 of §5.1.2: make the quads of each strip congruent (paper Fig. 10c).
//!
//! In: a grid aligned with a near-Killing field (row `i` a parallel, the
//! columns the orthogonal curves, square steps in Killing coordinates;
//! strip `i` = the faces between rows `i` and `i+1`) and [`StripOptions`].
//! Out: [`Strips`] — the moved grid `M'`, whose faces in each strip share
//! one set of the invariants of the paper's (1), `s_i = (S0, S1, G)_i`
//! ([`StripTargets`]), with the spread of those invariants before and after
//! and how far the nodes moved.
//!
//! One least-squares problem on the shared engine. Unknowns: the vertex
//! positions and `s_i` per strip. Energy (docs/rotational.md, step 3):
//! - per face of strip `i`: `|v0−v2|²−S0_i`, `|v1−v3|²−S1_i`,
//!   `(v0−v2)·(v1−v3)−G_i` (the paper's (1) against a shared target),
//!   divided by the grid's mean squared diagonal so that they are
//!   dimensionless (in length² units a smooth tangential correction costs
//!   `~h²` and the proximity term below freezes it: measured on the T1.3
//!   grid, spread 6.9e-3 → 5.4e-3 unscaled, → 5.9e-7 scaled);
//! - closeness (8) to the input's tangent planes (foot = initial node,
//!   normal = the input's vertex normal), weight 0.1;
//! - proximity `ε|v−v⁰|²`, `ε = 1e-4`: along the Killing field the other
//!   terms have a null direction (the grid slides along the parallels), so
//!   without it the parallels drift out of alignment (measured: the spread of
//!   v along parallels reached 5e-2).
//!
//! Work happens on the grid normalized to unit bounding-box diagonal
//! ([`Grid::normalization`]), where the weights are meant; the result is
//! mapped back.

use crate::isometry::terms::close::{PlaneTerm, PointTerm};
use crate::lsq::{Options, Rows, Solver, Term, Weighted};
use crate::mesh::Grid;
use crate::{Error, Result, Vec3};

/// The shared invariants of each strip, one entry per strip (`rows − 1`),
/// in the grid's units (length²): `s0 = |v0−v2|²`, `s1 = |v1−v3|²`,
/// `g = (v0−v2)·(v1−v3)` with the face order of [`Grid`].
#[derive(Clone, Debug, PartialEq)]
pub struct StripTargets {
    pub s0: Vec<f64>,
    pub s1: Vec<f64>,
    pub g: Vec<f64>,
}

impl StripTargets {
    /// Number of strips.
    pub fn len(&self) -> usize {
        self.s0.len()
    }

    pub fn is_empty(&self) -> bool {
        self.s0.is_empty()
    }

    /// The per-strip means of the invariants of `g`'s faces (what the
    /// targets of an already congruent grid are).
    pub fn of_grid(g: &Grid) -> StripTargets {
        let mut t = StripTargets {
            s0: Vec::new(),
            s1: Vec::new(),
            g: Vec::new(),
        };
        if g.rows < 2 || g.cols < 2 || g.pts.len() != g.rows * g.cols {
            return t;
        }
        for i in 0..g.rows - 1 {
            let mut m = [0.0; 3];
            for j in 0..g.cols - 1 {
                let q = face_invariants(g, i, j);
                for k in 0..3 {
                    m[k] += q[k];
                }
            }
            let n = (g.cols - 1) as f64;
            t.s0.push(m[0] / n);
            t.s1.push(m[1] / n);
            t.g.push(m[2] / n);
        }
        t
    }
}

/// Weights and iterations of [`congruent_strips`].
#[derive(Clone, Debug)]
pub struct StripOptions {
    /// Weight of the shared-target residuals (dimensionless, see the module docs).
    pub lambda_strip: f64,
    /// Weight of the tangent-plane closeness (8) (normalized units).
    pub lambda_close: f64,
    /// `ε` of the proximity term `ε|v−v⁰|²` (normalized units).
    pub epsilon: f64,
    /// Cap on accepted LM steps.
    pub iterations: usize,
}

impl Default for StripOptions {
    /// The weights: 1, 0.1 and 1e-4.
    fn default() -> Self {
        StripOptions {
            lambda_strip: 1.0,
            lambda_close: 0.1,
            epsilon: 1e-4,
            iterations: 50,
        }
    }
}

/// What [`congruent_strips`] made.
#[derive(Clone, Debug)]
pub struct Strips {
    /// The moved grid `M'`, in the input's units.
    pub grid: Grid,
    /// The shared invariants of each strip (the solved `s_i`).
    pub targets: StripTargets,
    /// [`strip_spread`] of the input and of `grid`.
    pub spread_before: f64,
    pub spread_after: f64,
    /// Largest distance a node moved, in the input's units.
    pub moved_max: f64,
}

/// `(|v0−v2|², |v1−v3|², (v0−v2)·(v1−v3))` of face `(i, j)`.
fn face_invariants(g: &Grid, i: usize, j: usize) -> [f64; 3] {
    let f = g.face(i, j);
    let a = g.pts[f[0]] - g.pts[f[2]];
    let b = g.pts[f[1]] - g.pts[f[3]];
    [a.norm_squared(), b.norm_squared(), a.dot(&b)]
}

/// How far the strips are from congruent: the largest, over strips and over
/// the three invariants `(S0, S1, G)`, of `max − min` within the strip,
/// divided by the strip's mean squared diagonal `mean((S0+S1)/2)`.
/// Dimensionless (the same for any scale of the grid; `G` shares the
/// denominator because it may vanish). 0 for a grid without faces.
pub fn strip_spread(g: &Grid) -> f64 {
    if g.rows < 2 || g.cols < 2 || g.pts.len() != g.rows * g.cols {
        return 0.0;
    }
    let mut worst = 0.0f64;
    for i in 0..g.rows - 1 {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        let mut diag = 0.0;
        for j in 0..g.cols - 1 {
            let q = face_invariants(g, i, j);
            for k in 0..3 {
                lo[k] = lo[k].min(q[k]);
                hi[k] = hi[k].max(q[k]);
            }
            diag += 0.5 * (q[0] + q[1]);
        }
        diag /= (g.cols - 1) as f64;
        for k in 0..3 {
            let s = (hi[k] - lo[k]) / diag;
            // NaN (degenerate strip) counts as the worst.
            worst = if s.is_nan() {
                f64::INFINITY
            } else {
                worst.max(s)
            };
        }
    }
    worst
}

/// The shared-target residuals of (1), strip by strip: per face of strip
/// `i`, `(q_k(face) − s_{i,k}) / d²` for the invariants `q = (S0, S1, G)`.
/// Vertices at `x[0..3n]`, the targets `s_i` at `x[targets + 3i ..]`.
struct StripIsoTerm {
    rows: usize,
    cols: usize,
    targets: usize,
    /// `1/d²`, the inverse mean squared diagonal.
    inv: f64,
}

impl Term for StripIsoTerm {
    fn name(&self) -> &str {
        "strip_iso"
    }

    fn eval(&self, x: &[f64], out: &mut Rows) {
        let p = |v: usize| Vec3::new(x[3 * v], x[3 * v + 1], x[3 * v + 2]);
        let w = self.inv;
        let mut e0 = [(0usize, 0.0f64); 7];
        let mut e1 = [(0usize, 0.0f64); 7];
        let mut e2 = [(0usize, 0.0f64); 13];
        for i in 0..self.rows - 1 {
            let s = self.targets + 3 * i;
            for j in 0..self.cols - 1 {
                let v0 = i * self.cols + j;
                let f = [v0, v0 + self.cols, v0 + self.cols + 1, v0 + 1];
                let a = p(f[0]) - p(f[2]);
                let b = p(f[1]) - p(f[3]);
                for d in 0..3 {
                    e0[2 * d] = (3 * f[0] + d, 2.0 * w * a[d]);
                    e0[2 * d + 1] = (3 * f[2] + d, -2.0 * w * a[d]);
                    e1[2 * d] = (3 * f[1] + d, 2.0 * w * b[d]);
                    e1[2 * d + 1] = (3 * f[3] + d, -2.0 * w * b[d]);
                    e2[4 * d] = (3 * f[0] + d, w * b[d]);
                    e2[4 * d + 1] = (3 * f[2] + d, -w * b[d]);
                    e2[4 * d + 2] = (3 * f[1] + d, w * a[d]);
                    e2[4 * d + 3] = (3 * f[3] + d, -w * a[d]);
                }
                e0[6] = (s, -w);
                e1[6] = (s + 1, -w);
                e2[12] = (s + 2, -w);
                out.push(w * (a.norm_squared() - x[s]), &e0);
                out.push(w * (b.norm_squared() - x[s + 1]), &e1);
                out.push(w * (a.dot(&b) - x[s + 2]), &e2);
            }
        }
    }
}

/// Step 3: move `g` slightly so that the quads of each strip become
/// congruent (see the module docs for the energy).
///
/// Errors: a grid with fewer than 2×2 nodes, non-finite or degenerate
/// (zero-size faces, no normal) is [`Error::Input`]; a failure of the solver
/// on a valid grid is [`Error::Numerical`].
pub fn congruent_strips(g: &Grid, o: &StripOptions) -> Result<Strips> {
    let bad = |msg: &str| Error::input("aligned grid", msg.to_string());
    if g.rows < 2 || g.cols < 2 || g.pts.len() != g.rows * g.cols {
        return Err(bad("needs at least 2×2 nodes to form one strip"));
    }
    if g.pts.iter().any(|p| !p.iter().all(|c| c.is_finite())) {
        return Err(bad("has non-finite nodes"));
    }
    let weights = [o.lambda_strip, o.lambda_close, o.epsilon];
    if weights.iter().any(|w| !w.is_finite() || *w < 0.0) {
        return Err(Error::input(
            "strip options",
            "weights must be finite and non-negative",
        ));
    }
    let norm = g.normalization();
    let m = g.normalized(&norm);
    let n = m.vertex_count();
    let strips = m.rows - 1;
    let normals = m.vertex_normals();
    if normals.iter().any(|v| !v.iter().all(|c| c.is_finite())) {
        return Err(bad(
            "has degenerate faces (no normal); resample it with a finer step",
        ));
    }
    let start = StripTargets::of_grid(&m);
    let d2 = start.s0.iter().chain(&start.s1).sum::<f64>() / (2 * strips) as f64;
    if !(d2.is_finite() && d2 > 0.0) {
        return Err(bad("has zero-size faces"));
    }

    let mut x = m.to_flat();
    for i in 0..strips {
        x.extend([start.s0[i], start.s1[i], start.g[i]]);
    }
    let iso = StripIsoTerm {
        rows: m.rows,
        cols: m.cols,
        targets: 3 * n,
        inv: 1.0 / d2,
    };
    // Foot = initial node, normal = the input's: the planes never move.
    let close = PlaneTerm::new((0..n).map(|v| (v, m.pts[v], normals[v])).collect(), 0, 0.0)
        .named("close_design");
    let near = PointTerm::new((0..n).map(|v| (v, m.pts[v])).collect(), 0);
    let terms = [
        Weighted::new(o.lambda_strip, &iso),
        Weighted::new(o.lambda_close, &close),
        Weighted::new(o.epsilon, &near),
    ];
    let mut solver = Solver::new(x.len(), &[]);
    let opts = Options {
        max_iterations: o.iterations,
        ..Options::default()
    };
    solver.minimize(&terms, &mut x, &opts)?;
    if !x.iter().all(|c| c.is_finite()) {
        return Err(Error::Numerical(
            "congruent strips: the solve left non-finite values".into(),
        ));
    }

    let moved = m.with_flat(&x[..3 * n]).map(|p| norm.inverse(p));
    let s2 = norm.scale * norm.scale;
    let t = &x[3 * n..];
    let targets = StripTargets {
        s0: (0..strips).map(|i| t[3 * i] * s2).collect(),
        s1: (0..strips).map(|i| t[3 * i + 1] * s2).collect(),
        g: (0..strips).map(|i| t[3 * i + 2] * s2).collect(),
    };
    let moved_max = g
        .pts
        .iter()
        .zip(&moved.pts)
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, f64::max);
    Ok(Strips {
        spread_before: strip_spread(g),
        spread_after: strip_spread(&moved),
        grid: moved,
        targets,
        moved_max,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lsq::jacobian_fd_error;

    fn wavy(rows: usize, cols: usize) -> Grid {
        Grid::from_fn(rows, cols, (0.0, 1.0), (0.0, 1.3), |u, v| {
            Vec3::new(u + 0.1 * v * v, v, 0.2 * (3.0 * u).sin() * (2.0 * v).cos())
        })
    }

    #[test]
    fn strip_term_jacobian() {
        let g = wavy(3, 4);
        let mut x = g.to_flat();
        x.extend([0.1, 0.2, -0.05, 0.3, 0.1, 0.0]);
        let t = StripIsoTerm {
            rows: 3,
            cols: 4,
            targets: 36,
            inv: 3.0,
        };
        assert!(jacobian_fd_error(&t, &x, 1e-6) < 1e-8);
    }

    #[test]
    fn congruent_grid_stays_put() {
        // A cylinder strip by strip is congruent already: nothing moves.
        let g = Grid::from_fn(5, 7, (0.0, 1.0), (0.0, 1.2), |u, v| {
            Vec3::new(2.0 * v.cos(), 2.0 * v.sin(), u)
        });
        assert!(strip_spread(&g) < 1e-12);
        let s = congruent_strips(&g, &StripOptions::default()).unwrap();
        assert!(s.moved_max < 1e-9, "moved {}", s.moved_max);
        assert!(s.spread_after < 1e-10);
        let t = StripTargets::of_grid(&g);
        for i in 0..t.len() {
            assert!((t.s0[i] - s.targets.s0[i]).abs() < 1e-9);
        }
    }

    #[test]
    fn bad_grids_are_input_errors() {
        let o = StripOptions::default();
        let tiny = Grid {
            rows: 1,
            cols: 3,
            pts: vec![Vec3::zeros(); 3],
        };
        assert!(matches!(
            congruent_strips(&tiny, &o),
            Err(Error::Input { .. })
        ));
        let flat = Grid::from_fn(3, 3, (0.0, 1.0), (0.0, 1.0), |_, _| Vec3::zeros());
        assert!(matches!(
            congruent_strips(&flat, &o),
            Err(Error::Input { .. })
        ));
        let mut nan = wavy(3, 3);
        nan.pts[4].x = f64::NAN;
        assert!(matches!(
            congruent_strips(&nan, &o),
            Err(Error::Input { .. })
        ));
    }
}
