//! Polygons → triangles for the parametrization (`docs/design.md`, "The
//! pipeline").
//!
//! In: vertex positions and polygon faces (any number of corners, as a
//! [`PolyMesh`](crate::mesh::PolyMesh) holds them). Out: triangles with the
//! faces' winding, in face order. Quads are split along their shorter
//! diagonal (the better-shaped pair of triangles, so the cotangent weights of
//! the harmonic map stay positive where they can); larger polygons are cut
//! by ear clipping in the plane of their Newell normal (the best-shaped ear
//! first), falling back to a
//! fan from the first corner when the polygon is too warped to project.

use crate::Vec3;

/// The triangles of `faces` (faces of fewer than 3 corners give none).
pub fn triangulate(vertices: &[Vec3], faces: &[Vec<usize>]) -> Vec<[usize; 3]> {
    let mut out = Vec::with_capacity(2 * faces.len());
    for f in faces {
        triangulate_face(vertices, f, &mut out);
    }
    out
}

/// Append the triangles of one polygon to `out`.
pub fn triangulate_face(vertices: &[Vec3], f: &[usize], out: &mut Vec<[usize; 3]>) {
    match f.len() {
        0..=2 => {}
        3 => out.push([f[0], f[1], f[2]]),
        4 => {
            let p = |k: usize| vertices[f[k]];
            if (p(2) - p(0)).norm_squared() <= (p(3) - p(1)).norm_squared() {
                out.push([f[0], f[1], f[2]]);
                out.push([f[0], f[2], f[3]]);
            } else {
                out.push([f[1], f[2], f[3]]);
                out.push([f[1], f[3], f[0]]);
            }
        }
        _ => ear_clip(vertices, f, out),
    }
}

/// Ear clipping in the polygon's best-fit plane (Newell normal).
fn ear_clip(vertices: &[Vec3], f: &[usize], out: &mut Vec<[usize; 3]>) {
    let n = f.len();
    let mut normal = Vec3::zeros();
    for k in 0..n {
        let (a, b) = (vertices[f[k]], vertices[f[(k + 1) % n]]);
        normal += Vec3::new(
            (a.y - b.y) * (a.z + b.z),
            (a.z - b.z) * (a.x + b.x),
            (a.x - b.x) * (a.y + b.y),
        );
    }
    let fan = |out: &mut Vec<[usize; 3]>| {
        for k in 1..n - 1 {
            out.push([f[0], f[k], f[k + 1]]);
        }
    };
    let len = normal.norm();
    if !(len > 0.0) {
        return fan(out);
    }
    let nz = normal / len;
    let t1 = if nz.x.abs() < 0.9 {
        Vec3::x().cross(&nz).normalize()
    } else {
        Vec3::y().cross(&nz).normalize()
    };
    let t2 = nz.cross(&t1);
    let p2: Vec<[f64; 2]> = f
        .iter()
        .map(|&v| [vertices[v].dot(&t1), vertices[v].dot(&t2)])
        .collect();
    let cross = |a: [f64; 2], b: [f64; 2], c: [f64; 2]| {
        (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    };
    let mut idx: Vec<usize> = (0..n).collect();
    let start = out.len();
    while idx.len() > 3 {
        let m = idx.len();
        let is_ear = |k: usize| {
            let (a, b, c) = (idx[(k + m - 1) % m], idx[k], idx[(k + 1) % m]);
            if cross(p2[a], p2[b], p2[c]) <= 0.0 {
                return false;
            }
            idx.iter().all(|&o| {
                o == a
                    || o == b
                    || o == c
                    || cross(p2[a], p2[b], p2[o]) < 0.0
                    || cross(p2[b], p2[c], p2[o]) < 0.0
                    || cross(p2[c], p2[a], p2[o]) < 0.0
            })
        };
        // the best-shaped ear (largest smallest angle): a polygon with
        // collinear corners (two quads merged) gets no slivers
        let ear = (0..m).filter(|&k| is_ear(k)).max_by(|&x, &y| {
            let q = |k: usize| {
                min_angle(
                    vertices[f[idx[(k + m - 1) % m]]],
                    vertices[f[idx[k]]],
                    vertices[f[idx[(k + 1) % m]]],
                )
            };
            q(x).total_cmp(&q(y)).then(y.cmp(&x))
        });
        let Some(k) = ear else {
            // not simple in projection: undo and use a fan
            out.truncate(start);
            return fan(out);
        };
        let (a, b, c) = (idx[(k + m - 1) % m], idx[k], idx[(k + 1) % m]);
        out.push([f[a], f[b], f[c]]);
        idx.remove(k);
    }
    out.push([f[idx[0]], f[idx[1]], f[idx[2]]]);
}

/// The smallest angle of a triangle (radians).
fn min_angle(a: Vec3, b: Vec3, c: Vec3) -> f64 {
    let angle = |p: Vec3, q: Vec3, r: Vec3| {
        let (u, v) = (q - p, r - p);
        u.cross(&v).norm().atan2(u.dot(&v))
    };
    angle(a, b, c).min(angle(b, c, a)).min(angle(c, a, b))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quads_split_along_the_shorter_diagonal_and_ngons_by_ears() {
        let v = vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(3.0, 0.0, 0.0),
            Vec3::new(3.0, 1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ];
        let t = triangulate(&v, &[vec![0, 1, 2, 3]]);
        assert_eq!(t.len(), 2);
        // an L-shaped hexagon (non-convex): a fan from corner 0 would fold
        let l = vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(2.0, 1.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(1.0, 2.0, 0.0),
            Vec3::new(0.0, 2.0, 0.0),
        ];
        let t = triangulate(&l, &[vec![0, 1, 2, 3, 4, 5]]);
        assert_eq!(t.len(), 4);
        let area: f64 = t
            .iter()
            .map(|t| 0.5 * (l[t[1]] - l[t[0]]).cross(&(l[t[2]] - l[t[0]])).z)
            .sum();
        assert!((area - 3.0).abs() < 1e-12);
        for tr in &t {
            assert!((l[tr[1]] - l[tr[0]]).cross(&(l[tr[2]] - l[tr[0]])).z > 0.0);
        }
    }
}
