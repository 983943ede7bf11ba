//! The per-panel tolerance report for QA sign-off (paper §5.1.1, Fig. 17;
//! `docs/design.md`, "The report").
//!
//! In: one [`PanelMeasure`] per panel (its fit metrics in model units, the
//! edge-length sums of L-err, its seam metrics), one [`MoldMeasure`] per mold,
//! the [`Tolerances`] and the [`Units`]. Out: a [`Report`] — plain numbers and
//! strings, serialized as `report.json` / `report.csv` ([`json`]) and drawn as
//! `report.html` ([`html`]). Seam metrics (kink angle, gap) come from [`seams`];
//! the chart of the panels' mold-curvature intervals from [`intervals_svg`].
//!
//! Conventions (the report's, stated once here and in the HTML):
//! - Lengths `delta_*`, `gap_max_mm`, `radius_mm` are millimetres
//!   (model value × `units.mm_per_unit`); curvatures `k_mean`, `curvature` are
//!   Gaussian curvatures in 1/(model unit)².
//! - `*_rel` are the paper's Fig. 17 normalization: the model scaled so that
//!   the panels' bounding-box diagonal is 1 on average — every `*_rel` of the
//!   report (panel rows and summary) is the model-unit value divided by the
//!   *mean* panel bounding-box diagonal (`summary.normalization_mm`).
//! - Summary maxima are the maxima of the panel maxima; summary averages are
//!   vertex-weighted means of the panel averages (each panel average being the
//!   mean over that panel's vertices), i.e. the mean over all vertices.
//! - `l_err` of a panel is `‖L'−L‖₂/‖L‖₂` over its edges; the summary `l_err`
//!   is the same ratio over all edges of all panels, `√(ΣΣ(L'−L)²)/√(ΣΣL²)`.
//! - A panel passes when it converged and each of δ_panel,max, δ_mold,max,
//!   L-err, kink and gap is within its tolerance; a NaN never passes.
//! - The report identifies its run ([`RunId`], key `run`: project, tool
//!   version, the sha256 of the config and of the input surface files, by
//!   file name) but holds no date and no absolute path, so two runs of the
//!   same config give the same report bytes; those go to `manifest.json` only.
//! - Each mold row carries the worst values of its panels and its failing
//!   count; `seams` lists every seam (panel ids, kink, gap) for the kink map.

pub mod bom;
pub mod cause;
mod histogram;
pub mod html;
mod intervals_svg;
pub mod json;
pub mod meridian_svg;
pub mod seams;
mod svg_maps;

use crate::mesh::Grid;
use crate::molds::MoldKind;
use cause::{Cause, CurvatureSpan, MoldFailure};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The configured acceptance limits a panel is judged against.
/// Whether a value is within its tolerance; NaN never is.
pub(crate) fn within(x: f64, limit: f64) -> bool {
    x <= limit
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tolerances {
    /// Largest allowed distance of the design-side panel M to the design surface.
    pub delta_panel_max_mm: f64,
    /// Largest allowed distance of the on-mold panel M' to its mold.
    pub delta_mold_max_mm: f64,
    /// Largest allowed relative edge-length error ‖L'−L‖/‖L‖ between M and M'.
    pub l_err_max: f64,
    /// Largest allowed angle between face normals across a seam.
    pub kink_max_deg: f64,
    /// Largest allowed distance between the boundaries of neighbouring panels.
    pub gap_max_mm: f64,
}

impl Default for Tolerances {
    /// The defaults of the config's `[tolerance]`: 10 mm to the design,
    /// 0.5 mm to the mold, L-err 1e-3 (the paper's worst model is 1.6e-3),
    /// 2° kinks, 5 mm gaps.
    fn default() -> Self {
        Tolerances {
            delta_panel_max_mm: 10.0,
            delta_mold_max_mm: 0.5,
            l_err_max: 1e-3,
            kink_max_deg: 2.0,
            gap_max_mm: 5.0,
        }
    }
}

/// The tolerance names used in [`PanelRow::failures`], in check order.
/// `mold`: the panel's mold cannot be milled (its reason is the mold row's
/// `error`). `fits_sheet` (only with `[stock]`): the panel's blank fits no
/// stock sheet (its reason is in [`Nesting::unfit`]).
pub const CHECKS: [&str; 8] = [
    "converged",
    "delta_panel_max",
    "delta_mold_max",
    "l_err",
    "kink_max_deg",
    "gap_max_mm",
    "mold",
    "fits_sheet",
];

/// Model units of the job.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Units {
    /// Name of the model unit as the config gives it (e.g. "m").
    pub model: String,
    /// Millimetres per model unit (1000 for metres).
    pub mm_per_unit: f64,
}

