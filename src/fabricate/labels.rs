//! Where a part's labels go, as Rhino's UnrollSrf puts them: a block of
//! lines (panel / mold, material and thickness, the side-up mark) inside the
//! part, and along each boundary run the id of the panel across that seam
//! (`docs/design.md`, "Fabrication outputs").
//!
//! In: the region the text must lie in (a closed loop in the part's frame,
//! mm: the trim line, so labels survive the trimming), the drill holes, the
//! block's lines, the edge runs (each a piece of the region's boundary and
//! the neighbour's id) and a text height. Out: [`Label`]s whose boxes
//! (width [`text_width`] × height, rotated) lie inside the region, at least
//! a quarter height from its boundary, clear of every hole by as much, and
//! clear of each other; and the side-up mark's centre and radius.
//!
//! Search, deterministic: the block, horizontal (the part's long side is
//! along X), at the region's centroid or else the nearest point of a 21 × 21
//! grid over its bounding box where it fits; each edge label parallel to its
//! run's chord, readable from the bottom or the right (−45° to 135°), its
//! box just inside the run's middle, else slid along the run or moved
//! inwards. Failing that, smaller (down to [`MIN_HEIGHT_MM`]); a label that
//! fits nowhere is left out.

use super::dxf::{centroid_and_size, text_width, DrillHole};
use super::part::{bbox, signed_area, Label};
use super::pins::{nearest_on_segment, point_in_polygon};

/// Smallest text height written (mm): engraved smaller it cannot be read.
pub const MIN_HEIGHT_MM: f64 = 3.0;
/// Baseline-to-baseline distance of the block's lines, in heights.
const LINE_PITCH: f64 = 1.5;
/// Width taken before the side-up line's text by its mark, in heights.
const MARK_ROOM: f64 = 1.2;

/// One boundary run and the id of the panel across it.
#[derive(Clone, Debug, PartialEq)]
pub struct EdgeRun {
    /// Points of the run, in the region loop's order.
    pub path: Vec<[f64; 2]>,
    pub value: String,
}

/// What [`place`] found.
#[derive(Clone, Debug, PartialEq)]
pub struct Placed {
    pub labels: Vec<Label>,
    /// The side-up mark (a scribed circle with a dot, beside the block's
    /// last line): centre and radius, if the block was placed.
    pub side_mark: Option<([f64; 2], f64)>,
    /// Edge runs whose label fitted nowhere.
    pub dropped: usize,
}

/// A rotated box: centre, unit direction of its width, half width and half
/// height.
#[derive(Clone, Copy, Debug)]
struct TextBox {
    c: [f64; 2],
    u: [f64; 2],
    a: f64,
    b: f64,
}

impl TextBox {
    fn v(&self) -> [f64; 2] {
        [-self.u[1], self.u[0]]
    }
    /// Point in the box's frame.
    fn local(&self, p: [f64; 2]) -> [f64; 2] {
        let d = [p[0] - self.c[0], p[1] - self.c[1]];
        let v = self.v();
        [
            d[0] * self.u[0] + d[1] * self.u[1],
            d[0] * v[0] + d[1] * v[1],
        ]
    }
    fn corners(&self) -> [[f64; 2]; 4] {
        let v = self.v();
        let at = |s: f64, t: f64| {
            [
                self.c[0] + s * self.a * self.u[0] + t * self.b * v[0],
                self.c[1] + s * self.a * self.u[1] + t * self.b * v[1],
            ]
        };
        [at(-1.0, -1.0), at(1.0, -1.0), at(1.0, 1.0), at(-1.0, 1.0)]
    }
    /// Distance from a point to the box (0 inside).
    fn distance(&self, p: [f64; 2]) -> f64 {
        let q = self.local(p);
        let dx = (q[0].abs() - self.a).max(0.0);
        let dy = (q[1].abs() - self.b).max(0.0);
        dx.hypot(dy)
    }
    /// Distance from a segment to the box (0 if they meet).
    fn segment_distance(&self, p: [f64; 2], q: [f64; 2]) -> f64 {
        let (lp, lq) = (self.local(p), self.local(q));
        if clips(lp, lq, self.a, self.b) {
            return 0.0;
        }
        let mut d = self.distance(p).min(self.distance(q));
        for c in self.corners() {
            d = d.min(nearest_on_segment(c, p, q).0);
        }
        d
    }
    /// Whether two boxes come closer than `gap`.
    fn near(&self, o: &TextBox, gap: f64) -> bool {
        // Separating axes of two rectangles: their four side directions.
        let grown = TextBox {
            a: self.a + gap,
            b: self.b + gap,
            ..*self
        };
        for axis in [grown.u, grown.v(), o.u, o.v()] {
            let proj = |b: &TextBox| {
                let cs: Vec<f64> = b
                    .corners()
                    .iter()
                    .map(|p| p[0] * axis[0] + p[1] * axis[1])
                    .collect();
                (
                    cs.iter().cloned().fold(f64::INFINITY, f64::min),
                    cs.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
                )
            };
            let (a0, a1) = proj(&grown);
            let (b0, b1) = proj(o);
            if a1 < b0 || b1 < a0 {
                return false;
            }
        }
        true
    }
}

