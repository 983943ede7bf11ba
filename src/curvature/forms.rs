//! First and second fundamental forms of a quad grid, per vertex (paper
//! §5.2.1, the forms `I, II` whose pencil gives the conjugate directions;
//! `docs/flex.md`, step 1).
//!
//! In: a [`Grid`] of at least 4 × 4 vertices. Out: one [`Forms`] per vertex,
//! in grid order: the tangents `x_u, x_v`, the unit normal along `x_u × x_v`,
//! `I = [x_a·x_b]` and `II = [x_ab·n]`, 2 × 2 in the parameter basis.
//!
//! Parameters `(u, v) ∈ [0,1]²`: `u = i/(rows−1)` along rows, `v =
//! j/(cols−1)` along columns, as [`Grid::from_fn`] and
//! [`crate::mesh::layout::GridSurface`]. The derivatives are fourth-order
//! finite differences along the grid lines (Fornberg weights: 5 centred
//! nodes inside, the 6 end nodes near the boundary; `x_uv` the tensor
//! product of the first-derivative weights), so `I` and `II` are O(h⁴) at
//! every vertex, boundary included. Why not the C² spline's derivatives: at
//! the nodes its second derivative is `x_uu − (h²/12)·∂⁴x/∂u⁴`, O(h²), which
//! on a 33 × 33 sphere cap → spindle put λ off by 2e-4 inside and 1.1e-3 on
//! the boundary, where 1e-4 is asked.

// `!(x > t)`: a NaN fails the test, as it should.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use crate::mesh::Grid;
use crate::{Error, Result, Vec3};
use std::path::Path;

/// The fundamental forms at one vertex, in the `(u, v)` parameter basis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Forms {
    pub xu: Vec3,
    pub xv: Vec3,
    /// Unit, along `xu × xv` (so two grids with the same connectivity have
    /// normals of the same winding).
    pub normal: Vec3,
    /// `I = [[xu·xu, xu·xv], [xv·xu, xv·xv]]`.
    pub first: [[f64; 2]; 2],
    /// `II = [[xuu·n, xuv·n], [xuv·n, xvv·n]]`.
    pub second: [[f64; 2]; 2],
}

/// Tangents whose cross product is below this fraction of `|xu||xv|` are
/// parallel to rounding: no normal, no forms.
const PARALLEL: f64 = 1e-10;

/// The forms at every vertex, in grid order. `file` names the grid in
/// messages. Refuses grids smaller than 4 × 4 (a cubic through 4 nodes is
/// the least that carries a second derivative with any accuracy),
/// non-finite coordinates and vertices whose tangents are zero or parallel
/// (a collapsed or folded grid).
pub fn grid_forms(g: &Grid, file: &Path) -> Result<Vec<Forms>> {
    if g.rows < 4 || g.cols < 4 || g.pts.len() != g.rows * g.cols {
        return Err(Error::input(
            file,
            format!(
                "a {}×{} grid is too small for fundamental forms; give at least 4×4 vertices",
                g.rows, g.cols
            ),
        ));
    }
    if let Some(k) = g.pts.iter().position(|p| !p.iter().all(|x| x.is_finite())) {
        return Err(Error::input(
            file,
            format!(
                "vertex (row {}, column {}) has a non-finite coordinate; fix the mesh",
                k / g.cols + 1,
                k % g.cols + 1
            ),
        ));
    }
    let (r, c) = (g.rows, g.cols);
    let wu: Vec<Stencil> = (0..r).map(|i| stencil(i, r)).collect();
    let wv: Vec<Stencil> = (0..c).map(|j| stencil(j, c)).collect();
    // d/du = (rows − 1) d/di
    let (su, sv) = ((r - 1) as f64, (c - 1) as f64);
    let mut out = Vec::with_capacity(g.pts.len());
    for (i, a) in wu.iter().enumerate() {
        for (j, b) in wv.iter().enumerate() {
            let along_u = |k: usize| -> Vec3 {
                a.nodes
                    .iter()
                    .zip(&a.w)
                    .map(|(&ii, w)| g.at(ii, j) * w[k])
                    .sum()
            };
            let along_v = |k: usize| -> Vec3 {
                b.nodes
                    .iter()
                    .zip(&b.w)
                    .map(|(&jj, w)| g.at(i, jj) * w[k])
                    .sum()
            };
            let xu = along_u(1) * su;
            let xv = along_v(1) * sv;
            let xuu = along_u(2) * (su * su);
            let xvv = along_v(2) * (sv * sv);
            let mut xuv = Vec3::zeros();
            for (&ii, wa) in a.nodes.iter().zip(&a.w) {
                for (&jj, wb) in b.nodes.iter().zip(&b.w) {
                    xuv += g.at(ii, jj) * (wa[1] * wb[1]);
                }
            }
            xuv *= su * sv;
            let cr = xu.cross(&xv);
            let scale = xu.norm() * xv.norm();
            if !(cr.norm() > PARALLEL * scale) || !cr.norm().is_finite() {
                return Err(Error::input(
                    file,
                    format!(
                        "at vertex (row {}, column {}) the grid's tangents are zero or parallel (a collapsed or folded grid); remove repeated points or folds",
                        i + 1,
                        j + 1
                    ),
                ));
            }
            let n = cr / cr.norm();
            let (e, f, gg) = (xu.dot(&xu), xu.dot(&xv), xv.dot(&xv));
            let (l, m, nn) = (xuu.dot(&n), xuv.dot(&n), xvv.dot(&n));
            out.push(Forms {
                xu,
                xv,
                normal: n,
                first: [[e, f], [f, gg]],
                second: [[l, m], [m, nn]],
            });
        }
    }
    Ok(out)
}