/// Σ(L'−L)² and ΣL² over a set of edges — what L-err is made of, kept as
/// sums so panels aggregate exactly.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EdgeSums {
    pub diff_sq: f64,
    pub len_sq: f64,
}

impl EdgeSums {
    /// The sums over all edges of two grids of the same size (`m` the
    /// reference lengths L, `mp` the bent panel's L').
    pub fn from_grids(m: &Grid, mp: &Grid) -> EdgeSums {
        assert_eq!(
            (m.rows, m.cols),
            (mp.rows, mp.cols),
            "L-err needs grids of equal size"
        );
        let mut s = EdgeSums::default();
        for (a, b) in m.edges() {
            let l = (m.pts[a] - m.pts[b]).norm();
            let lp = (mp.pts[a] - mp.pts[b]).norm();
            s.diff_sq += (lp - l) * (lp - l);
            s.len_sq += l * l;
        }
        s
    }

    /// `‖L'−L‖₂ / ‖L‖₂` (0 for an empty set).
    pub fn l_err(&self) -> f64 {
        if self.len_sq > 0.0 {
            (self.diff_sq / self.len_sq).sqrt()
        } else {
            0.0
        }
    }

    pub fn add(&self, o: &EdgeSums) -> EdgeSums {
        EdgeSums {
            diff_sq: self.diff_sq + o.diff_sq,
            len_sq: self.len_sq + o.len_sq,
        }
    }
}

/// What the pipeline measured for one panel (lengths in model units).
#[derive(Clone, Debug, PartialEq)]
pub struct PanelMeasure {
    pub id: String,
    /// Id of the mold the panel is assigned to.
    pub mold: String,
    pub kind: MoldKind,
    /// Mean Gaussian curvature of the design panel, 1/(model unit)².
    pub k_mean: f64,
    pub delta_panel_max: f64,
    /// Mean over the panel's vertices.
    pub delta_panel_avg: f64,
    pub delta_mold_max: f64,
    /// Mean over the panel's vertices.
    pub delta_mold_avg: f64,
    /// Bounding-box diagonal of the design panel (the `_rel` normalization).
    pub bbox_diagonal: f64,
    /// Vertex count (the weight of the panel's averages in the summary).
    pub vertices: usize,
    pub edges: EdgeSums,
    /// Largest relative face-diagonal error (reported beside L-err).
    pub diag_err: f64,
    pub kink_max_deg: f64,
    /// Largest seam gap, model units.
    pub gap_max: f64,
    pub iterations: usize,
    pub converged: bool,
    /// Cut file, relative to the output directory.
    pub dxf: String,
}

/// One mold (radius in model units).
#[derive(Clone, Debug, PartialEq)]
pub struct MoldMeasure {
    pub id: String,
    pub kind: MoldKind,
    /// Gaussian curvature, 1/(model unit)².
    pub curvature: f64,
    /// Sphere radius or pseudosphere scale `a`; `None` for the plane.
    pub radius: Option<f64>,
    /// Mold solid, relative to the output directory; `None` for the plane.
    pub stl: Option<String>,
    /// A surface of revolution's meridian `[r, h]` (model units) and its
    /// piece's angles about the axis (radians).
    pub profile: Option<Vec<[f64; 2]>>,
    pub angle_range: Option<[f64; 2]>,
}

/// JSON writes a non-finite float as `null`; read it back as NaN.
fn nullable<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// One input file of the run: its name (no directory, so the report does not
/// depend on where the project lives) and its sha256 (lowercase hex).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct InputFile {
    /// What the file is: `config`, `surface` or `reference`.
    pub role: String,
    pub file: String,
    pub sha256: String,
}

/// What identifies the run a report belongs to.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RunId {
    pub project: String,
    pub tool: String,
    pub version: String,
    /// The config first, then the surface and reference files it names.
    pub inputs: Vec<InputFile>,
    /// The built-in sample surface, when the config names one instead of a file.
    #[serde(default)]
    pub sample: Option<String>,
}

