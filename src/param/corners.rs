//! The four corners of a disk's boundary, which the harmonic map sends to the
//! corners of the unit square (`docs/design.md`, "The pipeline").
//!
//! In: vertex positions and normals, the boundary loop (vertex indices,
//! counter-clockwise seen from the normals' side, as
//! [`Topology::boundary_loops`](crate::mesh::topology::Topology) gives it) and
//! either nothing or four given vertices. Out: the corners' positions in the
//! loop, in loop order.
//!
//! - [`sharpest_corners`]: the four sharpest convex turns. The turn at a
//!   vertex is the 3-D angle between the chords to the boundary points an arc
//!   `a` behind and ahead of it (`a` = 3 mean boundary edges, at most 1/16 of
//!   the loop): measured over that arc, the in-and-out of a zig-zag boundary
//!   (a boundary vertex on 3 faces) cancels while a real corner keeps its
//!   angle. Its sign is that of the turn about the vertex normal (convex
//!   corners turn towards the surface). Corners are taken greedily, sharpest
//!   first, each at least 1/8 of the loop's length from those already taken,
//!   so that four adjacent vertices of one rounded corner are not all chosen.
//! - [`given_corners`]: `layout.corners`, checked to be boundary vertices in
//!   counter-clockwise order.

use std::path::Path;

use crate::{Error, Result, Vec3};

/// Cumulative arc length along a closed loop: `s[k]` at vertex `k`, and the total.
pub(crate) fn arc_lengths(pts: &[Vec3], lp: &[usize]) -> (Vec<f64>, f64) {
    let n = lp.len();
    let mut s = Vec::with_capacity(n);
    let mut acc = 0.0;
    for k in 0..n {
        s.push(acc);
        acc += (pts[lp[(k + 1) % n]] - pts[lp[k]]).norm();
    }
    (s, acc)
}

/// The point at arc length `t` (any real; wraps) along the loop.
fn point_at(pts: &[Vec3], lp: &[usize], s: &[f64], total: f64, t: f64) -> Vec3 {
    let n = lp.len();
    let t = t.rem_euclid(total);
    // the segment k..k+1 with s[k] ≤ t < s[k+1]
    let k = match s.binary_search_by(|x| x.total_cmp(&t)) {
        Ok(k) => k,
        Err(k) => k - 1,
    };
    let (a, b) = (pts[lp[k]], pts[lp[(k + 1) % n]]);
    let len = if k + 1 < n {
        s[k + 1] - s[k]
    } else {
        total - s[k]
    };
    if len > 0.0 {
        a + (b - a) * ((t - s[k]) / len)
    } else {
        a
    }
}

/// Signed turning angle (radians) at every loop vertex, measured over an
/// arc on each side (see the module docs); positive = convex.
pub fn turning_angles(pts: &[Vec3], normals: &[Vec3], lp: &[usize]) -> Vec<f64> {
    let n = lp.len();
    let (s, total) = arc_lengths(pts, lp);
    if n < 3 || !(total > 0.0) {
        return vec![0.0; n];
    }
    let arc = (3.0 * total / n as f64).min(total / 16.0);
    (0..n)
        .map(|k| {
            let p = pts[lp[k]];
            let back = point_at(pts, lp, &s, total, s[k] - arc);
            let ahead = point_at(pts, lp, &s, total, s[k] + arc);
            let (d1, d2) = (p - back, ahead - p);
            let c = d1.cross(&d2);
            let angle = c.norm().atan2(d1.dot(&d2));
            if c.dot(&normals[lp[k]]) >= 0.0 {
                angle
            } else {
                -angle
            }
        })
        .collect()
}

/// Positions (in loop order) of the four sharpest convex turns of the loop,
/// spread at least 1/8 of its length apart where possible.
pub fn sharpest_corners(pts: &[Vec3], normals: &[Vec3], lp: &[usize]) -> [usize; 4] {
    let turns = turning_angles(pts, normals, lp);
    let (s, total) = arc_lengths(pts, lp);
    pick_spread(&turns, &s, total, &[])
}

