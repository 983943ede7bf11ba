//! Per-panel registration metrics (paper Fig. 17; `docs/design.md`,
//! "The report").
//!
//! In: the design-side panel `M`, the on-mold panel `M'` (model units), the
//! placed mold, the distance of a point to the design surface, and the
//! optimizer's iteration count and convergence flag.
//! Out: [`FitMetrics`] — δ_panel (`M` to the design surface) and δ_mold
//! (`M'` to the mold), max and mean of the absolute vertex distances, in
//! model units and divided by the panel's bounding-box diagonal (the
//! paper's normalization); `L-err = ‖L' − L‖₂ / ‖L‖₂` over edge lengths; the
//! largest relative face-diagonal error.

use crate::isometry::metrics::{diag_err, l_err};
use crate::mesh::Grid;
use crate::molds::PlacedMold;
use crate::Vec3;

/// Quality of one registered panel.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FitMetrics {
    /// `M` to the design surface, model units.
    pub delta_panel_max: f64,
    pub delta_panel_avg: f64,
    /// `M'` to the mold, model units.
    pub delta_mold_max: f64,
    pub delta_mold_avg: f64,
    /// The same divided by the panel's bounding-box diagonal.
    pub delta_panel_max_rel: f64,
    pub delta_panel_avg_rel: f64,
    pub delta_mold_max_rel: f64,
    pub delta_mold_avg_rel: f64,
    /// `‖L' − L‖₂ / ‖L‖₂` over the edge lengths of `M` and `M'`.
    pub l_err: f64,
    /// Largest relative length error of a face diagonal.
    pub diag_err: f64,
    /// Outer iterations of Algorithm 1.
    pub iterations: usize,
    pub converged: bool,
}

/// `(max, mean)` of `|d|`.
fn max_avg(d: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut mx, mut sum, mut n) = (0.0f64, 0.0, 0usize);
    for v in d {
        mx = mx.max(v.abs());
        sum += v.abs();
        n += 1;
    }
    (mx, if n > 0 { sum / n as f64 } else { 0.0 })
}

/// The metrics of a fit; `design_distance(k, p)` is the distance of vertex
/// `k` of the design-side panel, at `p`, to the design surface.
pub fn fit_metrics(
    design: &Grid,
    on_mold: &Grid,
    mold: &PlacedMold,
    design_distance: &dyn Fn(usize, &Vec3) -> f64,
    iterations: usize,
    converged: bool,
) -> FitMetrics {
    let (pmax, pavg) = max_avg(
        design
            .pts
            .iter()
            .enumerate()
            .map(|(k, p)| design_distance(k, p)),
    );
    let (mmax, mavg) = max_avg(on_mold.pts.iter().map(|p| mold.closest(p).signed_distance));
    let diag = design.bbox_diagonal();
    let rel = |v: f64| if diag > 0.0 { v / diag } else { v };
    FitMetrics {
        delta_panel_max: pmax,
        delta_panel_avg: pavg,
        delta_mold_max: mmax,
        delta_mold_avg: mavg,
        delta_panel_max_rel: rel(pmax),
        delta_panel_avg_rel: rel(pavg),
        delta_mold_max_rel: rel(mmax),
        delta_mold_avg_rel: rel(mavg),
        l_err: l_err(design, on_mold),
        diag_err: diag_err(design, on_mold),
        iterations,
        converged,
    }
}