/// One seam between two panels (ids), its worst kink and gap; with the
/// joint seam step, its kinks before that step too.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SeamRow {
    pub a: String,
    pub b: String,
    #[serde(deserialize_with = "nullable")]
    pub kink_max_deg: f64,
    #[serde(deserialize_with = "nullable")]
    pub gap_max_mm: f64,
    /// Largest and mean angle between one-sided jet normals.
    #[serde(default, deserialize_with = "nullable")]
    pub kink_jet_max_deg: f64,
    #[serde(default, deserialize_with = "nullable")]
    pub kink_jet_mean_deg: f64,
    /// The same before the joint seam step (absent without it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub before: Option<SeamKinks>,
}

/// A seam's kinks at one stage (degrees).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SeamKinks {
    pub kink_max_deg: f64,
    pub kink_jet_max_deg: f64,
    pub kink_jet_mean_deg: f64,
}

/// What the joint seam step (`[seams]`) did, and the kinks before it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointRow {
    pub sweeps: usize,
    /// Windows solved, of which kept; windows whose seams kinked less than
    /// `skip_below_deg` were left alone.
    pub windows_solved: usize,
    pub windows_kept: usize,
    pub windows_left_alone: usize,
    pub skip_below_deg: f64,
    /// Over all seams before the step. (Its run time is in manifest.json's
    /// timings, not here: a report is byte-identical between runs.)
    pub before: SeamKinks,
}

/// The whole report; field order is the key order of `report.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// Empty from [`build`]; the pipeline fills it in.
    #[serde(default)]
    pub run: RunId,
    pub summary: Summary,
    pub tolerances: Tolerances,
    pub units: Units,
    pub molds: Vec<MoldRow>,
    pub panels: Vec<PanelRow>,
    /// Seams between panels, sorted by panel order of `(a, b)`; empty from
    /// [`build`] (see [`seam_rows`]).
    #[serde(default)]
    pub seams: Vec<SeamRow>,
    /// The stock sheets, when the config has `[stock]` (absent otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nesting: Option<Nesting>,
    /// How the molds were chosen (absent from [`build`]; the pipeline fills it in).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clustering: Option<ClusteringRow>,
    /// The joint seam step, when it ran.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint_seams: Option<JointRow>,
    /// `molds.family = "revolution"`: how Ψ was found (paper §5.1.2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotational: Option<RotationalRow>,
}

/// The rotational paneling's figures (paper §5.1.2), for QA: how close the
/// design is to isometric to a surface of revolution and what it took.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RotationalRow {
    /// `ω₁/ω₂` of the Killing matrix: the near-Killing field's eigenvalue
    /// against the next (small: a field; the gate needs ≤ 1e-2).
    #[serde(deserialize_with = "nullable")]
    pub eigenvalue_ratio: f64,
    /// Ψ's family parameter (relative to the design's turning) and the
    /// angle between neighbouring meridians of Ψ, degrees.
    pub omega: f64,
    #[serde(deserialize_with = "nullable")]
    pub alpha_deg: f64,
    /// Largest relative spread of a strip's face diagonals and their dot
    /// product, before and after the strips were made congruent.
    #[serde(deserialize_with = "nullable")]
    pub strip_spread_before: f64,
    #[serde(deserialize_with = "nullable")]
    pub strip_spread_after: f64,
    /// How far that step moved the field-aligned grid, mm.
    #[serde(deserialize_with = "nullable")]
    pub moved_max_mm: f64,
    /// Per mold (band of Ψ), the panel rows it serves (1-based).
    pub bands: Vec<BandRow>,
}

/// One band of Ψ: a mold and its panel rows.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BandRow {
    pub mold: String,
    pub panel_rows: Vec<usize>,
}

/// How the molds were chosen (`[clustering]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClusteringRow {
    /// `fewest` or `kmeans`.
    pub method: String,
    /// Curved molds (sphere and pseudosphere).
    pub curved_molds: usize,
    /// `fewest`: verification rounds made (1 when every panel passed on
    /// the first cover).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rounds: Option<usize>,
    /// `clustering.compare`: the smallest k-means per kind whose panels all
    /// pass (`[sphere k, pseudosphere k]`, null where none up to 12 does)
    /// and its mold count, the flat mold included.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kmeans_k: Option<[Option<usize>; 2]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kmeans_molds: Option<usize>,
}

