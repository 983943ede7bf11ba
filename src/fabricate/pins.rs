//! Locating pins: where a mold's holes go, where each blank's holes go, and
//! the tabs a blank's waste grows to reach them (`docs/design.md`,
//! "Fabrication outputs").
//!
//! In (all mm): the trim outlines of a mold's panels seen from above in the
//! solid's STL coordinates, the solid's footprint, the pin diameter. Out: the
//! mold holes (x, y) and, per panel, the two holes it uses. Blank side: the
//! flat grid of a blank and its on-mold grid (same indexing) give the
//! inverse of the flattening → on-mold map at a point of the mold, extended
//! past the panel by the affine map of the nearest face (the tangent-plane
//! extension); [`tabbed_outline`] unions the blank outline with a stadium
//! from the trim line to each hole.
//!
//! Hole choice: the panels of one mold share its region (one cap, one common
//! piece), their long axes roughly along one direction (the long side of
//! the minimum-area rectangle around all trim points); `e` is that direction
//! or the one across it, whichever puts the holes nearer to their panels. Along the line through the trim points' centre
//! in direction `e`, every panel blocks the interval of its trim outline's
//! extent along `e` grown by the clearance; a hole sits in each free gap
//! (at the blocked union's end for the two end gaps, so tabs stay short; at
//! the gap's middle between blocked runs). A hole in a gap lies at least the
//! clearance away (along `e`) from every trim outline, so it is never under a
//! trimmed part. Every panel uses the nearest gap on either side of its own
//! interval: when the panels overlap along `e` (a cap, a common piece) the
//! whole mold has two holes.

use i_overlay::core::fill_rule::FillRule;
use i_overlay::core::overlay_rule::OverlayRule;
use i_overlay::float::single::SingleFloatOverlay;

use crate::fabricate::flatten::signed_area;
use crate::mesh::trimesh::closest_on_triangle;
use crate::mesh::Grid;
use crate::Vec3;

/// Clearances, as multiples of the pin diameter `d`: a hole's centre keeps
/// 1.5 d from every trim line (a d/2 hole plus a d ring of waste), 2 d from
/// the edge of the mold surface; a tab is a stadium of radius d (a ring of
/// d/2 material around the hole).
pub const TRIM_CLEARANCE: f64 = 1.5;
pub const EDGE_CLEARANCE: f64 = 2.0;
pub const TAB_RADIUS: f64 = 1.0;

/// The mold holes of one mold and the two holes of each of its panels.
#[derive(Clone, Debug, PartialEq)]
pub struct HoleLayout {
    /// Hole centres (x, y) in STL mm, ordered along the axis.
    pub holes: Vec<[f64; 2]>,
    /// Per panel (in the order given): its two holes (indices into `holes`,
    /// low end first), or why it has none.
    pub panels: Vec<Result<[usize; 2], String>>,
}

/// Choose a mold's holes. `trims`: each panel's trim outline (closed, STL
/// xy); `footprint`: the milled surface's outline (convex, STL xy);
/// `on_surface`: whether a point and its surroundings within the edge
/// clearance lie on the milled surface (its footprint need not be convex: a
/// band's parallels are arcs); `d`: the
/// pin diameter.
pub fn choose_holes(
    trims: &[Vec<[f64; 2]>],
    footprint: &[[f64; 2]],
    on_surface: &dyn Fn([f64; 2], f64) -> bool,
    d: f64,
) -> HoleLayout {
    let all: Vec<[f64; 2]> = trims.iter().flatten().copied().collect();
    let (origin, _) = principal_axis(&all);
    // Of the common rectangle's two axes, the one whose holes lie nearer to
    // the panels using them (shorter tabs); the long side on a tie.
    let theta = long_side_angle(&all);
    let candidates = [theta, theta + std::f64::consts::FRAC_PI_2].map(|t| {
        let mut axis = [t.cos(), t.sin()];
        if axis[0] < -1e-12 || (axis[0].abs() <= 1e-12 && axis[1] < 0.0) {
            axis = [-axis[0], -axis[1]];
        }
        let l = holes_along(trims, footprint, on_surface, d, origin, axis);
        let cost: f64 = l
            .panels
            .iter()
            .zip(trims)
            .map(|(p, t)| match p {
                Ok(h) => h.iter().map(|&k| distance_to_polygon(&l.holes[k], t)).sum(),
                Err(_) => 1e12,
            })
            .sum();
        (cost, l)
    });
    let [a, b] = candidates;
    if b.0 < a.0 * (1.0 - 1e-9) {
        b.1
    } else {
        a.1
    }
}

