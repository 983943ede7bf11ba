//! Point location in a parameter-domain triangulation of the unit square
//! (`docs/design.md`, "The pipeline").
//!
//! In: `(u, v)` per vertex and triangles covering (part of) `[0,1]²`. Out:
//! for a query `(u, v)`, the triangle containing it and its barycentric
//! coordinates. A uniform bucket grid of about one cell per triangle holds
//! every triangle in the cells its bounding box meets (compressed rows); a
//! query tests the triangles of its cell and keeps the one whose smallest
//! barycentric coordinate is largest, so points on shared edges land in one
//! of the two triangles deterministically and points a rounding error
//! outside the domain still find the triangle they belong to. Queries
//! farther out search the surrounding rings of cells.

/// Bucketed triangles of a parameter domain.
pub struct Locator {
    uv: Vec<[f64; 2]>,
    tris: Vec<[usize; 3]>,
    m: usize,
    start: Vec<u32>,
    items: Vec<u32>,
}

impl Locator {
    pub fn new(uv: Vec<[f64; 2]>, tris: Vec<[usize; 3]>) -> Locator {
        let m = ((tris.len() as f64).sqrt().ceil() as usize).clamp(1, 2048);
        let cell = |x: f64| ((x * m as f64).floor().max(0.0) as usize).min(m - 1);
        let ranges: Vec<[usize; 4]> = tris
            .iter()
            .map(|t| {
                let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
                for &v in t {
                    for d in 0..2 {
                        lo[d] = lo[d].min(uv[v][d]);
                        hi[d] = hi[d].max(uv[v][d]);
                    }
                }
                [cell(lo[0]), cell(hi[0]), cell(lo[1]), cell(hi[1])]
            })
            .collect();
        let mut count = vec![0u32; m * m + 1];
        for r in &ranges {
            for a in r[0]..=r[1] {
                for b in r[2]..=r[3] {
                    count[a * m + b + 1] += 1;
                }
            }
        }
        for k in 0..m * m {
            count[k + 1] += count[k];
        }
        let start = count.clone();
        let mut fill = count;
        let mut items = vec![0u32; start[m * m] as usize];
        for (t, r) in ranges.iter().enumerate() {
            for a in r[0]..=r[1] {
                for b in r[2]..=r[3] {
                    let c = a * m + b;
                    items[fill[c] as usize] = t as u32;
                    fill[c] += 1;
                }
            }
        }
        Locator {
            uv,
            tris,
            m,
            start,
            items,
        }
    }

    pub fn triangles(&self) -> &[[usize; 3]] {
        &self.tris
    }

    pub fn uv(&self) -> &[[f64; 2]] {
        &self.uv
    }

    fn barycentric(&self, t: usize, p: [f64; 2]) -> [f64; 3] {
        let [a, b, c] = self.tris[t].map(|v| self.uv[v]);
        let d = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
        if d == 0.0 {
            return [f64::NEG_INFINITY; 3];
        }
        let l1 = ((p[0] - a[0]) * (c[1] - a[1]) - (p[1] - a[1]) * (c[0] - a[0])) / d;
        let l2 = ((b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])) / d;
        [1.0 - l1 - l2, l1, l2]
    }

    /// The best triangle among cells with Chebyshev distance `ring` from `(ca, cb)`.
    fn best_in_ring(
        &self,
        ca: usize,
        cb: usize,
        ring: usize,
        p: [f64; 2],
    ) -> Option<(usize, [f64; 3])> {
        let m = self.m as i64;
        let r = ring as i64;
        let mut best: Option<(f64, usize, [f64; 3])> = None;
        for a in (ca as i64 - r)..=(ca as i64 + r) {
            for b in (cb as i64 - r)..=(cb as i64 + r) {
                if a < 0 || b < 0 || a >= m || b >= m {
                    continue;
                }
                if (a - ca as i64).abs().max((b - cb as i64).abs()) != r {
                    continue;
                }
                let c = (a * m + b) as usize;
                for &t in &self.items[self.start[c] as usize..self.start[c + 1] as usize] {
                    let t = t as usize;
                    let l = self.barycentric(t, p);
                    let score = l[0].min(l[1]).min(l[2]);
                    if best.is_none_or(|(s, bt, _)| score > s || (score == s && t < bt)) {
                        best = Some((score, t, l));
                    }
                }
            }
        }
        best.map(|(_, t, l)| (t, l))
    }

    /// The triangle holding `(u, v)` and its barycentric coordinates; for a
    /// point outside the domain, the nearest triangle (by its smallest
    /// barycentric coordinate) and the coordinates extending it (some
    /// negative). `None` if the domain has no triangles.
    pub fn locate(&self, u: f64, v: f64) -> Option<(usize, [f64; 3])> {
        let m = self.m;
        let cell = |x: f64| ((x * m as f64).floor().max(0.0) as usize).min(m - 1);
        let (ca, cb) = (cell(u), cell(v));
        let mut found: Option<(usize, [f64; 3])> = None;
        for ring in 0..m {
            if let Some((t, l)) = self.best_in_ring(ca, cb, ring, [u, v]) {
                let score = l[0].min(l[1]).min(l[2]);
                if found.is_none_or(|(_, fl)| score > fl[0].min(fl[1]).min(fl[2])) {
                    found = Some((t, l));
                }
                // inside (up to rounding): no other triangle can do better
                if score >= -1e-12 {
                    break;
                }
            }
            // a hit outside its triangle: one more ring may hold the right one
            if found.is_some() && ring >= 2 {
                break;
            }
        }
        found
    }
}
