//! Why a failing panel cannot work, and the finer split that would pass
//! (`docs/design.md`, "The report"; the curvature argument is paper §4's:
//! a panel fits a constant-curvature mold isometrically only as far as its
//! Gaussian curvature matches the mold's).
//!
//! In: a failing [`PanelRow`], the panel's [`CurvatureSpan`] (K over its
//! vertices, its mean principal curvatures, its size) and the tolerances.
//! Out: one [`Cause`], a sentence with the figures behind it, and the split
//! factor `s` (cut the panel `s × s`) estimated to pass.
//!
//! The estimate (a rule of thumb, not a guarantee):
//! - A panel of diameter `D` bent onto a mold whose K differs by `ΔK`
//!   stretches by about `ΔK·D²/24` (the circumference of a geodesic disk of
//!   radius `r` is `2πr(1 − K r²/6)`), which L-err absorbs up to `l_err_max`;
//!   moving the design side by `δ ≤ delta_panel_max` (a bump of curvature
//!   `8δ/D²`) changes K by up to `(|κ₁|+|κ₂|)·8δ/D² + (8δ/D²)²`. Their sum is
//!   the K deviation the mold tolerates over the panel ([`tolerated_k`]).
//! - K varies smoothly, so over a panel cut `s × s` its spread shrinks like
//!   `1/s`, while the tolerated deviation grows like `s²`: `s = ⌈∛ratio⌉`.
//! - A panel out of tolerance for another reason: L-err and δ_mold grow like
//!   the K spread times `D²`, so the same cube root of its worst tolerance
//!   ratio (`merit`).

use serde::{Deserialize, Serialize};

use super::{PanelRow, Tolerances};

/// Why a panel fails: the first that applies, in this order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Cause {
    /// Its mold cannot be milled (an undercut, a surface the mill cannot reach).
    MoldUnmillable,
    /// It needs a mold larger than can be made (a pseudosphere band of more
    /// than a turn, a cap past the equator, too many facets).
    TooLargeForMold,
    /// K varies across it by more than its mold tolerates.
    CurvatureRange,
    /// The registration did not converge (or failed).
    NotConverged,
    /// Converged, but a figure is out of tolerance.
    Tolerance,
}

impl Cause {
    pub fn as_str(&self) -> &'static str {
        match self {
            Cause::MoldUnmillable => "mold_unmillable",
            Cause::TooLargeForMold => "too_large_for_mold",
            Cause::CurvatureRange => "curvature_range",
            Cause::NotConverged => "not_converged",
            Cause::Tolerance => "tolerance",
        }
    }
}

/// Why a mold was not made: its panels fail check `mold` with this cause.
#[derive(Clone, Debug, PartialEq)]
pub struct MoldFailure {
    /// [`Cause::MoldUnmillable`] or [`Cause::TooLargeForMold`].
    pub cause: Cause,
    /// The message, naming the mold.
    pub why: String,
    /// Cut each of its panels `split × split` (at least 2) to make it
    /// smaller, when that helps.
    pub split: Option<usize>,
}

/// A panel's curvature, model units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CurvatureSpan {
    /// Smallest and largest finite vertex K.
    pub k_min: f64,
    pub k_max: f64,
    /// K of its mold.
    pub k_mold: f64,
    /// Mean of `|κ₁| + |κ₂|` (area-weighted means of the principal curvatures).
    pub kappa: f64,
    /// Bounding-box diagonal of the design panel.
    pub diagonal: f64,
}

impl CurvatureSpan {
    /// From the vertex curvatures (NaN ones skipped).
    pub fn new(vertex_k: &[f64], k_mold: f64, k1: f64, k2: f64, diagonal: f64) -> CurvatureSpan {
        let (k_min, k_max) = vertex_k
            .iter()
            .filter(|k| k.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &k| {
                (lo.min(k), hi.max(k))
            });
        CurvatureSpan {
            k_min,
            k_max,
            k_mold,
            kappa: k1.abs() + k2.abs(),
            diagonal,
        }
    }

    /// Largest deviation of the panel's K from its mold's.
    pub fn deviation(&self) -> f64 {
        (self.k_max - self.k_mold)
            .abs()
            .max((self.k_min - self.k_mold).abs())
    }
}

