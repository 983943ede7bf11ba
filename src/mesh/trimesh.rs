//! Triangle meshes with a spatial index for exact closest-point queries.
//!
//! In: a [`TriMesh`] (vertices + triangles), e.g. the design surface or its finer
//! reference mesh. Out: for any point `p`, the [`Foot`] — the exact closest point
//! on the union of the triangles, its distance, the triangle it lies on and the
//! triangle's unit normal (from the winding). This is the `y*` and `n*` of the
//! paper's closeness terms (8),(9) on the design side (§4).
//!
//! The index is an R-tree (rstar) of triangles whose point distance is the exact
//! point–triangle distance (Ericson, *Real-Time Collision Detection*, §5.1.5), so
//! the best-first nearest-neighbour search returns the true closest point, not
//! the nearest vertex.

use crate::mesh::Grid;
use crate::Vec3;
use rstar::{PointDistance, RTree, RTreeObject, AABB};

/// An indexed triangle mesh.
#[derive(Clone, Debug, PartialEq)]
pub struct TriMesh {
    pub vertices: Vec<Vec3>,
    pub triangles: Vec<[usize; 3]>,
}

impl TriMesh {
    /// The grid's quads split along `v0–v2` ([`Grid::triangles`]), same vertex order.
    pub fn from_grid(g: &Grid) -> TriMesh {
        TriMesh {
            vertices: g.pts.clone(),
            triangles: g.triangles(),
        }
    }

    /// Total surface area.
    pub fn area(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| 0.5 * self.corners(t).cross_norm())
            .sum()
    }

    fn corners(&self, t: &[usize; 3]) -> Corners {
        Corners([
            self.vertices[t[0]],
            self.vertices[t[1]],
            self.vertices[t[2]],
        ])
    }

    /// Area-weighted unit vertex normals (oriented like the triangle winding).
    pub fn vertex_normals(&self) -> Vec<Vec3> {
        let mut n = vec![Vec3::zeros(); self.vertices.len()];
        for t in &self.triangles {
            let c = self.corners(t).cross();
            for &v in t {
                n[v] += c;
            }
        }
        n.into_iter()
            .map(|v| {
                let l = v.norm();
                if l > 0.0 {
                    v / l
                } else {
                    Vec3::z()
                }
            })
            .collect()
    }
}

struct Corners([Vec3; 3]);

impl Corners {
    fn cross(&self) -> Vec3 {
        let [a, b, c] = &self.0;
        (b - a).cross(&(c - a))
    }
    fn cross_norm(&self) -> f64 {
        self.cross().norm()
    }
}

/// The closest point of a surface to a query point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Foot {
    pub point: Vec3,
    /// Unit normal of `triangle`, oriented by its winding.
    pub normal: Vec3,
    /// Euclidean distance from the query point to `point`.
    pub distance: f64,
    /// Index into [`TriMesh::triangles`].
    pub triangle: usize,
}

