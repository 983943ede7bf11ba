//! A smooth surface over the parameter square from a triangle mesh and its
//! parametrization, for resampling the panels (`docs/design.md`, "The
//! pipeline").
//!
//! In: vertex positions, triangles and `(u, v)` per vertex (a bijection onto
//! the square). Out: a [`ParamSurface`] `S(u, v)`: locate `(u, v)` in the
//! parameter triangulation ([`Locator`]), take its barycentric coordinates
//! `b_i`, and blend the three corners' local surfaces,
//! `S = Σ b_i q_i(Σ b_j p_j)`, where `q_i` lifts a point onto the cubic
//! height function `h_i(x, y)` (no constant term: it passes through the
//! vertex) fitted by least squares to vertex `i`'s two-ring (vertices sharing a
//! face, then their neighbours) in its tangent frame — Phong tessellation (Boubekeur & Alexa 2008) with local cubics in
//! place of tangent planes. It interpolates the vertices, is continuous
//! across edges (on an edge only its two ends blend), and follows a smooth
//! surface to O(h⁴): the curvature that jets measure on the resampled panels
//! is the design's, not the facets' (piecewise-flat resampling puts all
//! curvature on the edges). The ring is grown to up to four rings until it
//! holds 16 vertices (corners of the boundary have few neighbours); with
//! fewer the fit is a quadric, with fewer than 6 the tangent plane (plain
//! Phong).

use crate::mesh::samples::ParamSurface;
use crate::mesh::TriMesh;
use crate::param::locate::Locator;
use crate::Vec3;
use nalgebra::{SMatrix, SVector};
use rayon::prelude::*;

/// The tangent frame and fitted height function of one vertex.
#[derive(Clone, Copy, Debug)]
struct Frame {
    t1: Vec3,
    t2: Vec3,
    n: Vec3,
    /// Coefficients of `h(x, y)` on the monomials [`monomials`].
    h: [f64; 9],
}

/// The smooth surface of a parametrized triangle mesh (see the module docs).
pub struct MeshSurface {
    pts: Vec<Vec3>,
    frames: Vec<Frame>,
    locator: Locator,
}

/// Vertex adjacency in compressed rows, neighbours sorted: vertices
/// sharing a face (so a quad's neighbourhood does not depend on how it was
/// split).
fn adjacency(n: usize, faces: &[Vec<usize>]) -> (Vec<usize>, Vec<usize>) {
    let mut pairs: Vec<(usize, usize)> = Vec::with_capacity(12 * faces.len());
    for f in faces {
        for &a in f {
            for &b in f {
                if a != b {
                    pairs.push((a, b));
                }
            }
        }
    }
    pairs.sort_unstable();
    pairs.dedup();
    let mut start = vec![0usize; n + 1];
    for &(a, _) in &pairs {
        start[a + 1] += 1;
    }
    for k in 0..n {
        start[k + 1] += start[k];
    }
    (start, pairs.into_iter().map(|p| p.1).collect())
}