/// The K deviation from its mold that a panel of this size can absorb
/// (model units; `delta_panel_max` in model units), see the module docs.
pub fn tolerated_k(span: &CurvatureSpan, l_err_max: f64, delta_panel_max: f64) -> f64 {
    let d2 = span.diagonal * span.diagonal;
    let bump = 8.0 * delta_panel_max / d2;
    24.0 * l_err_max / d2 + span.kappa.abs() * bump + bump * bump
}

/// Split factor `⌈∛ratio⌉`, at least 2, at most 32 (beyond that the estimate
/// says nothing useful: the panel is far from any mold).
fn split_for(ratio: f64) -> usize {
    if !ratio.is_finite() {
        return 2;
    }
    (ratio.cbrt().ceil() as usize).clamp(2, 32)
}

/// What [`diagnose`] found for one failing panel.
#[derive(Clone, Debug, PartialEq)]
pub struct Diagnosis {
    pub cause: Cause,
    pub detail: String,
    /// Cut it `split × split`; `None` when a finer split would not help
    /// (a kink or gap only).
    pub split: Option<usize>,
    /// `[k_min, k_max]` and the tolerated `[k_mold − t, k_mold + t]`, in
    /// 1/(model unit)² (the report's curvature unit), when the cause is
    /// [`Cause::CurvatureRange`].
    pub k_range: Option<[f64; 2]>,
    pub k_tolerated: Option<[f64; 2]>,
}

fn num(x: f64) -> String {
    crate::mesh::fmt::fmt_sig(x, 3)
}

/// The cause of a failing panel that is not a mold's: its curvature range,
/// else not converged, else tolerance. `mm` is millimetres per model unit;
/// `unit` the model unit's name (for the K figures).
pub fn diagnose(
    row: &PanelRow,
    span: &CurvatureSpan,
    tol: &Tolerances,
    mm: f64,
    unit: &str,
) -> Diagnosis {
    let allowed = tolerated_k(span, tol.l_err_max, tol.delta_panel_max_mm / mm);
    let deviation = span.deviation();
    // How far past its tolerance each measured figure is (NaN: unknown).
    let ratios = [
        row.l_err / tol.l_err_max,
        row.delta_mold_max / tol.delta_mold_max_mm,
        row.delta_panel_max / tol.delta_panel_max_mm,
    ];
    let merit = ratios
        .iter()
        .copied()
        .filter(|r| r.is_finite())
        .fold(0.0f64, f64::max);
    let fails = |n: &str| row.failures.iter().any(|f| f == n);
    let fit_fails =
        !row.converged || fails("l_err") || fails("delta_mold_max") || fails("delta_panel_max");
    if fit_fails && deviation.is_finite() && allowed > 0.0 && deviation > allowed {
        let spread = 0.5 * (span.k_max - span.k_min);
        return Diagnosis {
            cause: Cause::CurvatureRange,
            detail: format!(
                "K over the panel ranges {} … {} 1/{unit}², its mold {} has K = {}; over a panel this \
                 size ({} mm across) a mold tolerates K within ±{}",
                num(span.k_min),
                num(span.k_max),
                row.mold,
                num(span.k_mold),
                num(span.diagonal * mm),
                num(allowed)
            ),
            split: Some(split_for((spread.max(deviation - allowed)) / allowed)),
            k_range: Some([span.k_min, span.k_max]),
            k_tolerated: Some([span.k_mold - allowed, span.k_mold + allowed]),
        };
    }
    if !row.converged {
        return Diagnosis {
            cause: Cause::NotConverged,
            detail: format!(
                "the registration did not converge in {} iterations (worst tolerance ratio {})",
                row.iterations,
                num(merit)
            ),
            split: Some(split_for(merit)),
            k_range: None,
            k_tolerated: None,
        };
    }
    let failed: Vec<&str> = row.failures.iter().map(String::as_str).collect();
    Diagnosis {
        cause: Cause::Tolerance,
        detail: format!("out of tolerance: {}", failed.join(", ")),
        split: fit_fails.then(|| split_for(merit)),
        k_range: None,
        k_tolerated: None,
    }
}

/// The suggestion text of a split factor: `split 2×2`, and for a grid layout
/// of `rows × cols` panels the whole layout cut as finely.
pub fn split_text(split: usize, grid: Option<(usize, usize)>) -> String {
    match grid {
        Some((r, c)) => format!(
            "split {split}×{split} (layout.rows = {}, layout.cols = {})",
            r * split,
            c * split
        ),
        None => format!("split {split}×{split}"),
    }
}