/// Whether segment p–q (box frame) meets the box |x| ≤ a, |y| ≤ b
/// (Liang–Barsky clipping).
fn clips(p: [f64; 2], q: [f64; 2], a: f64, b: f64) -> bool {
    let d = [q[0] - p[0], q[1] - p[1]];
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (den, num) in [
        (-d[0], p[0] + a),
        (d[0], a - p[0]),
        (-d[1], p[1] + b),
        (d[1], b - p[1]),
    ] {
        if den == 0.0 {
            if num < 0.0 {
                return false;
            }
        } else {
            let t = num / den;
            if den < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
            if t0 > t1 {
                return false;
            }
        }
    }
    true
}

/// The labelling problem of one part.
struct Fit<'a> {
    region: &'a [[f64; 2]],
    holes: &'a [DrillHole],
    taken: Vec<TextBox>,
}

impl Fit<'_> {
    /// Whether the box lies inside the region `gap` from its boundary, the
    /// holes and the boxes already placed.
    fn fits(&self, b: &TextBox, gap: f64) -> bool {
        if !b.corners().iter().all(|c| point_in_polygon(c, self.region)) {
            return false;
        }
        if self
            .holes
            .iter()
            .any(|h| b.distance(h.at) < 0.5 * h.diameter + gap)
        {
            return false;
        }
        if self.taken.iter().any(|t| b.near(t, gap)) {
            return false;
        }
        let n = self.region.len();
        (0..n).all(|k| b.segment_distance(self.region[k], self.region[(k + 1) % n]) >= gap)
    }
}

/// Heights tried, largest first.
fn heights(h: f64) -> Vec<f64> {
    let mut out = vec![h];
    let mut x = h;
    while x * 0.8 >= MIN_HEIGHT_MM {
        x *= 0.8;
        out.push(x);
    }
    out
}

/// Place the block `lines` (the last one is the side-up line) and the edge
/// labels, text height `height` (edge labels `edge_height`).
pub fn place(
    region: &[[f64; 2]],
    holes: &[DrillHole],
    lines: &[String],
    edges: &[EdgeRun],
    height: f64,
    edge_height: f64,
) -> Placed {
    let mut fit = Fit {
        region,
        holes,
        taken: Vec::new(),
    };
    let mut labels = Vec::new();
    let mut side_mark = None;
    if !lines.is_empty() {
        if let Some((b, h)) = place_block(&fit, lines, height) {
            fit.taken.push(b);
            let left = b.c[0] - b.a;
            let top = b.c[1] + b.b;
            let last = lines.len() - 1;
            for (k, line) in lines.iter().enumerate() {
                let y = top - h - k as f64 * LINE_PITCH * h;
                let x = if k == last {
                    left + MARK_ROOM * h
                } else {
                    left
                };
                labels.push(Label {
                    at: [x, y],
                    height: h,
                    rotation_deg: 0.0,
                    value: line.clone(),
                });
                if k == last {
                    side_mark = Some(([left + 0.5 * h, y + 0.5 * h], 0.4 * h));
                }
            }
        }
    }
    let mut dropped = 0;
    for e in edges {
        match place_edge(&fit, e, edge_height) {
            Some((b, h, deg)) => {
                fit.taken.push(b);
                let (s, c) = deg.to_radians().sin_cos();
                let (u, v) = ([c, s], [-s, c]);
                labels.push(Label {
                    at: [
                        b.c[0] - b.a * u[0] - b.b * v[0],
                        b.c[1] - b.a * u[1] - b.b * v[1],
                    ],
                    height: h,
                    rotation_deg: deg,
                    value: e.value.clone(),
                });
            }
            None => dropped += 1,
        }
    }
    Placed {
        labels,
        side_mark,
        dropped,
    }
}

fn block_box(lines: &[String], h: f64, c: [f64; 2]) -> TextBox {
    let last = lines.len() - 1;
    let w = lines
        .iter()
        .enumerate()
        .map(|(k, l)| text_width(l, h) + if k == last { MARK_ROOM * h } else { 0.0 })
        .fold(0.0, f64::max);
    let tall = h * (LINE_PITCH * lines.len() as f64 - (LINE_PITCH - 1.0));
    TextBox {
        c,
        u: [1.0, 0.0],
        a: 0.5 * w,
        b: 0.5 * tall,
    }
}

