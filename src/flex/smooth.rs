//! Step 3a of flexible planar-quad meshes (paper §5.2.1; `docs/flex.md`):
//! one family of conjugate directions smoothed by angle doubling, weighted
//! by confidence, and given one consistent sign over the grid.
//!
//! In: the grid Φ, one direction per vertex in the parameter plane
//! `[du, dv]` (`u = i/(rows−1)` along rows, `v = j/(cols−1)` along columns;
//! sign arbitrary; zero or non-finite = no direction), a confidence weight
//! per vertex (`|λ₂ − λ₁|`, docs/flex.md, step 2) and a smoothing strength `μ`.
//! Out: one direction per vertex, `[du, dv]` with `du x_u + dv x_v` a unit
//! 3-D vector, smooth and with one sign.
//!
//! 1. Each direction as a unit 3-D tangent `ξ = du x_u + dv x_v` (central
//!    differences of the grid, second-order one-sided at its border) in the orthonormal
//!    frame `e₁ = x_u/|x_u|`, `e₂ ⟂ e₁` in the span of `x_u, x_v`, and
//!    doubled: `z⁰ = (ξ₁ + i ξ₂)²/|ξ|²`. Why a 3-D frame and not the
//!    parameter plane: angles (the noise, the 0.1° the net needs, the
//!    weights' meaning) are 3-D angles whatever the parametrization's shear
//!    and stretch, and the frame turns smoothly with the grid (its implied
//!    connection keeps `x_u` parallel), so a smooth family stays smooth in
//!    it. Doubling makes `ξ` and `−ξ` the same `z`: the input's signs do not
//!    matter.
//! 2. One linear least-squares solve over `z` (real and imaginary parts per
//!    vertex) on the shared engine's linear terms (`crate::lsq::sparse`):
//!    `min Σ_v w_v |z_v − z⁰_v|² + μ Σ_triples |z_a − 2z_b + z_c|²`, over
//!    consecutive vertex triples along rows and columns, weights scaled to
//!    a largest of 1 so that `μ` means the same for any confidence unit.
//!    Low-confidence vertices take their neighbours' directions. Why second
//!    differences and not edge differences `|z_a − z_b|²`: those pull a
//!    low-confidence vertex to the mean of its neighbours, which on the
//!    border is one-sided, an error of `h|∇z|` (measured: 0.55° on the test
//!    family at 33², against 0.1° wanted); second differences extrapolate
//!    linearly, exact for a linear `z` in the border as inside, and their
//!    bias on a smooth family is `O(μ h⁴)` instead of `O(μ h²)`.
//! 3. Back to a direction, `arg z / 2`, and one sign by propagation: a
//!    breadth-first walk from vertex 0 (neighbours up, down, left, right)
//!    gives each vertex the sign that agrees with the sum of its signed
//!    neighbours; vertex 0 points to increasing `u` (`ξ·x_u > 0`, or `ξ·x_v
//!    > 0` when `ξ ⟂ x_u`). Deterministic.
//!
//! Refusals (`Error::Input` naming `file`): mismatched sizes, non-finite
//! points, weights or strength, negative weights or strength, a degenerate
//! grid (`x_u ∥ x_v`), no vertex with a direction and a positive weight,
//! too few such vertices to fix the rest (zero strength with a vertex
//! left without a direction; fewer than four not on one grid line), and a
//! smoothed family
//! that cancels somewhere (`|z| < 0.05`: a singularity of the field, where
//! no net without singularities exists).

use std::collections::VecDeque;
use std::path::Path;

use faer::sparse::SparseColMat;

use crate::lsq::sparse::{normal_matrix, SpdFactor};
use crate::lsq::{Rows, Term, Weighted};
use crate::mesh::Grid;
use crate::{Error, Result, Vec3};

/// Smallest `|z|` after smoothing accepted: below it the doubled
/// directions around the vertex cancel (a singularity).
pub const MIN_COHERENCE: f64 = 0.05;

