//! Nesting: placing every blank of a job onto as few stock sheets as
//! possible (`docs/design.md`, "Fabrication outputs").
//!
//! In: the parts' outlines (mm, each in its own frame, as in `cut/`) and the
//! stock rules of `[stock]`. Out: per part, the sheet it goes on and the
//! rigid motion p′ = R·p + t that puts it there, or `None` when the part fits
//! no sheet (the pipeline's check `fits_sheet`).
//!
//! Not in the paper: this is the shop's side of §5.1.1's output.

pub mod shelf;

use crate::config::{Stock, StockRotation};
use crate::fabricate::part::Placement;

/// What a placement must respect, from `[stock]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Rules {
    /// Sheet width and height (mm).
    pub sheet: [f64; 2],
    /// Least distance between two parts: `spacing_mm + kerf_mm`.
    pub gap: f64,
    /// Least distance from a part to a sheet edge.
    pub edge_margin: f64,
    pub rotation: StockRotation,
    pub allow_mirror: bool,
    /// The optimiser's budget, in iterations.
    pub effort: u32,
}

impl Rules {
    pub fn from_stock(s: &Stock) -> Rules {
        Rules {
            sheet: s.sheet_mm,
            gap: s.spacing_mm + s.kerf_mm,
            edge_margin: s.edge_margin_mm,
            rotation: s.rotation,
            allow_mirror: s.allow_mirror,
            effort: s.effort,
        }
    }

    /// The usable rectangle of a sheet: `[x0, y0, x1, y1]`.
    pub fn usable(&self) -> [f64; 4] {
        let m = self.edge_margin;
        [m, m, self.sheet[0] - m, self.sheet[1] - m]
    }
}

/// Where one part goes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SheetPlacement {
    /// 0-based sheet index.
    pub sheet: usize,
    pub at: Placement,
}

/// A nesting of a whole job.
#[derive(Clone, Debug, PartialEq)]
pub struct Nesting {
    /// Sheets used.
    pub sheets: usize,
    /// Per part, in input order; `None`: the part fits no sheet.
    pub placements: Vec<Option<SheetPlacement>>,
}

impl Nesting {
    /// Per sheet, the parts' area over the sheet's area.
    pub fn utilisation(&self, outlines: &[Vec<[f64; 2]>], rules: &Rules) -> Vec<f64> {
        let mut used = vec![0.0; self.sheets];
        for (o, p) in outlines.iter().zip(&self.placements) {
            if let Some(p) = p {
                used[p.sheet] += crate::fabricate::part::signed_area(o).abs();
            }
        }
        let sheet = rules.sheet[0] * rules.sheet[1];
        used.into_iter().map(|a| a / sheet).collect()
    }
}

/// Axis-aligned bounding box `[x0, y0, x1, y1]` of points.
pub fn bbox(pts: &[[f64; 2]]) -> [f64; 4] {
    pts.iter().fold(
        [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ],
        |b, p| {
            [
                b[0].min(p[0]),
                b[1].min(p[1]),
                b[2].max(p[0]),
                b[3].max(p[1]),
            ]
        },
    )
}

/// Nest `outlines` onto sheets under `rules`; `progress` is called with the
/// number of optimiser iterations done so far (out of `rules.effort`).
pub fn nest(outlines: &[Vec<[f64; 2]>], rules: &Rules, progress: &dyn Fn(u64)) -> Nesting {
    progress(rules.effort as u64);
    shelf::shelf_pack(outlines, rules)
}
