//! A generated facade: the blank set the nesting benchmark and tests use.
//!
//! In: a number of storeys and of bays, a seed. Out: one outline per
//! panel, oriented as a cut part is (minimum-area rectangle along X, long
//! side along X, box at the origin, counter-clockwise). Bays are 600–2200
//! mm wide and storeys 800–1400 mm tall, irregular as facades are; each
//! panel's corners move by up to ±60 mm (trapezoids) and its edges bow by up
//! to ±20 mm (slightly curved), 12 segments per edge.

use super::search::Rng;
use crate::fabricate::part::{signed_area, Placement};

/// The panels of a `storeys` × `bays` facade.
pub fn facade_blanks(storeys: usize, bays: usize, seed: u64) -> Vec<Vec<[f64; 2]>> {
    let mut rng = Rng::new(seed);
    let mut r = |lo: f64, hi: f64| lo + (hi - lo) * rng.unit();
    let widths: Vec<f64> = (0..bays).map(|_| r(600.0, 2200.0)).collect();
    let heights: Vec<f64> = (0..storeys).map(|_| r(800.0, 1400.0)).collect();
    let mut out = Vec::new();
    for &h in &heights {
        for &w in &widths {
            let mut c = [[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]];
            for p in c.iter_mut() {
                p[0] += r(-60.0, 60.0);
                p[1] += r(-60.0, 60.0);
            }
            let mut pts = Vec::new();
            for k in 0..4 {
                let (a, b) = (c[k], c[(k + 1) % 4]);
                let bow = r(-20.0, 20.0);
                let d = [b[0] - a[0], b[1] - a[1]];
                let l = d[0].hypot(d[1]);
                let n = [-d[1] / l, d[0] / l];
                for s in 0..12 {
                    let t = s as f64 / 12.0;
                    let off = bow * 4.0 * t * (1.0 - t);
                    pts.push([a[0] + t * d[0] + off * n[0], a[1] + t * d[1] + off * n[1]]);
                }
            }
            out.push(as_cut_part(&pts));
        }
    }
    out
}

/// Turn an outline as the cut files are: minimum-area rectangle along X,
/// long side along X, box at the origin, counter-clockwise.
pub fn as_cut_part(pts: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let n = pts.len();
    let turned = |deg: f64| -> Vec<[f64; 2]> {
        let at = Placement {
            rotation_deg: deg,
            ..Placement::IDENTITY
        };
        pts.iter().map(|&p| at.apply(p)).collect()
    };
    let size = |v: &[[f64; 2]]| {
        let b = super::bbox(v);
        (b[2] - b[0], b[3] - b[1])
    };
    // The minimum-area rectangle has a side along some edge of the hull; every
    // edge of the outline includes the hull's.
    let mut best = (f64::INFINITY, 0.0);
    for k in 0..n {
        let (a, b) = (pts[k], pts[(k + 1) % n]);
        let deg = -(b[1] - a[1]).atan2(b[0] - a[0]).to_degrees();
        let (w, h) = size(&turned(deg));
        if w * h < best.0 {
            best = (w * h, deg);
        }
    }
    let mut v = turned(best.1);
    let (w, h) = size(&v);
    if h > w {
        v = turned(best.1 + 90.0);
    }
    let b = super::bbox(&v);
    let mut v: Vec<[f64; 2]> = v.iter().map(|p| [p[0] - b[0], p[1] - b[1]]).collect();
    if signed_area(&v) < 0.0 {
        v.reverse();
    }
    v
}