/// The family smoothed and signed (module docs); messages name `file`.
pub fn smooth_family(
    g: &Grid,
    dirs: &[[f64; 2]],
    weights: &[f64],
    strength: f64,
    file: &Path,
) -> Result<Vec<[f64; 2]>> {
    let n = check_grid(g, file)?;
    if dirs.len() != n || weights.len() != n {
        return Err(Error::input(
            file,
            format!(
                "{} directions and {} weights for a grid of {n} vertices; give one of each per \
                 vertex",
                dirs.len(),
                weights.len()
            ),
        ));
    }
    if !(strength >= 0.0 && strength.is_finite()) {
        return Err(Error::input(
            file,
            format!("the smoothing strength {strength} must be finite and not negative"),
        ));
    }
    if let Some(k) = weights.iter().position(|w| !(*w >= 0.0 && w.is_finite())) {
        return Err(Error::input(
            file,
            format!(
                "the confidence weight of vertex {} is {}; weights must be finite and not \
                 negative",
                k + 1,
                weights[k]
            ),
        ));
    }
    let tan = grid_tangents(g);
    let frames = frames(&tan, file)?;

    // 1. doubled directions; a missing direction carries no weight
    let mut z0 = vec![[0.0; 2]; n];
    let mut w = vec![0.0; n];
    for v in 0..n {
        let [du, dv] = dirs[v];
        let x = du * tan[v][0] + dv * tan[v][1];
        let (c, s) = (x.dot(&frames[v][0]), x.dot(&frames[v][1]));
        let r2 = c * c + s * s;
        if r2 > 0.0 && r2.is_finite() {
            z0[v] = [(c * c - s * s) / r2, 2.0 * c * s / r2];
            w[v] = weights[v];
        }
    }
    let wmax = w.iter().fold(0.0f64, |a, &b| a.max(b));
    if wmax <= 0.0 {
        return Err(Error::input(
            file,
            "the direction family vanishes: no vertex has a direction with a positive \
             confidence; check that the two surfaces are not congruent (II′ ∝ II everywhere)",
        ));
    }
    w.iter_mut().for_each(|x| *x /= wmax);

    // 2. one linear least-squares solve on the engine's terms
    let data = DataTerm { w: &w, z0: &z0 };
    let triples = SecondDifferenceTerm {
        triples: g.triples(),
    };
    let terms = [Weighted::new(1.0, &data), Weighted::new(strength, &triples)];
    let z = solve_linear(&terms, 2 * n).map_err(|_| {
        Error::input(
            file,
            "too few vertices have a direction with a positive confidence to fix the others \
             (with a zero smoothing strength every vertex needs one; with a positive strength \
             at least four not on one grid line); give a positive smoothing strength, or \
             directions at more vertices",
        )
    })?;

    // 3. halve the angle, check coherence, sign by propagation
    let mut xi = Vec::with_capacity(n);
    for v in 0..n {
        let (re, im) = (z[2 * v], z[2 * v + 1]);
        let r = re.hypot(im);
        if r.is_nan() || r < MIN_COHERENCE {
            return Err(Error::input(
                file,
                format!(
                    "the direction family cancels at vertex (row {}, column {}) after smoothing \
                     (coherence {r:.3} < {MIN_COHERENCE}): the field has a singularity there, \
                     and a net without singularities cannot follow it; use a piece without \
                     umbilic-like points",
                    v / g.cols + 1,
                    v % g.cols + 1
                ),
            ));
        }
        let th = 0.5 * im.atan2(re);
        xi.push(th.cos() * frames[v][0] + th.sin() * frames[v][1]);
    }
    propagate_signs(g, &tan, &mut xi);
    Ok(to_parameter_plane(&tan, &xi))
}

/// The directions `dirs` (parameter plane, as [`smooth_family`]) with one
/// consistent sign over the grid and unit 3-D length, unsmoothed — for a
/// family that is smooth already but signed at random. Zero or non-finite
/// directions are refused.
pub fn consistent_signs(g: &Grid, dirs: &[[f64; 2]], file: &Path) -> Result<Vec<[f64; 2]>> {
    let n = check_grid(g, file)?;
    if dirs.len() != n {
        return Err(Error::input(
            file,
            format!(
                "{} directions for a grid of {n} vertices; give one per vertex",
                dirs.len()
            ),
        ));
    }
    let tan = grid_tangents(g);
    frames(&tan, file)?;
    let mut xi = Vec::with_capacity(n);
    for v in 0..n {
        let x = dirs[v][0] * tan[v][0] + dirs[v][1] * tan[v][1];
        let l = x.norm();
        if !(l > 0.0 && l.is_finite()) {
            return Err(Error::input(
                file,
                format!(
                    "the direction family vanishes at vertex (row {}, column {}); give a nonzero \
                     finite direction at every vertex",
                    v / g.cols + 1,
                    v % g.cols + 1
                ),
            ));
        }
        xi.push(x / l);
    }
    propagate_signs(g, &tan, &mut xi);
    Ok(to_parameter_plane(&tan, &xi))
}