fn place_block(fit: &Fit, lines: &[String], height: f64) -> Option<(TextBox, f64)> {
    let (centroid, _, _) = centroid_and_size(fit.region);
    let [x0, y0, x1, y1] = bbox(fit.region);
    let (lo, hi) = ([x0, y0], [x1, y1]);
    let mut grid: Vec<[f64; 2]> = Vec::with_capacity(442);
    grid.push(centroid);
    const N: usize = 21;
    for i in 0..N {
        for j in 0..N {
            let s = (i as f64 + 0.5) / N as f64;
            let t = (j as f64 + 0.5) / N as f64;
            grid.push([lo[0] + s * (hi[0] - lo[0]), lo[1] + t * (hi[1] - lo[1])]);
        }
    }
    let dist = |p: &[f64; 2]| (p[0] - centroid[0]).hypot(p[1] - centroid[1]);
    // Stable sort: equal distances keep the grid's order.
    grid[1..].sort_by(|a, b| dist(a).total_cmp(&dist(b)));
    for h in heights(height) {
        for &c in &grid {
            let b = block_box(lines, h, c);
            if fit.fits(&b, 0.25 * h) {
                return Some((b, h));
            }
        }
    }
    None
}

/// Point at arc length fraction `f` of a path, and the path's length.
fn along(path: &[[f64; 2]], f: f64) -> [f64; 2] {
    let seg = |k: usize| (path[k + 1][0] - path[k][0]).hypot(path[k + 1][1] - path[k][1]);
    let total: f64 = (0..path.len() - 1).map(seg).sum();
    let mut left = f * total;
    for k in 0..path.len() - 1 {
        let l = seg(k);
        if left <= l && l > 0.0 {
            let t = left / l;
            return [
                path[k][0] + t * (path[k + 1][0] - path[k][0]),
                path[k][1] + t * (path[k + 1][1] - path[k][1]),
            ];
        }
        left -= l;
    }
    path[path.len() - 1]
}

fn place_edge(fit: &Fit, e: &EdgeRun, height: f64) -> Option<(TextBox, f64, f64)> {
    if e.path.len() < 2 {
        return None;
    }
    let (p, q) = (e.path[0], e.path[e.path.len() - 1]);
    let len = (q[0] - p[0]).hypot(q[1] - p[1]);
    if len <= 0.0 {
        return None;
    }
    let d = [(q[0] - p[0]) / len, (q[1] - p[1]) / len];
    // Inwards: left of the run for a counter-clockwise region.
    let s = if signed_area(fit.region) >= 0.0 {
        1.0
    } else {
        -1.0
    };
    let n = [-s * d[1], s * d[0]];
    // Readable from the bottom or the right (the drafting rule): the
    // direction turned into (−45°, 135°], so a near-vertical run reads
    // upwards whichever way it leans.
    let mut deg = d[1].atan2(d[0]).to_degrees();
    if deg <= -45.0 + 1e-9 || deg > 135.0 + 1e-9 {
        deg = (deg + 180.0).rem_euclid(360.0);
        if deg > 180.0 {
            deg -= 360.0;
        }
    }
    let (sn, cs) = deg.to_radians().sin_cos();
    for h in heights(height) {
        let gap = 0.25 * h;
        let w = text_width(&e.value, h);
        for slide in [0.0, 0.1, -0.1, 0.2, -0.2, 0.3, -0.3] {
            let base = along(&e.path, 0.5 + slide);
            for depth in 0..4 {
                let off = 2.0 * gap + 0.5 * h + depth as f64 * 0.5 * h;
                let b = TextBox {
                    c: [base[0] + off * n[0], base[1] + off * n[1]],
                    u: [cs, sn],
                    a: 0.5 * w,
                    b: 0.5 * h,
                };
                if fit.fits(&b, gap) {
                    return Some((b, h, deg));
                }
            }
        }
    }
    None
}

