//! The report's maps of the skin as inline SVG (`docs/design.md`, "The
//! report"): the panel map (ids, molds told apart, failing panels outlined),
//! the deviation map (δ_panel,max per panel, legend in mm), the kink maps of
//! the seams (face-normal and jet kinks, before and after the joint seam
//! step when it ran; legends in degrees) and the pass/fail map.
//!
//! In: the report, each panel's boundary polyline in model units (design
//! side). Out: SVG elements, deterministic for a given input.
//!
//! The view: panels are projected to the best-fit plane of all outlines,
//! seen from the side its normal points to (positive z first). The map's up
//! direction is the model's +y (north) projected to that plane, so a roof
//! modelled z-up is drawn as a plan with north up and the axes read the
//! model's x and y in metres; when +y is nearly along the normal (a facade
//! facing north or south), up is the model's +z and the north arrow is left
//! out. Outlines are simplified (Douglas–Peucker, a third of a pixel) so a
//! 10 000-panel map stays a few megabytes, and every map's polygons are
//! grouped by fill colour.

use super::html::{escape, num};
use super::{Report, SeamRow};
use crate::mesh::pca::principal_axes;
use crate::molds::MoldKind;
use crate::Vec3;
use std::collections::HashMap;
use std::fmt::Write as _;

/// Fill colours. Chosen saturated so a screenshot shows them.
pub const COLOR_SPHERE: &str = "#d62020";
pub const COLOR_PSEUDOSPHERE: &str = "#2050d6";
pub const COLOR_PLANE: &str = "#e4e4e4";
pub const COLOR_PASS: &str = "#3aa655";
pub const COLOR_FAIL: &str = "#ff9800";
/// A panel or seam whose value is NaN.
pub const COLOR_NAN: &str = "#000000";

/// Sphere molds in warm hues, the first the kind's red.
const SPHERE_HUES: [&str; 8] = [
    COLOR_SPHERE,
    "#f28e2b",
    "#b5179e",
    "#8c2d04",
    "#e8c547",
    "#ff6f91",
    "#7a0010",
    "#d98a6c",
];
/// Pseudosphere molds in cool hues, the first the kind's blue.
const PSEUDOSPHERE_HUES: [&str; 8] = [
    COLOR_PSEUDOSPHERE,
    "#17becf",
    "#6a3fc1",
    "#0b2e6b",
    "#7fb8ff",
    "#2ca02c",
    "#3d7c8c",
    "#9e9ac8",
];
/// Plane molds in greys.
/// For the bands of a surface of revolution: dark, far apart (neighbouring
/// bands meet on the meridian picture).
const REVOLUTION_HUES: [&str; 6] = [
    "#1b7837", "#b35806", "#542788", "#c51b7d", "#01665e", "#8c510a",
];
const PLANE_HUES: [&str; 3] = [COLOR_PLANE, "#b0b0b0", "#cfc6b8"];

/// The sequential scale of the deviation and kink maps (light = small,
/// dark red = large), one colour per class.
pub const SCALE: [&str; 8] = [
    "#ffffcc", "#ffeda0", "#fed976", "#feb24c", "#fd8d3c", "#fc4e2a", "#e31a1c", "#b10026",
];

/// The kink map's scale: blue (small) through yellow to red (large), so
/// every seam shows on the light panels.
pub const KINK_SCALE: [&str; 8] = [
    "#2c7bb6", "#00a6ca", "#00ccbc", "#90eb9d", "#e6e65c", "#f9d057", "#f29e2e", "#d7191c",
];

/// Width of the panel map and of the smaller maps, CSS pixels.
pub const PANEL_MAP_W: f64 = 1400.0;
pub const SMALL_MAP_W: f64 = 700.0;

/// Margins of the map area: left and bottom hold the axes' labels.
const PAD_L: f64 = 56.0;
const PAD_R: f64 = 14.0;
const PAD_T: f64 = 14.0;
const PAD_B: f64 = 36.0;

