//! A given planar-quad net flexed along its own flexion (`isopanel flex
//! --net NET.obj --steps T`; paper §5.2.1, `docs/flex.md`).
//!
//! In: a planar-quad grid `net`, the number of steps `T`, the `amount` (the
//! largest displacement of `M_T` over the bounding-box diagonal) and
//! [`FlexOptions`]. Out: the [`FlexPath`] `M_0 = net, M_1 … M_T`.
//!
//! The flexion's tangent is the right singular vector of `σ₇` of the
//! rigidity-and-planarity Jacobian ([`smallest_singular`]), taken from the
//! span of the 7 smallest and made orthogonal to the 6 rigid motions (the
//! 7 near-zero values of a flexible net are degenerate, so any single
//! vector mixes in rigid motions). The infinitesimal rigid motion it has
//! on the centre face is removed, so that face stays put: it is the
//! anchor [`solve_path`] fixes. Positions start on the tangent line,
//! `M_k = M_0 + (k/T)·s·d`, and are pushed by a drive on the vertex that
//! moves most, `⟨M_k − M_0, d_v/|d_v|⟩ = (k/T)·s·|d_v|`. A net that is not
//! flexible keeps a large residual: that is the answer, not an error.

use nalgebra::{DMatrix, DVector, Matrix3};

use crate::flex::metrics::{mean_edge, planarity, smallest_singular};
use crate::flex::solve::{solve_path, Drive, FlexOptions, FlexPath, FlexProblem};
use crate::mesh::Grid;
use crate::{Error, Result, Vec3};

/// Largest planarity (diagonal-line distance over the mean edge) a net may
/// have to be flexed: the flexion assumes planar faces.
pub const PLANARITY_LIMIT: f64 = 1e-6;

/// Flex `net` along its own flexion in `steps` steps (see the module docs).
///
/// Errors ([`Error::Input`]): fewer than 3×3 vertices, non-finite or
/// degenerate vertices, faces not planar (planarity above
/// [`PLANARITY_LIMIT`]), `steps = 0`, `amount` not in `(0, 1]`.
pub fn own_flexion(net: &Grid, steps: usize, amount: f64, o: &FlexOptions) -> Result<FlexPath> {
    let bad = |m: String| Err(Error::input("flex net", m));
    if net.rows < 3 || net.cols < 3 || net.pts.len() != net.rows * net.cols {
        return bad("needs a grid of at least 3×3 vertices".into());
    }
    if !net.pts.iter().all(|p| p.iter().all(|c| c.is_finite())) {
        return bad("has non-finite vertices".into());
    }
    if steps == 0 || steps > 10_000 {
        return bad(format!("--steps must be between 1 and 10000, got {steps}"));
    }
    if !(amount > 0.0 && amount <= 1.0) {
        return bad(format!(
            "the amount must be in (0, 1] of the bounding-box diagonal, got {amount}"
        ));
    }
    let norm = net.normalization();
    let m = net.normalized(&norm);
    let e = mean_edge(&m);
    let shortest = m
        .edges()
        .iter()
        .map(|&(a, b)| (m.pts[a] - m.pts[b]).norm())
        .fold(f64::INFINITY, f64::min);
    if !(e > 0.0 && shortest > 1e-9 * e) {
        return bad("has zero-length edges; remove degenerate faces".into());
    }
    let pmax = planarity(&m).1;
    if pmax.is_nan() || pmax > PLANARITY_LIMIT {
        return bad(format!(
            "faces are not planar (planarity max {pmax:.3e} > {PLANARITY_LIMIT:e}); \
             make a planar-quad net first (isopanel flex PHI.obj PHI2.obj)"
        ));
    }

    let n = m.vertex_count();
    let sing = smallest_singular(&m, 7)?;
    let d = flex_tangent(&m, &sing.vectors)?;
    let d = pin_centre_face(&m, d)?;
    let disp = |v: usize| Vec3::new(d[3 * v], d[3 * v + 1], d[3 * v + 2]);
    let (vmax, dmax) =
        (0..n)
            .map(|v| (v, disp(v).norm()))
            .fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
    if dmax.is_nan() || dmax <= 0.0 {
        return Err(Error::Numerical("flex tangent vanished".into()));
    }
    let s = amount / dmax;
    let init: Vec<Grid> = std::iter::once(net.clone())
        .chain((1..=steps).map(|k| {
            let t = s * k as f64 / steps as f64;
            let pts = (0..n).map(|v| norm.inverse(&(m.pts[v] + t * disp(v))));
            Grid {
                rows: m.rows,
                cols: m.cols,
                pts: pts.collect(),
            }
        }))
        .collect();
    let mut direction = vec![0.0; 3 * n];
    let u = disp(vmax) / dmax;
    direction[3 * vmax..3 * vmax + 3].copy_from_slice(u.as_slice());
    let drive = Drive {
        direction,
        amounts: (1..=steps)
            .map(|k| s * dmax * norm.scale * k as f64 / steps as f64)
            .collect(),
    };
    solve_path(
        &FlexProblem {
            init: &init,
            start_planes: None,
            end_planes: None,
            fix_first: true,
            drive: Some(&drive),
        },
        o,
    )
}

