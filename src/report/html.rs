//! `report.html`: the QA page, one self-contained file (inline CSS and SVG,
//! a few lines of inline script for sorting the table; nothing from the
//! network), deterministic bytes for a given report (`docs/design.md`, "The
//! report"; the paper's Fig. 17 for the deviations).
//!
//! In: a [`Report`] and, per panel row, its boundary polyline in model units
//! (design side). Out: HTML with
//! - what run it is (project, tool version, sha256 of the config and of the
//!   surface files) and a PASS/FAIL banner;
//! - the summary against the tolerances;
//! - the maps ([`super::svg_maps`]): panel ids, molds in distinct hues,
//!   failing panels outlined, axes in metres and a north arrow; δ_panel per
//!   panel with its legend in mm; the seams' face-normal kinks and their jet
//!   kinks (before and after the joint seam step, on one scale, when it
//!   ran) with legends in degrees; pass/fail;
//! - per-mold worst values; with `clustering.method = "fewest"` the panels'
//!   intervals of mold curvatures and the chosen molds
//!   ([`super::intervals_svg`]); histograms against the tolerance lines
//!   ([`super::histogram`]);
//! - the panel table, failing panels first, then by id (click a header to
//!   re-sort). Up to [`FULL_TABLE_PANELS`] panels every row is in full; above
//!   it the table holds the failing panels (at most [`FULL_TABLE_PANELS`])
//!   and the [`WORST_N`] worst of each toleranced value, and every other
//!   panel is one line of a compact listing, which keeps a 10 000-panel page
//!   a few megabytes (`report.csv` / `report.json` have every value).
//!
//! A print stylesheet (`print.css`) sets A3 landscape and sizes the table so
//! that every column is on the page. All text is HTML-escaped.

use super::histogram::histogram_svg;
use super::svg_maps::{self, mold_colors, View};
use super::{Nesting, PanelRow, Report};
use crate::{Error, Result, Vec3};
use std::fmt::Write as _;
use std::path::Path;

pub use super::svg_maps::{
    COLOR_FAIL, COLOR_PASS, COLOR_PLANE, COLOR_PSEUDOSPHERE, COLOR_SPHERE, KINK_SCALE, SCALE,
};

/// Up to this many panels the table lists every panel in full.
pub const FULL_TABLE_PANELS: usize = 1000;
/// Failing panels listed in "Why panels fail" (the rest are in report.json).
pub const CAUSE_ROWS: usize = 100;
/// Above [`FULL_TABLE_PANELS`], the worst panels per toleranced value that
/// the table lists in full besides the failing ones.
pub const WORST_N: usize = 25;

/// The print stylesheet (A3 landscape).
const PRINT_CSS: &str = include_str!("print.css");

/// Escape text for HTML element content and attribute values.
pub fn escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            _ => o.push(c),
        }
    }
    o
}

