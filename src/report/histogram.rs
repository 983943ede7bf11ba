//! Histograms of one per-panel quantity against its tolerance, as inline SVG
//! (`docs/design.md`, "The report").
//!
//! In: a title, the values (NaN and ±∞ are counted apart, not binned), an
//! optional tolerance. Out: an SVG of 20 bins on `[0, max(values, limit)·1.05]`
//! with the tolerance as a dashed red line, the panels beyond it counted in
//! the title line, so the count is readable on paper as well.

use super::html::{escape, num};
use std::fmt::Write as _;

/// Width and height in CSS pixels.
pub const W: f64 = 380.0;
pub const H: f64 = 200.0;

/// The histogram's SVG element.
pub fn histogram_svg(title: &str, values: &[f64], limit: Option<f64>) -> String {
    let (w, h, ml, mb, mt) = (W, H, 40.0, 34.0, 22.0);
    let bins = 20usize;
    let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    let not_finite = values.len() - finite.len();
    let limit = limit.filter(|l| l.is_finite());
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
    let mut tail = format!("{} panels", values.len());
    if let Some(l) = limit {
        let x = ml + pw * l / hi;
        let over = finite.iter().filter(|&&v| v > l).count();
        let _ = write!(
            s,
            r##"<line x1="{x:.2}" y1="{mt}" x2="{x:.2}" y2="{y}" stroke="#c00000" stroke-dasharray="4 3" stroke-width="1.5"/><text x="{x:.2}" y="{ty}" class="ax tol" text-anchor="middle">tol {l}</text>"##,
            y = mt + ph,
            ty = mt + ph + 28.0,
            l = escape(&num(l)),
        );
        let _ = write!(tail, ", {over} over tol");
    }
    if not_finite > 0 {
        let _ = write!(tail, ", {not_finite} NaN");
    }
    let _ = write!(
        s,
        r#"<text x="{x}" y="{y}" class="ax" text-anchor="end">{tail}</text></svg>"#,
        x = w - 10.0,
        y = 15.0,
    );
    s
}