/// Tangents `[x_u, x_v]` per vertex in the unit-square parameters, by
/// central differences, second-order one-sided ones on the border (so that
/// the frames, and a smooth family's `z` in them, stay smooth up to the
/// border, where the second differences of step 2 would see a kink).
pub(crate) fn grid_tangents(g: &Grid) -> Vec<[Vec3; 2]> {
    let (r, c) = (g.rows, g.cols);
    // derivative along a line of n points p(0..n) at k, step 1/(n−1)
    let d = |p: &dyn Fn(usize) -> Vec3, k: usize, n: usize| -> Vec3 {
        let s = (n - 1) as f64;
        if n == 2 {
            (p(1) - p(0)) * s
        } else if k == 0 {
            (p(1) * 4.0 - p(0) * 3.0 - p(2)) * (0.5 * s)
        } else if k == n - 1 {
            (p(n - 1) * 3.0 - p(n - 2) * 4.0 + p(n - 3)) * (0.5 * s)
        } else {
            (p(k + 1) - p(k - 1)) * (0.5 * s)
        }
    };
    let mut out = Vec::with_capacity(r * c);
    for i in 0..r {
        for j in 0..c {
            out.push([d(&|a| g.at(a, j), i, r), d(&|b| g.at(i, b), j, c)]);
        }
    }
    out
}

/// A grid of at least 2 × 2 finite points; its vertex count.
fn check_grid(g: &Grid, file: &Path) -> Result<usize> {
    let n = g.pts.len();
    if g.rows < 2 || g.cols < 2 || n != g.rows * g.cols {
        return Err(Error::input(
            file,
            format!(
                "a grid of {} × {} vertices holding {n} points; give a grid of at least 2 × 2",
                g.rows, g.cols
            ),
        ));
    }
    if g.pts.iter().any(|p| !p.iter().all(|x| x.is_finite())) {
        return Err(Error::input(
            file,
            "non-finite vertex coordinates; fix the export",
        ));
    }
    Ok(n)
}

/// The orthonormal frames `[e₁, e₂]` of the module docs.
fn frames(tan: &[[Vec3; 2]], file: &Path) -> Result<Vec<[Vec3; 2]>> {
    tan.iter()
        .enumerate()
        .map(|(v, [xu, xv])| {
            let lu = xu.norm();
            let e1 = xu / lu;
            let q = xv - e1 * xv.dot(&e1);
            let lq = q.norm();
            if !(lu > 0.0 && lq > 1e-9 * xv.norm()) {
                return Err(Error::input(
                    file,
                    format!(
                        "the grid is degenerate at vertex {} (repeated points, or rows along \
                         columns): it has no tangent plane there; remove duplicate rows or \
                         columns",
                        v + 1
                    ),
                ));
            }
            Ok([e1, q / lq])
        })
        .collect()
}

/// One sign over the grid by breadth-first propagation (module docs, 3).
fn propagate_signs(g: &Grid, tan: &[[Vec3; 2]], xi: &mut [Vec3]) {
    let (r, c) = (g.rows, g.cols);
    let first = xi[0];
    let flip0 = {
        let (a, b) = (first.dot(&tan[0][0]), first.dot(&tan[0][1]));
        a < 0.0 || (a == 0.0 && b < 0.0)
    };
    if flip0 {
        xi[0] = -xi[0];
    }
    let mut done = vec![false; r * c];
    done[0] = true;
    let mut queue = VecDeque::from([0usize]);
    let neighbours = |v: usize| {
        let (i, j) = (v / c, v % c);
        let mut nb = [usize::MAX; 4];
        if i > 0 {
            nb[0] = v - c;
        }
        if i + 1 < r {
            nb[1] = v + c;
        }
        if j > 0 {
            nb[2] = v - 1;
        }
        if j + 1 < c {
            nb[3] = v + 1;
        }
        nb
    };
    while let Some(v) = queue.pop_front() {
        for u in neighbours(v) {
            if u == usize::MAX || done[u] {
                continue;
            }
            let sum: Vec3 = neighbours(u)
                .into_iter()
                .filter(|&w| w != usize::MAX && done[w])
                .map(|w| xi[w])
                .sum();
            if xi[u].dot(&sum) < 0.0 {
                xi[u] = -xi[u];
            }
            done[u] = true;
            queue.push_back(u);
        }
    }
}

/// Unit 3-D tangents back to `[du, dv]` with `du x_u + dv x_v = ξ`.
fn to_parameter_plane(tan: &[[Vec3; 2]], xi: &[Vec3]) -> Vec<[f64; 2]> {
    tan.iter()
        .zip(xi)
        .map(|([xu, xv], x)| {
            let (e, f, gg) = (xu.dot(xu), xu.dot(xv), xv.dot(xv));
            let (a, b) = (x.dot(xu), x.dot(xv));
            let det = e * gg - f * f;
            [(gg * a - f * b) / det, (e * b - f * a) / det]
        })
        .collect()
}