/// The nesting of every blank onto stock sheets (`sheets/`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Nesting {
    /// `stock.sheet_mm`: width and height of one sheet.
    pub sheet_mm: [f64; 2],
    /// The sheet minus `stock.edge_margin_mm` along every edge.
    pub usable_mm: [f64; 2],
    /// `stock.material` ("" when not given).
    pub material: String,
    /// Sheets used.
    pub sheets: usize,
    /// Parts' area over the area of all sheets used.
    #[serde(deserialize_with = "nullable")]
    pub utilisation: f64,
    /// Per sheet, in sheet order: parts' area over the sheet's area.
    pub sheet_utilisation: Vec<f64>,
    /// Parts placed on a sheet.
    pub parts_placed: usize,
    /// Parts that fit no sheet (their panels fail `fits_sheet`).
    pub unfit: Vec<UnfitPart>,
}

/// A part that fits no sheet.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct UnfitPart {
    pub panel: String,
    /// Its minimum-area rectangle, long side first.
    pub size_mm: [f64; 2],
    /// What is wrong and what to change.
    pub message: String,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub panels: usize,
    pub molds: usize,
    /// Panels on the plane mold.
    pub flat: usize,
    /// Panels on sphere molds (K > 0).
    pub positive: usize,
    /// Panels on pseudosphere molds (K < 0).
    pub negative: usize,
    /// Panels on bands of a surface of revolution (paper §5.1.2).
    #[serde(default)]
    pub revolution: usize,
    #[serde(deserialize_with = "nullable")]
    pub delta_panel_max: f64,
    #[serde(deserialize_with = "nullable")]
    pub delta_panel_avg: f64,
    #[serde(deserialize_with = "nullable")]
    pub delta_mold_max: f64,
    #[serde(deserialize_with = "nullable")]
    pub delta_mold_avg: f64,
    #[serde(deserialize_with = "nullable")]
    pub delta_panel_max_rel: f64,
    #[serde(deserialize_with = "nullable")]
    pub delta_panel_avg_rel: f64,
    #[serde(deserialize_with = "nullable")]
    pub delta_mold_max_rel: f64,
    #[serde(deserialize_with = "nullable")]
    pub delta_mold_avg_rel: f64,
    /// Over all edges of all panels.
    #[serde(deserialize_with = "nullable")]
    pub l_err: f64,
    /// Largest panel face-diagonal error.
    #[serde(deserialize_with = "nullable")]
    pub diag_err: f64,
    #[serde(deserialize_with = "nullable")]
    pub kink_max_deg: f64,
    /// Largest and mean angle between one-sided jet normals across the
    /// seams ([`seams`]): the kink itself, without the faces'
    /// discretization angle.
    #[serde(default, deserialize_with = "nullable")]
    pub kink_jet_max_deg: f64,
    #[serde(default, deserialize_with = "nullable")]
    pub kink_jet_mean_deg: f64,
    #[serde(deserialize_with = "nullable")]
    pub gap_max_mm: f64,
    /// Number of failing panels.
    pub failed: usize,
    pub pass: bool,
    /// Mean panel bounding-box diagonal in mm: the unit of every `*_rel`.
    #[serde(deserialize_with = "nullable")]
    pub normalization_mm: f64,
    /// When panels fail: the finer layout estimated to pass (grid mode,
    /// `layout.rows = …, layout.cols = …`) or what to split (groups mode).
    /// Absent when every panel passes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub suggestion: Option<String>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MoldRow {
    pub id: String,
    pub kind: MoldKind,
    #[serde(deserialize_with = "nullable")]
    pub curvature: f64,
    pub radius_mm: Option<f64>,
    /// A surface of revolution (paper §5.1.2): its meridian `[r, h]` in mm,
    /// radius from the axis and height along it, one knot per parallel.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub profile_mm: Option<Vec<[f64; 2]>>,
    /// Its piece's angles about the axis, `[from, to]` degrees (where the
    /// panels lie; the solid adds `fabrication.mold_margin_mm`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub angle_range_deg: Option<[f64; 2]>,
    /// Ids of the panels on this mold, in panel order.
    pub panels: Vec<String>,
    pub stl: Option<String>,
    /// Failing panels on this mold.
    #[serde(default)]
    pub failed: usize,
    /// Worst values over the mold's panels (as the panel rows; 0 when the
    /// mold has no panel, NaN when one of them is NaN).
    #[serde(default, deserialize_with = "nullable")]
    pub delta_panel_max: f64,
    #[serde(default, deserialize_with = "nullable")]
    pub delta_mold_max: f64,
    #[serde(default, deserialize_with = "nullable")]
    pub l_err_max: f64,
    #[serde(default, deserialize_with = "nullable")]
    pub kink_max_deg: f64,
    #[serde(default, deserialize_with = "nullable")]
    pub gap_max_mm: f64,
    /// The blocks the mold is milled from (empty for the flat mold and for
    /// a mold that cannot be milled).
    #[serde(default)]
    pub blocks: Vec<BlockRow>,
    /// Stock of all its blocks (m³, the sum of their bounding boxes).
    #[serde(default)]
    pub stock_m3: f64,
    /// Why the mold cannot be milled; its panels fail check `mold`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// One block of a mold: the bill of materials.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BlockRow {
    /// `B1`, `B2`, …
    pub id: String,
    /// Its solid, relative to the output directory.
    pub stl: String,
    /// Bounding box (mm): footprint x, y and height z, base included.
    pub size_mm: [f64; 3],
    /// Stock: the bounding box's volume (m³).
    pub stock_m3: f64,
    /// Ids of the panels whose trim outline (seen from above) overlaps it.
    pub panels: Vec<String>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PanelRow {
    pub id: String,
    pub mold: String,
    pub kind: MoldKind,
    #[serde(deserialize_with = "nullable")]
    pub k_mean: f64,
    #[serde(deserialize_with = "nullable")]
    pub delta_panel_max: f64,
    #[serde(deserialize_with = "nullable")]
    pub delta_panel_avg: f64,
    #[serde(deserialize_with = "nullable")]
    pub delta_mold_max: f64,
    #[serde(deserialize_with = "nullable")]
    pub delta_mold_avg: f64,
    #[serde(deserialize_with = "nullable")]
    pub delta_panel_max_rel: f64,
    #[serde(deserialize_with = "nullable")]
    pub delta_panel_avg_rel: f64,
    #[serde(deserialize_with = "nullable")]
    pub delta_mold_max_rel: f64,
    #[serde(deserialize_with = "nullable")]
    pub delta_mold_avg_rel: f64,
    #[serde(deserialize_with = "nullable")]
    pub l_err: f64,
    #[serde(deserialize_with = "nullable")]
    pub diag_err: f64,
    #[serde(deserialize_with = "nullable")]
    pub kink_max_deg: f64,
    /// Largest jet kink over the panel's seams.
    #[serde(default, deserialize_with = "nullable")]
    pub kink_jet_max_deg: f64,
    #[serde(deserialize_with = "nullable")]
    pub gap_max_mm: f64,
    pub iterations: usize,
    pub converged: bool,
    pub pass: bool,
    /// Names from [`CHECKS`] of the tolerances this panel misses.
    pub failures: Vec<String>,
    pub dxf: String,
    /// Why a failing panel cannot work ([`cause`]); absent when it passes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cause: Option<Cause>,
    /// The figures behind the cause, as a sentence.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cause_detail: Option<String>,
    /// `cause = curvature_range`: K over the panel `[min, max]` and the K
    /// its mold tolerates over a panel this size, 1/(model unit)².
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k_range: Option<[f64; 2]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k_tolerated: Option<[f64; 2]>,
    /// Cut the panel `split × split` (estimated to pass); absent when a finer
    /// split would not help (a kink or gap only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub split: Option<usize>,
    /// `split 2×2`, in grid mode with the whole layout that gives it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub suggestion: Option<String>,
    /// The registration's merit, `max(L-err / l_err_max, δ_mold,max /
    /// delta_mold_max_mm, δ_panel,max / delta_panel_max_mm)` (≤ 1 within
    /// all three), and its value after each outer iteration
    /// (`docs/design.md`, "Registration"); none for a failed registration.
    #[serde(default)]
    pub merit: Option<f64>,
    #[serde(default)]
    pub merit_history: Vec<f64>,
    /// The merit of the first settled iterate (`docs/design.md`,
    /// "Registration"): a failing panel never ends worse than this.
    #[serde(default)]
    pub merit_first_settled: Option<f64>,
    /// The curvature of the panel's mold (0 on the plane), 1/(model unit)².
    #[serde(default, deserialize_with = "nullable")]
    pub mold_k: f64,
    /// `clustering.method = "fewest"`, curved panels: the interval of mold
    /// curvatures on which the panel meets its per-panel tolerances
    /// (`[lo, hi]`, signed, `lo ≤ hi`; when even its best curvature misses
    /// them, that curvature `K*` within the search's 2%) and `K*`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k_interval: Option<[f64; 2]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k_star: Option<f64>,
}