/// The four corners of a label's estimated box (width [`text_width`]).
pub fn label_corners(l: &Label) -> [[f64; 2]; 4] {
    let (s, c) = l.rotation_deg.to_radians().sin_cos();
    let w = text_width(&l.value, l.height);
    [(0.0, 0.0), (w, 0.0), (w, l.height), (0.0, l.height)]
        .map(|(u, v)| [l.at[0] + c * u - s * v, l.at[1] + s * u + c * v])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fabricate::pins::distance_to_polygon;

    fn rect(w: f64, h: f64) -> Vec<[f64; 2]> {
        vec![[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]]
    }

    fn corners_inside(l: &Label, region: &[[f64; 2]], holes: &[DrillHole]) {
        for c in label_corners(l) {
            assert!(point_in_polygon(&c, region), "{l:?}: corner {c:?} outside");
            assert!(distance_to_polygon(&c, region) >= 0.25 * l.height - 1e-9);
        }
        // The hole's centre is farther from the box than its radius.
        let (s, c) = l.rotation_deg.to_radians().sin_cos();
        let b = TextBox {
            c: [
                l.at[0] + c * 0.5 * text_width(&l.value, l.height) - s * 0.5 * l.height,
                l.at[1] + s * 0.5 * text_width(&l.value, l.height) + c * 0.5 * l.height,
            ],
            u: [c, s],
            a: 0.5 * text_width(&l.value, l.height),
            b: 0.5 * l.height,
        };
        for h in holes {
            assert!(
                b.distance(h.at) >= 0.5 * h.diameter,
                "{l:?} over hole {h:?}"
            );
        }
    }

    #[test]
    fn labels_lie_inside_and_clear_of_holes() {
        let region = rect(2000.0, 1000.0);
        // A hole right at the centroid pushes the block off the middle.
        let holes = [DrillHole {
            at: [1000.0, 500.0],
            diameter: 40.0,
        }];
        let lines = ["R07C01 / S1".to_string(), "MOLD SIDE DOWN".to_string()];
        let edges: Vec<EdgeRun> = [
            (vec![[0.0, 0.0], [2000.0, 0.0]], "R06C01"),
            (vec![[2000.0, 0.0], [2000.0, 1000.0]], "R07C02"),
            (vec![[2000.0, 1000.0], [0.0, 1000.0]], "R08C01"),
            (vec![[0.0, 1000.0], [0.0, 0.0]], "R07C00"),
        ]
        .into_iter()
        .map(|(path, v)| EdgeRun {
            path,
            value: v.into(),
        })
        .collect();
        let p = place(&region, &holes, &lines, &edges, 40.0, 30.0);
        assert_eq!((p.labels.len(), p.dropped), (6, 0), "{p:?}");
        for l in &p.labels {
            corners_inside(l, &region, &holes);
        }
        // Edge labels read from the bottom or the right, next to their edge.
        let r = &p.labels[2..];
        assert_eq!(
            r.iter().map(|l| l.rotation_deg).collect::<Vec<_>>(),
            [0.0, 90.0, 0.0, 90.0]
        );
        assert!(r[0].at[1] < 60.0 && r[2].at[1] > 900.0, "{r:?}");
        assert!(r[1].at[0] > 1900.0 && r[3].at[0] < 100.0, "{r:?}");
        // A run leaning 2° past the vertical still reads upwards.
        let lean = EdgeRun {
            path: vec![[30.0, 900.0], [30.0 + 800.0 * 0.035, 100.0]],
            value: "R07C00".into(),
        };
        let q = place(&region, &[], &[], &[lean], 40.0, 30.0);
        let deg = q.labels[0].rotation_deg;
        assert!(deg > 90.0 && deg < 95.0, "{deg}");
        let m = p.side_mark.unwrap();
        assert!((m.0[0] - 1000.0).hypot(m.0[1] - 500.0) > 20.0 + m.1);
    }

    #[test]
    fn a_narrow_part_gets_smaller_text_or_none() {
        // 40 mm wide: the block shrinks to fit.
        let region = rect(600.0, 40.0);
        let lines = ["R01C01 / S1".to_string()];
        let p = place(&region, &[], &lines, &[], 40.0, 30.0);
        assert_eq!(p.labels.len(), 1);
        assert!(p.labels[0].height < 40.0 && p.labels[0].height >= MIN_HEIGHT_MM);
        corners_inside(&p.labels[0], &region, &[]);
        // 3 mm wide: nothing fits, nothing is written.
        let p = place(&rect(600.0, 3.0), &[], &lines, &[], 40.0, 30.0);
        assert!(p.labels.is_empty() && p.side_mark.is_none());
    }

    #[test]
    fn box_distances() {
        let b = TextBox {
            c: [0.0, 0.0],
            u: [1.0, 0.0],
            a: 2.0,
            b: 1.0,
        };
        assert_eq!(b.distance([5.0, 0.0]), 3.0);
        assert_eq!(b.segment_distance([-5.0, 0.0], [5.0, 0.0]), 0.0);
        assert!((b.segment_distance([-5.0, 3.0], [5.0, 3.0]) - 2.0).abs() < 1e-12);
        let o = TextBox { c: [4.5, 0.0], ..b };
        assert!(!o.near(&b, 0.4) && o.near(&b, 0.6));
    }
}
