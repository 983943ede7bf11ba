//! Nesting: placing every blank of a job onto as few stock sheets as
//! possible (`docs/design.md`, "Fabrication outputs").
//!
//! In: the parts' outlines (mm, each in its own frame, as in `cut/`) and the
//! stock rules of `[stock]`. Out: per part, the sheet it goes on and the
//! rigid motion p′ = R·p + t that puts it there, or `None` when the part fits
//! no sheet (the pipeline's check `fits_sheet`).
//!
//! Not in the paper: this is the shop's side of §5.1.1's output.

pub mod check;
pub mod facade;
pub mod fill;
pub mod json;
pub mod search;
pub mod sheet_dxf;
pub mod shelf;
pub mod svg;

pub use json::{NestedPart, NestingJson};
pub use sheet_dxf::{sheet_dxf_bytes, sheet_file_name, LAYER_SHEET};
pub use svg::sheet_svg;

use rayon::prelude::*;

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

pub use crate::fabricate::part::bbox;

/// Nest `outlines` onto sheets under `rules`; `progress` is called with the
/// number of optimiser iterations done so far (out of `rules.effort`), once
/// per batch of [`search::PROGRESS_BATCH`].
///
/// The optimiser: a bottom-left fill of the parts, largest first, each on
/// the first sheet that takes it ([`fill`], jagua-rs answering the
/// collision queries), then `effort` ruin-and-recreate moves ([`search`]).
/// The shelf packing of the parts' boxes ([`shelf::shelf_pack`]) is run
/// too, and the better of the two is returned, so the result is never
/// worse than that baseline: more parts placed, then fewer sheets, then
/// the sheets' utilisations, fullest first, compared in turn. Our result
/// is also checked in f64 ([`check::violations`], 0.01 mm); should it fail
/// (it never has), the shelf packing is returned.
///
/// Deterministic: the moves come from a fixed-seed generator, candidates
/// are evaluated in parallel but reduced in a fixed order, so the result is
/// the same whatever the number of threads. A part that fits no empty sheet
/// in any allowed orientation gets `None` and does not hold up the rest.
/// Our sheets are numbered fullest first.
pub fn nest(outlines: &[Vec<[f64; 2]>], rules: &Rules, progress: &dyn Fn(u64)) -> Nesting {
    let shelf = shelf::shelf_pack(outlines, rules);
    let ours = optimise(outlines, rules, progress);
    if check::violations(outlines, &ours, rules, 0.01).is_empty()
        && better(&ours, &shelf, outlines, rules)
    {
        ours
    } else {
        shelf
    }
}

/// Whether `a` beats `b`: more parts placed, fewer sheets, then higher
/// utilisation of the fullest sheet, the next, and so on.
pub fn better(a: &Nesting, b: &Nesting, outlines: &[Vec<[f64; 2]>], rules: &Rules) -> bool {
    let placed = |n: &Nesting| n.placements.iter().filter(|p| p.is_some()).count();
    if placed(a) != placed(b) {
        return placed(a) > placed(b);
    }
    if a.sheets != b.sheets {
        return a.sheets < b.sheets;
    }
    let sorted = |n: &Nesting| {
        let mut u = n.utilisation(outlines, rules);
        u.sort_by(|x, y| y.total_cmp(x));
        u
    };
    let (ua, ub) = (sorted(a), sorted(b));
    for (x, y) in ua.iter().zip(&ub) {
        if x != y {
            return x > y;
        }
    }
    false
}

/// Our optimiser alone (without the shelf fallback): bottom-left fill, then
/// `rules.effort` ruin-and-recreate moves.
pub fn optimise(outlines: &[Vec<[f64; 2]>], rules: &Rules, progress: &dyn Fn(u64)) -> Nesting {
    let none = Nesting {
        sheets: 0,
        placements: vec![None; outlines.len()],
    };
    let Some(setup) = fill::Setup::new(rules) else {
        progress(rules.effort as u64);
        return none;
    };
    let pieces: Vec<Option<fill::Piece>> = outlines
        .par_iter()
        .enumerate()
        .map(|(i, o)| setup.piece(i, o))
        .collect();
    // A piece that fits no empty sheet is left out; the others are indexed
    // densely for the fill.
    let empty = fill::SheetLayout::new(&setup);
    let mut dense: Vec<fill::Piece> = Vec::new();
    let mut of_dense: Vec<usize> = Vec::new();
    for (i, p) in pieces.into_iter().enumerate() {
        if let Some(p) = p {
            if empty.best(&setup, &p).is_some() {
                dense.push(p);
                of_dense.push(i);
            }
        }
    }
    let mut order: Vec<usize> = (0..dense.len()).collect();
    order.sort_by(|&a, &b| dense[b].area.total_cmp(&dense[a].area).then(a.cmp(&b)));
    let mut sheets = Vec::new();
    fill::first_fit(&setup, &dense, &order, &mut sheets);
    search::improve(&setup, &dense, &mut sheets, rules.effort, progress);
    // Fullest first; ties by the smallest part index on the sheet.
    let key = |s: &fill::SheetLayout| s.spots.iter().map(|(p, _)| p.piece).min().unwrap_or(0);
    sheets.sort_by(|a, b| b.area.total_cmp(&a.area).then(key(a).cmp(&key(b))));
    debug_assert!(sheets.iter().all(|s| s.collision_free()));
    let mut placements = none.placements;
    for (k, s) in sheets.iter().enumerate() {
        for (spot, _) in &s.spots {
            let at = dense[spot.piece].placement(spot.orient, spot.pos);
            placements[of_dense[spot.piece]] = Some(SheetPlacement { sheet: k, at });
        }
    }
    Nesting {
        sheets: sheets.len(),
        placements,
    }
}

#[cfg(test)]
mod tests;