/// Finite-difference weights at one node of a grid line: the nodes used and,
/// per node, the weights of the value and of the first and second
/// derivatives with respect to the index.
struct Stencil {
    nodes: Vec<usize>,
    w: Vec<[f64; 3]>,
}

/// Node `i` of a line of `n` nodes: the 5 centred nodes where they fit, else
/// the 6 nodes at that end (6, not 5, so the one-sided second derivative
/// stays O(h⁴)), or every node of a shorter line.
fn stencil(i: usize, n: usize) -> Stencil {
    let nodes: Vec<usize> = if n <= 5 {
        (0..n).collect()
    } else if i >= 2 && i + 2 < n {
        (i - 2..=i + 2).collect()
    } else if i < 2 {
        (0..6).collect()
    } else {
        (n - 6..n).collect()
    };
    let x: Vec<f64> = nodes.iter().map(|&k| k as f64 - i as f64).collect();
    Stencil {
        w: fornberg(&x),
        nodes,
    }
}

/// Fornberg's recursion (Math. Comp. 51, 1988): the weights of derivatives
/// 0, 1, 2 at 0 of the polynomial interpolating at the nodes `x`.
fn fornberg(x: &[f64]) -> Vec<[f64; 3]> {
    let n = x.len();
    let mut c = vec![[0.0f64; 3]; n];
    c[0][0] = 1.0;
    let (mut c1, mut c4) = (1.0, x[0]);
    for i in 1..n {
        let mn = i.min(2);
        let mut c2 = 1.0;
        let c5 = c4;
        c4 = x[i];
        for j in 0..i {
            let c3 = x[i] - x[j];
            c2 *= c3;
            if j == i - 1 {
                for k in (1..=mn).rev() {
                    c[i][k] = c1 * (k as f64 * c[i - 1][k - 1] - c5 * c[i - 1][k]) / c2;
                }
                c[i][0] = -c1 * c5 * c[i - 1][0] / c2;
            }
            for k in (1..=mn).rev() {
                c[j][k] = (c4 * c[j][k] - k as f64 * c[j][k - 1]) / c3;
            }
            c[j][0] = c4 * c[j][0] / c3;
        }
        c1 = c2;
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_are_the_textbook_ones() {
        let w = fornberg(&[-2.0, -1.0, 0.0, 1.0, 2.0]);
        let d1 = [1.0 / 12.0, -2.0 / 3.0, 0.0, 2.0 / 3.0, -1.0 / 12.0];
        let d2 = [-1.0 / 12.0, 4.0 / 3.0, -5.0 / 2.0, 4.0 / 3.0, -1.0 / 12.0];
        for k in 0..5 {
            assert!((w[k][1] - d1[k]).abs() < 1e-15, "{w:?}");
            assert!((w[k][2] - d2[k]).abs() < 1e-14, "{w:?}");
        }
        // one-sided at the end of a line: exact on quintics
        let s = stencil(0, 10);
        let f = |t: f64| t.powi(5) - 2.0 * t.powi(3) + t;
        let d1: f64 = s
            .nodes
            .iter()
            .zip(&s.w)
            .map(|(&k, w)| w[1] * f(k as f64))
            .sum();
        let d2: f64 = s
            .nodes
            .iter()
            .zip(&s.w)
            .map(|(&k, w)| w[2] * f(k as f64))
            .sum();
        assert!((d1 - 1.0).abs() < 1e-12 && d2.abs() < 1e-12, "{d1} {d2}");
    }

    #[test]
    fn refuses_small_and_non_finite_grids() {
        let p = Path::new("g");
        let g = Grid::from_fn(3, 5, (0.0, 1.0), (0.0, 1.0), |u, v| Vec3::new(u, v, u * v));
        assert!(grid_forms(&g, p).is_err());
        let mut g = Grid::from_fn(5, 5, (0.0, 1.0), (0.0, 1.0), |u, v| Vec3::new(u, v, u * v));
        g.pts[7].z = f64::NAN;
        assert!(grid_forms(&g, p).is_err());
        let g = Grid::from_fn(5, 5, (0.0, 1.0), (0.0, 1.0), |u, _| Vec3::new(u, 0.0, 0.0));
        assert!(grid_forms(&g, p).is_err());
        // z = uv: II = [[0, 1], [1, 0]]/|n|-scaled, exact
        let g = Grid::from_fn(6, 6, (0.0, 1.0), (0.0, 1.0), |u, v| Vec3::new(u, v, u * v));
        let f = grid_forms(&g, p).unwrap();
        let k = g.idx(2, 3);
        let (u, v): (f64, f64) = (0.4, 0.6);
        let w = (1.0 + u * u + v * v).sqrt();
        assert!((f[k].second[0][1] - 1.0 / w).abs() < 1e-12);
        assert!(f[k].second[0][0].abs() < 1e-12 && f[k].second[1][1].abs() < 1e-12);
    }
}
