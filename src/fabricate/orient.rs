//! The one orientation rule of every part, and the clean-up of its loops
//! (`docs/design.md`, "Fabrication outputs").
//!
//! In: a part's outline in any planar frame (mm), and whether the frame
//! shows the part from the wrong side. Out: the rigid motion (a
//! [`Placement`], with the reflection if asked for) that puts the outline's
//! minimum-area rectangle along the axes, its long side along X, and the
//! bounding box's lower-left corner at the origin (0, 0), no offset.
//!
//! The minimum-area rectangle has a side on the convex hull (Freeman &
//! Shapira 1975), so rotating calipers over the hull's edges find it.
//! [`clean_loop`] merges vertices closer than a length (CAM programs choke
//! on segments of a micrometre: the offset of a flattened grid leaves
//! them); [`counter_clockwise`] turns a loop counter-clockwise keeping its
//! first vertex.

use super::part::{signed_area, Placement};
use super::pins::convex_hull;

/// Shortest segment a cut file keeps (mm).
pub const MIN_SEGMENT_MM: f64 = 0.01;

/// The minimum-area rectangle around a point set.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MinAreaRect {
    /// Direction of the long side (radians, in (−π/2, π/2]).
    pub angle: f64,
    pub long: f64,
    pub short: f64,
}

/// The minimum-area rectangle around `pts` (rotating calipers on the hull).
/// Of equal areas (a rectangle's opposite edges) the first edge found wins,
/// so the result is a function of the input.
pub fn min_area_rect(pts: &[[f64; 2]]) -> MinAreaRect {
    let h = convex_hull(pts);
    let n = h.len();
    let mut best = MinAreaRect {
        angle: 0.0,
        long: 0.0,
        short: 0.0,
    };
    let mut best_area = f64::INFINITY;
    for k in 0..n.max(1) {
        let theta = if n >= 2 {
            let (a, b) = (h[k], h[(k + 1) % n]);
            (b[1] - a[1]).atan2(b[0] - a[0])
        } else {
            0.0
        };
        let (w, l) = extent(&h, theta);
        let area = w * l;
        if area < best_area * (1.0 - 1e-12) {
            best_area = area;
            best = if w >= l {
                MinAreaRect {
                    angle: theta,
                    long: w,
                    short: l,
                }
            } else {
                MinAreaRect {
                    angle: theta + std::f64::consts::FRAC_PI_2,
                    long: l,
                    short: w,
                }
            };
        }
    }
    let mut t = best.angle;
    while t > std::f64::consts::FRAC_PI_2 {
        t -= std::f64::consts::PI;
    }
    while t <= -std::f64::consts::FRAC_PI_2 {
        t += std::f64::consts::PI;
    }
    best.angle = t;
    best
}

/// Extent of `pts` along direction `theta` and across it.
fn extent(pts: &[[f64; 2]], theta: f64) -> (f64, f64) {
    let (s, c) = theta.sin_cos();
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in pts {
        let u = [p[0] * c + p[1] * s, -p[0] * s + p[1] * c];
        for d in 0..2 {
            lo[d] = lo[d].min(u[d]);
            hi[d] = hi[d].max(u[d]);
        }
    }
    (hi[0] - lo[0], hi[1] - lo[1])
}

/// The motion of the orientation rule: mirror (if `mirrored`), turn the
/// minimum-area rectangle's long side onto X, move the bounding box's
/// lower-left corner to the origin.
pub fn orientation(outline: &[[f64; 2]], mirrored: bool) -> Placement {
    let turn = |rotation_deg: f64| Placement {
        rotation_deg,
        translate: [0.0, 0.0],
        mirrored,
    };
    let seen: Vec<[f64; 2]> = outline.iter().map(|&p| turn(0.0).apply(p)).collect();
    let r = min_area_rect(&seen);
    let t = turn(-r.angle.to_degrees());
    let (mut lo_x, mut lo_y) = (f64::INFINITY, f64::INFINITY);
    for &p in outline {
        let q = t.apply(p);
        lo_x = lo_x.min(q[0]);
        lo_y = lo_y.min(q[1]);
    }
    Placement {
        translate: [-lo_x, -lo_y],
        ..t
    }
}

