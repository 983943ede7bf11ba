//! The structured quad grid every isometry computation works on
//! (`docs/design.md`, "Data model").
//!
//! A grid has `rows × cols` vertices stored row-major, `v[i][j] = pts[i*cols + j]`,
//! and `(rows-1) × (cols-1)` quad faces `f(i,j) = (v[i][j], v[i+1][j], v[i+1][j+1], v[i][j+1])`.
//! In that order the face diagonals of the paper's (1) are `v0−v2` and `v1−v3`.
//! Regular combinatorics make every term's sparsity pattern known in advance.

use crate::Vec3;

#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    pub rows: usize,
    pub cols: usize,
    pub pts: Vec<Vec3>,
}

/// The similarity that maps a grid to unit size (centre at the origin,
/// bounding-box diagonal 1) — the paper's weights assume unit-sized panels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Normalization {
    pub center: Vec3,
    /// Model length of one normalized unit (the original bounding-box diagonal).
    pub scale: f64,
}

impl Normalization {
    pub fn forward(&self, p: &Vec3) -> Vec3 {
        (p - self.center) / self.scale
    }
    pub fn inverse(&self, p: &Vec3) -> Vec3 {
        p * self.scale + self.center
    }
}

impl Grid {
    /// A grid from row-major points; panics if the count does not match.
    pub fn new(rows: usize, cols: usize, pts: Vec<Vec3>) -> Self {
        assert_eq!(rows * cols, pts.len(), "grid size mismatch");
        assert!(rows >= 2 && cols >= 2, "a grid needs at least 2×2 vertices");
        Grid { rows, cols, pts }
    }

    /// A grid sampled from a parametrization `f(u, v)` on `[u0,u1]×[v0,v1]`,
    /// `u` along rows (index i), `v` along columns (index j).
    pub fn from_fn(
        rows: usize,
        cols: usize,
        (u0, u1): (f64, f64),
        (v0, v1): (f64, f64),
        f: impl Fn(f64, f64) -> Vec3,
    ) -> Self {
        let mut pts = Vec::with_capacity(rows * cols);
        for i in 0..rows {
            let u = u0 + (u1 - u0) * i as f64 / (rows - 1) as f64;
            for j in 0..cols {
                let v = v0 + (v1 - v0) * j as f64 / (cols - 1) as f64;
                pts.push(f(u, v));
            }
        }
        Grid::new(rows, cols, pts)
    }

    /// Every few rows and columns, about evenly spaced, both ends kept:
    /// a grid of at most `rows × cols` vertices (the grid itself if smaller).
    pub fn subsampled(&self, rows: usize, cols: usize) -> Grid {
        let pick = |n: usize, m: usize| -> Vec<usize> {
            let m = m.clamp(2, n.max(2)).min(n);
            if m >= n {
                return (0..n).collect();
            }
            (0..m)
                .map(|t| ((t * (n - 1)) as f64 / (m - 1) as f64).round() as usize)
                .collect()
        };
        let (ri, ci) = (pick(self.rows, rows), pick(self.cols, cols));
        let pts = ri
            .iter()
            .flat_map(|&i| ci.iter().map(move |&j| (i, j)))
            .map(|(i, j)| self.at(i, j))
            .collect();
        Grid::new(ri.len(), ci.len(), pts)
    }

    #[inline]
    pub fn idx(&self, i: usize, j: usize) -> usize {
        i * self.cols + j
    }

    #[inline]
    pub fn at(&self, i: usize, j: usize) -> Vec3 {
        self.pts[i * self.cols + j]
    }

    pub fn vertex_count(&self) -> usize {
        self.pts.len()
    }

    pub fn face_count(&self) -> usize {
        (self.rows - 1) * (self.cols - 1)
    }

    /// Vertex indices of face `(i, j)` in the order `v0..v3` of the paper's (1).
    #[inline]
    pub fn face(&self, i: usize, j: usize) -> [usize; 4] {
        [
            self.idx(i, j),
            self.idx(i + 1, j),
            self.idx(i + 1, j + 1),
            self.idx(i, j + 1),
        ]
    }

    /// All faces, row-major over `(i, j)`.
    pub fn faces(&self) -> Vec<[usize; 4]> {
        let mut f = Vec::with_capacity(self.face_count());
        for i in 0..self.rows - 1 {
            for j in 0..self.cols - 1 {
                f.push(self.face(i, j));
            }
        }
        f
    }

    /// All edges `(a, b)`: first the edges along rows (j → j+1), then along
    /// columns (i → i+1). The order is fixed so edge-length vectors of two
    /// grids of the same size correspond (L-err).
    pub fn edges(&self) -> Vec<(usize, usize)> {
        let mut e = Vec::with_capacity(2 * self.pts.len());
        for i in 0..self.rows {
            for j in 0..self.cols - 1 {
                e.push((self.idx(i, j), self.idx(i, j + 1)));
            }
        }
        for i in 0..self.rows - 1 {
            for j in 0..self.cols {
                e.push((self.idx(i, j), self.idx(i + 1, j)));
            }
        }
        e
    }

    /// Consecutive vertex triples `(i, j, k)` along both grid directions —
    /// the second differences of fairness (3).
    pub fn triples(&self) -> Vec<[usize; 3]> {
        let mut t = Vec::new();
        for i in 0..self.rows {
            for j in 1..self.cols - 1 {
                t.push([self.idx(i, j - 1), self.idx(i, j), self.idx(i, j + 1)]);
            }
        }
        for i in 1..self.rows - 1 {
            for j in 0..self.cols {
                t.push([self.idx(i - 1, j), self.idx(i, j), self.idx(i + 1, j)]);
            }
        }
        t
    }