impl Tolerances {
    /// Names of the checks a panel with these values (mm) fails, in
    /// [`CHECKS`] order. `x <= limit` is false for NaN, so NaN fails.
    ///
    /// Registration holds the design side within `delta_panel_max_mm`
    /// ([`PANEL_CAP`](crate::registration::local::PANEL_CAP) of it), so a
    /// panel whose design side ended at that bound while it still misses the
    /// mold (δ_mold or L-err) could not stay within it and fit: it fails on
    /// `delta_panel_max` too.
    pub fn failures(&self, p: &PanelRow) -> Vec<String> {
        let capped = p.delta_panel_max >= 0.99 * self.delta_panel_max_mm
            && !(within(p.delta_mold_max, self.delta_mold_max_mm)
                && within(p.l_err, self.l_err_max));
        let ok = [
            p.converged,
            within(p.delta_panel_max, self.delta_panel_max_mm) && !capped,
            within(p.delta_mold_max, self.delta_mold_max_mm),
            within(p.l_err, self.l_err_max),
            within(p.kink_max_deg, self.kink_max_deg),
            within(p.gap_max_mm, self.gap_max_mm),
        ];
        CHECKS
            .iter()
            .zip(ok)
            .filter(|(_, ok)| !ok)
            .map(|(n, _)| n.to_string())
            .collect()
    }
}