/// `√w_v (z_v − z⁰_v)`, real and imaginary parts (variables `2v`, `2v+1`).
struct DataTerm<'a> {
    w: &'a [f64],
    z0: &'a [[f64; 2]],
}

impl Term for DataTerm<'_> {
    fn name(&self) -> &str {
        "direction_data"
    }
    fn eval(&self, x: &[f64], out: &mut Rows) {
        for (v, (&w, z0)) in self.w.iter().zip(self.z0).enumerate() {
            let s = w.sqrt();
            for k in 0..2 {
                out.push(s * (x[2 * v + k] - z0[k]), &[(2 * v + k, s)]);
            }
        }
    }
}

/// `z_a − 2 z_b + z_c` over consecutive triples, both parts.
struct SecondDifferenceTerm {
    triples: Vec<[usize; 3]>,
}

impl Term for SecondDifferenceTerm {
    fn name(&self) -> &str {
        "direction_smooth"
    }
    fn eval(&self, x: &[f64], out: &mut Rows) {
        for &[a, b, c] in &self.triples {
            for k in 0..2 {
                let (a, b, c) = (2 * a + k, 2 * b + k, 2 * c + k);
                out.push(x[a] - 2.0 * x[b] + x[c], &[(a, 1.0), (b, -2.0), (c, 1.0)]);
            }
        }
    }
}

/// The minimizer of `Σ λ_t ‖r_t(x)‖²` for linear (affine) terms: the
/// normal equations `(Σ λ JᵀJ) x = −Σ λ Jᵀ r(0)`, one sparse Cholesky.
fn solve_linear(terms: &[Weighted], n_vars: usize) -> Result<Vec<f64>> {
    let k: SparseColMat<usize, f64> = normal_matrix(terms, n_vars);
    let zero = vec![0.0; n_vars];
    let mut rhs = vec![0.0; n_vars];
    let mut rows = Rows::new();
    for t in terms {
        rows.clear();
        t.term.eval(&zero, &mut rows);
        for r in 0..rows.len() {
            let res = rows.residuals()[r];
            let (cols, vals) = rows.row(r);
            for (&c, &v) in cols.iter().zip(vals) {
                rhs[c] -= t.weight * v * res;
            }
        }
    }
    let f = SpdFactor::new(&k)?;
    f.solve_in_place(&mut rhs);
    Ok(rhs)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_inputs_are_input_errors() {
        let g = Grid::from_fn(4, 5, (0.0, 1.0), (0.0, 1.0), |x, y| Vec3::new(x, y, 0.0));
        let n = g.vertex_count();
        let d = vec![[1.0, 0.0]; n];
        let w = vec![1.0; n];
        let f = Path::new("t.obj");
        let mut holes = w.clone();
        holes[3] = 0.0;
        let flat = Grid::from_fn(4, 5, (0.0, 1.0), (0.0, 1.0), |x, _| Vec3::new(x, 0.0, 0.0));
        let mut nan = w.clone();
        nan[2] = f64::NAN;
        // a vortex: the doubled directions cancel at its centre
        let c = Grid::from_fn(9, 9, (-1.0, 1.0), (-1.0, 1.0), |x, y| Vec3::new(x, y, 0.0));
        let vortex: Vec<[f64; 2]> = c.pts.iter().map(|p| [-p.y, p.x]).collect();
        for e in [
            smooth_family(&g, &d[1..], &w, 1.0, f).unwrap_err(),
            smooth_family(&g, &d, &w[1..], 1.0, f).unwrap_err(),
            smooth_family(&g, &d, &w, -1.0, f).unwrap_err(),
            smooth_family(&g, &d, &nan, 1.0, f).unwrap_err(),
            smooth_family(&g, &d, &vec![0.0; n], 1.0, f).unwrap_err(),
            smooth_family(&g, &vec![[0.0, 0.0]; n], &w, 1.0, f).unwrap_err(),
            smooth_family(&g, &d, &holes, 0.0, f).unwrap_err(),
            smooth_family(&flat, &d, &w, 1.0, f).unwrap_err(),
            smooth_family(&c, &vortex, &vec![1.0; 81], 1.0, f).unwrap_err(),
            consistent_signs(&g, &vec![[f64::NAN, 0.0]; n], f).unwrap_err(),
        ] {
            assert_eq!(e.exit_code(), 2, "{e}");
        }
        // a direction missing where the strength fills it in is fine
        let s = smooth_family(&g, &d, &holes, 0.1, f).expect("filled in");
        assert!(
            (s[3][0] - 1.0).abs() < 1e-12 && s[3][1].abs() < 1e-12,
            "{:?}",
            s[3]
        );
    }
}