/// [`choose_holes`] along the line `origin + s · axis`.
fn holes_along(
    trims: &[Vec<[f64; 2]>],
    footprint: &[[f64; 2]],
    on_surface: &dyn Fn([f64; 2], f64) -> bool,
    d: f64,
    origin: [f64; 2],
    axis: [f64; 2],
) -> HoleLayout {
    let along = |p: &[f64; 2]| (p[0] - origin[0]) * axis[0] + (p[1] - origin[1]) * axis[1];
    let at = |s: f64| [origin[0] + s * axis[0], origin[1] + s * axis[1]];
    let clear = TRIM_CLEARANCE * d;
    // Blocked intervals along the line, one per panel.
    let blocked: Vec<(f64, f64)> = trims
        .iter()
        .map(|t| {
            let (lo, hi) = t
                .iter()
                .map(along)
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), s| {
                    (l.min(s), h.max(s))
                });
            (lo - clear, hi + clear)
        })
        .collect();
    // Their union, as sorted disjoint runs.
    let mut order: Vec<usize> = (0..blocked.len()).collect();
    order.sort_by(|&a, &b| blocked[a].0.total_cmp(&blocked[b].0));
    let mut runs: Vec<(f64, f64)> = Vec::new();
    for &k in &order {
        let (lo, hi) = blocked[k];
        match runs.last_mut() {
            Some(r) if lo <= r.1 => r.1 = r.1.max(hi),
            _ => runs.push((lo, hi)),
        }
    }
    // One hole per gap: before the first run, between runs, after the last.
    let edge = EDGE_CLEARANCE * d;
    let inside = |s: f64| {
        let p = at(s);
        point_in_polygon(&p, footprint)
            && distance_to_polygon(&p, footprint) >= edge
            && on_surface(p, edge)
    };
    let mut holes: Vec<Option<[f64; 2]>> = Vec::with_capacity(runs.len() + 1);
    if let Some(first) = runs.first() {
        holes.push(inside(first.0).then(|| at(first.0)));
    }
    for w in runs.windows(2) {
        let s = 0.5 * (w[0].1 + w[1].0);
        holes.push(inside(s).then(|| at(s)));
    }
    if let Some(last) = runs.last() {
        holes.push(inside(last.1).then(|| at(last.1)));
    }
    // Panel k lies in run r: its holes are gaps r and r + 1.
    let run_of = |lo: f64| runs.iter().rposition(|r| r.0 <= lo).unwrap_or(0);
    let mut used = vec![false; holes.len()];
    let picks: Vec<Result<[usize; 2], String>> = blocked
        .iter()
        .map(|&(lo, _)| {
            let r = run_of(lo);
            match (holes[r], holes[r + 1]) {
                (Some(_), Some(_)) => {
                    used[r] = true;
                    used[r + 1] = true;
                    Ok([r, r + 1])
                }
                _ => Err(format!(
                    "no room for a locating pin on the mold: a hole {clear} mm clear of every \
                     trim line would lie within {edge} mm of the mold's edge; use a larger \
                     fabrication.mold_margin_mm or a smaller fabrication.pin_diameter_mm"
                )),
            }
        })
        .collect();
    // Keep the used holes only, renumbered in order along the axis.
    let mut renumber = vec![usize::MAX; holes.len()];
    let mut kept = Vec::new();
    for (k, h) in holes.iter().enumerate() {
        if used[k] {
            renumber[k] = kept.len();
            kept.push(h.expect("a used hole exists"));
        }
    }
    HoleLayout {
        holes: kept,
        panels: picks
            .into_iter()
            .map(|p| p.map(|[a, b]| [renumber[a], renumber[b]]))
            .collect(),
    }
}

