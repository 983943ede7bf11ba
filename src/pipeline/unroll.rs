//! The exact unrolling of a flat panel (`docs/design.md`,
//! "Fabrication outputs": a panel on the plane mold *is* its cut pattern).
//!
//! In: the registration of a panel onto the plane mold (design side `M`, its
//! bent copy `M'` near the plane), the panel as laid out (`M₀`) and a
//! [`Flattener`]. Out: the fit with `(M, M')` replaced by `M₀` and its
//! least-distortion flattening — exact, to working precision, for a
//! developable panel — laid into the plane mold where the registration put
//! `M'` (a rigid motion in the plane, 2-D Kabsch), when that is more
//! isometric than the registration's pair.
//!
//! Algorithm 1 stops once its steps are small (L-err ~1e-7..1e-6 on the
//! vault); the flattening runs the isometry to convergence with `M` fixed, so
//! the cut outline of a developable panel matches the design's edge lengths
//! to ~1e-12.

use crate::fabricate::flatten::{signed_area, FlattenOptions, Flattener};
use crate::mesh::Grid;
use crate::registration::metrics::fit_metrics;
use crate::registration::{DesignSurface, PanelFit};
use crate::Vec3;

/// The more isometric (by L-err) of the registration's `(M, M')` and the
/// design panel as laid out with its unrolling `(M₀, flat M₀)` — exact for
/// a developable panel, and on the design surface.
pub fn unroll_on_plane(
    fit: &PanelFit,
    original: &Grid,
    flattener: &mut Flattener,
    design: &dyn DesignSurface,
) -> PanelFit {
    let unrolled = |m: &Grid, flattener: &mut Flattener| -> Option<PanelFit> {
        let flat = flattener.flatten(m, &FlattenOptions::default()).ok()?.flat;
        let on_mold = lay_into_plane(fit, &flat);
        let dist = |_: usize, q: &Vec3| design.distance(q);
        let r = &fit.metrics;
        let metrics = fit_metrics(m, &on_mold, &fit.mold, &dist, r.iterations, r.converged);
        Some(PanelFit {
            design: m.clone(),
            on_mold,
            metrics,
            ..fit.clone()
        })
    };
    unrolled(original, flattener)
        .filter(|c| c.metrics.l_err < fit.metrics.l_err)
        .unwrap_or_else(|| fit.clone())
}

/// A flat pattern moved rigidly in the plane mold onto where the
/// registration left `M'` (mirrored first if it is wound the other way).
fn lay_into_plane(fit: &PanelFit, flat: &Grid) -> Grid {
    let target: Vec<[f64; 2]> = fit
        .on_mold
        .pts
        .iter()
        .map(|p| {
            let q = fit.mold.to_canonical(p);
            [q.x, q.y]
        })
        .collect();
    let mut source: Vec<[f64; 2]> = flat.pts.iter().map(|p| [p.x, p.y]).collect();
    let loop_area = |pts: &[[f64; 2]]| {
        let b: Vec<[f64; 2]> = flat.boundary_loop().iter().map(|&k| pts[k]).collect();
        signed_area(&b)
    };
    if loop_area(&source) * loop_area(&target) < 0.0 {
        for p in &mut source {
            p[1] = -p[1];
        }
    }
    let placed = kabsch_2d(&source, &target);
    fit.on_mold.with_flat(
        &placed
            .iter()
            .flat_map(|q| {
                let w = fit.mold.to_world(&Vec3::new(q[0], q[1], 0.0));
                [w.x, w.y, w.z]
            })
            .collect::<Vec<f64>>(),
    )
}

/// `source` moved by the rotation and translation that best fit it to
/// `target` in the least-squares sense.
fn kabsch_2d(source: &[[f64; 2]], target: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let n = source.len() as f64;
    let mean = |pts: &[[f64; 2]]| {
        let s = pts
            .iter()
            .fold([0.0, 0.0], |a, p| [a[0] + p[0], a[1] + p[1]]);
        [s[0] / n, s[1] / n]
    };
    let (ca, cb) = (mean(source), mean(target));
    let (mut h00, mut h01, mut h10, mut h11) = (0.0, 0.0, 0.0, 0.0);
    for (a, b) in source.iter().zip(target) {
        let (ax, ay) = (a[0] - ca[0], a[1] - ca[1]);
        let (bx, by) = (b[0] - cb[0], b[1] - cb[1]);
        h00 += ax * bx;
        h01 += ax * by;
        h10 += ay * bx;
        h11 += ay * by;
    }
    let th = (h01 - h10).atan2(h00 + h11);
    let (c, s) = (th.cos(), th.sin());
    source
        .iter()
        .map(|a| {
            let (ax, ay) = (a[0] - ca[0], a[1] - ca[1]);
            [c * ax - s * ay + cb[0], s * ax + c * ay + cb[1]]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kabsch_recovers_a_rigid_motion() {
        let src: Vec<[f64; 2]> = (0..20)
            .map(|k| [(k as f64 * 0.7).sin() * 3.0, k as f64 * 0.2])
            .collect();
        let (c, s) = (0.3f64.cos(), 0.3f64.sin());
        let dst: Vec<[f64; 2]> = src
            .iter()
            .map(|p| [c * p[0] - s * p[1] + 5.0, s * p[0] + c * p[1] - 2.0])
            .collect();
        for (a, b) in kabsch_2d(&src, &dst).iter().zip(&dst) {
            assert!((a[0] - b[0]).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-12);
        }
    }
}
