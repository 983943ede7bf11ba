//! The "Mold curvatures" section of `report.html`: each curved panel's
//! interval of mold curvatures as a Gantt-like chart, one per curved mold
//! kind (`docs/design.md`, "The report" and "Molds"; the paper's §5.1 asks
//! for a set of molds "as small as possible").
//!
//! In: a [`Report`] whose panels carry `k_interval` (and `k_star`), i.e. a
//! run with `clustering.method = "fewest"`. Out: HTML (nothing when no panel
//! has an interval) with, per kind (sphere K > 0, pseudosphere K < 0), an
//! inline SVG: one thin horizontal bar per panel from the low to the high
//! end of its interval in |K| (log axis, curvatures in 1/(model unit)²),
//! bars sorted by their high end — the order in which the greedy minimum
//! point cover places its molds — coloured by the panel's mold, a black tick
//! at the panel's best curvature K*, and each chosen mold curvature as a
//! vertical line labelled with the mold id. Panel ids are `<title>`
//! tooltips only, and the plot's height is capped ([`PLOT_H_MAX`]) so
//! hundreds of panels stay one readable picture, on screen and on paper.
//!
//! The pseudosphere is drawn in |K| like the sphere: its bars run from
//! `|hi|` to `|lo|` and are sorted by `|lo|`, the larger |K|.

use super::html::{escape, num};
use super::svg_maps::mold_colors;
use super::{ClusteringRow, PanelRow, Report};
use crate::cluster::feasible::{SearchOptions, FEASIBLE_MERIT};
use crate::molds::MoldKind;
use std::collections::HashMap;
use std::fmt::Write as _;

/// Width of one chart, CSS pixels (two fit side by side on A3 landscape).
pub const W: f64 = 720.0;
/// The plot area never gets taller than this, however many panels.
pub const PLOT_H_MAX: f64 = 440.0;
/// Row pitch of a bar when there are few panels.
const PITCH_MAX: f64 = 12.0;
/// Margins: left holds the vertical title, top the mold labels, bottom
/// the axis' two label rows and its title.
const ML: f64 = 26.0;
const MR: f64 = 18.0;
const LABEL_ROW: f64 = 13.0;
const LABEL_ROWS: usize = 3;
const MB: f64 = 58.0;
/// A bar is at least this wide: a single-point interval (the panel misses
/// its tolerances even at K*) stays visible beside a mold line on it.
const MIN_BAR_W: f64 = 6.0;

/// One bar: a panel's interval in |K|.
struct Bar<'a> {
    panel: &'a PanelRow,
    /// `|K|` ends, `a ≤ b`.
    a: f64,
    b: f64,
    k_star: Option<f64>,
}