/// Complete `fixed` (loop positions already chosen) to four corners by the
/// largest `score`s, spread as in [`sharpest_corners`]; in loop order.
pub fn pick_spread(score: &[f64], s: &[f64], total: f64, fixed: &[usize]) -> [usize; 4] {
    let n = score.len();
    let mut order: Vec<usize> = (0..n).collect();
    // sharpest first; ties by position so the choice is deterministic
    order.sort_by(|&a, &b| score[b].total_cmp(&score[a]).then(a.cmp(&b)));
    let mut chosen: Vec<usize> = fixed.iter().copied().take(4).collect();
    let gap = |a: usize, b: usize| {
        let d = (s[a] - s[b]).abs();
        d.min(total - d)
    };
    for frac in [8.0, 16.0, 64.0, f64::INFINITY] {
        for &k in &order {
            if chosen.len() == 4 {
                break;
            }
            if !chosen.contains(&k) && chosen.iter().all(|&c| gap(c, k) >= total / frac) {
                chosen.push(k);
            }
        }
    }
    chosen.sort_unstable();
    [chosen[0], chosen[1], chosen[2], chosen[3]]
}

/// `layout.corners` (0-based vertex indices) as loop positions: each must be
/// on the boundary loop, and they must follow it counter-clockwise.
pub fn given_corners(lp: &[usize], corners: [usize; 4], file: &Path) -> Result<[usize; 4]> {
    let mut pos = [0usize; 4];
    for (k, &v) in corners.iter().enumerate() {
        pos[k] = lp.iter().position(|&x| x == v).ok_or_else(|| {
            Error::input(
                file,
                format!(
                    "layout.corners: vertex {} is not on the boundary of the surface; \
                     give four boundary vertices (1-based, as in the file)",
                    v + 1
                ),
            )
        })?;
    }
    let n = lp.len();
    let ahead = |k: usize| (pos[k] + n - pos[0]) % n;
    if !(ahead(1) < ahead(2) && ahead(2) < ahead(3)) {
        return Err(Error::input(
            file,
            format!(
                "layout.corners: vertices {}, {}, {}, {} do not follow the boundary counter-clockwise \
                 (seen from the side the normals point to); the boundary from vertex {} runs through them in the order {}; \
                 list them in that order",
                corners[0] + 1,
                corners[1] + 1,
                corners[2] + 1,
                corners[3] + 1,
                corners[0] + 1,
                {
                    let mut o: Vec<usize> = (0..4).collect();
                    o.sort_by_key(|&k| ahead(k));
                    o.iter()
                        .map(|&k| (corners[k] + 1).to_string())
                        .collect::<Vec<_>>()
                        .join(", ")
                }
            ),
        ));
    }
    Ok(pos)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A square of side 1 with 10 points per side, zig-zagging by a tenth of
    /// an edge in and out: the corners are still found.
    #[test]
    fn zig_zag_square_keeps_its_corners() {
        let mut pts = Vec::new();
        let corners = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        for side in 0..4 {
            let (a, b) = (corners[side], corners[(side + 1) % 4]);
            for k in 0..10 {
                let t = k as f64 / 10.0;
                let mut p = Vec3::new(a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t, 0.0);
                if k % 2 == 1 {
                    // inward normal of a ccw side
                    p += Vec3::new(-(b[1] - a[1]), b[0] - a[0], 0.0) * 0.03;
                }
                pts.push(p);
            }
        }
        let normals = vec![Vec3::z(); pts.len()];
        let lp: Vec<usize> = (0..pts.len()).collect();
        assert_eq!(sharpest_corners(&pts, &normals, &lp), [0, 10, 20, 30]);
        let file = Path::new("x.obj");
        assert_eq!(
            given_corners(&lp, [10, 20, 30, 0], file).unwrap(),
            [10, 20, 30, 0]
        );
        let e = given_corners(&lp, [10, 30, 20, 0], file)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("layout.corners") && e.contains("11, 21, 31, 1"),
            "{e}"
        );
        let e = given_corners(&lp, [10, 20, 30, 99], file)
            .unwrap_err()
            .to_string();
        assert!(e.contains("vertex 100 is not on the boundary"), "{e}");
    }
}
