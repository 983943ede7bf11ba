//! The bill of materials: every mold's blocks as `molds.csv` and as a table
//! of `report.html` (`docs/design.md`, "The report").
//!
//! In: a [`Report`] whose mold rows carry their [`super::BlockRow`]s. Out:
//! the CSV text (the `#` identification lines of `report.csv`, then one row
//! per block, one `total` row per mold and one for the job; units in the
//! header: `_mm` millimetres, `_m3` cubic metres, panels joined by `;`) and
//! the HTML table. Stock is the bounding block of each block: what a shop
//! orders or glues up before milling.

use std::fmt::Write;

use super::html::{escape, num};
use super::json::csv_preamble;
use super::Report;

/// Above this many blocks the HTML table has one line per mold (the
/// blocks are in `molds.csv`), so the printed report stays short.
pub const FULL_TABLE_BLOCKS: usize = 60;

/// Column names of `molds.csv`.
pub const CSV_HEADER: [&str; 8] = [
    "mold",
    "block",
    "size_x_mm",
    "size_y_mm",
    "size_z_mm",
    "stock_m3",
    "panels",
    "stl",
];

fn f(x: f64) -> String {
    serde_json::Value::from(x).to_string()
}

/// The text of `molds.csv`.
pub fn to_csv(report: &Report) -> String {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(CSV_HEADER).expect("in-memory CSV");
    let (mut blocks, mut stock) = (0usize, 0.0f64);
    for m in report.molds.iter().filter(|m| !m.blocks.is_empty()) {
        for b in &m.blocks {
            w.write_record([
                m.id.clone(),
                b.id.clone(),
                f(b.size_mm[0]),
                f(b.size_mm[1]),
                f(b.size_mm[2]),
                f(b.stock_m3),
                b.panels.join(";"),
                b.stl.clone(),
            ])
            .expect("in-memory CSV");
        }
        w.write_record([
            m.id.clone(),
            "total".into(),
            String::new(),
            String::new(),
            String::new(),
            f(m.stock_m3),
            m.panels.join(";"),
            String::new(),
        ])
        .expect("in-memory CSV");
        blocks += m.blocks.len();
        stock += m.stock_m3;
    }
    w.write_record([
        "total".into(),
        format!("{blocks} blocks"),
        String::new(),
        String::new(),
        String::new(),
        f(stock),
        String::new(),
        String::new(),
    ])
    .expect("in-memory CSV");
    let table =
        String::from_utf8(w.into_inner().expect("in-memory CSV")).expect("CSV of UTF-8 fields");
    csv_preamble(report) + &table
}

/// A block's panels for the HTML table: the ids when few, else their count
/// (the ids are in `molds.csv`), so the printed report stays short.
fn carried(panels: &[String]) -> String {
    if panels.len() <= 6 {
        escape(&panels.join(" "))
    } else {
        format!("{} panels (ids in molds.csv)", panels.len())
    }
}

/// The bill-of-materials section of `report.html` (empty without blocks).
pub fn html(report: &Report) -> String {
    let mut h = String::new();
    let failed: Vec<_> = report.molds.iter().filter(|m| m.error.is_some()).collect();
    if report.molds.iter().all(|m| m.blocks.is_empty()) && failed.is_empty() {
        return h;
    }
    h.push_str("<h2>Bill of materials</h2><table><thead><tr><th class=\"t\">mold</th><th class=\"t\">block</th><th>x mm</th><th>y mm</th><th>height mm</th><th>stock m³</th><th class=\"t\">panels</th></tr></thead><tbody>");
    let (mut blocks, mut stock) = (0usize, 0.0f64);
    let total: usize = report.molds.iter().map(|m| m.blocks.len()).sum();
    let full = total <= FULL_TABLE_BLOCKS;
    for m in report.molds.iter().filter(|m| !m.blocks.is_empty()) {
        if !full {
            // One line per mold: its largest footprint and height.
            let big = |d: usize| m.blocks.iter().map(|b| b.size_mm[d]).fold(0.0, f64::max);
            let _ = write!(
                h,
                r#"<tr><td class="t">{}</td><td class="t">{} blocks, largest</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td class="w">{} panels</td></tr>"#,
                escape(&m.id),
                m.blocks.len(),
                num(big(0)),
                num(big(1)),
                num(big(2)),
                num(m.stock_m3),
                m.panels.len()
            );
            blocks += m.blocks.len();
            stock += m.stock_m3;
            continue;
        }
        for b in &m.blocks {
            let _ = write!(
                h,
                r#"<tr><td class="t">{}</td><td class="t">{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td class="w">{}</td></tr>"#,
                escape(&m.id),
                escape(&b.id),
                num(b.size_mm[0]),
                num(b.size_mm[1]),
                num(b.size_mm[2]),
                num(b.stock_m3),
                carried(&b.panels)
            );
        }
        let _ = write!(
            h,
            r#"<tr><th class="t">{}</th><th class="t">{} blocks</th><td></td><td></td><td></td><th>{}</th><td class="w">{} panels</td></tr>"#,
            escape(&m.id),
            m.blocks.len(),
            num(m.stock_m3),
            m.panels.len()
        );
        blocks += m.blocks.len();
        stock += m.stock_m3;
    }
    let _ = write!(
        h,
        r#"<tr><th class="t">total</th><th class="t">{blocks} blocks</th><td></td><td></td><td></td><th>{}</th><td></td></tr></tbody></table>"#,
        num(stock)
    );
    if !full {
        let _ = write!(
            h,
            r#"<p class="note">{total} blocks: each block’s size, stock and panels are in molds.csv and report.json (molds[].blocks).</p>"#
        );
    }
    for m in failed {
        let _ = write!(
            h,
            r#"<p class="note">Mold {} cannot be milled: {}</p>"#,
            escape(&m.id),
            escape(m.error.as_deref().unwrap_or(""))
        );
    }
    h
}
