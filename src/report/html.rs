//! `report.html`: the QA page, one self-contained file (inline CSS and SVG,
//! a few lines of inline script for sorting the table; nothing from the
//! network), deterministic bytes for a given report.
//!
//! In: a [`Report`] and, per panel row, its boundary polyline in model units
//! (design side). Out: HTML with
//! - a PASS/FAIL banner and the summary against the tolerances;
//! - two panel maps (SVG): the outlines projected to the best-fit plane of all
//!   outlines (PCA; viewed from the side the plane normal points to, chosen
//!   with a positive z component), filled by mold kind (red sphere, blue
//!   pseudosphere, light grey plane) and by pass/fail;
//! - histograms (SVG) of the panels' δ_panel,max, δ_mold,max and L-err with
//!   the tolerance marked;
//! - the panel table, failing panels first, then by id (click a header to
//!   re-sort); the mold listing.
//!
//! All text is HTML-escaped.

use super::{PanelRow, Report};
use crate::mesh::pca::principal_axes;
use crate::molds::MoldKind;
use crate::{Error, Result, Vec3};
use std::fmt::Write as _;
use std::path::Path;

/// Fill colours of the maps. Chosen saturated so a screenshot shows them.
pub const COLOR_SPHERE: &str = "#d62020";
pub const COLOR_PSEUDOSPHERE: &str = "#2050d6";
pub const COLOR_PLANE: &str = "#e4e4e4";
pub const COLOR_PASS: &str = "#3aa655";
pub const COLOR_FAIL: &str = "#ff9800";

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
fn num(x: f64) -> String {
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

fn kind_color(k: MoldKind) -> &'static str {
    match k {
        MoldKind::Sphere => COLOR_SPHERE,
        MoldKind::Pseudosphere => COLOR_PSEUDOSPHERE,
        MoldKind::Plane => COLOR_PLANE,
    }
}

/// Orthonormal frame of the best-fit plane of `pts`: (e1, e2, normal),
/// right-handed, e1 along the largest spread, normal with positive z (or y,
/// x when z vanishes), so the map is a top view and always the same.
fn best_fit_frame(pts: &[Vec3]) -> (Vec3, Vec3, Vec3) {
    let pa = principal_axes(pts);
    let mut e1 = pa.axes[0];
    let mut nrm = pa.axes[2];
    let lead = |v: &Vec3| {
        if v.z.abs() > 1e-9 {
            v.z
        } else if v.y.abs() > 1e-9 {
            v.y
        } else {
            v.x
        }
    };
    if lead(&nrm) < 0.0 {
        nrm = -nrm;
    }
    let imax = e1.iamax();
    if e1[imax] < 0.0 {
        e1 = -e1;
    }
    let e2 = nrm.cross(&e1);
    (e1, e2, nrm)
}

