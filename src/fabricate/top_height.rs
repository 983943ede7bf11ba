//! Height of a mold's milled surface above a point of its base
//! (`docs/design.md`, "Molds").
//!
//! In: a [`MoldSolid`] (mm), whose first `top_vertices` vertices and the
//! triangles among them are the milled surface, a height field over the base.
//! Out: `z = h(x, y)` on that faceted surface, or `None` outside the
//! footprint. A uniform grid of buckets over the footprint holds each top
//! triangle's bounding box, so a query tests a handful of triangles.

use crate::fabricate::mold_stl::MoldSolid;
use crate::Vec3;

/// The milled surface of a mold as a queryable height field.
pub struct TopHeight {
    tris: Vec<[Vec3; 3]>,
    lo: [f64; 2],
    cell: f64,
    n: [usize; 2],
    /// Bucket `b` holds `items[start[b]..start[b + 1]]` (triangle indices).
    start: Vec<usize>,
    items: Vec<u32>,
}

impl TopHeight {
    pub fn new(mold: &MoldSolid) -> TopHeight {
        let v = &mold.solid.vertices;
        let tris: Vec<[Vec3; 3]> = mold
            .solid
            .triangles
            .iter()
            .filter(|t| t.iter().all(|&k| k < mold.top_vertices))
            .map(|t| t.map(|k| v[k]))
            .collect();
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in tris.iter().flatten() {
            for d in 0..2 {
                lo[d] = lo[d].min(p[d]);
                hi[d] = hi[d].max(p[d]);
            }
        }
        let area = ((hi[0] - lo[0]) * (hi[1] - lo[1])).max(1e-12);
        // About two triangles per bucket.
        let cell = (2.0 * area / tris.len().max(1) as f64).sqrt().max(1e-6);
        let n = [0, 1].map(|d| (((hi[d] - lo[d]) / cell).ceil() as usize).clamp(1, 4096));
        let bucket =
            |p: f64, d: usize| (((p - lo[d]) / cell).floor().max(0.0) as usize).min(n[d] - 1);
        let range = |t: &[Vec3; 3], d: usize| {
            let (a, b) = t
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                    (a.min(p[d]), b.max(p[d]))
                });
            (bucket(a, d), bucket(b, d))
        };
        let mut count = vec![0usize; n[0] * n[1] + 1];
        for t in &tris {
            let ((x0, x1), (y0, y1)) = (range(t, 0), range(t, 1));
            for y in y0..=y1 {
                for x in x0..=x1 {
                    count[y * n[0] + x + 1] += 1;
                }
            }
        }
        for b in 1..count.len() {
            count[b] += count[b - 1];
        }
        let mut fill = count.clone();
        let mut items = vec![0u32; *count.last().unwrap_or(&0)];
        for (k, t) in tris.iter().enumerate() {
            let ((x0, x1), (y0, y1)) = (range(t, 0), range(t, 1));
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let b = y * n[0] + x;
                    items[fill[b]] = k as u32;
                    fill[b] += 1;
                }
            }
        }
        TopHeight {
            tris,
            lo,
            cell,
            n,
            start: count,
            items,
        }
    }

    /// `h(x, y)` on the faceted milled surface; `None` outside the footprint.
    pub fn at(&self, x: f64, y: f64) -> Option<f64> {
        let b = [(x, 0), (y, 1)].map(|(p, d)| ((p - self.lo[d]) / self.cell).floor());
        if b.iter().zip(self.n).any(|(&b, n)| b < 0.0 || b >= n as f64) {
            return None;
        }
        let b = b[1] as usize * self.n[0] + b[0] as usize;
        for &k in &self.items[self.start[b]..self.start[b + 1]] {
            let [p, q, r] = &self.tris[k as usize];
            let det = (q.x - p.x) * (r.y - p.y) - (r.x - p.x) * (q.y - p.y);
            if det == 0.0 {
                continue;
            }
            let l1 = ((x - p.x) * (r.y - p.y) - (r.x - p.x) * (y - p.y)) / det;
            let l2 = ((q.x - p.x) * (y - p.y) - (x - p.x) * (q.y - p.y)) / det;
            let l0 = 1.0 - l1 - l2;
            // A point on a shared edge belongs to either neighbour.
            const TOL: f64 = -1e-12;
            if l0 >= TOL && l1 >= TOL && l2 >= TOL {
                return Some(l0 * p.z + l1 * q.z + l2 * r.z);
            }
        }
        None
    }
}