/// The section, or "" when no panel has an interval.
pub fn section(report: &Report) -> String {
    if !report.panels.iter().any(|p| p.k_interval.is_some()) {
        return String::new();
    }
    let u = escape(&report.units.model);
    let margin = num(100.0 * FEASIBLE_MERIT);
    // The search's reach as the pipeline uses it (the default options).
    let reach = num(SearchOptions::default().reach.exp());
    let mut h = String::from(r#"<section class="ivsec"><h2>Mold curvatures</h2>"#);
    let _ = write!(
        h,
        r#"<p class="note">Each bar is one curved panel: the interval of mold curvatures K on which the panel meets its per-panel tolerances (δ_panel max, δ_mold max and L-err each at most {margin} % of its tolerance; seams and sheets cannot be judged panel by panel), on a log axis of |K| in 1/{u}². The black tick is the panel’s best curvature K* (registration up to scale); bars are sorted by their larger |K| and coloured by the mold the panel was assigned; each vertical line is a chosen mold’s curvature. The search runs ×{reach} each way around K*, so an interval that ends there may be wider in truth. Hover a bar for the panel’s id and figures.</p>"#
    );
    if let Some(c) = &report.clustering {
        if let Some(text) = comparison(c, report.summary.molds) {
            let _ = write!(h, r#"<p class="note">{}</p>"#, escape(&text));
        }
    }
    let colors = mold_colors(report);
    h.push_str(r#"<div class="ivs">"#);
    for kind in [MoldKind::Sphere, MoldKind::Pseudosphere] {
        if let Some(svg) = chart(report, kind, &colors) {
            h.push_str(&svg);
        }
    }
    h.push_str("</div></section>");
    h
}

/// "fewest: N curved molds …; smallest k-means that passes: M molds, k = …"
/// when the run compared (`clustering.compare`).
fn comparison(c: &ClusteringRow, molds_in_all: usize) -> Option<String> {
    let ks = c.kmeans_k?;
    let k = |x: Option<usize>| x.map_or("none passes".to_string(), |k| k.to_string());
    let ks_text = format!("k = {} sphere / {} pseudosphere", k(ks[0]), k(ks[1]));
    let fewest = format!(
        "{}: {} curved molds ({} in all)",
        c.method, c.curved_molds, molds_in_all
    );
    Some(match c.kmeans_molds {
        Some(m) => format!("{fewest}; smallest k-means that passes: {m} molds in all, {ks_text}."),
        None => format!("{fewest}; no k-means tried passes every panel ({ks_text})."),
    })
}

/// A panel's interval as a bar of `kind`: both ends finite, non-zero and of
/// the kind's sign (a log axis cannot show 0).
fn bar_of(p: &PanelRow, kind: MoldKind) -> Option<Bar<'_>> {
    let [lo, hi] = p.k_interval?;
    let sign = if kind == MoldKind::Sphere { 1.0 } else { -1.0 };
    let (x, y) = (lo * sign, hi * sign);
    if !(x.is_finite() && y.is_finite() && x > 0.0 && y > 0.0) {
        return None;
    }
    Some(Bar {
        panel: p,
        a: x.min(y),
        b: x.max(y),
        k_star: p
            .k_star
            .map(|k| k * sign)
            .filter(|k| k.is_finite() && *k > 0.0),
    })
}

/// Ticks of a log axis on `[l0, l1]` (log10): `(value, labelled)`, at
/// 1…9 × 10ⁿ, labelled at 1, 2, 3, 4, 5, 7 × 10ⁿ on an axis of about a
/// decade, at 1, 2, 5 × 10ⁿ up to 2.5 decades and at 10ⁿ beyond (so
/// neighbouring labels stay apart).
fn ticks(l0: f64, l1: f64) -> Vec<(f64, bool)> {
    let labelled: &[u32] = match l1 - l0 {
        d if d <= 1.2 => &[1, 2, 3, 4, 5, 7],
        d if d <= 2.5 => &[1, 2, 5],
        _ => &[1],
    };
    let mut t = Vec::new();
    for e in (l0.floor() as i32)..=(l1.ceil() as i32) {
        for m in 1..=9u32 {
            let v = f64::from(m) * 10f64.powi(e);
            let l = v.log10();
            if l >= l0 - 1e-9 && l <= l1 + 1e-9 {
                t.push((v, labelled.contains(&m)));
            }
        }
    }
    t
}

/// `m·10ⁿ` with a superscript exponent (`10⁻⁴`, `2·10⁻⁴`), plain from
/// 0.01 to 1000.
fn tick_text(v: f64) -> String {
    let e = v.log10().floor() as i32;
    let m = (v / 10f64.powi(e)).round() as i64;
    if (-2..=3).contains(&e) {
        return num(v);
    }
    const SUP: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let mut exp = String::new();
    if e < 0 {
        exp.push('⁻');
    }
    for d in e.unsigned_abs().to_string().bytes() {
        exp.push(SUP[(d - b'0') as usize]);
    }
    if m == 1 {
        format!("10{exp}")
    } else {
        format!("{m}·10{exp}")
    }
}

/// The chart of one kind, or `None` when none of its panels has an interval.
fn chart(
    report: &Report,
    kind: MoldKind,
    colors: &HashMap<String, &'static str>,
) -> Option<String> {
    let mut bars: Vec<Bar> = report
        .panels
        .iter()
        .filter_map(|p| bar_of(p, kind))
        .collect();
    if bars.is_empty() {
        return None;
    }
    // By the larger |K|, then the smaller, then panel order (stable sort).
    bars.sort_by(|x, y| x.b.total_cmp(&y.b).then(x.a.total_cmp(&y.a)));
    let molds: Vec<(&str, f64)> = report
        .molds
        .iter()
        .filter(|m| m.kind == kind && m.curvature.is_finite() && m.curvature != 0.0)
        .map(|m| (m.id.as_str(), m.curvature.abs()))
        .collect();

    // The axis spans every bar, K* and mold, with a little room each side.
    let values = bars
        .iter()
        .flat_map(|b| [Some(b.a), Some(b.b), b.k_star])
        .flatten()
        .chain(molds.iter().map(|m| m.1));
    let (mut l0, mut l1) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v.log10()), b.max(v.log10()))
    });
    let pad = ((l1 - l0) * 0.04).max(0.05);
    l0 -= pad;
    l1 += pad;

    let n = bars.len();
    let pitch = (PLOT_H_MAX / n as f64).min(PITCH_MAX);
    let bar_h = (pitch * 0.72).max(0.5);
    let mt = LABEL_ROW * LABEL_ROWS as f64 + 6.0;
    let ph = pitch * n as f64;
    let pw = W - ML - MR;
    let h = mt + ph + MB;
    let x_of = |v: f64| ML + pw * (v.log10() - l0) / (l1 - l0);
    let (name, sign) = match kind {
        MoldKind::Sphere => ("sphere", "K &gt; 0"),
        _ => ("pseudosphere", "K &lt; 0"),
    };
    let u = escape(&report.units.model);

    let mut s = String::new();
    let _ = write!(
        s,
        r##"<figure class="iv" style="max-width:{W}px"><svg class="iv {name}" xmlns="http://www.w3.org/2000/svg" width="{W}" height="{h:.0}" viewBox="0 0 {W} {h:.2}" role="img" aria-label="mold curvatures, {name}"><rect width="{W}" height="{h:.2}" fill="#ffffff"/>"##
    );
    // Grid lines and tick labels; the second row is 1/√|K| (the sphere's
    // radius, the pseudosphere's scale a), what a mold maker measures.
    let (y0, y1) = (mt, mt + ph);
    for (v, labelled) in ticks(l0, l1) {
        let x = x_of(v);
        let _ = write!(
            s,
            r##"<line x1="{x:.2}" y1="{y0:.2}" x2="{x:.2}" y2="{y1:.2}" stroke="{}" stroke-width="{}"/>"##,
            if labelled { "#c8c8c8" } else { "#ececec" },
            if labelled { 1.0 } else { 0.7 },
        );
        if labelled {
            let _ = write!(
                s,
                r##"<text x="{x:.2}" y="{:.2}" class="ax" text-anchor="middle">{}</text><text x="{x:.2}" y="{:.2}" class="ax" text-anchor="middle" fill="#707070">{}</text>"##,
                y1 + 13.0,
                escape(&tick_text(v)),
                y1 + 26.0,
                escape(&num(1.0 / v.sqrt())),
            );
        }
    }
    let _ = write!(
        s,
        r##"<line x1="{ML}" y1="{y1:.2}" x2="{:.2}" y2="{y1:.2}" stroke="#000000"/><text x="{:.2}" y="{:.2}" class="ax" text-anchor="middle">|K| in 1/{u}² (log scale; grey: 1/√|K| in {u}, the {})</text>"##,
        ML + pw,
        ML + pw / 2.0,
        y1 + 44.0,
        if kind == MoldKind::Sphere {
            "sphere radius"
        } else {
            "pseudosphere scale a"
        },
    );
    if ph >= 160.0 {
        let _ = write!(
            s,
            r#"<text class="ax" text-anchor="middle" transform="translate(14 {:.2}) rotate(-90)">{n} panels, by larger |K|</text>"#,
            y0 + ph / 2.0
        );
    }
    // The bars in their molds' colours; K* ticks on top of them.
    for (i, b) in bars.iter().enumerate() {
        let y = y0 + i as f64 * pitch + (pitch - bar_h) / 2.0;
        let (mut xa, mut xb) = (x_of(b.a), x_of(b.b));
        if xb - xa < MIN_BAR_W {
            let c = (xa + xb) / 2.0;
            (xa, xb) = (c - MIN_BAR_W / 2.0, c + MIN_BAR_W / 2.0);
        }
        let p = b.panel;
        let [lo, hi] = p.k_interval.unwrap_or([f64::NAN; 2]);
        let _ = write!(
            s,
            r##"<rect class="ivb" x="{xa:.2}" y="{y:.2}" width="{:.2}" height="{bar_h:.2}" fill="{}"><title>{} → {}: K ∈ [{}, {}], K* {} 1/{u}²{}</title></rect>"##,
            xb - xa,
            colors.get(&p.mold).copied().unwrap_or("#000000"),
            escape(&p.id),
            escape(&p.mold),
            escape(&num(lo)),
            escape(&num(hi)),
            escape(&p.k_star.map_or("—".to_string(), num)),
            if b.a == b.b {
                " (misses its tolerances even at K*)"
            } else {
                ""
            },
        );
    }
    let _ = write!(s, r##"<g class="kstar" fill="#000000">"##);
    for (i, b) in bars.iter().enumerate() {
        if let Some(k) = b.k_star {
            let _ = write!(
                s,
                r#"<rect x="{:.2}" y="{:.2}" width="1.4" height="{:.2}"/>"#,
                x_of(k) - 0.7,
                y0 + i as f64 * pitch,
                pitch.max(1.0),
            );
        }
    }
    s.push_str("</g>");
    // Mold lines, labels staggered over the rows when they would touch.
    let mut order: Vec<usize> = (0..molds.len()).collect();
    order.sort_by(|&a, &b| molds[a].1.total_cmp(&molds[b].1));
    let mut row_end = [f64::NEG_INFINITY; LABEL_ROWS];
    for &k in &order {
        let (id, v) = molds[k];
        let x = x_of(v);
        let w = 7.0 * id.chars().count() as f64 + 4.0;
        let row = (0..LABEL_ROWS)
            .find(|&r| row_end[r] + 3.0 < x - w / 2.0)
            .unwrap_or(k % LABEL_ROWS);
        row_end[row] = x + w / 2.0;
        // Row 0 right above the plot; lines start below every label row.
        let ty = y0 - 5.0 - LABEL_ROW * row as f64;
        let _ = write!(
            s,
            r##"<line class="ivm" data-mold="{id}" x1="{x:.2}" y1="{:.2}" x2="{x:.2}" y2="{y1:.2}" stroke="#000000" stroke-width="1.3"><title>mold {id}: K = {}</title></line><text class="ax ivl" x="{x:.2}" y="{ty:.2}" text-anchor="middle" font-weight="700">{id}</text>"##,
            y0 - 3.0,
            escape(&num(if kind == MoldKind::Sphere { v } else { -v })),
            id = escape(id),
        );
    }
    s.push_str("</svg>");
    let _ = write!(
        s,
        "<figcaption>{} molds ({sign}): {n} panels, {} mold{}",
        if kind == MoldKind::Sphere {
            "Sphere"
        } else {
            "Pseudosphere"
        },
        molds.len(),
        if molds.len() == 1 { "" } else { "s" }
    );
    for (id, v) in &molds {
        let _ = write!(
            s,
            r#"<span class="sw" style="background:{}"></span>{} K = {} 1/{u}²"#,
            colors.get(*id).copied().unwrap_or("#000000"),
            escape(id),
            escape(&num(if kind == MoldKind::Sphere { *v } else { -*v })),
        );
    }
    let points = bars.iter().filter(|b| b.a == b.b).count();
    if points > 0 {
        let _ = write!(
            s,
            ". {points} panel{} miss{} the tolerances even at K* (a single point, drawn {MIN_BAR_W} px wide)",
            if points == 1 { "" } else { "s" },
            if points == 1 { "es" } else { "" }
        );
    }
    s.push_str(".</figcaption></figure>");
    Some(s)
}