/// A number for people: 4 significant digits, scientific when small or large.
pub fn num(x: f64) -> String {
    if x.is_nan() {
        "NaN".into()
    } else if x.is_infinite() {
        if x > 0.0 { "∞" } else { "−∞" }.into()
    } else if x == 0.0 {
        "0".into()
    } else if (1e-3..1e5).contains(&x.abs()) {
        let digits = (3 - x.abs().log10().floor() as i32).max(0) as usize;
        let s = format!("{x:.digits$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        format!("{x:.3e}")
    }
}

const STYLE: &str = r#"
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,Arial,sans-serif;margin:24px;color:#1b1b1b;background:#ffffff}
h1{font-size:22px;margin:0 0 12px}h2{font-size:18px;margin:28px 0 8px}
.banner{padding:14px 18px;font-size:22px;font-weight:700;color:#ffffff;border-radius:6px}
.banner.pass{background:#2e7d32}.banner.fail{background:#9e1b1b}
table{border-collapse:collapse;font-size:13px}
th,td{border:1px solid #c8c8c8;padding:3px 7px;text-align:right;white-space:nowrap}
th{background:#f0f0f0;cursor:pointer}
td.t,th.t{text-align:left}
td.w{white-space:normal;max-width:560px;text-align:left}
tr.failrow td{background:#fff1e0}
td.bad{background:#ffd2cc;font-weight:700}
.ok{color:#2e7d32;font-weight:700}.no{color:#c62828;font-weight:700}
.maps,.hists{display:flex;flex-wrap:wrap;gap:16px}
.sheets{display:flex;flex-wrap:wrap;gap:8px}.sheets figcaption{font-size:11px}
figure{margin:0}figcaption{font-size:13px;margin:4px 0}
.ht{font-size:13px;font-weight:700}.ax{font-size:11px}.tol{fill:#c00000}
.sw{display:inline-block;width:12px;height:12px;border:1px solid #333;vertical-align:middle;margin:0 4px 0 10px}
.scroll{overflow-x:auto}
table.run{margin:0 0 12px;font-size:12px}table.run th{cursor:auto}
.sha{font-family:ui-monospace,Menlo,Consolas,monospace;font-size:11px;color:#333333}
svg.map,svg.legend{max-width:100%;height:auto;display:block}
.lbl{text-anchor:middle;dominant-baseline:middle;fill:#000000}
.nl{font-size:13px;font-weight:700}
pre.compact{font-size:11px;line-height:1.2}
.note{font-size:12px;color:#555555;max-width:1100px}
.ivs{display:flex;flex-wrap:wrap;gap:16px}svg.iv{max-width:100%;height:auto;display:block}
"#;

/// Sorting by a clicked header: numbers by value (`data-v`), text otherwise.
const SCRIPT: &str = r#"
document.querySelectorAll('table.sortable th').forEach(function(th,i){th.addEventListener('click',function(){
var tb=th.closest('table').tBodies[0],rows=Array.prototype.slice.call(tb.rows),asc=th.dataset.asc!=='1';th.dataset.asc=asc?'1':'0';
rows.sort(function(a,b){var x=a.cells[i],y=b.cells[i],p=parseFloat(x.dataset.v),q=parseFloat(y.dataset.v),r;
if(!isNaN(p)&&!isNaN(q)){r=p-q}else{r=x.textContent.localeCompare(y.textContent)}return asc?r:-r});
rows.forEach(function(r){tb.appendChild(r)})})});
"#;

fn td_num(x: f64, bad: bool) -> String {
    format!(
        r#"<td data-v="{}"{}>{}</td>"#,
        if x.is_finite() {
            format!("{x:e}")
        } else {
            "NaN".into()
        },
        if bad { r#" class="bad""# } else { "" },
        escape(&num(x))
    )
}

fn td_text(s: &str, bad: bool) -> String {
    format!(
        r#"<td class="t{}">{}</td>"#,
        if bad { " bad" } else { "" },
        escape(s)
    )
}

/// One row of the panel table.
fn panel_row(h: &mut String, p: &PanelRow) {
    let fails = |n: &str| p.failures.iter().any(|f| f == n);
    let _ = write!(h, "<tr{}>", if p.pass { "" } else { r#" class="failrow""# });
    h.push_str(&td_text(&p.id, false));
    h.push_str(&td_text(&p.mold, false));
    h.push_str(&td_text(p.kind.as_str(), false));
    h.push_str(&td_num(p.k_mean, false));
    h.push_str(&td_num(p.delta_panel_max, fails("delta_panel_max")));
    h.push_str(&td_num(p.delta_panel_avg, false));
    h.push_str(&td_num(p.delta_mold_max, fails("delta_mold_max")));
    h.push_str(&td_num(p.delta_mold_avg, false));
    h.push_str(&td_num(p.delta_panel_max_rel, false));
    h.push_str(&td_num(p.delta_panel_avg_rel, false));
    h.push_str(&td_num(p.delta_mold_max_rel, false));
    h.push_str(&td_num(p.delta_mold_avg_rel, false));
    h.push_str(&td_num(p.l_err, fails("l_err")));
    h.push_str(&td_num(p.diag_err, false));
    h.push_str(&td_num(p.kink_max_deg, fails("kink_max_deg")));
    h.push_str(&td_num(p.kink_jet_max_deg, false));
    h.push_str(&td_num(p.gap_max_mm, fails("gap_max_mm")));
    h.push_str(&td_num(p.iterations as f64, false));
    h.push_str(&td_text(
        if p.converged { "yes" } else { "no" },
        !p.converged,
    ));
    h.push_str(&td_text(if p.pass { "pass" } else { "FAIL" }, !p.pass));
    let cause = p
        .cause
        .map(|c| format!(" → {}", c.as_str()))
        .unwrap_or_default();
    let _ = write!(
        h,
        r#"<td class="t fc">{}{}</td>"#,
        escape(&p.failures.join(", ")),
        escape(&cause)
    );
    h.push_str(&td_text(&p.dxf, false));
    h.push_str("</tr>");
}

/// Which panels the table lists in full: all up to [`FULL_TABLE_PANELS`];
/// above, the failing ones (at most that many) and the [`WORST_N`] worst of
/// each toleranced value. `true` at index `i` = panel `i` in full.
fn full_rows(report: &Report) -> Vec<bool> {
    let n = report.panels.len();
    if n <= FULL_TABLE_PANELS {
        return vec![true; n];
    }
    let mut full = vec![false; n];
    let mut failing = 0;
    for (i, p) in report.panels.iter().enumerate() {
        if !p.pass && failing < FULL_TABLE_PANELS {
            full[i] = true;
            failing += 1;
        }
    }
    let keys: [&dyn Fn(&PanelRow) -> f64; 5] = [
        &|p| p.delta_panel_max,
        &|p| p.delta_mold_max,
        &|p| p.l_err,
        &|p| p.kink_max_deg,
        &|p| p.gap_max_mm,
    ];
    for key in keys {
        let mut idx: Vec<usize> = (0..n).collect();
        // Largest first, NaN first of all; ties by panel order.
        idx.sort_by(|&a, &b| {
            let (x, y) = (key(&report.panels[a]), key(&report.panels[b]));
            let (x, y) = (
                if x.is_nan() { f64::INFINITY } else { x },
                if y.is_nan() { f64::INFINITY } else { y },
            );
            y.total_cmp(&x).then(a.cmp(&b))
        });
        for &i in idx.iter().take(WORST_N) {
            full[i] = true;
        }
    }
    full
}

/// A compact listing line (fixed-width columns).
fn compact_line(h: &mut String, p: &PanelRow) {
    let _ = writeln!(
        h,
        "{:<12} {:<6} {:<4} {:>9} {:>9} {:>9} {:>7} {:>7} {:>8} {:>4} {}",
        escape(&p.id),
        escape(&p.mold),
        if p.pass { "pass" } else { "FAIL" },
        num(p.delta_panel_max),
        num(p.delta_mold_max),
        num(p.l_err),
        num(p.kink_max_deg),
        num(p.kink_jet_max_deg),
        num(p.gap_max_mm),
        p.iterations,
        escape(&p.failures.join(","))
    );
}

/// The run's identification block.
fn run_block(h: &mut String, report: &Report) {
    let r = &report.run;
    h.push_str(r#"<table class="run"><tbody>"#);
    let _ = write!(
        h,
        r#"<tr><th class="t">project</th><td class="t">{}</td></tr><tr><th class="t">tool</th><td class="t">{} {}</td></tr>"#,
        escape(&r.project),
        escape(&r.tool),
        escape(&r.version)
    );
    if let Some(sample) = &r.sample {
        let _ = write!(
            h,
            r#"<tr><th class="t">surface</th><td class="t">built-in sample “{}”</td></tr>"#,
            escape(sample)
        );
    }
    for f in &r.inputs {
        let _ = write!(
            h,
            r#"<tr><th class="t">{}</th><td class="t">{} <span class="sha">sha256 {}</span></td></tr>"#,
            escape(&f.role),
            escape(&f.file),
            escape(&f.sha256)
        );
    }
    h.push_str("</tbody></table>");
}

/// The page's `<head>` and the styles.
fn head(h: &mut String, report: &Report) {
    h.push_str("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">");
    h.push_str("<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">");
    let project = if report.run.project.is_empty() {
        String::new()
    } else {
        format!("{} — ", escape(&report.run.project))
    };
    let _ = write!(
        h,
        "<title>{project}isopanel tolerance report — {}</title><style>{STYLE}{PRINT_CSS}</style></head><body>",
        if report.summary.pass { "PASS" } else { "FAIL" }
    );
}

/// The report page. `outlines[i]` is the boundary of `report.panels[i]`
/// (model units); with a different count the maps are left out.
pub fn render(report: &Report, outlines: &[Vec<Vec3>]) -> String {
    render_with_sheets(report, outlines, &[])
}

/// [`render`] with a thumbnail per stock sheet (`sheets[k]`: an inline SVG
/// of sheet k + 1) in the "Stock sheets" section, shown when the report has
/// a nesting.
pub fn render_with_sheets(report: &Report, outlines: &[Vec<Vec3>], sheets: &[String]) -> String {
    let s = &report.summary;
    let t = &report.tolerances;
    let u = &report.units;
    let mut h = String::new();
    head(&mut h, report);
    if report.run.project.is_empty() {
        h.push_str("<h1>isopanel tolerance report</h1>");
    } else {
        let _ = write!(
            h,
            "<h1>isopanel tolerance report: {}</h1>",
            escape(&report.run.project)
        );
    }
    run_block(&mut h, report);
    if s.pass {
        let _ = write!(
            h,
            r#"<div class="banner pass">PASS — all {} panels within tolerance</div>"#,
            s.panels
        );
    } else {
        let _ = write!(
            h,
            r#"<div class="banner fail">FAIL — {} of {} panels outside tolerance</div>"#,
            s.failed, s.panels
        );
    }

    causes(&mut h, report);

    // Summary against the tolerances.
    let worst = |f: &dyn Fn(&PanelRow) -> f64| {
        report.panels.iter().map(f).fold(0.0, |m: f64, v| {
            if v.is_nan() || m.is_nan() {
                f64::NAN
            } else {
                m.max(v)
            }
        })
    };
    let failing = |name: &str| {
        report
            .panels
            .iter()
            .filter(|p| p.failures.iter().any(|f| f == name))
            .count()
    };
    let converged = report.panels.iter().filter(|p| p.converged).count();
    h.push_str("<h2>Summary</h2><table><thead><tr><th class=\"t\">quantity</th><th>value</th><th>tolerance</th><th>failing panels</th><th class=\"t\">status</th></tr></thead><tbody>");
    let mut srow = |name: &str, value: String, tol: String, fails: Option<usize>| {
        let status = match fails {
            Some(0) => r#"<span class="ok">ok</span>"#.to_string(),
            Some(_) => r#"<span class="no">FAIL</span>"#.to_string(),
            None => String::new(),
        };
        let _ = write!(
            h,
            r#"<tr><td class="t">{}</td><td>{}</td><td>{}</td><td>{}</td><td class="t">{}</td></tr>"#,
            escape(name),
            escape(&value),
            escape(&tol),
            fails.map(|f| f.to_string()).unwrap_or_default(),
            status
        );
    };
    if s.revolution > 0 {
        srow(
            "panels (on a surface of revolution)",
            format!("{} ({})", s.panels, s.revolution),
            String::new(),
            None,
        );
    } else {
        srow(
            "panels (plane / sphere / pseudosphere)",
            format!(
                "{} ({} / {} / {})",
                s.panels, s.flat, s.positive, s.negative
            ),
            String::new(),
            None,
        );
    }
    srow("molds", s.molds.to_string(), String::new(), None);
    if let Some(c) = &report.clustering {
        let rounds = c
            .rounds
            .map(|r| format!(", {r} verification round{}", if r == 1 { "" } else { "s" }))
            .unwrap_or_default();
        srow(
            "mold choice (clustering.method)",
            format!("{}: {} curved molds{rounds}", c.method, c.curved_molds),
            String::new(),
            None,
        );
    }
    srow(
        "converged",
        format!("{converged} of {}", s.panels),
        "all".into(),
        Some(failing("converged")),
    );
    srow(
        "δ_panel max (mm)",
        num(s.delta_panel_max),
        format!("≤ {}", num(t.delta_panel_max_mm)),
        Some(failing("delta_panel_max")),
    );
    srow(
        "δ_panel avg (mm)",
        num(s.delta_panel_avg),
        String::new(),
        None,
    );
    srow(
        "δ_mold max (mm)",
        num(s.delta_mold_max),
        format!("≤ {}", num(t.delta_mold_max_mm)),
        Some(failing("delta_mold_max")),
    );
    srow(
        "δ_mold avg (mm)",
        num(s.delta_mold_avg),
        String::new(),
        None,
    );
    srow(
        "δ_panel max / avg, normalized",
        format!(
            "{} / {}",
            num(s.delta_panel_max_rel),
            num(s.delta_panel_avg_rel)
        ),
        String::new(),
        None,
    );
    srow(
        "δ_mold max / avg, normalized",
        format!(
            "{} / {}",
            num(s.delta_mold_max_rel),
            num(s.delta_mold_avg_rel)
        ),
        String::new(),
        None,
    );
    srow("L-err, all edges", num(s.l_err), String::new(), None);
    srow(
        "L-err, worst panel",
        num(worst(&|p| p.l_err)),
        format!("≤ {}", num(t.l_err_max)),
        Some(failing("l_err")),
    );
    srow(
        "face-diagonal error, worst panel",
        num(s.diag_err),
        String::new(),
        None,
    );
    // With the joint seam step, each kink as "before → after" it.
    let joint = report.joint_seams.as_ref();
    let kink = |before: Option<f64>, after: f64| match before {
        Some(b) => format!("{} → {}", num(b), num(after)),
        None => num(after),
    };
    srow(
        "kink angle max (°)",
        kink(joint.map(|j| j.before.kink_max_deg), s.kink_max_deg),
        format!("≤ {}", num(t.kink_max_deg)),
        Some(failing("kink_max_deg")),
    );
    srow(
        "jet kink max (°)",
        kink(joint.map(|j| j.before.kink_jet_max_deg), s.kink_jet_max_deg),
        String::new(),
        None,
    );
    srow(
        "jet kink mean (°)",
        kink(
            joint.map(|j| j.before.kink_jet_mean_deg),
            s.kink_jet_mean_deg,
        ),
        String::new(),
        None,
    );
    srow(
        "seam gap max (mm)",
        num(s.gap_max_mm),
        format!("≤ {}", num(t.gap_max_mm)),
        Some(failing("gap_max_mm")),
    );
    h.push_str("</tbody></table>");
    let _ = write!(
        h,
        r#"<p class="note">Lengths in mm (model unit “{}” = {} mm); curvatures K in 1/{}². Normalized values are divided by the mean panel bounding-box diagonal, {} mm (the paper’s Fig. 17 convention). Averages are over all vertices; L-err = ‖L′−L‖/‖L‖ over edge lengths. A panel passes when it converged and every toleranced value is within its limit. The kink tolerance judges the face-normal kink, which includes the faces’ discretization angle; the jet kink (between one-sided jet normals across the seam) does not.{}</p>"#,
        escape(&u.model),
        escape(&num(u.mm_per_unit)),
        escape(&u.model),
        escape(&num(s.normalization_mm)),
        joint.map(joint_sentence).unwrap_or_default()
    );

    // Maps.
    let colors = mold_colors(report);
    if outlines.len() == report.panels.len() && !outlines.is_empty() {
        let view = View::new(outlines);
        h.push_str("<h2>Panel map</h2><figure>");
        h.push_str(&svg_maps::panel_map(report, &view));
        h.push_str("<figcaption>Plan on the best-fit plane of the skin, north (+y of the model) up; axes in metres. Panel ids at the panel centres (zoom in, or print); failing panels outlined in orange. Molds:");
        for m in &report.molds {
            let _ = write!(
                h,
                r#"<span class="sw" style="background:{}"></span>{} ({})"#,
                colors.get(&m.id).copied().unwrap_or("#000000"),
                escape(&m.id),
                m.kind.as_str()
            );
        }
        let _ = write!(
            h,
            r#"<span class="sw" style="border:2px solid {COLOR_FAIL}"></span>failing</figcaption></figure>"#
        );
        h.push_str(r#"<div class="maps"><figure>"#);
        h.push_str(&svg_maps::deviation_map(report, &view));
        h.push_str("<figcaption>Deviation map: δ_panel max of each panel (distance of the placed panel to the design surface), mm.</figcaption></figure><figure>");
        // Pass/fail next to the deviations, before the seam maps: the first
        // thing a reviewer looks for.
        h.push_str(&svg_maps::pass_map(report, &view));
        let _ = write!(
            h,
            r#"<figcaption>By tolerance:<span class="sw" style="background:{COLOR_PASS}"></span>pass<span class="sw" style="background:{COLOR_FAIL}"></span>fail</figcaption></figure><figure>"#
        );
        h.push_str(&svg_maps::kink_map(report, &report.seams, &view));
        let _ = write!(
            h,
            "<figcaption>Kink map: each seam coloured by its largest angle between the panels’ face normals, degrees ({} seams).</figcaption></figure>",
            report.seams.len()
        );
        let jet = svg_maps::jet_kink_maps(report, &report.seams, &view);
        let captions: &[&str] = if jet.len() == 2 {
            &[
                "Jet kink before the joint seam step: each seam coloured by its largest angle between one-sided jet normals, degrees; same colour scale as the map after it.",
                "Jet kink after the joint seam step, on the scale of the map before it.",
            ]
        } else {
            &["Jet kink map: each seam coloured by its largest angle between one-sided jet normals (without the faces’ discretization angle), degrees."]
        };
        for (map, caption) in jet.iter().zip(captions) {
            let _ = write!(
                h,
                "<figure>{map}<figcaption>{caption}</figcaption></figure>"
            );
        }
        h.push_str("</div>");
    } else {
        h.push_str(r#"<h2>Panel map</h2><p class="note">No panel outlines were given.</p>"#);
    }

    // Per-mold summaries.
    h.push_str("<h2>Molds</h2><table class=\"sortable\"><thead><tr><th class=\"t\">id</th><th class=\"t\">kind</th><th>curvature K</th><th>radius / scale mm</th><th>panels</th><th>failing</th><th>worst δ_panel max mm</th><th>worst δ_mold max mm</th><th>worst L-err</th><th>worst kink °</th><th>worst gap mm</th><th class=\"t\">size / volume</th><th class=\"t\">solid</th></tr></thead><tbody>");
    for m in &report.molds {
        let _ = write!(
            h,
            r#"<tr><td class="t"><span class="sw" style="background:{}"></span>{}</td>"#,
            colors.get(&m.id).copied().unwrap_or("#000000"),
            escape(&m.id)
        );
        h.push_str(&td_text(m.kind.as_str(), false));
        h.push_str(&td_num(m.curvature, false));
        match m.radius_mm {
            Some(r) => h.push_str(&td_num(r, false)),
            None => h.push_str("<td>—</td>"),
        }
        h.push_str(&td_num(m.panels.len() as f64, false));
        h.push_str(&td_num(m.failed as f64, m.failed > 0));
        let worst = [
            (m.delta_panel_max, t.delta_panel_max_mm),
            (m.delta_mold_max, t.delta_mold_max_mm),
            (m.l_err_max, t.l_err_max),
            (m.kink_max_deg, t.kink_max_deg),
            (m.gap_max_mm, t.gap_max_mm),
        ];
        for (value, limit) in worst {
            h.push_str(&td_num(value, !super::within(value, limit)));
        }
        if m.blocks.is_empty() {
            h.push_str(&td_text(
                m.error.as_deref().map_or("—", |_| "cannot be milled"),
                m.error.is_some(),
            ));
        } else {
            h.push_str(&td_text(
                &format!(
                    "{} block{}, {} m³",
                    m.blocks.len(),
                    if m.blocks.len() == 1 { "" } else { "s" },
                    num(m.stock_m3)
                ),
                false,
            ));
        }
        h.push_str(&td_text(m.stl.as_deref().unwrap_or("—"), false));
        h.push_str("</tr>");
    }
    h.push_str("</tbody></table>");
    if report.panels.len() <= FULL_TABLE_PANELS {
        h.push_str("<table><thead><tr><th class=\"t\">mold</th><th class=\"t\">panel ids</th></tr></thead><tbody>");
        for m in &report.molds {
            let _ = write!(
                h,
                r#"<tr><td class="t">{}</td><td class="w">{}</td></tr>"#,
                escape(&m.id),
                escape(&m.panels.join(" "))
            );
        }
        h.push_str("</tbody></table>");
    } else {
        h.push_str(
            r#"<p class="note">Each mold’s panel ids are in report.json (molds[].panels).</p>"#,
        );
    }

    h.push_str(&super::intervals_svg::section(report));
    h.push_str(&super::meridian_svg::section(report, &colors));
    h.push_str(&super::bom::html(report));

    // Distributions.
    if let Some(n) = &report.nesting {
        stock_sheets(&mut h, n, sheets);
    }

    h.push_str("<h2>Distributions over panels</h2><div class=\"hists\">");
    let hists: [(&str, fn(&PanelRow) -> f64, Option<f64>); 7] = [
        (
            "δ_panel max (mm)",
            |p| p.delta_panel_max,
            Some(t.delta_panel_max_mm),
        ),
        (
            "δ_mold max (mm)",
            |p| p.delta_mold_max,
            Some(t.delta_mold_max_mm),
        ),
        ("L-err", |p| p.l_err, Some(t.l_err_max)),
        ("kink max (°)", |p| p.kink_max_deg, Some(t.kink_max_deg)),
        ("seam gap max (mm)", |p| p.gap_max_mm, Some(t.gap_max_mm)),
        ("δ_panel avg (mm)", |p| p.delta_panel_avg, None),
        ("δ_mold avg (mm)", |p| p.delta_mold_avg, None),
    ];
    for (title, value, limit) in hists {
        let values: Vec<f64> = report.panels.iter().map(value).collect();
        h.push_str(&histogram_svg(title, &values, limit));
    }
    h.push_str("</div>");

    // Panel table: failing first, then by id.
    let full = full_rows(report);
    let mut order: Vec<usize> = (0..report.panels.len()).collect();
    order.sort_by(|&a, &b| {
        let (a, b) = (&report.panels[a], &report.panels[b]);
        a.pass.cmp(&b.pass).then_with(|| a.id.cmp(&b.id))
    });
    let in_full = full.iter().filter(|&&f| f).count();
    h.push_str("<h2>Panels</h2>");
    if in_full < report.panels.len() {
        let _ = write!(
            h,
            r#"<p class="note">{in_full} of {} panels in full: the failing ones (up to {FULL_TABLE_PANELS}) and the {WORST_N} worst of each toleranced value; the others follow as one line each. Every value of every panel is in report.csv and report.json.</p>"#,
            report.panels.len()
        );
    }
    h.push_str("<div class=\"scroll\"><table class=\"sortable panels\"><thead><tr>");
    let k_head = format!("K mean 1/{}²", u.model);
    for (name, text) in [
        ("id", true),
        ("mold", true),
        ("kind", true),
        (k_head.as_str(), false),
        ("δ_panel max mm", false),
        ("δ_panel avg mm", false),
        ("δ_mold max mm", false),
        ("δ_mold avg mm", false),
        ("δ_panel max rel", false),
        ("δ_panel avg rel", false),
        ("δ_mold max rel", false),
        ("δ_mold avg rel", false),
        ("L-err", false),
        ("diag err", false),
        ("kink °", false),
        ("jet kink °", false),
        ("gap mm", false),
        ("iterations", false),
        ("converged", true),
        ("pass", true),
        ("failed checks", true),
        ("cut file", true),
    ] {
        let _ = write!(
            h,
            "<th{}>{}</th>",
            if text { r#" class="t""# } else { "" },
            escape(name)
        );
    }
    h.push_str("</tr></thead><tbody>");
    for &i in &order {
        if full[i] {
            panel_row(&mut h, &report.panels[i]);
        }
    }
    h.push_str("</tbody></table></div>");
    if in_full < report.panels.len() {
        h.push_str("<h2>Other panels</h2><pre class=\"compact\">");
        let _ = writeln!(
            h,
            "{:<12} {:<6} {:<4} {:>9} {:>9} {:>9} {:>7} {:>7} {:>8} {:>4} failed checks",
            "id", "mold", "", "δp max mm", "δm max mm", "L-err", "kink °", "jet °", "gap mm", "its"
        );
        for &i in &order {
            if !full[i] {
                compact_line(&mut h, &report.panels[i]);
            }
        }
        h.push_str("</pre>");
    }
    let _ = writeln!(h, "<script>{SCRIPT}</script></body></html>");
    h
}

/// The summary note's sentence on the joint seam step.
fn joint_sentence(j: &super::JointRow) -> String {
    let n = |k: usize, one: &str, many: &str| format!("{k} {}", if k == 1 { one } else { many });
    format!(
        " The joint seam step ran {}, solved {} of which {} kept, left {} alone (seams kinking less than {}°); its run time is in manifest.json.",
        n(j.sweeps, "sweep", "sweeps"),
        n(j.windows_solved, "window", "windows"),
        n(j.windows_kept, "was", "were"),
        j.windows_left_alone,
        escape(&num(j.skip_below_deg))
    )
}

/// "Why panels fail": per failing panel (at most [`CAUSE_ROWS`]) its
/// cause, the figures behind it and the split estimated to pass, then the
/// layout the summary suggests. Nothing when every panel passes.
fn causes(h: &mut String, report: &Report) {
    let failing: Vec<&PanelRow> = report.panels.iter().filter(|p| !p.pass).collect();
    if failing.is_empty() {
        return;
    }
    h.push_str("<h2>Why panels fail</h2>");
    let mut counts: Vec<(&str, usize)> = Vec::new();
    for p in &failing {
        let c = p.cause.map_or("unknown", |c| c.as_str());
        match counts.iter_mut().find(|(n, _)| *n == c) {
            Some((_, k)) => *k += 1,
            None => counts.push((c, 1)),
        }
    }
    let listed: Vec<String> = counts.iter().map(|(c, k)| format!("{k} {c}")).collect();
    let _ = write!(h, r#"<p class="note">{}"#, escape(&listed.join(", ")));
    if let Some(s) = &report.summary.suggestion {
        let _ = write!(h, "; suggestion: {}", escape(s));
    }
    h.push_str(".</p>");
    h.push_str(r#"<table class="causes"><thead><tr><th class="t">panel</th><th class="t">cause</th><th class="t">why</th><th class="t">suggestion</th></tr></thead><tbody>"#);
    for p in failing.iter().take(CAUSE_ROWS) {
        let _ = write!(
            h,
            r#"<tr><td class="t">{}</td><td class="t bad">{}</td><td class="w">{}</td><td class="t">{}</td></tr>"#,
            escape(&p.id),
            p.cause.map_or("—", |c| c.as_str()),
            escape(p.cause_detail.as_deref().unwrap_or("—")),
            escape(p.suggestion.as_deref().unwrap_or("—"))
        );
    }
    h.push_str("</tbody></table>");
    if failing.len() > CAUSE_ROWS {
        let _ = write!(
            h,
            r#"<p class="note">{} more failing panels: their causes are in report.json (panels[].cause).</p>"#,
            failing.len() - CAUSE_ROWS
        );
    }
}

/// The "Stock sheets" section: sheet size and material, per sheet its
/// thumbnail and utilisation, and the parts that fit no sheet.
fn stock_sheets(h: &mut String, n: &Nesting, sheets: &[String]) {
    h.push_str("<h2>Stock sheets</h2>");
    let material = if n.material.is_empty() {
        String::new()
    } else {
        format!(" of {}", escape(&n.material))
    };
    let _ = write!(
        h,
        r#"<p class="note">{} sheets{} of {} × {} mm (usable {} × {} mm inside the edge margin); {} parts placed, utilisation {} % (parts’ area over the sheets’ area). Files: <code>sheets/sheet-NNN.dxf</code>, placements in <code>sheets/nesting.json</code>.</p>"#,
        n.sheets,
        material,
        num(n.sheet_mm[0]),
        num(n.sheet_mm[1]),
        num(n.usable_mm[0]),
        num(n.usable_mm[1]),
        n.parts_placed,
        pct(n.utilisation),
    );
    if !n.unfit.is_empty() {
        let _ = write!(
            h,
            r#"<p class="no">{} parts fit no sheet (check <code>fits_sheet</code>):</p><ul class="unfit">"#,
            n.unfit.len()
        );
        for u in &n.unfit {
            let _ = write!(h, "<li>{}</li>", escape(&u.message));
        }
        h.push_str("</ul>");
    }
    h.push_str(r#"<div class="sheets">"#);
    for (k, u) in n.sheet_utilisation.iter().enumerate() {
        let _ = write!(
            h,
            r#"<figure class="sheet" aria-label="sheet-{:03}">{}<figcaption>sheet-{:03}: {} %</figcaption></figure>"#,
            k + 1,
            sheets.get(k).map(String::as_str).unwrap_or(""),
            k + 1,
            pct(*u)
        );
    }
    h.push_str("</div>");
}

/// A fraction as a percentage with one decimal.
fn pct(x: f64) -> String {
    format!("{:.1}", 100.0 * x)
}

/// Write `report.html`.
pub fn write_html(path: &Path, report: &Report, outlines: &[Vec<Vec3>]) -> Result<()> {
    write_html_with_sheets(path, report, outlines, &[])
}

/// Write `report.html` with the stock sheets' thumbnails (see
/// [`render_with_sheets`]).
pub fn write_html_with_sheets(
    path: &Path,
    report: &Report,
    outlines: &[Vec<Vec3>],
    sheets: &[String],
) -> Result<()> {
    std::fs::write(path, render_with_sheets(report, outlines, sheets)).map_err(|source| {
        Error::Output {
            path: path.to_path_buf(),
            source,
        }
    })
}