/// A closed loop without segments shorter than `min_len`: a vertex closer
/// than that to the last one kept is merged into it (dropped), and so is a
/// last vertex too close to the first. Returns `None` if fewer than three
/// vertices remain.
pub fn clean_loop(pts: &[[f64; 2]], min_len: f64) -> Option<Vec<[f64; 2]>> {
    let far = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]) >= min_len;
    let mut out: Vec<[f64; 2]> = Vec::with_capacity(pts.len());
    for &p in pts {
        if out.last().is_none_or(|&q| far(p, q)) {
            out.push(p);
        }
    }
    while out.len() > 1 && !far(out[out.len() - 1], out[0]) {
        out.pop();
    }
    (out.len() >= 3).then_some(out)
}

/// The loop counter-clockwise: reversed (first vertex kept first) if it runs
/// clockwise.
pub fn counter_clockwise(mut pts: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    if signed_area(&pts) < 0.0 {
        pts[1..].reverse();
    }
    pts
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nesting::bbox;

    fn turned_rect(turn: f64, at: [f64; 2]) -> Vec<[f64; 2]> {
        let (s, c) = turn.sin_cos();
        [[-50.0, -20.0], [50.0, -20.0], [50.0, 20.0], [-50.0, 20.0]]
            .iter()
            .map(|p| [c * p[0] - s * p[1] + at[0], s * p[0] + c * p[1] + at[1]])
            .collect()
    }

    #[test]
    fn min_area_rect_of_turned_rectangles() {
        for turn in [0.0f64, 0.3, -1.2, 1.5, 2.9] {
            let r = min_area_rect(&turned_rect(turn, [7.0, -3.0]));
            let want = (turn + std::f64::consts::FRAC_PI_2).rem_euclid(std::f64::consts::PI)
                - std::f64::consts::FRAC_PI_2;
            assert!((r.angle - want).abs() < 1e-9, "{turn}: {r:?}");
            assert!((r.long - 100.0).abs() < 1e-9 && (r.short - 40.0).abs() < 1e-9);
        }
    }

    #[test]
    fn orientation_puts_the_long_side_on_x_and_the_corner_at_the_origin() {
        // A turned trapezoid-ish outline with an inner vertex (not on the hull).
        for (turn, mirrored) in [(0.7f64, false), (-2.0, true), (1.4, false)] {
            let mut pts = turned_rect(turn, [300.0, -900.0]);
            pts.insert(1, {
                let (s, c) = turn.sin_cos();
                [c * 0.0 - s * -10.0 + 300.0, s * 0.0 + c * -10.0 - 900.0]
            });
            let t = orientation(&pts, mirrored);
            let moved: Vec<[f64; 2]> = pts.iter().map(|&p| t.apply(p)).collect();
            let b = bbox(&moved);
            assert!(b[0].abs() < 1e-9 && b[1].abs() < 1e-9, "{b:?}");
            assert!(
                (b[2] - 100.0).abs() < 1e-9 && (b[3] - 40.0).abs() < 1e-9,
                "{b:?}"
            );
            // A rigid motion: the area is kept, its sign flips when mirrored.
            let (a0, a1) = (signed_area(&pts), signed_area(&moved));
            assert!((a1 - if mirrored { -a0 } else { a0 }).abs() < 1e-6);
        }
    }

    #[test]
    fn clean_loop_merges_near_duplicates_and_keeps_it_closed() {
        let pts = vec![
            [0.0, 0.0],
            [1e-7, 0.0],
            [10.0, 0.0],
            [10.0, 0.005],
            [10.0, 10.0],
            [0.0, 10.0],
            [0.0, 0.004],
        ];
        let c = clean_loop(&pts, MIN_SEGMENT_MM).unwrap();
        assert_eq!(c, vec![[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]]);
        let n = c.len();
        let shortest = (0..n)
            .map(|k| {
                let (a, b) = (c[k], c[(k + 1) % n]);
                (a[0] - b[0]).hypot(a[1] - b[1])
            })
            .fold(f64::INFINITY, f64::min);
        assert!(shortest >= MIN_SEGMENT_MM);
        assert_eq!(
            clean_loop(&[[0.0, 0.0], [0.001, 0.0], [0.0, 0.002]], 0.01),
            None
        );
    }

    #[test]
    fn counter_clockwise_keeps_the_first_vertex() {
        let cw = vec![[0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0]];
        let ccw = counter_clockwise(cw);
        assert_eq!(ccw[0], [0.0, 0.0]);
        assert!(signed_area(&ccw) > 0.0);
        assert_eq!(ccw[1], [1.0, 0.0]);
    }
}