/// Maximum that propagates NaN (a NaN anywhere must show in the summary).
fn nan_max(values: impl Iterator<Item = f64>) -> f64 {
    values.fold(0.0, |m, v| {
        if v.is_nan() || m.is_nan() {
            f64::NAN
        } else {
            m.max(v)
        }
    })
}

/// Build the report: convert to mm, normalize, judge every panel, aggregate.
/// Panels keep their input order; molds keep theirs and list their panels.
pub fn build(
    panels: &[PanelMeasure],
    molds: &[MoldMeasure],
    tolerances: &Tolerances,
    units: &Units,
) -> Report {
    let mm = units.mm_per_unit;
    let n = panels.len();
    let mean_diag = if n > 0 {
        panels.iter().map(|p| p.bbox_diagonal).sum::<f64>() / n as f64
    } else {
        1.0
    };
    let rel = |x: f64| x / mean_diag;

    let rows: Vec<PanelRow> = panels
        .iter()
        .map(|p| {
            let mut row = PanelRow {
                id: p.id.clone(),
                mold: p.mold.clone(),
                kind: p.kind,
                k_mean: p.k_mean,
                delta_panel_max: p.delta_panel_max * mm,
                delta_panel_avg: p.delta_panel_avg * mm,
                delta_mold_max: p.delta_mold_max * mm,
                delta_mold_avg: p.delta_mold_avg * mm,
                delta_panel_max_rel: rel(p.delta_panel_max),
                delta_panel_avg_rel: rel(p.delta_panel_avg),
                delta_mold_max_rel: rel(p.delta_mold_max),
                delta_mold_avg_rel: rel(p.delta_mold_avg),
                l_err: p.edges.l_err(),
                diag_err: p.diag_err,
                kink_max_deg: p.kink_max_deg,
                // 0 until `set_jet_kinks`, as for a panel without seams
                // (and as an older report.json reads); NaN would make
                // every report unequal to its own JSON round trip.
                kink_jet_max_deg: 0.0,
                gap_max_mm: p.gap_max * mm,
                iterations: p.iterations,
                converged: p.converged,
                pass: false,
                failures: Vec::new(),
                dxf: p.dxf.clone(),
                cause: None,
                cause_detail: None,
                k_range: None,
                k_tolerated: None,
                split: None,
                suggestion: None,
                merit: None,
                merit_history: Vec::new(),
                merit_first_settled: None,
                mold_k: 0.0,
                k_interval: None,
                k_star: None,
            };
            row.failures = tolerances.failures(&row);
            row.pass = row.failures.is_empty();
            row
        })
        .collect();

    // Vertex-weighted mean of per-panel averages = mean over all vertices.
    let weight: f64 = panels.iter().map(|p| p.vertices as f64).sum();
    let wmean = |f: &dyn Fn(&PanelMeasure) -> f64| {
        if weight > 0.0 {
            panels.iter().map(|p| f(p) * p.vertices as f64).sum::<f64>() / weight
        } else {
            0.0
        }
    };
    let dp_avg = wmean(&|p| p.delta_panel_avg);
    let dm_avg = wmean(&|p| p.delta_mold_avg);
    let dp_max = nan_max(panels.iter().map(|p| p.delta_panel_max));
    let dm_max = nan_max(panels.iter().map(|p| p.delta_mold_max));
    let edges = panels
        .iter()
        .fold(EdgeSums::default(), |s, p| s.add(&p.edges));
    let failed = rows.iter().filter(|r| !r.pass).count();
    let count = |k: MoldKind| panels.iter().filter(|p| p.kind == k).count();

    let summary = Summary {
        panels: n,
        molds: molds.len(),
        flat: count(MoldKind::Plane),
        positive: count(MoldKind::Sphere),
        revolution: count(MoldKind::Revolution),
        negative: count(MoldKind::Pseudosphere),
        delta_panel_max: dp_max * mm,
        delta_panel_avg: dp_avg * mm,
        delta_mold_max: dm_max * mm,
        delta_mold_avg: dm_avg * mm,
        delta_panel_max_rel: rel(dp_max),
        delta_panel_avg_rel: rel(dp_avg),
        delta_mold_max_rel: rel(dm_max),
        delta_mold_avg_rel: rel(dm_avg),
        l_err: edges.l_err(),
        diag_err: nan_max(panels.iter().map(|p| p.diag_err)),
        kink_max_deg: nan_max(panels.iter().map(|p| p.kink_max_deg)),
        kink_jet_max_deg: 0.0,
        kink_jet_mean_deg: 0.0,
        gap_max_mm: nan_max(panels.iter().map(|p| p.gap_max)) * mm,
        failed,
        pass: failed == 0,
        normalization_mm: mean_diag * mm,
        suggestion: None,
    };

    let mold_rows = molds
        .iter()
        .map(|m| {
            let on: Vec<&PanelRow> = rows.iter().filter(|p| p.mold == m.id).collect();
            let worst = |f: &dyn Fn(&PanelRow) -> f64| nan_max(on.iter().map(|p| f(p)));
            MoldRow {
                id: m.id.clone(),
                kind: m.kind,
                curvature: m.curvature,
                radius_mm: m.radius.map(|r| r * mm),
                profile_mm: m
                    .profile
                    .as_ref()
                    .map(|k| k.iter().map(|&[r, h]| [r * mm, h * mm]).collect()),
                angle_range_deg: m.angle_range.map(|a| a.map(f64::to_degrees)),
                panels: on.iter().map(|p| p.id.clone()).collect(),
                stl: m.stl.clone(),
                failed: on.iter().filter(|p| !p.pass).count(),
                delta_panel_max: worst(&|p| p.delta_panel_max),
                delta_mold_max: worst(&|p| p.delta_mold_max),
                l_err_max: worst(&|p| p.l_err),
                kink_max_deg: worst(&|p| p.kink_max_deg),
                gap_max_mm: worst(&|p| p.gap_max_mm),
                blocks: Vec::new(),
                stock_m3: 0.0,
                error: None,
            }
        })
        .collect();

    Report {
        run: RunId::default(),
        summary,
        tolerances: tolerances.clone(),
        units: units.clone(),
        molds: mold_rows,
        panels: rows,
        seams: Vec::new(),
        nesting: None,
        clustering: None,
        joint_seams: None,
        rotational: None,
    }
}

