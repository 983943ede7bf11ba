//! An independent check of a nesting in f64, without jagua-rs.
//!
//! In: the outlines, a [`Nesting`] and the [`Rules`], a tolerance (mm).
//! Out: the violations, each a sentence: a part outside the sheet minus its
//! edge margin, two parts on one sheet closer than the gap (or
//! overlapping), a placement on a sheet that does not exist, or a mirrored
//! part where mirroring is not allowed. Distances are exact polygon
//! distances (segment to segment), not boxes.

use super::{bbox, Nesting, Rules};
use crate::fabricate::pins::{nearest_on_segment, point_in_polygon};

fn orient(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

fn segments_cross(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> bool {
    let (o1, o2) = (orient(a, b, c), orient(a, b, d));
    let (o3, o4) = (orient(c, d, a), orient(c, d, b));
    // Proper crossings only; touching and collinear cases have a zero
    // point-segment distance, which segment_segment finds anyway.
    ((o1 > 0.0 && o2 < 0.0) || (o1 < 0.0 && o2 > 0.0))
        && ((o3 > 0.0 && o4 < 0.0) || (o3 < 0.0 && o4 > 0.0))
}

fn segment_segment(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> f64 {
    if segments_cross(a, b, c, d) {
        return 0.0;
    }
    nearest_on_segment(a, c, d)
        .0
        .min(nearest_on_segment(b, c, d).0)
        .min(nearest_on_segment(c, a, b).0)
        .min(nearest_on_segment(d, a, b).0)
}

/// Distance between two closed polygons; 0 when they overlap.
pub fn polygon_distance(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    if point_in_polygon(&a[0], b) || point_in_polygon(&b[0], a) {
        return 0.0;
    }
    let mut d = f64::INFINITY;
    for i in 0..a.len() {
        let (p, q) = (a[i], a[(i + 1) % a.len()]);
        for j in 0..b.len() {
            d = d.min(segment_segment(p, q, b[j], b[(j + 1) % b.len()]));
        }
    }
    d
}

/// The violations of `nesting` under `rules`, allowing `tol` mm.
pub fn violations(
    outlines: &[Vec<[f64; 2]>],
    nesting: &Nesting,
    rules: &Rules,
    tol: f64,
) -> Vec<String> {
    let mut out = Vec::new();
    let u = rules.usable();
    let moved: Vec<Option<(usize, Vec<[f64; 2]>, [f64; 4])>> = outlines
        .iter()
        .zip(&nesting.placements)
        .map(|(o, p)| {
            p.map(|p| {
                let m: Vec<[f64; 2]> = o.iter().map(|&q| p.at.apply(q)).collect();
                let b = bbox(&m);
                (p.sheet, m, b)
            })
        })
        .collect();
    for (i, m) in moved.iter().enumerate() {
        let Some((sheet, _, b)) = m else { continue };
        let at = nesting.placements[i].unwrap().at;
        if *sheet >= nesting.sheets {
            out.push(format!(
                "part {i} is on sheet {sheet} of {}",
                nesting.sheets
            ));
        }
        if at.mirrored && !rules.allow_mirror {
            out.push(format!("part {i} is mirrored"));
        }
        if b[0] < u[0] - tol || b[1] < u[1] - tol || b[2] > u[2] + tol || b[3] > u[3] + tol {
            out.push(format!("part {i} (box {b:?}) leaves the usable area {u:?}"));
        }
    }
    for i in 0..moved.len() {
        let Some((si, pi, bi)) = &moved[i] else {
            continue;
        };
        for (j, m) in moved.iter().enumerate().skip(i + 1) {
            let Some((sj, pj, bj)) = m else { continue };
            if si != sj {
                continue;
            }
            // Boxes farther apart than the gap cannot violate it.
            let apart = (bj[0] - bi[2])
                .max(bi[0] - bj[2])
                .max(bj[1] - bi[3])
                .max(bi[1] - bj[3]);
            if apart >= rules.gap {
                continue;
            }
            let d = polygon_distance(pi, pj);
            if d < rules.gap - tol {
                out.push(format!(
                    "parts {i} and {j} on sheet {si} are {d:.4} mm apart"
                ));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distances_of_squares() {
        let sq = |x: f64, y: f64| vec![[x, y], [x + 1.0, y], [x + 1.0, y + 1.0], [x, y + 1.0]];
        assert!((polygon_distance(&sq(0.0, 0.0), &sq(3.0, 0.0)) - 2.0).abs() < 1e-12);
        assert!((polygon_distance(&sq(0.0, 0.0), &sq(4.0, 5.0)) - 5.0).abs() < 1e-12);
        assert_eq!(polygon_distance(&sq(0.0, 0.0), &sq(0.5, 0.5)), 0.0);
        // One inside the other: overlap without crossing edges.
        let big = vec![[-5.0, -5.0], [5.0, -5.0], [5.0, 5.0], [-5.0, 5.0]];
        assert_eq!(polygon_distance(&big, &sq(0.0, 0.0)), 0.0);
    }
}
