//! `report.json` and `report.csv`: the [`Report`] as files.
//!
//! In: a [`Report`]. Out: pretty JSON whose key order is the struct order
//! (serde derives fields in declaration order) and one CSV row per panel with
//! the fields of [`PanelRow`] in the same order (`failures` joined by `;`,
//! a missing value empty). Floats are written by `ryu` (serde_json and csv
//! both): the shortest text that reads back to the same `f64`, so equal
//! numbers give equal bytes. A non-finite float is written as JSON `null`.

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

/// Column names of `report.csv`, the [`PanelRow`] fields in order.
pub const CSV_HEADER: [&str; 21] = [
    "id",
    "mold",
    "kind",
    "k_mean",
    "delta_panel_max",
    "delta_panel_avg",
    "delta_mold_max",
    "delta_mold_avg",
    "delta_panel_max_rel",
    "delta_panel_avg_rel",
    "delta_mold_max_rel",
    "delta_mold_avg_rel",
    "l_err",
    "diag_err",
    "kink_max_deg",
    "gap_max_mm",
    "iterations",
    "converged",
    "pass",
    "failures",
    "dxf",
];

/// One panel as CSV fields (floats via `ryu`, like serde_json).
fn csv_record(p: &PanelRow) -> Vec<String> {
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
        f(p.k_mean),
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
    ]
}

/// The float text serde_json writes, so JSON and CSV agree digit for digit.
fn ryu_text(x: f64) -> String {
    serde_json::Value::from(x).to_string()
}

/// The CSV text of `report.csv`: header plus one row per panel.
pub fn to_csv(report: &Report) -> String {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(CSV_HEADER).expect("in-memory CSV");
    for p in &report.panels {
        w.write_record(csv_record(p)).expect("in-memory CSV");
    }
    String::from_utf8(w.into_inner().expect("in-memory CSV")).expect("CSV of UTF-8 fields")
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