/// A fill colour per mold id: hues by kind, in the order of `report.molds`.
pub fn mold_colors(report: &Report) -> HashMap<String, &'static str> {
    let mut n = [0usize; 4];
    report
        .molds
        .iter()
        .map(|m| {
            let (k, pal): (usize, &[&'static str]) = match m.kind {
                MoldKind::Sphere => (0, &SPHERE_HUES),
                MoldKind::Pseudosphere => (1, &PSEUDOSPHERE_HUES),
                MoldKind::Plane => (2, &PLANE_HUES),
                MoldKind::Revolution => (3, &REVOLUTION_HUES),
            };
            let c = pal[n[k] % pal.len()];
            n[k] += 1;
            (m.id.clone(), c)
        })
        .collect()
}

/// The projection of the outlines into a map of a given width.
pub struct View {
    /// Model extent along e1 / e2.
    u0: f64,
    u1: f64,
    v0: f64,
    v1: f64,
    /// Map direction of the model's +y, when it is not along the view.
    north: Option<(f64, f64)>,
    /// Outlines in model units along (e1, e2).
    uv: Vec<Vec<(f64, f64)>>,
}

/// Orthonormal view frame `(right, up, normal)` of `pts`, see the header.
fn view_frame(pts: &[Vec3]) -> (Vec3, Vec3, Vec3, bool) {
    let pa = principal_axes(pts);
    let mut nrm = pa.axes[2];
    let lead = if nrm.z.abs() > 1e-9 {
        nrm.z
    } else if nrm.y.abs() > 1e-9 {
        nrm.y
    } else {
        nrm.x
    };
    if lead < 0.0 {
        nrm = -nrm;
    }
    let along = |d: Vec3| d - nrm * d.dot(&nrm);
    let north = along(Vec3::y());
    let (up, has_north) = if north.norm() > 0.2 {
        (north.normalize(), true)
    } else if along(Vec3::z()).norm() > 0.2 {
        (along(Vec3::z()).normalize(), false)
    } else {
        (pa.axes[1], false)
    };
    (up.cross(&nrm), up, nrm, has_north)
}

