//! The "Surface of revolution Ψ" section of `report.html` (paper §5.1.2,
//! Fig. 10): what a QA reviewer needs to sign off a rotational paneling.
//!
//! In: a [`Report`] with `rotational` set and its molds of kind
//! `revolution` carrying `profile_mm`. Out: HTML (nothing otherwise): a
//! table of the figures (the near-Killing field's eigenvalue ratio, ω and
//! the meridian angle, the strips' spread before and after they were made
//! congruent, how far that moved the grid, the bands and their panel rows)
//! and an inline SVG of Ψ's meridian — radius from the axis across, height
//! along it up, to scale in mm — each band's piece in its mold's colour,
//! labelled with its mold id, the axis drawn where it falls in view.

use super::html::{escape, num};
use super::Report;
use crate::molds::MoldKind;
use std::collections::HashMap;
use std::fmt::Write as _;

/// Plot size, CSS pixels, and its margins (left for the height labels,
/// bottom for the radius labels).
const W: f64 = 560.0;
const H: f64 = 420.0;
const ML: f64 = 96.0;
const MB: f64 = 40.0;
const M: f64 = 14.0;

/// The section, or "" for a run without a surface of revolution.
pub fn section(report: &Report, colors: &HashMap<String, &'static str>) -> String {
    let Some(rot) = &report.rotational else {
        return String::new();
    };
    let mut h = String::new();
    h.push_str("<h2>Surface of revolution Ψ</h2><table><tbody>");
    let rows: [(&str, String); 6] = [
        (
            "near-Killing field: ω₁/ω₂ (a field: ≤ 1e-2)",
            num(rot.eigenvalue_ratio),
        ),
        ("ω (1: Ψ turns like the design)", num(rot.omega)),
        ("angle between meridians of Ψ, °", num(rot.alpha_deg)),
        (
            "strip spread before → after congruence",
            format!(
                "{} → {}",
                num(rot.strip_spread_before),
                num(rot.strip_spread_after)
            ),
        ),
        ("grid moved by that step, mm", num(rot.moved_max_mm)),
        ("bands (molds)", rot.bands.len().to_string()),
    ];
    for (k, v) in rows {
        let _ = write!(h, "<tr><td class=\"t\">{k}</td><td>{v}</td></tr>");
    }
    for b in &rot.bands {
        let ids: Vec<String> = b.panel_rows.iter().map(|r| r.to_string()).collect();
        let _ = write!(
            h,
            "<tr><td class=\"t\">band {} serves panel rows</td><td>{}</td></tr>",
            escape(&b.mold),
            ids.join(", ")
        );
    }
    h.push_str("</tbody></table>");
    h.push_str(&meridian(report, colors));
    h
}

/// Ψ's meridian to scale, one polyline per band.
fn meridian(report: &Report, colors: &HashMap<String, &'static str>) -> String {
    let bands: Vec<(&str, &[[f64; 2]])> = report
        .molds
        .iter()
        .filter(|m| m.kind == MoldKind::Revolution)
        .filter_map(|m| m.profile_mm.as_deref().map(|p| (m.id.as_str(), p)))
        .filter(|(_, p)| p.len() >= 2)
        .collect();
    let all = bands.iter().flat_map(|(_, p)| p.iter());
    let (mut r0, mut r1, mut z0, mut z1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &[r, z] in all {
        if r.is_finite() && z.is_finite() {
            r0 = r0.min(r);
            r1 = r1.max(r);
            z0 = z0.min(z);
            z1 = z1.max(z);
        }
    }
    if !(r1 > r0 || z1 > z0) {
        return String::new();
    }
    // One scale for both axes (a meridian to scale), centred.
    let (pw, ph) = (W - ML - M, H - MB - M);
    let s = (pw / (r1 - r0).max(1e-9)).min(ph / (z1 - z0).max(1e-9));
    let (ox, oy) = (
        ML + 0.5 * (pw - s * (r1 - r0)),
        M + 0.5 * (ph + s * (z1 - z0)),
    );
    let x = |r: f64| ox + s * (r - r0);
    let y = |z: f64| oy - s * (z - z0);
    let mut h = String::new();
    let _ = write!(
        h,
        r#"<figure><svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}" role="img" aria-label="meridian of the surface of revolution">"#
    );
    let _ = write!(
        h,
        r##"<rect x="{ML}" y="{M}" width="{pw}" height="{ph}" fill="none" stroke="#ccc"/>"##
    );
    if x(0.0) >= ML {
        let _ = write!(
            h,
            r##"<line x1="{0:.1}" y1="{M}" x2="{0:.1}" y2="{1:.1}" stroke="#888" stroke-dasharray="4 3"/><text x="{0:.1}" y="{2:.1}" font-size="10" text-anchor="middle">axis</text>"##,
            x(0.0),
            M + ph,
            M + ph + 12.0
        );
    }
    for (id, p) in &bands {
        let pts: Vec<String> = p
            .iter()
            .map(|&[r, z]| format!("{:.1},{:.1}", x(r), y(z)))
            .collect();
        let c = colors.get(*id).copied().unwrap_or("#000000");
        let _ = write!(
            h,
            r#"<polyline points="{}" fill="none" stroke="{c}" stroke-width="3"><title>{}</title></polyline>"#,
            pts.join(" "),
            escape(id)
        );
        let mid = p[p.len() / 2];
        let _ = write!(
            h,
            r#"<text x="{:.1}" y="{:.1}" font-size="11">{}</text>"#,
            x(mid[0]) + 6.0,
            y(mid[1]) + 4.0,
            escape(id)
        );
    }
    // The extents as labels, in mm.
    let _ = write!(
        h,
        r#"<text x="{:.1}" y="{:.1}" font-size="10" text-anchor="middle">r = {} mm</text><text x="{:.1}" y="{:.1}" font-size="10" text-anchor="middle">r = {} mm</text>"#,
        x(r0),
        H - 8.0,
        num(r0),
        x(r1),
        H - 22.0,
        num(r1)
    );
    let _ = write!(
        h,
        r#"<text x="{:.1}" y="{:.1}" font-size="10" text-anchor="end">h = {} mm</text><text x="{:.1}" y="{:.1}" font-size="10" text-anchor="end">h = {} mm</text>"#,
        ML - 4.0,
        y(z0),
        num(z0),
        ML - 4.0,
        y(z1) + 10.0,
        num(z1)
    );
    h.push_str("</svg><figcaption>Ψ’s meridian, to scale: radius from the axis across, height along it up; each mold is the band of Ψ in its colour.</figcaption></figure>");
    h
}