/// Panel outlines in map coordinates (x right, y down) fitted into width `w`
/// and at most height `h_max`, and the height they take.
fn project(outlines: &[Vec<Vec3>], w: f64, h_max: f64, pad: f64) -> (Vec<Vec<(f64, f64)>>, f64) {
    let all: Vec<Vec3> = outlines.iter().flatten().copied().collect();
    if all.is_empty() {
        return (vec![Vec::new(); outlines.len()], 2.0 * pad);
    }
    let (e1, e2, _) = best_fit_frame(&all);
    let uv: Vec<Vec<(f64, f64)>> = outlines
        .iter()
        .map(|o| o.iter().map(|p| (p.dot(&e1), -p.dot(&e2))).collect())
        .collect();
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(x, y) in uv.iter().flatten() {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    let tiny = (x1 - x0).max(y1 - y0).max(1e-300) * 1e-9;
    let s = ((w - 2.0 * pad) / (x1 - x0).max(tiny)).min((h_max - 2.0 * pad) / (y1 - y0).max(tiny));
    let ox = pad + ((w - 2.0 * pad) - s * (x1 - x0)) / 2.0;
    let poly = uv
        .into_iter()
        .map(|o| {
            o.into_iter()
                .map(|(x, y)| (ox + s * (x - x0), pad + s * (y - y0)))
                .collect()
        })
        .collect();
    (poly, s * (y1 - y0) + 2.0 * pad)
}

/// Map dimensions in CSS pixels.
const MAP_W: f64 = 600.0;

/// One SVG map: each panel a polygon filled by `fill`.
fn map_svg(
    report: &Report,
    poly: &[Vec<(f64, f64)>],
    h: f64,
    title: &str,
    fill: &dyn Fn(&PanelRow) -> &'static str,
) -> String {
    let mut s = String::new();
    let _ = write!(
        s,
        r##"<svg class="map" xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" role="img" aria-label="{t}"><rect width="{w}" height="{h}" fill="#ffffff"/>"##,
        w = MAP_W,
        h = num(h),
        t = escape(title)
    );
    let label = report.panels.len() <= 80;
    for (p, pts) in report.panels.iter().zip(poly) {
        if pts.len() < 3 {
            continue;
        }
        let mut d = String::new();
        for (x, y) in pts {
            let _ = write!(d, "{:.2},{:.2} ", x, y);
        }
        let _ = write!(
            s,
            r##"<polygon points="{}" fill="{}" stroke="#333333" stroke-width="0.6"><title>{} · mold {} · {}</title></polygon>"##,
            d.trim_end(),
            fill(p),
            escape(&p.id),
            escape(&p.mold),
            if p.pass { "pass" } else { "FAIL" }
        );
        if label {
            let n = pts.len() as f64;
            let cx = pts.iter().map(|q| q.0).sum::<f64>() / n;
            let cy = pts.iter().map(|q| q.1).sum::<f64>() / n;
            let _ = write!(
                s,
                r#"<text x="{cx:.1}" y="{cy:.1}" class="lbl">{}</text>"#,
                escape(&p.id)
            );
        }
    }
    s.push_str("</svg>");
    s
}

/// An SVG histogram of `values` on `[0, max(values, limit)]` with the
/// tolerance `limit` drawn as a dashed line.
fn histogram_svg(title: &str, values: &[f64], limit: Option<f64>) -> String {
    let (w, h, ml, mb, mt) = (380.0, 200.0, 40.0, 34.0, 22.0);
    let bins = 20usize;
    let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    let hi = finite
        .iter()
        .copied()
        .fold(limit.unwrap_or(0.0), f64::max)
        .max(1e-300)
        * 1.05;
    let mut counts = vec![0usize; bins];
    for v in &finite {
        let b = ((v / hi) * bins as f64)
            .floor()
            .clamp(0.0, (bins - 1) as f64) as usize;
        counts[b] += 1;
    }
    let cmax = counts.iter().copied().max().unwrap_or(0).max(1);
    let pw = w - ml - 10.0;
    let ph = h - mb - mt;
    let mut s = String::new();
    let _ = write!(
        s,
        r##"<svg class="hist" xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" role="img" aria-label="{t}"><rect width="{w}" height="{h}" fill="#ffffff"/><text x="{ml}" y="15" class="ht">{t}</text>"##,
        t = escape(title)
    );
    for (i, &c) in counts.iter().enumerate() {
        if c == 0 {
            continue;
        }
        let bh = ph * c as f64 / cmax as f64;
        let x = ml + pw * i as f64 / bins as f64;
        let _ = write!(
            s,
            r##"<rect x="{:.2}" y="{:.2}" width="{:.2}" height="{:.2}" fill="#5b7fa6"><title>{}</title></rect>"##,
            x,
            mt + ph - bh,
            pw / bins as f64 - 1.0,
            bh,
            c
        );
    }
    let _ = write!(
        s,
        r##"<line x1="{ml}" y1="{y}" x2="{x2}" y2="{y}" stroke="#000000"/><line x1="{ml}" y1="{mt}" x2="{ml}" y2="{y}" stroke="#000000"/><text x="{ml}" y="{ty}" class="ax">0</text><text x="{x2}" y="{ty}" class="ax" text-anchor="end">{hi}</text><text x="{lx}" y="{cy}" class="ax" text-anchor="end">{cmax}</text>"##,
        y = mt + ph,
        x2 = ml + pw,
        ty = mt + ph + 14.0,
        hi = escape(&num(hi)),
        lx = ml - 4.0,
        cy = mt + 10.0,
    );
    if let Some(l) = limit.filter(|l| l.is_finite()) {
        let x = ml + pw * l / hi;
        let _ = write!(
            s,
            r##"<line x1="{x:.2}" y1="{mt}" x2="{x:.2}" y2="{y}" stroke="#c00000" stroke-dasharray="4 3" stroke-width="1.5"/><text x="{x:.2}" y="{ty}" class="ax tol" text-anchor="middle">tol {l}</text>"##,
            y = mt + ph,
            ty = mt + ph + 28.0,
            l = escape(&num(l)),
        );
    }
    let _ = write!(
        s,
        r#"<text x="{x}" y="{y}" class="ax" text-anchor="end">{n} panels</text></svg>"#,
        x = w - 10.0,
        y = 15.0,
        n = values.len()
    );
    s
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
figure{margin:0}figcaption{font-size:13px;margin:4px 0}
.lbl{font-size:7px;text-anchor:middle;dominant-baseline:middle;fill:#000000}
.ht{font-size:13px;font-weight:700}.ax{font-size:11px}.tol{fill:#c00000}
.sw{display:inline-block;width:12px;height:12px;border:1px solid #333;vertical-align:middle;margin:0 4px 0 10px}
.scroll{overflow-x:auto}
.note{font-size:12px;color:#555555;max-width:1100px}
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

/// The report page. `outlines[i]` is the boundary of `report.panels[i]`
/// (model units); with a different count the maps are left out.
pub fn render(report: &Report, outlines: &[Vec<Vec3>]) -> String {
    let s = &report.summary;
    let t = &report.tolerances;
    let u = &report.units;
    let mut h = String::new();
    h.push_str("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">");
    h.push_str("<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">");
    let _ = write!(
        h,
        "<title>isopanel tolerance report — {}</title><style>{STYLE}</style></head><body>",
        if s.pass { "PASS" } else { "FAIL" }
    );
    h.push_str("<h1>isopanel tolerance report</h1>");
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
    srow(
        "panels (plane / sphere / pseudosphere)",
        format!(
            "{} ({} / {} / {})",
            s.panels, s.flat, s.positive, s.negative
        ),
        String::new(),
        None,
    );
    srow("molds", s.molds.to_string(), String::new(), None);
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
    srow(
        "kink angle max (°)",
        num(s.kink_max_deg),
        format!("≤ {}", num(t.kink_max_deg)),
        Some(failing("kink_max_deg")),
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
        r#"<p class="note">Lengths in mm (model unit “{}” = {} mm); curvatures K in 1/{}². Normalized values are divided by the mean panel bounding-box diagonal, {} mm (the paper’s Fig. 17 convention). Averages are over all vertices; L-err = ‖L′−L‖/‖L‖ over edge lengths. A panel passes when it converged and every toleranced value is within its limit.</p>"#,
        escape(&u.model),
        escape(&num(u.mm_per_unit)),
        escape(&u.model),
        escape(&num(s.normalization_mm))
    );

    // Panel maps.
    h.push_str("<h2>Panel map (top view on the best-fit plane)</h2>");
    if outlines.len() == report.panels.len() && !outlines.is_empty() {
        let (poly, mh) = project(outlines, MAP_W, MAP_W, 12.0);
        h.push_str(r#"<div class="maps"><figure>"#);
        h.push_str(&map_svg(report, &poly, mh, "panels by mold kind", &|p| {
            kind_color(p.kind)
        }));
        let _ = write!(
            h,
            r#"<figcaption>by mold kind:<span class="sw" style="background:{COLOR_SPHERE}"></span>sphere (K&gt;0)<span class="sw" style="background:{COLOR_PSEUDOSPHERE}"></span>pseudosphere (K&lt;0)<span class="sw" style="background:{COLOR_PLANE}"></span>plane</figcaption></figure><figure>"#
        );
        h.push_str(&map_svg(report, &poly, mh, "panels by pass/fail", &|p| {
            if p.pass {
                COLOR_PASS
            } else {
                COLOR_FAIL
            }
        }));
        let _ = write!(
            h,
            r#"<figcaption>by tolerance:<span class="sw" style="background:{COLOR_PASS}"></span>pass<span class="sw" style="background:{COLOR_FAIL}"></span>fail</figcaption></figure></div>"#
        );
    } else {
        h.push_str(r#"<p class="note">No panel outlines were given.</p>"#);
    }

    // Distributions.
    h.push_str("<h2>Distributions over panels</h2><div class=\"hists\">");
    let col = |f: &dyn Fn(&PanelRow) -> f64| report.panels.iter().map(f).collect::<Vec<f64>>();
    h.push_str(&histogram_svg(
        "δ_panel max (mm)",
        &col(&|p| p.delta_panel_max),
        Some(t.delta_panel_max_mm),
    ));
    h.push_str(&histogram_svg(
        "δ_mold max (mm)",
        &col(&|p| p.delta_mold_max),
        Some(t.delta_mold_max_mm),
    ));
    h.push_str(&histogram_svg(
        "L-err",
        &col(&|p| p.l_err),
        Some(t.l_err_max),
    ));
    h.push_str(&histogram_svg(
        "δ_panel avg (mm)",
        &col(&|p| p.delta_panel_avg),
        None,
    ));
    h.push_str(&histogram_svg(
        "δ_mold avg (mm)",
        &col(&|p| p.delta_mold_avg),
        None,
    ));
    h.push_str("</div>");

    // Panel table: failing first, then by id.
    let mut order: Vec<&PanelRow> = report.panels.iter().collect();
    order.sort_by(|a, b| a.pass.cmp(&b.pass).then_with(|| a.id.cmp(&b.id)));
    h.push_str("<h2>Panels</h2><div class=\"scroll\"><table class=\"sortable\"><thead><tr>");
    for (name, text) in [
        ("id", true),
        ("mold", true),
        ("kind", true),
        ("K mean", false),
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
    for p in order {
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
        h.push_str(&td_num(p.gap_max_mm, fails("gap_max_mm")));
        h.push_str(&td_num(p.iterations as f64, false));
        h.push_str(&td_text(
            if p.converged { "yes" } else { "no" },
            !p.converged,
        ));
        h.push_str(&td_text(if p.pass { "pass" } else { "FAIL" }, !p.pass));
        h.push_str(&td_text(&p.failures.join(", "), false));
        h.push_str(&td_text(&p.dxf, false));
        h.push_str("</tr>");
    }
    h.push_str("</tbody></table></div>");

    // Molds.
    h.push_str("<h2>Molds</h2><table class=\"sortable\"><thead><tr><th class=\"t\">id</th><th class=\"t\">kind</th><th>curvature K</th><th>radius / scale mm</th><th>panels</th><th class=\"t\">panel ids</th><th class=\"t\">solid</th></tr></thead><tbody>");
    for m in &report.molds {
        h.push_str("<tr>");
        h.push_str(&td_text(&m.id, false));
        h.push_str(&td_text(m.kind.as_str(), false));
        h.push_str(&td_num(m.curvature, false));
        match m.radius_mm {
            Some(r) => h.push_str(&td_num(r, false)),
            None => h.push_str("<td>—</td>"),
        }
        h.push_str(&td_num(m.panels.len() as f64, false));
        let _ = write!(h, r#"<td class="w">{}</td>"#, escape(&m.panels.join(" ")));
        h.push_str(&td_text(m.stl.as_deref().unwrap_or("—"), false));
        h.push_str("</tr>");
    }
    h.push_str("</tbody></table>");
    let _ = writeln!(h, "<script>{SCRIPT}</script></body></html>");
    h
}

/// Write `report.html`.
pub fn write_html(path: &Path, report: &Report, outlines: &[Vec<Vec3>]) -> Result<()> {
    std::fs::write(path, render(report, outlines)).map_err(|source| Error::Output {
        path: path.to_path_buf(),
        source,
    })
}