impl Report {
    /// Mark mold `mold` as one that cannot be milled, for `failure`: each of
    /// its panels fails check `mold` with the failure's cause; the failing
    /// counts follow.
    pub fn fail_mold(&mut self, mold: &str, failure: &MoldFailure) {
        for p in self.panels.iter_mut().filter(|p| p.mold == mold) {
            if !p.failures.iter().any(|f| f == "mold") {
                p.failures.push("mold".into());
            }
            p.pass = false;
            p.cause = Some(failure.cause);
            p.cause_detail = Some(failure.why.clone());
            p.split = failure.split;
            p.k_range = None;
            p.k_tolerated = None;
        }
        for m in &mut self.molds {
            if m.id == mold {
                m.error = Some(failure.why.clone());
                m.blocks.clear();
                m.stock_m3 = 0.0;
                m.stl = None;
            }
        }
        self.recount();
    }

    /// Mark panel `panel` as one whose blank fits no stock sheet: it fails
    /// check `fits_sheet`; the failing counts follow.
    pub fn fail_fits_sheet(&mut self, panel: &str) {
        for p in self.panels.iter_mut().filter(|p| p.id == panel) {
            if !p.failures.iter().any(|f| f == "fits_sheet") {
                p.failures.push("fits_sheet".into());
            }
            p.pass = false;
        }
        self.recount();
    }