/// Vertex `i`'s frame and height function (see the module docs).
fn fit_frame(i: usize, pts: &[Vec3], nz: Vec3, start: &[usize], adj: &[usize]) -> Frame {
    let (t1, t2) = tangent_frame(nz);
    // the two-ring of i, grown ring by ring (up to four) until it holds 16
    // vertices: boundary corners have few neighbours
    let mut ring: Vec<usize> = Vec::with_capacity(32);
    let mut frontier = vec![i];
    for depth in 0..4 {
        let mut next = Vec::new();
        for &j in &frontier {
            for &k in &adj[start[j]..start[j + 1]] {
                if k != i && !ring.contains(&k) {
                    ring.push(k);
                    next.push(k);
                }
            }
        }
        frontier = next;
        if depth >= 1 && ring.len() >= 16 {
            break;
        }
    }
    let mut h = [0.0; 9];
    // cubic where the ring has enough points, else quadric
    let terms = if ring.len() >= 16 { 9 } else { 5 };
    if ring.len() >= 6 {
        // scale by the ring's size so the normal equations are well conditioned
        let s = ring.iter().map(|&j| (pts[j] - pts[i]).norm()).sum::<f64>() / ring.len() as f64;
        if s > 0.0 {
            let mut a = SMatrix::<f64, 9, 9>::zeros();
            let mut r = SVector::<f64, 9>::zeros();
            for &j in &ring {
                let d = (pts[j] - pts[i]) / s;
                let (x, y, z) = (d.dot(&t1), d.dot(&t2), d.dot(&nz));
                let m = monomials(x, y);
                for p in 0..terms {
                    r[p] += m[p] * z;
                    for q in 0..terms {
                        a[(p, q)] += m[p] * m[q];
                    }
                }
            }
            // unused (cubic) terms solve to zero
            for p in terms..9 {
                a[(p, p)] = 1.0;
            }
            if let Some(c) = a.cholesky() {
                let c = c.solve(&r);
                // back to model units: z = s·ẑ(x/s, y/s)
                let mut fit = [0.0; 9];
                for p in 0..terms {
                    fit[p] = c[p] * s.powi(1 - DEGREE[p]);
                }
                if fit.iter().all(|x| x.is_finite()) {
                    h = fit;
                }
            }
        }
    }
    Frame { t1, t2, n: nz, h }
}

/// The height function's monomials: linear, quadratic, then cubic.
fn monomials(x: f64, y: f64) -> [f64; 9] {
    [
        x,
        y,
        x * x,
        x * y,
        y * y,
        x * x * x,
        x * x * y,
        x * y * y,
        y * y * y,
    ]
}

/// Degree of each of [`monomials`].
const DEGREE: [i32; 9] = [1, 1, 2, 2, 2, 3, 3, 3, 3];

fn tangent_frame(n: Vec3) -> (Vec3, Vec3) {
    let t1 = if n.x.abs() < 0.9 {
        Vec3::x().cross(&n).normalize()
    } else {
        Vec3::y().cross(&n).normalize()
    };
    (t1, n.cross(&t1))
}

impl MeshSurface {
    /// The surface of `pts` on `tris` (the triangulation of `faces`, whose
    /// shared faces define the vertices' rings) over `uv`.
    pub fn new(
        pts: Vec<Vec3>,
        faces: &[Vec<usize>],
        tris: Vec<[usize; 3]>,
        uv: Vec<[f64; 2]>,
    ) -> MeshSurface {
        let n = pts.len();
        let normals = TriMesh {
            vertices: pts.clone(),
            triangles: tris.clone(),
        }
        .vertex_normals();
        let (start, adj) = adjacency(n, faces);
        // independent per vertex: in parallel, the same result on any thread count
        let frames = (0..n)
            .into_par_iter()
            .map(|i| fit_frame(i, &pts, normals[i], &start, &adj))
            .collect();
        MeshSurface {
            pts,
            frames,
            locator: Locator::new(uv, tris),
        }
    }

    /// The parameter-domain triangulation.
    pub fn locator(&self) -> &Locator {
        &self.locator
    }

    /// `q_i(p)`: `p` lifted onto vertex `i`'s height function.
    fn lift(&self, i: usize, p: &Vec3) -> Vec3 {
        let f = &self.frames[i];
        let d = p - self.pts[i];
        let (x, y) = (d.dot(&f.t1), d.dot(&f.t2));
        let m = monomials(x, y);
        let z: f64 = (0..9).map(|k| f.h[k] * m[k]).sum();
        self.pts[i] + f.t1 * x + f.t2 * y + f.n * z
    }
}

impl ParamSurface for MeshSurface {
    fn eval(&self, u: f64, v: f64) -> Vec3 {
        let Some((t, b)) = self.locator.locate(u, v) else {
            return Vec3::zeros();
        };
        let tri = self.locator.triangles()[t];
        let p: Vec3 = (0..3).map(|k| self.pts[tri[k]] * b[k]).sum();
        (0..3).map(|k| self.lift(tri[k], &p) * b[k]).sum()
    }
}

impl std::fmt::Debug for MeshSurface {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MeshSurface")
            .field("vertices", &self.pts.len())
            .field("triangles", &self.locator.triangles().len())
            .finish()
    }
}
