//! The nesting stage of `isopanel run` (`docs/design.md`, "Fabrication
//! outputs"), run only when the config has `[stock]`.
//!
//! In: every panel's part (its blank in the frame of `cut/<panel>.dxf`) and
//! `[stock]`. Out: the stock sheets `sheets/sheet-NNN.dxf` (NNN from 001),
//! `sheets/nesting.json` (per placed part its sheet and the motion
//! p′ = R·p + t from its `cut/` frame onto that sheet), one SVG thumbnail
//! per sheet for `report.html`, and the report's nesting summary; a part
//! that fits no sheet is on no sheet and its panel fails check `fits_sheet`.
//!
//! Not in the paper: the shop's side of §5.1.1's output.

use crate::config::{Stock, StockRotation};
use crate::fabricate::orient::min_area_rect;
use crate::fabricate::part::{Part, Placement};
use crate::nesting::{self, Rules};
use crate::pipeline::progress::Progress;
use crate::report::{self, Report, UnfitPart};
use crate::{Error, Result};

/// The stock sheets' folder in the output directory.
pub const SHEETS_DIR: &str = "sheets";
/// The placements of every nested part.
pub const NESTING_JSON: &str = "sheets/nesting.json";

/// `sheets/sheet-NNN.dxf` of 0-based sheet `k`.
pub fn sheet_path(k: usize) -> String {
    format!("{SHEETS_DIR}/{}", nesting::sheet_file_name(k))
}

/// The stage's result.
pub struct Nested {
    /// Files to write, relative to the output directory: the sheets in
    /// order, then `nesting.json`.
    pub files: Vec<(String, Vec<u8>)>,
    /// Per sheet, an inline SVG thumbnail.
    pub thumbnails: Vec<String>,
    pub summary: report::Nesting,
}

/// Nest `parts` (`ids[i]` the panel of `parts[i]`) onto sheets of `stock`,
/// with a progress bar over the optimiser's iterations.
pub fn nest_job(
    stock: &Stock,
    ids: &[String],
    parts: &[&Part],
    progress: Progress,
) -> Result<Nested> {
    let rules = Rules::from_stock(stock);
    let outlines: Vec<Vec<[f64; 2]>> = parts.iter().map(|p| p.outline.clone()).collect();
    let stage = progress.stage("nesting", rules.effort as usize);
    let n = nesting::nest(&outlines, &rules, &|k| stage.set(k as usize));
    stage.finish();
    if n.placements.len() != parts.len() {
        return Err(Error::Numerical(format!(
            "nesting placed {} of {} parts",
            n.placements.len(),
            parts.len()
        )));
    }

    let mut on: Vec<Vec<(&Part, Placement)>> = vec![Vec::new(); n.sheets];
    for (part, p) in parts.iter().zip(&n.placements) {
        if let Some(p) = p {
            on[p.sheet].push((part, p.at));
        }
    }
    let mut files = Vec::with_capacity(n.sheets + 1);
    let mut thumbnails = Vec::with_capacity(n.sheets);
    for (k, placed) in on.iter().enumerate() {
        files.push((sheet_path(k), nesting::sheet_dxf_bytes(k, placed, &rules)?));
        let outlines: Vec<(&[[f64; 2]], Placement)> = placed
            .iter()
            .map(|(p, at)| (p.outline.as_slice(), *at))
            .collect();
        thumbnails.push(nesting::sheet_svg(&outlines, &rules));
    }
    let bytes = nesting::NestingJson::new(ids, &n).to_bytes();
    files.push((NESTING_JSON.to_string(), bytes));

    let u = rules.usable();
    let usable_mm = [u[2] - u[0], u[3] - u[1]];
    let mut unfit_rows = Vec::new();
    for (i, p) in n.placements.iter().enumerate() {
        if p.is_some() {
            continue;
        }
        let size_mm = min_area_rectangle(&parts[i].outline);
        let b = nesting::bbox(&parts[i].outline);
        let frame = [b[2] - b[0], b[3] - b[1]];
        unfit_rows.push(UnfitPart {
            panel: ids[i].clone(),
            size_mm,
            message: unfit_message(&ids[i], size_mm, frame, stock, usable_mm),
        });
    }
    let sheet_utilisation = n.utilisation(&outlines, &rules);
    // The parts' area over the sheets' area: the mean of the sheets'.
    let utilisation = if n.sheets > 0 {
        sheet_utilisation.iter().sum::<f64>() / n.sheets as f64
    } else {
        0.0
    };
    Ok(Nested {
        files,
        thumbnails,
        summary: report::Nesting {
            sheet_mm: stock.sheet_mm,
            usable_mm,
            material: stock.material.clone(),
            sheets: n.sheets,
            utilisation,
            sheet_utilisation,
            parts_placed: parts.len() - unfit_rows.len(),
            unfit: unfit_rows,
        },
    })
}

/// Put the nesting into the report: its summary, and check `fits_sheet`
/// failed on every panel whose part fits no sheet (one warning each).
pub fn report(report: &mut Report, nested: &Nested, warnings: &mut Vec<String>) {
    for u in &nested.summary.unfit {
        report.fail_fits_sheet(&u.panel);
        warnings.push(u.message.clone());
    }
    report.nesting = Some(nested.summary.clone());
}