/// The 6 rigid motions at `g`'s vertices, orthonormal columns (`3n × 6`).
fn rigid_motions(g: &Grid) -> DMatrix<f64> {
    let n = g.vertex_count();
    let c = g.pts.iter().sum::<Vec3>() / n as f64;
    let mut r = DMatrix::zeros(3 * n, 6);
    for v in 0..n {
        let p = g.pts[v] - c;
        for a in 0..3 {
            r[(3 * v + a, a)] = 1.0;
            let w = Vec3::ith(a, 1.0).cross(&p);
            for b in 0..3 {
                r[(3 * v + b, 3 + a)] = w[b];
            }
        }
    }
    r.qr().q()
}

/// The unit direction in the span of `vectors` farthest from the rigid
/// motions, with its largest entry positive (a deterministic sign).
fn flex_tangent(g: &Grid, vectors: &[Vec<f64>]) -> Result<Vec<f64>> {
    let nv = 3 * g.vertex_count();
    let r = rigid_motions(g);
    let mut v = DMatrix::zeros(nv, vectors.len());
    for (c, w) in vectors.iter().enumerate() {
        v.column_mut(c).copy_from_slice(w);
    }
    let p = &v - &r * (r.transpose() * &v);
    let svd = p.svd(true, false);
    let u = svd
        .u
        .ok_or_else(|| Error::Numerical("flex tangent SVD failed".into()))?;
    let best = (0..svd.singular_values.len())
        .max_by(|&a, &b| svd.singular_values[a].total_cmp(&svd.singular_values[b]))
        .unwrap_or(0);
    let mut d: Vec<f64> = u.column(best).iter().copied().collect();
    let big = (0..nv)
        .max_by(|&a, &b| d[a].abs().total_cmp(&d[b].abs()))
        .unwrap_or(0);
    if d[big] < 0.0 {
        d.iter_mut().for_each(|x| *x = -*x);
    }
    Ok(d)
}

/// `d` minus the infinitesimal rigid motion `ω × p + t` that fits it best on
/// the centre face, so that this face does not move to first order.
fn pin_centre_face(g: &Grid, mut d: Vec<f64>) -> Result<Vec<f64>> {
    let f = g.face((g.rows - 1) / 2, (g.cols - 1) / 2);
    let mut a = DMatrix::zeros(12, 6);
    let mut b = DVector::zeros(12);
    for (q, &v) in f.iter().enumerate() {
        let p = g.pts[v];
        // ω × p = −[p]× ω.
        let px = Matrix3::new(0.0, -p.z, p.y, p.z, 0.0, -p.x, -p.y, p.x, 0.0);
        for i in 0..3 {
            for j in 0..3 {
                a[(3 * q + i, j)] = -px[(i, j)];
            }
            a[(3 * q + i, 3 + i)] = 1.0;
            b[3 * q + i] = d[3 * v + i];
        }
    }
    let sol = a
        .svd(true, true)
        .solve(&b, 1e-12)
        .map_err(|e| Error::Numerical(format!("flex anchor fit: {e}")))?;
    let (w, t) = (
        Vec3::new(sol[0], sol[1], sol[2]),
        Vec3::new(sol[3], sol[4], sol[5]),
    );
    for v in 0..g.vertex_count() {
        let m = w.cross(&g.pts[v]) + t;
        for i in 0..3 {
            d[3 * v + i] -= m[i];
        }
    }
    Ok(d)
}