    /// Give every failing panel without a cause yet (a mold's failure sets
    /// its own) its cause and split ([`cause::diagnose`]; `spans[i]` is panel
    /// `i`'s curvature), each split its suggestion text, and the summary the
    /// layout estimated to pass. `grid` is `(rows, cols)` in grid mode.
    /// Call it last, after every check.
    pub fn diagnose(&mut self, spans: &[CurvatureSpan], grid: Option<(usize, usize)>) {
        let mm = self.units.mm_per_unit;
        for (p, span) in self.panels.iter_mut().zip(spans) {
            if p.pass {
                continue;
            }
            if p.cause.is_none() {
                let d = cause::diagnose(p, span, &self.tolerances, mm, &self.units.model);
                p.cause = Some(d.cause);
                p.cause_detail = Some(d.detail);
                p.split = d.split;
                p.k_range = d.k_range;
                p.k_tolerated = d.k_tolerated;
            }
            p.suggestion = p.split.map(|s| cause::split_text(s, grid));
        }
        let worst = self.panels.iter().filter_map(|p| p.split).max();
        self.summary.suggestion = match (worst, grid) {
            (Some(s), Some((r, c))) => Some(format!(
                "layout.rows = {}, layout.cols = {} (each panel split {s}×{s})",
                r * s,
                c * s
            )),
            (Some(s), None) => Some(format!(
                "split each failing panel's group as its suggestion says (up to {s}×{s})"
            )),
            (None, _) => None,
        };
    }

    /// The failing counts of the molds and the summary, from the panels.
    fn recount(&mut self) {
        for m in &mut self.molds {
            m.failed = self
                .panels
                .iter()
                .filter(|p| p.mold == m.id && !p.pass)
                .count();
        }
        self.summary.failed = self.panels.iter().filter(|p| !p.pass).count();
        self.summary.pass = self.summary.failed == 0;
    }
}

/// The report's seam list from [`seams::Seams`] (`ids[i]` the id of panel
/// `i`, gaps converted to mm), each with its kinks in `before` (the seams
/// before the joint step, when it ran).
pub fn seam_rows(
    s: &seams::Seams,
    before: Option<&seams::Seams>,
    ids: &[String],
    mm_per_unit: f64,
) -> Vec<SeamRow> {
    let kinks = |e: &seams::Seam| SeamKinks {
        kink_max_deg: e.kink_max_deg,
        kink_jet_max_deg: e.kink_jet_max_deg,
        kink_jet_mean_deg: e.kink_jet_mean_deg,
    };
    let earlier: BTreeMap<(usize, usize), SeamKinks> = before
        .map(|b| b.seams.iter().map(|e| ((e.a, e.b), kinks(e))).collect())
        .unwrap_or_default();
    s.seams
        .iter()
        .map(|e| SeamRow {
            a: ids[e.a].clone(),
            b: ids[e.b].clone(),
            kink_max_deg: e.kink_max_deg,
            gap_max_mm: e.gap_max * mm_per_unit,
            kink_jet_max_deg: e.kink_jet_max_deg,
            kink_jet_mean_deg: e.kink_jet_mean_deg,
            before: before.map(|_| earlier.get(&(e.a, e.b)).copied().unwrap_or_default()),
        })
        .collect()
}

impl Report {
    /// The seams' jet kinks into the panel rows and the summary.
    pub fn set_jet_kinks(&mut self, s: &seams::Seams) {
        for (row, k) in self.panels.iter_mut().zip(&s.kink_jet_max_deg) {
            row.kink_jet_max_deg = *k;
        }
        self.summary.kink_jet_max_deg = s.kink_jet_max_deg.iter().copied().fold(0.0, f64::max);
        self.summary.kink_jet_mean_deg = s.kink_jet_mean_deg();
    }
}

/// All seams' kinks at one stage: the largest face and jet kinks and the
/// mean jet kink.
pub fn seam_kinks(s: &seams::Seams) -> SeamKinks {
    SeamKinks {
        kink_max_deg: s.kink_max_deg.iter().copied().fold(0.0, f64::max),
        kink_jet_max_deg: s.kink_jet_max_deg.iter().copied().fold(0.0, f64::max),
        kink_jet_mean_deg: s.kink_jet_mean_deg(),
    }
}