/// The centre and the principal direction (unit, sign fixed: x > 0, or
/// y > 0 when x = 0) of a point set, by its 2×2 covariance (the centre
/// alone is used: the covariance of a near-square set has no stable axis).
fn principal_axis(pts: &[[f64; 2]]) -> ([f64; 2], [f64; 2]) {
    let n = pts.len().max(1) as f64;
    let c = [
        pts.iter().map(|p| p[0]).sum::<f64>() / n,
        pts.iter().map(|p| p[1]).sum::<f64>() / n,
    ];
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in pts {
        let (x, y) = (p[0] - c[0], p[1] - c[1]);
        sxx += x * x;
        sxy += x * y;
        syy += y * y;
    }
    // Angle of the major axis of the covariance ellipse.
    let theta = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let mut e = [theta.cos(), theta.sin()];
    if e[0] < -1e-12 || (e[0].abs() <= 1e-12 && e[1] < 0.0) {
        e = [-e[0], -e[1]];
    }
    (c, e)
}

/// The direction (angle in (−π/2, π/2]) of the long side of the
/// minimum-area rectangle around a point set (rotating calipers over the
/// convex hull's edges): the panel's long axis, also for near-square panels
/// whose covariance has none.
pub fn long_side_angle(pts: &[[f64; 2]]) -> f64 {
    let h = convex_hull(pts);
    let n = h.len();
    let mut best = (f64::INFINITY, 0.0);
    for k in 0..n {
        let (a, b) = (h[k], h[(k + 1) % n]);
        let theta = (b[1] - a[1]).atan2(b[0] - a[0]);
        let (c, s) = (theta.cos(), theta.sin());
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in &h {
            let u = [p[0] * c + p[1] * s, -p[0] * s + p[1] * c];
            for d in 0..2 {
                lo[d] = lo[d].min(u[d]);
                hi[d] = hi[d].max(u[d]);
            }
        }
        let (w, l) = (hi[0] - lo[0], hi[1] - lo[1]);
        let area = w * l;
        // Ties (a rectangle's opposite edges) keep the first edge found.
        if area < best.0 * (1.0 - 1e-12) {
            best = (
                area,
                if w >= l {
                    theta
                } else {
                    theta + std::f64::consts::FRAC_PI_2
                },
            );
        }
    }
    let mut t = best.1;
    while t > std::f64::consts::FRAC_PI_2 {
        t -= std::f64::consts::PI;
    }
    while t <= -std::f64::consts::FRAC_PI_2 {
        t += std::f64::consts::PI;
    }
    t
}

/// Even-odd point-in-polygon test.
pub fn point_in_polygon(p: &[f64; 2], poly: &[[f64; 2]]) -> bool {
    let n = poly.len();
    let mut inside = false;
    for k in 0..n {
        let (a, b) = (poly[k], poly[(k + 1) % n]);
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if p[0] < x {
                inside = !inside;
            }
        }
    }
    inside
}