impl View {
    pub fn new(outlines: &[Vec<Vec3>]) -> View {
        let all: Vec<Vec3> = outlines.iter().flatten().copied().collect();
        let (e1, e2, _, has_north) = if all.len() >= 3 {
            view_frame(&all)
        } else {
            (Vec3::x(), Vec3::y(), Vec3::z(), true)
        };
        let uv: Vec<Vec<(f64, f64)>> = outlines
            .iter()
            .map(|o| o.iter().map(|p| (p.dot(&e1), p.dot(&e2))).collect())
            .collect();
        let (mut u0, mut u1, mut v0, mut v1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for &(u, v) in uv.iter().flatten() {
            u0 = u0.min(u);
            u1 = u1.max(u);
            v0 = v0.min(v);
            v1 = v1.max(v);
        }
        if !(u0.is_finite() && u1.is_finite() && v0.is_finite() && v1.is_finite()) {
            (u0, u1, v0, v1) = (0.0, 1.0, 0.0, 1.0);
        }
        let span = (u1 - u0).max(v1 - v0).max(1e-300);
        let north = has_north.then(|| {
            let y = Vec3::y();
            let d = (y.dot(&e1), -y.dot(&e2));
            let l = (d.0 * d.0 + d.1 * d.1).sqrt();
            (d.0 / l, d.1 / l)
        });
        View {
            u0,
            u1: u1.max(u0 + span * 1e-9),
            v0,
            v1: v1.max(v0 + span * 1e-9),
            north,
            uv,
        }
    }

    /// The map of width `w`: its height, and each outline in map pixels.
    fn fit(&self, w: f64) -> Fitted {
        let aw = w - PAD_L - PAD_R;
        // At most as tall as wide (a long skin becomes a strip).
        let s = (aw / (self.u1 - self.u0)).min(aw / (self.v1 - self.v0));
        let ox = PAD_L + (aw - s * (self.u1 - self.u0)) / 2.0;
        let h = s * (self.v1 - self.v0) + PAD_T + PAD_B;
        let to = |(u, v): (f64, f64)| (ox + s * (u - self.u0), PAD_T + s * (self.v1 - v));
        let raw: Vec<Vec<(f64, f64)>> = self
            .uv
            .iter()
            .map(|o| o.iter().map(|&p| to(p)).collect())
            .collect();
        let polys = raw.iter().map(|o| simplify_closed(o, 0.33)).collect();
        Fitted {
            w,
            h,
            s,
            ox,
            raw,
            polys,
        }
    }
}

/// A view fitted into one map's width.
struct Fitted {
    w: f64,
    h: f64,
    /// Pixels per model unit.
    s: f64,
    ox: f64,
    /// Outlines in pixels, as given and simplified.
    raw: Vec<Vec<(f64, f64)>>,
    polys: Vec<Vec<(f64, f64)>>,
}

fn seg_dist(p: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let l2 = dx * dx + dy * dy;
    let t = if l2 > 0.0 {
        (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (qx, qy) = (a.0 + t * dx - p.0, a.1 + t * dy - p.1);
    (qx * qx + qy * qy).sqrt()
}

/// Douglas–Peucker of an open polyline: the points within `eps` of the
/// chord are dropped (first and last kept).
fn simplify_open(pts: &[(f64, f64)], eps: f64) -> Vec<(f64, f64)> {
    if pts.len() <= 2 {
        return pts.to_vec();
    }
    let mut keep = vec![false; pts.len()];
    keep[0] = true;
    keep[pts.len() - 1] = true;
    let mut stack = vec![(0usize, pts.len() - 1)];
    while let Some((a, b)) = stack.pop() {
        let (mut far, mut dmax) = (a, 0.0);
        for i in a + 1..b {
            let d = seg_dist(pts[i], pts[a], pts[b]);
            if d > dmax {
                (far, dmax) = (i, d);
            }
        }
        if dmax > eps {
            keep[far] = true;
            stack.push((a, far));
            stack.push((far, b));
        }
    }
    pts.iter()
        .zip(keep)
        .filter(|(_, k)| *k)
        .map(|(p, _)| *p)
        .collect()
}

/// Douglas–Peucker of a closed loop, split at its first point and the
/// point farthest from it.
fn simplify_closed(pts: &[(f64, f64)], eps: f64) -> Vec<(f64, f64)> {
    if pts.len() <= 3 {
        return pts.to_vec();
    }
    let d2 = |p: (f64, f64)| (p.0 - pts[0].0).powi(2) + (p.1 - pts[0].1).powi(2);
    let far = (1..pts.len())
        .max_by(|&i, &j| d2(pts[i]).total_cmp(&d2(pts[j])).then(j.cmp(&i)))
        .expect("more than 3 points");
    let mut a = simplify_open(&pts[..=far], eps);
    let mut rest: Vec<(f64, f64)> = pts[far..].to_vec();
    rest.push(pts[0]);
    let b = simplify_open(&rest, eps);
    a.extend_from_slice(&b[1..b.len() - 1]);
    a
}

fn points(pts: &[(f64, f64)]) -> String {
    let mut d = String::with_capacity(pts.len() * 12);
    for (i, (x, y)) in pts.iter().enumerate() {
        if i > 0 {
            d.push(' ');
        }
        let _ = write!(d, "{x:.1},{y:.1}");
    }
    d
}

fn svg_open(f: &Fitted, class: &str, label: &str) -> String {
    format!(
        r##"<svg class="map {class}" xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" role="img" aria-label="{t}"><rect width="{w}" height="{h}" fill="#ffffff"/>"##,
        w = f.w,
        h = num_px(f.h),
        t = escape(label)
    )
}

fn num_px(x: f64) -> String {
    format!("{x:.1}")
}

/// Polygons grouped by fill (groups in first-use order), optional
/// per-polygon hover titles.
fn filled(
    f: &Fitted,
    fill: &dyn Fn(usize) -> &'static str,
    stroke: &str,
    stroke_w: f64,
    title: Option<&dyn Fn(usize) -> String>,
) -> String {
    let mut groups: Vec<(&'static str, String)> = Vec::new();
    for (i, pts) in f.polys.iter().enumerate() {
        if pts.len() < 3 {
            continue;
        }
        let c = fill(i);
        let at = match groups.iter().position(|g| g.0 == c) {
            Some(k) => k,
            None => {
                groups.push((c, String::new()));
                groups.len() - 1
            }
        };
        let g = &mut groups[at].1;
        match title {
            Some(t) => {
                let _ = write!(
                    g,
                    r#"<polygon points="{}"><title>{}</title></polygon>"#,
                    points(pts),
                    escape(&t(i))
                );
            }
            None => {
                let _ = write!(g, r#"<polygon points="{}"/>"#, points(pts));
            }
        }
    }
    let mut s = String::new();
    for (c, body) in groups {
        let _ = write!(
            s,
            r#"<g fill="{c}" stroke="{stroke}" stroke-width="{stroke_w}" stroke-linejoin="round">{body}</g>"#
        );
    }
    s
}

/// A step for about `n` ticks over `range`: 1, 2 or 5 × 10^k.
fn nice_step(range: f64, n: f64) -> f64 {
    let raw = (range / n).max(1e-300);
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .find(|&s| s >= raw)
        .unwrap_or(10.0 * p)
}

fn tick_text(t: f64, step: f64) -> String {
    let dec = if step >= 1.0 {
        0
    } else {
        (-step.log10()).ceil() as usize
    };
    let mut s = format!("{t:.dec$}");
    if s.contains('.') {
        s = s.trim_end_matches('0').trim_end_matches('.').to_string();
    }
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        "0".into()
    } else {
        s
    }
}

/// Axes in metres along the map's right and up directions, a frame around
/// the map area, and the north arrow.
fn axes(v: &View, f: &Fitted, m_per_unit: f64) -> String {
    let mut s = String::new();
    let (x0, x1) = (f.ox, f.ox + f.s * (v.u1 - v.u0));
    let (y0, y1) = (PAD_T, PAD_T + f.s * (v.v1 - v.v0));
    let _ = write!(
        s,
        r##"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="none" stroke="#777777" stroke-width="0.6"/>"##,
        x0 - 3.0,
        y0 - 3.0,
        x1 - x0 + 6.0,
        y1 - y0 + 6.0
    );
    let ticks = |lo: f64, hi: f64, px: f64| {
        let step = nice_step((hi - lo) * m_per_unit, (px / 90.0).clamp(2.0, 10.0));
        let k0 = (lo * m_per_unit / step).ceil() as i64;
        let k1 = (hi * m_per_unit / step).floor() as i64;
        (k0..=k1)
            .map(|k| (k as f64 * step, k as f64 * step / m_per_unit))
            .map(move |(m, u)| (m, u, step))
            .collect::<Vec<_>>()
    };
    for (m, u, step) in ticks(v.u0, v.u1, x1 - x0) {
        let x = f.ox + f.s * (u - v.u0);
        let _ = write!(
            s,
            r##"<line x1="{x:.1}" y1="{a:.1}" x2="{x:.1}" y2="{b:.1}" stroke="#777777" stroke-width="0.6"/><text x="{x:.1}" y="{t:.1}" class="ax" text-anchor="middle">{}</text>"##,
            tick_text(m, step),
            a = y1 + 3.0,
            b = y1 + 8.0,
            t = y1 + 19.0
        );
    }
    for (m, u, step) in ticks(v.v0, v.v1, y1 - y0) {
        let y = PAD_T + f.s * (v.v1 - u);
        let _ = write!(
            s,
            r##"<line x1="{a:.1}" y1="{y:.1}" x2="{b:.1}" y2="{y:.1}" stroke="#777777" stroke-width="0.6"/><text x="{t:.1}" y="{ty:.1}" class="ax" text-anchor="end">{}</text>"##,
            tick_text(m, step),
            a = x0 - 8.0,
            b = x0 - 3.0,
            t = x0 - 10.0,
            ty = y + 4.0
        );
    }
    let _ = write!(
        s,
        r#"<text x="{:.1}" y="{:.1}" class="ax" text-anchor="end">m</text><text x="{:.1}" y="{:.1}" class="ax" text-anchor="end">m</text>"#,
        x1 + 3.0,
        y1 + 32.0,
        x0 - 10.0,
        (y0 - 5.0).max(9.0)
    );
    if let Some((dx, dy)) = v.north {
        let (cx, cy, l) = (f.w - PAD_R - 22.0, PAD_T + 40.0, 18.0);
        let (tx, ty) = (cx + dx * l, cy + dy * l);
        let (bx, by) = (cx - dx * l, cy - dy * l);
        // Arrow head: two barbs back from the tip.
        let (px, py) = (-dy, dx);
        let _ = write!(
            s,
            r##"<g class="north"><circle cx="{cx:.1}" cy="{cy:.1}" r="{r:.1}" fill="#ffffff" stroke="#333333" stroke-width="0.8"/><line x1="{bx:.1}" y1="{by:.1}" x2="{tx:.1}" y2="{ty:.1}" stroke="#000000" stroke-width="2"/><polygon points="{tx:.1},{ty:.1} {ax:.1},{ay:.1} {cx2:.1},{cy2:.1}" fill="#000000"/><text x="{nx:.1}" y="{ny:.1}" class="nl" text-anchor="middle">N</text></g>"##,
            r = l + 4.0,
            ax = tx - dx * 8.0 + px * 5.0,
            ay = ty - dy * 8.0 + py * 5.0,
            cx2 = tx - dx * 8.0 - px * 5.0,
            cy2 = ty - dy * 8.0 - py * 5.0,
            nx = cx + dx * (l + 14.0),
            ny = cy + dy * (l + 14.0) + 5.0,
        );
    }
    s
}

/// Median of the panels' smaller bounding-box side in map pixels.
fn median_panel_px(f: &Fitted) -> f64 {
    let mut sides: Vec<f64> = f
        .polys
        .iter()
        .filter(|p| !p.is_empty())
        .map(|p| {
            let (mut a, mut b, mut c, mut d) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
            for &(x, y) in p {
                a = a.min(x);
                b = b.max(x);
                c = c.min(y);
                d = d.max(y);
            }
            (b - a).min(d - c)
        })
        .collect();
    if sides.is_empty() {
        return 10.0;
    }
    sides.sort_by(f64::total_cmp);
    sides[sides.len() / 2]
}

fn centroid(p: &[(f64, f64)]) -> (f64, f64) {
    let n = p.len().max(1) as f64;
    (
        p.iter().map(|q| q.0).sum::<f64>() / n,
        p.iter().map(|q| q.1).sum::<f64>() / n,
    )
}

/// Every panel's id at its centre, one font size for all that fits the
/// longest id into the median panel (vector text: a printed or zoomed map
/// reads it even when the screen cannot).
fn labels(report: &Report, f: &Fitted) -> String {
    let side = median_panel_px(f);
    let longest = report
        .panels
        .iter()
        .map(|p| p.id.chars().count())
        .max()
        .unwrap_or(1)
        .max(1) as f64;
    let font = (0.9 * side / (0.6 * longest)).min(0.45 * side).min(12.0);
    // A white halo under each id keeps it legible on dark fills.
    let mut s = format!(
        r##"<g class="lbl" font-size="{}" stroke="#ffffff" stroke-width="{}" paint-order="stroke" stroke-linejoin="round">"##,
        num_px(font.max(0.1)),
        num_px(font.max(0.1) * 0.25)
    );
    for (p, pts) in report.panels.iter().zip(&f.polys) {
        if pts.len() < 3 {
            continue;
        }
        let (cx, cy) = centroid(pts);
        let _ = write!(
            s,
            r#"<text x="{cx:.1}" y="{cy:.1}">{}</text>"#,
            escape(&p.id)
        );
    }
    s.push_str("</g>");
    s
}

/// The panel map: fills by mold, failing panels outlined, ids, axes, north.
pub fn panel_map(report: &Report, v: &View) -> String {
    let f = v.fit(PANEL_MAP_W);
    let colors = mold_colors(report);
    let mut s = svg_open(&f, "panels", "panel map: ids, molds, failing panels");
    let fill = |i: usize| {
        colors
            .get(&report.panels[i].mold)
            .copied()
            .unwrap_or(COLOR_NAN)
    };
    let title = |i: usize| {
        let p = &report.panels[i];
        format!(
            "{} · mold {} · {}",
            p.id,
            p.mold,
            if p.pass { "pass" } else { "FAIL" }
        )
    };
    // Hover titles only where they stay cheap; the ids are drawn anyway.
    let titled = report.panels.len() <= 2000;
    s += &filled(
        &f,
        &fill,
        "#333333",
        0.5,
        if titled { Some(&title) } else { None },
    );
    let side = median_panel_px(&f);
    let mut fails = String::new();
    for (p, pts) in report.panels.iter().zip(&f.polys) {
        if !p.pass && pts.len() >= 3 {
            let _ = write!(fails, r#"<polygon points="{}"/>"#, points(pts));
        }
    }
    if !fails.is_empty() {
        let _ = write!(
            s,
            r#"<g fill="none" stroke="{COLOR_FAIL}" stroke-width="{}" stroke-linejoin="round">{fails}</g>"#,
            num_px((side * 0.12).clamp(1.0, 3.5))
        );
    }
    s += &labels(report, &f);
    s += &axes(v, &f, report.units.mm_per_unit / 1000.0);
    s.push_str("</svg>");
    s
}

/// The pass/fail map.
pub fn pass_map(report: &Report, v: &View) -> String {
    let f = v.fit(SMALL_MAP_W);
    let mut s = svg_open(&f, "passfail", "panels by pass/fail");
    let fill = |i: usize| {
        if report.panels[i].pass {
            COLOR_PASS
        } else {
            COLOR_FAIL
        }
    };
    s += &filled(&f, &fill, "#333333", 0.4, None);
    s += &axes(v, &f, report.units.mm_per_unit / 1000.0);
    s.push_str("</svg>");
    s
}

/// The class of `x` on `[0, max]` in [`SCALE`], `None` for NaN.
fn class_of(x: f64, max: f64) -> Option<usize> {
    if x.is_nan() {
        return None;
    }
    if max <= 0.0 || !max.is_finite() {
        return Some(0);
    }
    Some(
        ((x / max) * SCALE.len() as f64)
            .floor()
            .clamp(0.0, (SCALE.len() - 1) as f64) as usize,
    )
}

fn class_color(x: f64, max: f64, scale: &[&'static str; 8]) -> &'static str {
    class_of(x, max).map_or(COLOR_NAN, |k| scale[k])
}

/// Largest finite value (0 when none).
pub fn finite_max(values: impl Iterator<Item = f64>) -> f64 {
    values.filter(|v| v.is_finite()).fold(0.0, f64::max)
}

/// The axes and end of a map coloured on `scale`, then its legend;
/// `(unit, tol, what)` as for [`legend`].
fn close_with_legend(
    v: &View,
    f: &Fitted,
    report: &Report,
    scale: &[&'static str; 8],
    max: f64,
    (unit, tol, what): (&str, f64, &str),
) -> String {
    let mut s = axes(v, f, report.units.mm_per_unit / 1000.0);
    s.push_str("</svg>");
    s + &legend(f, scale, max, unit, tol, what)
}

/// The colour legend of a scale on `[0, max]` in `unit`, with the tolerance
/// marked when it is on the scale. The largest value is also in the
/// `data-max` attribute (shortest round-trip text) for machine checks.
fn legend(
    f: &Fitted,
    scale: &[&'static str; 8],
    max: f64,
    unit: &str,
    tol: f64,
    what: &str,
) -> String {
    let n = scale.len();
    let (x0, y, bw, bh) = (PAD_L, 8.0, (f.w - PAD_L - PAD_R - 40.0) / n as f64, 12.0);
    let mut s = format!(
        r#"<svg class="legend" xmlns="http://www.w3.org/2000/svg" width="{w}" height="64" viewBox="0 0 {w} 64" role="img" aria-label="legend: {t}"><text x="{x0}" y="{ty:.1}" class="ax">{t} ({u}), 0 to the largest value</text>"#,
        w = f.w,
        ty = y + 4.0,
        t = escape(what),
        u = escape(unit)
    );
    for (k, c) in scale.iter().enumerate() {
        let _ = write!(
            s,
            r##"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{bh}" fill="{c}" stroke="#555555" stroke-width="0.4"/>"##,
            x0 + bw * k as f64,
            y + 10.0,
            bw
        );
    }
    for k in 0..n {
        let x = x0 + bw * k as f64;
        let _ = write!(
            s,
            r#"<text x="{x:.1}" y="{:.1}" class="ax" text-anchor="middle">{}</text>"#,
            y + 36.0,
            escape(&num(max * k as f64 / n as f64))
        );
    }
    let _ = write!(
        s,
        r#"<text x="{:.1}" y="{:.1}" class="ax legmax" text-anchor="middle" data-max="{}">{} {}</text>"#,
        x0 + bw * n as f64,
        y + 36.0,
        max,
        escape(&num(max)),
        escape(unit)
    );
    let _ = write!(
        s,
        r##"<rect x="{:.1}" y="{:.1}" width="14" height="{bh}" fill="{COLOR_NAN}"/><text x="{:.1}" y="{:.1}" class="ax">NaN</text>"##,
        x0 + bw * n as f64 + 12.0,
        y + 10.0,
        x0 + bw * n as f64 + 12.0,
        y + 50.0,
    );
    if tol.is_finite() && tol <= max && max > 0.0 {
        let x = x0 + bw * n as f64 * tol / max;
        let _ = write!(
            s,
            r##"<line x1="{x:.1}" y1="{:.1}" x2="{x:.1}" y2="{:.1}" stroke="#c00000" stroke-width="2"/><text x="{x:.1}" y="{:.1}" class="ax tol" text-anchor="middle">tol {}</text>"##,
            y + 6.0,
            y + 26.0,
            y + 50.0,
            escape(&num(tol))
        );
    } else if tol.is_finite() {
        let _ = write!(
            s,
            r#"<text x="{:.1}" y="{:.1}" class="ax">all below the tolerance {} {}</text>"#,
            x0,
            y + 50.0,
            escape(&num(tol)),
            escape(unit)
        );
    }
    s.push_str("</svg>");
    s
}

/// The deviation map: each panel filled by its δ_panel,max (mm) on the
/// scale from 0 to the largest; then its legend.
pub fn deviation_map(report: &Report, v: &View) -> String {
    let f = v.fit(SMALL_MAP_W);
    let max = finite_max(report.panels.iter().map(|p| p.delta_panel_max));
    let mut s = svg_open(&f, "deviation", "deviation map: δ_panel max per panel (mm)");
    let fill = |i: usize| class_color(report.panels[i].delta_panel_max, max, &SCALE);
    s += &filled(&f, &fill, "#666666", 0.3, None);
    let tol = report.tolerances.delta_panel_max_mm;
    s += &close_with_legend(v, &f, report, &SCALE, max, ("mm", tol, "δ_panel max"));
    s
}

/// The points of `a` that lie on `b` (within `tol` of its polyline), as
/// runs of consecutive loop points: the shared boundary of two panels.
fn shared_runs(a: &[(f64, f64)], b: &[(f64, f64)], tol: f64) -> Vec<Vec<(f64, f64)>> {
    let n = a.len();
    if n < 2 || b.len() < 2 {
        return Vec::new();
    }
    let on_b = |p: (f64, f64)| (0..b.len()).any(|j| seg_dist(p, b[j], b[(j + 1) % b.len()]) <= tol);
    let kept: Vec<bool> = a.iter().map(|&p| on_b(p)).collect();
    let Some(start) = kept.iter().position(|k| !k) else {
        return vec![a.to_vec()];
    };
    let mut runs = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    for k in 1..=n {
        let i = (start + k) % n;
        if kept[i] {
            cur.push(a[i]);
        } else if !cur.is_empty() {
            if cur.len() >= 2 {
                runs.push(std::mem::take(&mut cur));
            }
            cur.clear();
        }
    }
    if cur.len() >= 2 {
        runs.push(cur);
    }
    runs
}

/// Median boundary edge length of a loop, pixels.
fn median_edge(a: &[(f64, f64)]) -> f64 {
    let mut e: Vec<f64> = (0..a.len())
        .map(|i| {
            let (p, q) = (a[i], a[(i + 1) % a.len()]);
            ((p.0 - q.0).powi(2) + (p.1 - q.1).powi(2)).sqrt()
        })
        .collect();
    if e.is_empty() {
        return 0.0;
    }
    e.sort_by(f64::total_cmp);
    e[e.len() / 2]
}

/// What a seam map colours: a value of each seam, the map's SVG class and
/// label, the legend's text and the tolerance it marks (NaN: none).
pub struct SeamMap<'a> {
    pub value: &'a dyn Fn(&SeamRow) -> f64,
    pub class: &'a str,
    pub label: &'a str,
    pub legend: &'a str,
    pub tol: f64,
}

/// The kink map: each seam coloured by its largest face-normal kink angle
/// (degrees) against the `kink_max_deg` tolerance.
pub fn kink_map(report: &Report, seams: &[SeamRow], v: &View) -> String {
    let value = |e: &SeamRow| e.kink_max_deg;
    let max = finite_max(seams.iter().map(value));
    let what = SeamMap {
        value: &value,
        class: "kink",
        label: "kink map of the seams (degrees)",
        legend: "seam kink max",
        tol: report.tolerances.kink_max_deg,
    };
    seam_map(report, seams, v, &what, max)
}

/// The jet kink maps (largest jet kink per seam, degrees): "before" and
/// "after" the joint seam step when it ran, on one scale so that their
/// colours compare; otherwise one map. No tolerance line: the tolerance
/// judges the face-normal kink.
pub fn jet_kink_maps(report: &Report, seams: &[SeamRow], v: &View) -> Vec<String> {
    let after = |e: &SeamRow| e.kink_jet_max_deg;
    let map = |value: &dyn Fn(&SeamRow) -> f64, class, label, legend, max| {
        let what = SeamMap {
            value,
            class,
            label,
            legend,
            tol: f64::NAN,
        };
        seam_map(report, seams, v, &what, max)
    };
    if report.joint_seams.is_none() {
        let max = finite_max(seams.iter().map(after));
        return vec![map(
            &after,
            "kink-jet",
            "jet kink map of the seams (degrees)",
            "seam jet kink max",
            max,
        )];
    }
    let before = |e: &SeamRow| e.before.map_or(f64::NAN, |b| b.kink_jet_max_deg);
    let max = finite_max(seams.iter().flat_map(|e| [before(e), after(e)]));
    vec![
        map(
            &before,
            "kink-jet-before",
            "jet kink map of the seams before the joint seam step (degrees)",
            "seam jet kink max before",
            max,
        ),
        map(
            &after,
            "kink-jet-after",
            "jet kink map of the seams after the joint seam step (degrees)",
            "seam jet kink max after",
            max,
        ),
    ]
}

/// A seam map: panels in light grey, each seam drawn along the shared
/// boundary coloured by `what.value` on `[0, max]`; then its legend.
pub fn seam_map(report: &Report, seams: &[SeamRow], v: &View, what: &SeamMap, max: f64) -> String {
    let f = v.fit(SMALL_MAP_W);
    let index: HashMap<&str, usize> = report
        .panels
        .iter()
        .enumerate()
        .map(|(i, p)| (p.id.as_str(), i))
        .collect();
    let mut s = svg_open(&f, what.class, what.label);
    s += &filled(&f, &|_| "#f2f2f2", "#bbbbbb", 0.3, None);
    let width = (median_panel_px(&f) * 0.14).clamp(0.8, 3.0);
    let mut groups: Vec<(&'static str, String)> = Vec::new();
    for e in seams {
        let (Some(&a), Some(&b)) = (index.get(e.a.as_str()), index.get(e.b.as_str())) else {
            continue;
        };
        let (pa, pb) = (&f.raw[a], &f.raw[b]);
        let tol = 0.3 * median_edge(pa).min(median_edge(pb));
        let c = class_color((what.value)(e), max, &KINK_SCALE);
        let at = match groups.iter().position(|g| g.0 == c) {
            Some(k) => k,
            None => {
                groups.push((c, String::new()));
                groups.len() - 1
            }
        };
        for run in shared_runs(pa, pb, tol) {
            let _ = write!(
                groups[at].1,
                r#"<polyline points="{}"/>"#,
                points(&simplify_open(&run, 0.33))
            );
        }
    }
    // Light classes first, so the worst seams are drawn on top.
    groups.sort_by_key(|g| {
        KINK_SCALE
            .iter()
            .position(|c| *c == g.0)
            .unwrap_or(KINK_SCALE.len())
    });
    for (c, body) in groups {
        let _ = write!(
            s,
            r#"<g fill="none" stroke="{c}" stroke-width="{}" stroke-linecap="round">{body}</g>"#,
            num_px(width)
        );
    }
    s += &close_with_legend(
        v,
        &f,
        report,
        &KINK_SCALE,
        max,
        ("°", what.tol, what.legend),
    );
    s
}