    /// Whether vertex `k` lies on the grid boundary.
    pub fn is_boundary(&self, k: usize) -> bool {
        let (i, j) = (k / self.cols, k % self.cols);
        i == 0 || j == 0 || i == self.rows - 1 || j == self.cols - 1
    }

    /// Boundary vertex indices as one closed loop (no repeat of the first),
    /// counter-clockwise in parameter space: along i=0, then j=cols-1, ...
    pub fn boundary_loop(&self) -> Vec<usize> {
        let (r, c) = (self.rows, self.cols);
        let mut l = Vec::with_capacity(2 * (r + c));
        for j in 0..c {
            l.push(self.idx(0, j));
        }
        for i in 1..r {
            l.push(self.idx(i, c - 1));
        }
        for j in (0..c - 1).rev() {
            l.push(self.idx(r - 1, j));
        }
        for i in (1..r - 1).rev() {
            l.push(self.idx(i, 0));
        }
        l
    }

    /// Indices of the central vertex, or of the central 2 or 4 vertices
    /// when a side has an even count.
    pub fn central_vertices(&self) -> Vec<usize> {
        let mid = |n: usize| {
            if n % 2 == 1 {
                n / 2..n / 2 + 1
            } else {
                n / 2 - 1..n / 2 + 1
            }
        };
        mid(self.rows)
            .flat_map(|i| mid(self.cols).map(move |j| self.idx(i, j)))
            .collect()
    }

    /// The mean of [`Grid::central_vertices`].
    pub fn centre(&self) -> Vec3 {
        let c = self.central_vertices();
        c.iter().map(|&k| self.pts[k]).sum::<Vec3>() / c.len() as f64
    }

    /// Axis-aligned bounding box `(min, max)`.
    pub fn bbox(&self) -> (Vec3, Vec3) {
        points_bbox(&self.pts)
    }

    pub fn bbox_diagonal(&self) -> f64 {
        let (lo, hi) = self.bbox();
        (hi - lo).norm()
    }

    /// The normalization to unit bounding-box diagonal, centred at the centroid.
    pub fn normalization(&self) -> Normalization {
        let c = self.pts.iter().sum::<Vec3>() / self.pts.len() as f64;
        let d = self.bbox_diagonal();
        Normalization {
            center: c,
            scale: if d > 0.0 { d } else { 1.0 },
        }
    }

    /// This grid mapped by `n.forward`.
    pub fn normalized(&self, n: &Normalization) -> Grid {
        self.map(|p| n.forward(p))
    }

    /// This grid mapped point-wise.
    pub fn map(&self, f: impl Fn(&Vec3) -> Vec3) -> Grid {
        Grid {
            rows: self.rows,
            cols: self.cols,
            pts: self.pts.iter().map(f).collect(),
        }
    }

    /// Face normal of the inscribed parallelogram, `(v2−v0)×(v3−v1)` normalized
    /// (paper Remark 4).
    pub fn face_normal(&self, f: [usize; 4]) -> Vec3 {
        let p = &self.pts;
        (p[f[2]] - p[f[0]]).cross(&(p[f[3]] - p[f[1]])).normalize()
    }

    /// Unit vertex normals: the normalized sum of the normals of the faces
    /// around each vertex, oriented like the face normals.
    pub fn vertex_normals(&self) -> Vec<Vec3> {
        let mut n = vec![Vec3::zeros(); self.pts.len()];
        for f in self.faces() {
            let p = &self.pts;
            let fnrm = (p[f[2]] - p[f[0]]).cross(&(p[f[3]] - p[f[1]]));
            for &v in &f {
                n[v] += fnrm;
            }
        }
        n.iter().map(|v| v.normalize()).collect()
    }

    /// Flat coordinate vector `[x0,y0,z0,x1,...]` — the engine's variable layout.
    pub fn to_flat(&self) -> Vec<f64> {
        self.pts.iter().flat_map(|p| [p.x, p.y, p.z]).collect()
    }

    /// A grid of this size from a flat coordinate slice (first `3·n` entries).
    pub fn with_flat(&self, x: &[f64]) -> Grid {
        let pts = (0..self.pts.len())
            .map(|k| Vec3::new(x[3 * k], x[3 * k + 1], x[3 * k + 2]))
            .collect();
        Grid {
            rows: self.rows,
            cols: self.cols,
            pts,
        }
    }

    /// Triangulated faces (two triangles per quad, split along v0–v2), for
    /// STL/PLY output and triangle-mesh queries.
    pub fn triangles(&self) -> Vec<[usize; 3]> {
        self.faces()
            .into_iter()
            .flat_map(|f| [[f[0], f[1], f[2]], [f[0], f[2], f[3]]])
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_and_orders() {
        let g = Grid::from_fn(3, 4, (0.0, 2.0), (0.0, 3.0), |u, v| Vec3::new(u, v, 0.0));
        assert_eq!(g.face_count(), 6);
        assert_eq!(g.edges().len(), 3 * 3 + 2 * 4);
        assert_eq!(g.triples().len(), 3 * 2 + 4);
        assert_eq!(g.boundary_loop().len(), 10);
        assert!((g.bbox_diagonal() - 13f64.sqrt()).abs() < 1e-12);
        // face (0,0) normal: (v2-v0)x(v3-v1) = (1,1,0)x(-1,1,0) = (0,0,2)
        assert!((g.face_normal(g.face(0, 0)) - Vec3::z()).norm() < 1e-12);
    }
}

/// Axis-aligned bounding box `(min, max)` of points (infinite when empty).
pub fn points_bbox(pts: &[Vec3]) -> (Vec3, Vec3) {
    let mut lo = Vec3::repeat(f64::INFINITY);
    let mut hi = Vec3::repeat(f64::NEG_INFINITY);
    for p in pts {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    (lo, hi)
}