/// The nearest point of segment `[a, b]` to `p`, and its distance.
pub fn nearest_on_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> (f64, [f64; 2]) {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l2 = dx * dx + dy * dy;
    let t = if l2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let q = [a[0] + t * dx, a[1] + t * dy];
    (((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt(), q)
}

/// Distance from a point to a closed polyline, and the nearest point on it.
pub fn nearest_on_polygon(p: &[f64; 2], poly: &[[f64; 2]]) -> (f64, [f64; 2]) {
    let n = poly.len();
    let mut best = (f64::INFINITY, poly[0]);
    for k in 0..n {
        let near = nearest_on_segment(*p, poly[k], poly[(k + 1) % n]);
        if near.0 < best.0 {
            best = near;
        }
    }
    best
}

/// Distance from a point to a closed polyline.
pub fn distance_to_polygon(p: &[f64; 2], poly: &[[f64; 2]]) -> f64 {
    nearest_on_polygon(p, poly).0
}

/// Convex hull (counter-clockwise, Andrew's monotone chain) of points.
pub fn convex_hull(pts: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut p = pts.to_vec();
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut h: Vec<[f64; 2]> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = h.len();
        let it: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for &q in it {
            while h.len() >= start + 2 && cross(h[h.len() - 2], h[h.len() - 1], q) <= 0.0 {
                h.pop();
            }
            h.push(q);
        }
        h.pop();
    }
    h
}

/// Where a point of the mold, given on the on-mold panel's side in model
/// coordinates, lies on the blank: the inverse of the flattening → on-mold
/// map (barycentric in a face), extended past the panel by the affine map
/// of the nearest face (the tangent-plane extension). Past the panel the
/// blank point is the one whose extension lies on the mold's normal line
/// through the point, so that wrapping the extension onto the mold (along
/// the normal) brings it back to the point. `flat` (mm, z = 0) and
/// `on_mold` share the grid's indexing.
#[derive(Clone, Copy, Debug)]
pub struct BlankPoint {
    /// The blank point (mm).
    pub at: [f64; 2],
    /// Distance (model units) along the normal from the mold point to the
    /// nearest face's plane: the tangent-plane extension's sag.
    pub sag: f64,
    /// How far (mm) the same point lands on the blank when the second
    /// nearest face's affine map is used instead: the extension's spread.
    pub spread: f64,
}

/// See [`BlankPoint`]; `s` is the mold point, `n` the mold's unit normal there.
pub fn blank_point(flat: &Grid, on_mold: &Grid, s: &Vec3, n: &Vec3) -> BlankPoint {
    let tris = on_mold.triangles();
    let mut best: [(f64, usize); 2] = [(f64::INFINITY, 0); 2];
    for (k, t) in tris.iter().enumerate() {
        let (foot, _) = closest_on_triangle(
            s,
            &on_mold.pts[t[0]],
            &on_mold.pts[t[1]],
            &on_mold.pts[t[2]],
        );
        let d = (s - foot).norm();
        if d < best[0].0 {
            best[1] = best[0];
            best[0] = (d, k);
        } else if d < best[1].0 {
            best[1] = (d, k);
        }
    }
    let map = |k: usize| {
        let t = tris[k];
        let (p0, p1, p2) = (on_mold.pts[t[0]], on_mold.pts[t[1]], on_mold.pts[t[2]]);
        let (e1, e2) = (p1 - p0, p2 - p0);
        // The normal line s + λ n meets the face's plane at λ.
        let nf = e1.cross(&e2);
        let along = n.dot(&nf);
        let lambda = if along.abs() > 1e-6 * nf.norm() {
            (p0 - s).dot(&nf) / along
        } else {
            0.0
        };
        let r = s + lambda * n - p0;
        // r = u e1 + v e2 (least squares: r lies in the plane).
        let (a, b, c) = (e1.dot(&e1), e1.dot(&e2), e2.dot(&e2));
        let det = a * c - b * b;
        let (r1, r2) = (e1.dot(&r), e2.dot(&r));
        let u = (c * r1 - b * r2) / det;
        let v = (a * r2 - b * r1) / det;
        let (f0, f1, f2) = (flat.pts[t[0]], flat.pts[t[1]], flat.pts[t[2]]);
        let f = f0 + u * (f1 - f0) + v * (f2 - f0);
        ([f.x, f.y], lambda.abs())
    };
    let (at, sag) = map(best[0].1);
    let spread = if tris.len() > 1 {
        let (other, _) = map(best[1].1);
        ((at[0] - other[0]).powi(2) + (at[1] - other[1]).powi(2)).sqrt()
    } else {
        0.0
    };
    BlankPoint { at, sag, spread }
}

/// The blank outline grown by a tab to every hole whose ring (radius
/// `TAB_RADIUS · d`) it does not already hold: the union with a stadium of
/// that radius from the nearest point of the trim line `trim` to the hole.
/// Returns the outline and the longest tab (how far past the blank outline
/// the grown outline reaches, 0 when no tab was needed), mm.
pub fn tabbed_outline(
    blank: &[[f64; 2]],
    trim: &[[f64; 2]],
    holes: &[[f64; 2]],
    d: f64,
) -> (Vec<[f64; 2]>, f64) {
    let r = TAB_RADIUS * d;
    let mut tabs: Vec<Vec<[f64; 2]>> = Vec::new();
    let mut longest = 0.0f64;
    for h in holes {
        let inside = point_in_polygon(h, blank);
        let to_edge = distance_to_polygon(h, blank);
        if inside && to_edge >= r {
            continue;
        }
        longest = longest.max(if inside { r - to_edge } else { r + to_edge });
        let (_, q) = nearest_on_polygon(h, trim);
        tabs.push(stadium(q, *h, r));
    }
    if tabs.is_empty() {
        return (blank.to_vec(), 0.0);
    }
    let shapes = blank
        .to_vec()
        .overlay_as::<i64>(&tabs, OverlayRule::Union, FillRule::NonZero);
    let outer = shapes
        .iter()
        .filter_map(|s| s.first())
        .max_by(|a, b| signed_area(a).abs().total_cmp(&signed_area(b).abs()));
    match outer {
        Some(o) => {
            let mut o = o.clone();
            if signed_area(&o) < 0.0 {
                o.reverse();
            }
            (o, longest)
        }
        None => (blank.to_vec(), 0.0),
    }
}

/// A stadium (counter-clockwise): the points within `r` of the segment a–b,
/// with 12 segments per half circle.
fn stadium(a: [f64; 2], b: [f64; 2], r: f64) -> Vec<[f64; 2]> {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let base = dy.atan2(dx);
    let mut out = Vec::with_capacity(26);
    for (c, start) in [
        (b, base - std::f64::consts::FRAC_PI_2),
        (a, base + std::f64::consts::FRAC_PI_2),
    ] {
        for k in 0..=12 {
            let t = start + std::f64::consts::PI * k as f64 / 12.0;
            out.push([c[0] + r * t.cos(), c[1] + r * t.sin()]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rect(x0: f64, y0: f64, w: f64, h: f64) -> Vec<[f64; 2]> {
        vec![[x0, y0], [x0 + w, y0], [x0 + w, y0 + h], [x0, y0 + h]]
    }

    #[test]
    fn overlapping_panels_share_two_holes() {
        let trims = vec![
            rect(-700.0, -300.0, 1400.0, 600.0),
            rect(-650.0, -200.0, 1350.0, 400.0),
            rect(-720.0, -310.0, 1380.0, 590.0),
        ];
        let foot = rect(-900.0, -500.0, 1800.0, 1000.0);
        let l = choose_holes(&trims, &foot, &|_, _| true, 8.0);
        assert_eq!(l.holes.len(), 2, "{l:?}");
        for p in &l.panels {
            assert_eq!(p.as_ref().unwrap(), &[0, 1]);
        }
        // On the long axis, 12 mm past the union's ends.
        assert!((l.holes[0][0] + 732.0).abs() < 1e-6 && (l.holes[1][0] - 712.0).abs() < 1e-6);
        for h in &l.holes {
            for t in &trims {
                assert!(!point_in_polygon(h, t) && distance_to_polygon(h, t) >= 12.0 - 1e-9);
            }
        }
    }

    #[test]
    fn separate_runs_share_the_gap_between_them() {
        // Holes across (at the gap's ends, 51 mm from each panel) would be
        // farther than along the row (12 mm and 50 mm).
        let trims = vec![
            rect(0.0, 0.0, 1000.0, 300.0),
            rect(1100.0, 0.0, 1000.0, 300.0),
        ];
        let foot = rect(-100.0, -100.0, 2300.0, 500.0);
        let l = choose_holes(&trims, &foot, &|_, _| true, 8.0);
        assert_eq!(l.holes.len(), 3, "{l:?}");
        assert_eq!(l.panels[0].as_ref().unwrap(), &[0, 1]);
        assert_eq!(l.panels[1].as_ref().unwrap(), &[1, 2]);
        assert!((l.holes[1][0] - 1050.0).abs() < 1e-6);
        // No room at the edge: a named reason, not a hole outside the mold.
        let tight = rect(-10.0, -20.0, 2120.0, 340.0);
        let l = choose_holes(&trims, &tight, &|_, _| true, 8.0);
        assert!(l.panels[0].as_ref().unwrap_err().contains("mold_margin_mm"));
    }

    #[test]
    fn blank_point_inverts_the_map_inside_and_extends_it_outside() {
        // An affine map flat → on-mold is inverted exactly, inside and out.
        let flat = Grid::from_fn(5, 6, (0.0, 400.0), (0.0, 500.0), |u, v| {
            Vec3::new(u, v, 0.0)
        });
        let on_mold = flat.map(|p| Vec3::new(0.001 * p.x + 2.0, 0.0005 * p.y, 0.0003 * p.x));
        for q in [[100.0, 250.0], [-30.0, 250.0], [420.0, -15.0]] {
            let s = Vec3::new(0.001 * q[0] + 2.0, 0.0005 * q[1], 0.0003 * q[0]);
            let b = blank_point(&flat, &on_mold, &s, &Vec3::new(-0.3, 0.0, 1.0).normalize());
            assert!(
                (b.at[0] - q[0]).abs() < 1e-9 && (b.at[1] - q[1]).abs() < 1e-9,
                "{b:?}"
            );
            assert!(b.sag < 1e-12 && b.spread < 1e-9);
        }
    }

    #[test]
    fn tabs_reach_the_holes() {
        let trim = rect(0.0, 0.0, 100.0, 50.0);
        let blank = rect(-20.0, -20.0, 140.0, 90.0);
        let (same, l) = tabbed_outline(&blank, &trim, &[[-12.0, 25.0]], 8.0);
        assert_eq!((same.len(), l), (4, 0.0));
        let (grown, l) = tabbed_outline(&blank, &trim, &[[-60.0, 25.0]], 8.0);
        assert!((l - 48.0).abs() < 1e-9, "{l}");
        assert!(signed_area(&grown) > signed_area(&blank) + 40.0 * 16.0 * 0.9);
        assert!(grown.iter().any(|p| p[0] < -67.0));
    }

    #[test]
    fn long_side_of_a_turned_rectangle() {
        for turn in [0.0f64, 0.3, -1.2, 1.5] {
            let (c, s) = (turn.cos(), turn.sin());
            let pts: Vec<[f64; 2]> = rect(-50.0, -20.0, 100.0, 40.0)
                .iter()
                .map(|p| [c * p[0] - s * p[1] + 7.0, s * p[0] + c * p[1] - 3.0])
                .collect();
            assert!((long_side_angle(&pts) - turn).abs() < 1e-9, "{turn}");
        }
    }

    #[test]
    fn hull_of_a_square_with_inner_points() {
        let h = convex_hull(&[
            [0.0, 0.0],
            [1.0, 0.0],
            [0.5, 0.5],
            [1.0, 1.0],
            [0.0, 1.0],
            [0.2, 0.8],
        ]);
        assert_eq!(h.len(), 4);
        assert!((signed_area(&h) - 1.0).abs() < 1e-12);
    }
}