/// Closest point on triangle `abc` to `p` and its barycentric coordinates,
/// by Voronoi regions (Ericson §5.1.5). Exact up to rounding, also for points
/// far off the plane; degenerate (zero-area) triangles fall back to their edges.
pub fn closest_on_triangle(p: &Vec3, a: &Vec3, b: &Vec3, c: &Vec3) -> (Vec3, [f64; 3]) {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(&ap);
    let d2 = ac.dot(&ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (*a, [1.0, 0.0, 0.0]);
    }
    let bp = p - b;
    let d3 = ab.dot(&bp);
    let d4 = ac.dot(&bp);
    if d3 >= 0.0 && d4 <= d3 {
        return (*b, [0.0, 1.0, 0.0]);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 && d1 - d3 > 0.0 {
        let v = d1 / (d1 - d3);
        return (a + ab * v, [1.0 - v, v, 0.0]);
    }
    let cp = p - c;
    let d5 = ab.dot(&cp);
    let d6 = ac.dot(&cp);
    if d6 >= 0.0 && d5 <= d6 {
        return (*c, [0.0, 0.0, 1.0]);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 && d2 - d6 > 0.0 {
        let w = d2 / (d2 - d6);
        return (a + ac * w, [1.0 - w, 0.0, w]);
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 && (d4 - d3) + (d5 - d6) > 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + (c - b) * w, [0.0, 1.0 - w, w]);
    }
    let denom = va + vb + vc;
    if denom > 0.0 && denom.is_finite() {
        let v = vb / denom;
        let w = vc / denom;
        return (a + ab * v + ac * w, [1.0 - v - w, v, w]);
    }
    closest_on_edges(p, a, b, c)
}

/// Closest point on the three edges of a (degenerate) triangle.
fn closest_on_edges(p: &Vec3, a: &Vec3, b: &Vec3, c: &Vec3) -> (Vec3, [f64; 3]) {
    let seg = |x: &Vec3, y: &Vec3| -> (Vec3, f64) {
        let d = y - x;
        let l2 = d.norm_squared();
        let t = if l2 > 0.0 {
            ((p - x).dot(&d) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (x + d * t, t)
    };
    let (q_ab, t_ab) = seg(a, b);
    let (q_bc, t_bc) = seg(b, c);
    let (q_ca, t_ca) = seg(c, a);
    let cands = [
        (q_ab, [1.0 - t_ab, t_ab, 0.0]),
        (q_bc, [0.0, 1.0 - t_bc, t_bc]),
        (q_ca, [t_ca, 0.0, 1.0 - t_ca]),
    ];
    let mut best = cands[0];
    for c in &cands[1..] {
        if (c.0 - p).norm_squared() < (best.0 - p).norm_squared() {
            best = *c;
        }
    }
    best
}

/// One triangle as an R-tree entry, with its bounding box: the searches
/// ask for a leaf's box at every visit, and most leaves they visit are
/// rejected by it without the exact distance.
struct IndexedTriangle {
    corners: [Vec3; 3],
    index: usize,
    bbox: AABB<[f64; 3]>,
}

impl IndexedTriangle {
    fn new(corners: [Vec3; 3], index: usize) -> IndexedTriangle {
        let [a, b, c] = &corners;
        let lo = a.inf(b).inf(c);
        let hi = a.sup(b).sup(c);
        let bbox = AABB::from_corners([lo.x, lo.y, lo.z], [hi.x, hi.y, hi.z]);
        IndexedTriangle {
            corners,
            index,
            bbox,
        }
    }
}

impl RTreeObject for IndexedTriangle {
    type Envelope = AABB<[f64; 3]>;
    fn envelope(&self) -> Self::Envelope {
        self.bbox
    }
}

impl PointDistance for IndexedTriangle {
    fn distance_2(&self, p: &[f64; 3]) -> f64 {
        let q = Vec3::new(p[0], p[1], p[2]);
        let [a, b, c] = &self.corners;
        (closest_on_triangle(&q, a, b, c).0 - q).norm_squared()
    }

    fn distance_2_if_less_or_equal(&self, p: &[f64; 3], max: f64) -> Option<f64> {
        if self.bbox.distance_2(p) > max {
            return None;
        }
        let d = self.distance_2(p);
        (d <= max).then_some(d)
    }
}

/// The closest of `candidates` to `q` with its squared distance; of equally
/// close ones the lowest-numbered, so the answer does not depend on the
/// order the tree yields them in.
fn closest_of<'a>(
    candidates: impl Iterator<Item = &'a IndexedTriangle>,
    q: &[f64; 3],
) -> Option<(f64, &'a IndexedTriangle)> {
    let mut best: Option<(f64, &IndexedTriangle)> = None;
    for t in candidates {
        let bound = best.map_or(f64::INFINITY, |(b, _)| b);
        if let Some(d2) = t.distance_2_if_less_or_equal(q, bound) {
            if best.is_none_or(|(b, bt)| d2 < b || (d2 == b && t.index < bt.index)) {
                best = Some((d2, t));
            }
        }
    }
    best
}

/// Exact closest-point queries on a triangle mesh (Send + Sync: share it
/// across rayon workers by reference).
pub struct SurfaceIndex {
    mesh: TriMesh,
    tree: RTree<IndexedTriangle>,
    face_normals: Vec<Vec3>,
    vertex_normals: Vec<Vec3>,
    /// Mean edge length: the half-side of the box a query searches first.
    reach: f64,
}

impl SurfaceIndex {
    pub fn new(mesh: TriMesh) -> SurfaceIndex {
        let vertex_normals = mesh.vertex_normals();
        let face_normals = mesh
            .triangles
            .iter()
            .map(|t| {
                let c = mesh.corners(t).cross();
                let l = c.norm();
                if l > 0.0 {
                    c / l
                } else {
                    // A zero-area triangle has no winding normal: borrow its vertices'.
                    let s: Vec3 = t.iter().map(|&v| vertex_normals[v]).sum();
                    if s.norm() > 0.0 {
                        s.normalize()
                    } else {
                        Vec3::z()
                    }
                }
            })
            .collect();
        let entries: Vec<IndexedTriangle> = mesh
            .triangles
            .iter()
            .enumerate()
            .map(|(index, t)| IndexedTriangle::new(mesh.corners(t).0, index))
            .collect();
        let edges: f64 = entries
            .iter()
            .map(|t| {
                let [a, b, c] = &t.corners;
                (b - a).norm() + (c - b).norm() + (a - c).norm()
            })
            .sum();
        let reach = edges / (3 * entries.len().max(1)) as f64;
        SurfaceIndex {
            tree: RTree::bulk_load(entries),
            mesh,
            face_normals,
            vertex_normals,
            reach,
        }
    }

    /// An index of a grid's triangulation ([`TriMesh::from_grid`]).
    pub fn from_grid(g: &Grid) -> SurfaceIndex {
        SurfaceIndex::new(TriMesh::from_grid(g))
    }

    pub fn mesh(&self) -> &TriMesh {
        &self.mesh
    }

    /// The exact closest point of the mesh to `p`. Panics on a mesh without
    /// triangles (the readers refuse those).
    pub fn closest(&self, p: &Vec3) -> Foot {
        self.closest_with_barycentric(p).0
    }

    /// [`closest`](Self::closest) plus the foot's barycentric coordinates in its triangle.
    ///
    /// Most queries lie within an edge length of the mesh (feet of panel
    /// vertices): the triangles whose boxes meet the cube of half-side
    /// `reach` around `p` are searched first. When the closest of them is
    /// within `0.9·reach`, it is the closest of all (any closer triangle has
    /// its foot inside the cube, clear of its faces by more than rounding,
    /// so its box meets it) — exact, without the best-first descent, which
    /// is only the fallback.
    pub fn closest_with_barycentric(&self, p: &Vec3) -> (Foot, [f64; 3]) {
        let q = [p.x, p.y, p.z];
        let h = self.reach;
        let cube = AABB::from_corners([p.x - h, p.y - h, p.z - h], [p.x + h, p.y + h, p.z + h]);
        if let Some((d2, hit)) = closest_of(self.tree.locate_in_envelope_intersecting(cube), &q) {
            if d2 <= 0.81 * h * h {
                return self.foot_on(hit, p);
            }
        }
        let hit = self
            .tree
            .nearest_neighbor(q)
            // rstar documents that rounding can, rarely, make the single-neighbour
            // search give up; its iterator never does.
            .or_else(|| self.tree.nearest_neighbor_iter(q).next())
            .expect("closest point query on a mesh without triangles");
        self.foot_on(hit, p)
    }

    /// The foot of `p` on triangle `hit`, with its barycentric coordinates.
    fn foot_on(&self, hit: &IndexedTriangle, p: &Vec3) -> (Foot, [f64; 3]) {
        let [a, b, c] = &hit.corners;
        let (point, bary) = closest_on_triangle(p, a, b, c);
        (
            Foot {
                point,
                normal: self.face_normals[hit.index],
                distance: (point - p).norm(),
                triangle: hit.index,
            },
            bary,
        )
    }

    /// [`closest`](Self::closest) knowing a point `near` of the mesh (e.g.
    /// the foot of a point that has since moved a little): the closest
    /// point is no farther from `p` than `near` is, so only triangles whose
    /// boxes lie that close are examined — exact, and a handful of
    /// triangles instead of a best-first descent when `p` is near the
    /// surface.
    pub fn closest_near(&self, p: &Vec3, near: &Vec3) -> Foot {
        let q = [p.x, p.y, p.z];
        // `near` lies on the mesh up to rounding: widen the ball by a little.
        let r2 = (p - near).norm_squared() * (1.0 + 1e-6) + 1e-24 * (1.0 + p.norm_squared());
        match closest_of(self.tree.locate_within_distance(q, r2), &q) {
            Some((_, hit)) => self.foot_on(hit, p).0,
            None => self.closest(p),
        }
    }

    /// Unit normal at a foot interpolated from the area-weighted vertex
    /// normals — smooth across triangle edges, unlike [`Foot::normal`].
    pub fn closest_smooth_normal(&self, p: &Vec3) -> (Foot, Vec3) {
        let (foot, bary) = self.closest_with_barycentric(p);
        let t = self.mesh.triangles[foot.triangle];
        let n: Vec3 = (0..3).map(|k| self.vertex_normals[t[k]] * bary[k]).sum();
        let l = n.norm();
        (foot, if l > 0.0 { n / l } else { foot.normal })
    }

    /// Unit face normal of triangle `t` (from its winding).
    pub fn face_normal(&self, t: usize) -> Vec3 {
        self.face_normals[t]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regions_of_one_triangle() {
        let (a, b, c) = (Vec3::zeros(), Vec3::x(), Vec3::y());
        let cases = [
            (Vec3::new(0.2, 0.2, 3.0), Vec3::new(0.2, 0.2, 0.0)),
            (Vec3::new(-1.0, -1.0, 1.0), a),
            (Vec3::new(2.0, -0.1, 0.0), b),
            (Vec3::new(-0.1, 2.0, 0.0), c),
            (Vec3::new(0.5, -1.0, 0.0), Vec3::new(0.5, 0.0, 0.0)),
            (Vec3::new(-1.0, 0.5, 0.0), Vec3::new(0.0, 0.5, 0.0)),
            (Vec3::new(1.0, 1.0, -2.0), Vec3::new(0.5, 0.5, 0.0)),
        ];
        for (p, want) in cases {
            let (q, bary) = closest_on_triangle(&p, &a, &b, &c);
            assert!((q - want).norm() < 1e-15, "{p:?}: {q:?} != {want:?}");
            let back = a * bary[0] + b * bary[1] + c * bary[2];
            assert!((back - q).norm() < 1e-15);
        }
        // degenerate: all on the x axis
        let (q, _) = closest_on_triangle(&Vec3::new(0.5, 1.0, 0.0), &a, &b, &(b * 2.0));
        assert!((q - Vec3::new(0.5, 0.0, 0.0)).norm() < 1e-15);
    }

    #[test]
    fn closest_near_a_known_foot_is_the_exact_closest_point() {
        // A bumpy 40×40 sheet; points near it, their feet, then the points
        // moved by up to 5% of the sheet (hint far from the new foot too).
        let g = crate::mesh::Grid::from_fn(40, 40, (0.0, 1.0), (0.0, 1.0), |u, v| {
            Vec3::new(u, v, 0.1 * (5.0 * u).sin() * (3.0 * v).cos())
        });
        let index = SurfaceIndex::from_grid(&g);
        let mut worst = 0.0f64;
        let mut same_triangle = 0;
        let n = 500;
        for k in 0..n {
            let t = k as f64;
            let p0 = Vec3::new(
                (0.37 * t).fract(),
                (0.61 * t + 0.1).fract(),
                0.02 * (1.3 * t).sin(),
            );
            let f0 = index.closest(&p0);
            let scale = if k % 2 == 0 { 1e-4 } else { 0.05 };
            let p = p0 + scale * Vec3::new((2.1 * t).sin(), (1.7 * t).cos(), (0.9 * t).sin());
            let exact = index.closest(&p);
            let near = index.closest_near(&p, &f0.point);
            worst = worst.max((near.distance - exact.distance).abs());
            same_triangle += usize::from(near.triangle == exact.triangle);
        }
        assert!(worst <= 1e-15, "closest_near off by {worst:e}");
        // Ties (a foot on a shared edge or vertex) may pick another triangle
        // of the same distance; most feet are inside one triangle.
        assert!(same_triangle > n * 9 / 10, "{same_triangle} of {n}");
    }

    #[test]
    fn closest_is_the_brute_force_closest_at_every_distance() {
        // Points from on the sheet to far off it: the cube search and its
        // fallback both give the exact distance of a scan of all triangles.
        let g = crate::mesh::Grid::from_fn(30, 30, (0.0, 1.0), (0.0, 1.0), |u, v| {
            Vec3::new(u, v, 0.1 * (5.0 * u).sin() * (3.0 * v).cos())
        });
        let index = SurfaceIndex::from_grid(&g);
        let mesh = index.mesh();
        let mut worst = 0.0f64;
        for k in 0..600 {
            let t = k as f64;
            let off = [0.0, 1e-6, 1e-3, 0.02, 0.3, 2.0][k % 6];
            let p = Vec3::new(
                1.4 * (0.37 * t).fract() - 0.2,
                1.4 * (0.61 * t + 0.1).fract() - 0.2,
                off * (1.3 * t).sin().signum(),
            );
            let brute = mesh
                .triangles
                .iter()
                .map(|tri| {
                    let [a, b, c] = mesh.corners(tri).0;
                    (closest_on_triangle(&p, &a, &b, &c).0 - p).norm()
                })
                .fold(f64::INFINITY, f64::min);
            worst = worst.max((index.closest(&p).distance - brute).abs());
        }
        assert!(worst <= 1e-15, "off by {worst:e}");
    }

    #[test]
    fn index_is_send_sync() {
        fn check<T: Send + Sync>() {}
        check::<SurfaceIndex>();
    }
}