/// The terminal summary's line: "nesting: N sheets of W × H mm,
/// utilisation X % (min–max)".
pub fn summary_line(n: &report::Nesting) -> String {
    let lo = n
        .sheet_utilisation
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    let hi = n.sheet_utilisation.iter().copied().fold(0.0, f64::max);
    let range = if n.sheets > 0 {
        format!(" ({:.1}–{:.1})", 100.0 * lo, 100.0 * hi)
    } else {
        String::new()
    };
    let mut line = format!(
        "nesting: {} sheets of {} × {} mm, utilisation {:.1} %{range}",
        n.sheets,
        mm(n.sheet_mm[0]),
        mm(n.sheet_mm[1]),
        100.0 * n.utilisation
    );
    if !n.unfit.is_empty() {
        line.push_str(&format!("; {} parts fit no sheet", n.unfit.len()));
    }
    line
}

/// A length in mm as written in messages: whole millimetres when it is one,
/// else one decimal.
fn mm(x: f64) -> String {
    if (x - x.round()).abs() < 1e-9 {
        format!("{}", x.round())
    } else {
        format!("{x:.1}")
    }
}

/// Why a part fits no sheet and what to change. `frame`: the part's box in
/// its `cut/` frame, named too when turns by 90° only keep it off the
/// sheet although its minimum-area rectangle would fit.
fn unfit_message(
    panel: &str,
    size: [f64; 2],
    frame: [f64; 2],
    stock: &Stock,
    usable: [f64; 2],
) -> String {
    let quarter = stock.rotation == StockRotation::Quarter;
    let fits =
        |w: f64, h: f64| (w <= usable[0] && h <= usable[1]) || (h <= usable[0] && w <= usable[1]);
    let framed = if quarter && fits(size[0], size[1]) && !fits(frame[0], frame[1]) {
        format!(
            " (in its cut/ frame {} × {} mm, and stock.rotation = \"90\" turns it by 90° only)",
            mm(frame[0]),
            mm(frame[1])
        )
    } else {
        String::new()
    };
    format!(
        "panel {panel}: check fits_sheet failed: its blank is {} × {} mm (minimum-area \
         rectangle){framed} and fits no stock sheet of {} × {} mm, usable {} × {} mm inside \
         stock.edge_margin_mm = {}; use a larger stock.sheet_mm, or smaller panels: raise \
         layout.rows/cols",
        mm(size[0]),
        mm(size[1]),
        mm(stock.sheet_mm[0]),
        mm(stock.sheet_mm[1]),
        mm(usable[0]),
        mm(usable[1]),
        mm(stock.edge_margin_mm),
    )
}

/// Width and height (long side first) of the minimum-area rectangle
/// around `pts`.
pub fn min_area_rectangle(pts: &[[f64; 2]]) -> [f64; 2] {
    let r = min_area_rect(pts);
    [r.long, r.short]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn min_area_rectangle_of_a_turned_rectangle() {
        // A 300 × 100 rectangle turned by 30°: its box is larger, its
        // minimum-area rectangle is itself.
        let (s, c) = 30f64.to_radians().sin_cos();
        let pts: Vec<[f64; 2]> = [[0.0, 0.0], [300.0, 0.0], [300.0, 100.0], [0.0, 100.0]]
            .iter()
            .map(|p| [c * p[0] - s * p[1], s * p[0] + c * p[1]])
            .collect();
        let [w, h] = min_area_rectangle(&pts);
        assert!(
            (w - 300.0).abs() < 1e-9 && (h - 100.0).abs() < 1e-9,
            "{w} {h}"
        );
    }

    #[test]
    fn an_oversize_part_is_named_with_both_sizes() {
        let stock = Stock {
            sheet_mm: [3000.0, 1500.0],
            ..Stock::default()
        };
        let usable = [2980.0, 1480.0];
        let m = unfit_message("R01C01", [7500.0, 3141.6], [7500.0, 3141.6], &stock, usable);
        for want in [
            "R01C01",
            "fits_sheet",
            "7500 × 3141.6 mm",
            "3000 × 1500 mm",
            "2980 × 1480 mm",
            "stock.sheet_mm",
            "layout.rows/cols",
        ] {
            assert!(m.contains(want), "{want:?} not in {m}");
        }
        assert!(!m.contains("cut/ frame"), "{m}");
        // Fits when turned freely, not by quarter turns in its frame.
        let m = unfit_message("R01C02", [2000.0, 1000.0], [2100.0, 1900.0], &stock, usable);
        assert!(m.contains("in its cut/ frame 2100 × 1900 mm"), "{m}");
    }

    #[test]
    fn summary_line_gives_count_size_and_utilisation_range() {
        let n = report::Nesting {
            sheet_mm: [5000.0, 2500.0],
            usable_mm: [4980.0, 2480.0],
            material: String::new(),
            sheets: 2,
            utilisation: 0.6,
            sheet_utilisation: vec![0.75, 0.45],
            parts_placed: 7,
            unfit: Vec::new(),
        };
        assert_eq!(
            summary_line(&n),
            "nesting: 2 sheets of 5000 × 2500 mm, utilisation 60.0 % (45.0–75.0)"
        );
    }
}
