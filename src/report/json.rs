//! `report.json` and `report.csv`: the [`Report`] as files.
//!
//! In: a [`Report`]. Out: pretty JSON whose key order is the struct order
//! (serde derives fields in declaration order) and one CSV row per panel with
//! the fields of [`PanelRow`] in the same order (`failures` joined by `;`,
//! a missing value empty). Floats are written by `ryu` (serde_json and csv
//! both): the shortest text that reads back to the same `f64`, so equal
//! numbers give equal bytes. A non-finite float is written as JSON `null`.
//!
//! `report.csv` names the unit of every column ([`CSV_HEADER`]: `_mm`
//! millimetres, `_deg` degrees, `_per_m2` 1/m², `_rel` divided by the mean
//! panel bounding-box diagonal, `_ratio` a ratio of lengths). The curvature
//! columns (`k_mean`, the mold's `mold_k`, the interval `k_lo`, `k_hi` and
//! `k_star`) are converted to 1/m² so the header does not depend on the
//! model unit. The run's identification comes first, as lines starting with `#`
//! (project, tool and version, sha256 of each input, the normalization), and
//! holds no comma, so a spreadsheet shows each in its first cell and the
//! table below it; readers skip them with `comment='#'` (pandas) or
//! `ReaderBuilder::comment(Some(b'#'))` (Rust csv).

use super::{PanelRow, Report};
use crate::{Error, Result};
use std::path::Path;

/// The JSON text of `report.json` (pretty, trailing newline).
pub fn to_json(report: &Report) -> String {
    let mut s = serde_json::to_string_pretty(report).expect("a report always serializes");
    s.push('\n');
    s
}

/// Read back a `report.json`.
pub fn from_json(text: &str, file: &Path) -> Result<Report> {
    serde_json::from_str(text).map_err(|e| Error::input(file, format!("not a report.json: {e}")))
}

/// Column names of `report.csv`, the [`PanelRow`] fields in order, each
/// with its unit; `k_interval` is split into `k_lo_per_m2` and
/// `k_hi_per_m2` (signed, lo ≤ hi; empty, like `k_star_per_m2`, when the
/// panel has no interval).
pub const CSV_HEADER: [&str; 28] = [
    "id",
    "mold",
    "kind",
    "k_mean_per_m2",
    "delta_panel_max_mm",
    "delta_panel_avg_mm",
    "delta_mold_max_mm",
    "delta_mold_avg_mm",
    "delta_panel_max_rel",
    "delta_panel_avg_rel",
    "delta_mold_max_rel",
    "delta_mold_avg_rel",
    "l_err_ratio",
    "diag_err_ratio",
    "kink_max_deg",
    "gap_max_mm",
    "iterations",
    "converged",
    "pass",
    "failures",
    "dxf",
    "cause",
    "suggestion",
    "mold_k_per_m2",
    "k_lo_per_m2",
    "k_hi_per_m2",
    "k_star_per_m2",
    "kink_jet_max_deg",
];

/// One panel as CSV fields (floats via `ryu`, like serde_json); `per_m2`
/// converts a curvature in 1/(model unit)² to 1/m².
fn csv_record(p: &PanelRow, per_m2: f64) -> Vec<String> {
    let f = |x: f64| {
        if x.is_finite() {
            ryu_text(x)
        } else {
            String::new()
        }
    };
    vec![
        p.id.clone(),
        p.mold.clone(),
        p.kind.as_str().to_string(),
        f(p.k_mean * per_m2),
        f(p.delta_panel_max),
        f(p.delta_panel_avg),
        f(p.delta_mold_max),
        f(p.delta_mold_avg),
        f(p.delta_panel_max_rel),
        f(p.delta_panel_avg_rel),
        f(p.delta_mold_max_rel),
        f(p.delta_mold_avg_rel),
        f(p.l_err),
        f(p.diag_err),
        f(p.kink_max_deg),
        f(p.gap_max_mm),
        p.iterations.to_string(),
        p.converged.to_string(),
        p.pass.to_string(),
        p.failures.join(";"),
        p.dxf.clone(),
        p.cause.map(|c| c.as_str().to_string()).unwrap_or_default(),
        p.suggestion.clone().unwrap_or_default(),
        f(p.mold_k * per_m2),
        p.k_interval.map(|k| f(k[0] * per_m2)).unwrap_or_default(),
        p.k_interval.map(|k| f(k[1] * per_m2)).unwrap_or_default(),
        p.k_star.map(|k| f(k * per_m2)).unwrap_or_default(),
        f(p.kink_jet_max_deg),
    ]
}

/// The float text serde_json writes, so JSON and CSV agree digit for digit.
fn ryu_text(x: f64) -> String {
    serde_json::Value::from(x).to_string()
}

/// Text for a `#` line: no control character (a line break would end the
/// comment) and no comma (a spreadsheet would split the line into cells).
fn comment_text(s: &str) -> String {
    s.chars()
        .map(|c| if c.is_control() || c == ',' { ' ' } else { c })
        .collect()
}

/// The `#` lines that open `report.csv`: the run's identification.
pub fn csv_preamble(report: &Report) -> String {
    let r = &report.run;
    let mut s = format!(
        "# {} {} tolerance report; project {}\n",
        comment_text(&r.tool),
        comment_text(&r.version),
        comment_text(&r.project)
    );
    if let Some(sample) = &r.sample {
        s += &format!("# surface: built-in sample {}\n", comment_text(sample));
    }
    for f in &r.inputs {
        s += &format!(
            "# {} {} sha256 {}\n",
            comment_text(&f.role),
            comment_text(&f.file),
            comment_text(&f.sha256)
        );
    }
    s += &format!(
        "# units: lengths mm; curvature 1/m^2; _rel = value / {} mm (mean panel bounding-box diagonal); lines starting with # are comments\n",
        ryu_text(report.summary.normalization_mm)
    );
    s
}

/// The CSV text of `report.csv`: the `#` identification lines, the header
/// and one row per panel.
pub fn to_csv(report: &Report) -> String {
    // 1/(model unit)² → 1/m²: divide by (m per unit)².
    let m_per_unit = report.units.mm_per_unit / 1000.0;
    let per_m2 = 1.0 / (m_per_unit * m_per_unit);
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(CSV_HEADER).expect("in-memory CSV");
    for p in &report.panels {
        w.write_record(csv_record(p, per_m2))
            .expect("in-memory CSV");
    }
    let table =
        String::from_utf8(w.into_inner().expect("in-memory CSV")).expect("CSV of UTF-8 fields");
    csv_preamble(report) + &table
}

fn write(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).map_err(|source| Error::Output {
        path: path.to_path_buf(),
        source,
    })
}

/// Write `report.json`.
pub fn write_json(path: &Path, report: &Report) -> Result<()> {
    write(path, &to_json(report))
}

/// Write `report.csv`.
pub fn write_csv(path: &Path, report: &Report) -> Result<()> {
    write(path, &to_csv(report))
}
