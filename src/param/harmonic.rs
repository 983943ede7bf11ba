//! The harmonic map of a triangulated disk onto the unit square
//! (`docs/design.md`, "The pipeline"; Floater 1997, "Parametrization and
//! smooth approximation of surface triangulations"; Pinkall & Polthier 1993
//! for the cotangent weights).
//!
//! In: vertex positions, triangles (a topological disk), its boundary loop
//! (counter-clockwise seen from the normals' side) and the loop positions of
//! four corners. Out: `(u, v)` per vertex (vertices no triangle uses get
//! `[0, 0]`), every triangle with positive signed area: a bijection onto the
//! square.
//!
//! The boundary is fixed on the square — corner `k` to `(0,0)`, `(1,0)`,
//! `(1,1)`, `(0,1)` (counter-clockwise, `u` first, so `S_u × S_v` agrees
//! with the faces' normals), the vertices between two corners spaced by arc
//! length. Each interior vertex is the weighted mean of its neighbours,
//! `Σ_j w_ij (x_j − x_i) = 0`, with the cotangent weights
//! `w_ij = ½ (cot α_ij + cot β_ij)` (a quad's averaged over both of its
//! splits, [`weight_triangles`]) floored at [`WEIGHT_FLOOR`]: cotangent
//! weights alone turn negative on obtuse triangulations and can fold the
//! map; with every weight positive and symmetric the system is symmetric
//! positive definite (sparse Cholesky, faer) and, the square being convex,
//! Tutte's theorem as generalised by Floater makes the map a bijection.
//! Should rounding still leave a triangle with non-positive area (slivers),
//! the map is recomputed with uniform weights (Tutte's barycentric map).

use faer::sparse::{SparseColMat, Triplet};
use faer::MatMut;

use crate::lsq::sparse::SpdFactor;
use crate::{Error, Result, Vec3};

/// Smallest edge weight: about a tenth of an equilateral triangle's `½ cot 60°`.
pub const WEIGHT_FLOOR: f64 = 0.05;

/// Which weights the map was computed with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Weights {
    /// Cotangent weights floored at [`WEIGHT_FLOOR`].
    Cotangent,
    /// Uniform weights (Tutte's barycentric embedding).
    Uniform,
}

/// Twice the signed area of a parameter-domain triangle.
pub fn signed_area2(uv: &[[f64; 2]], t: &[usize; 3]) -> f64 {
    let [a, b, c] = [uv[t[0]], uv[t[1]], uv[t[2]]];
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// Triangles with non-positive signed area in the parameter domain, apart
/// from those with all three corners on the boundary (a boundary "ear"
/// between two corners is flat on the square's side, not folded).
pub fn flipped(uv: &[[f64; 2]], tris: &[[usize; 3]], on_boundary: &[bool]) -> usize {
    tris.iter()
        .filter(|t| signed_area2(uv, t) <= 0.0 && !t.iter().all(|&v| on_boundary[v]))
        .count()
}

/// Boundary positions on the square: corner `k` of `corners` (loop
/// positions, in loop order) to the square's corner `k`, arc length between.
pub fn square_boundary(pts: &[Vec3], lp: &[usize], corners: [usize; 4]) -> Vec<[f64; 2]> {
    const SQUARE: [[f64; 2]; 4] = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
    let n = lp.len();
    let mut out = vec![[0.0; 2]; n];
    for side in 0..4 {
        let (a, b) = (corners[side], corners[(side + 1) % 4]);
        let steps = (b + n - a) % n;
        let steps = if steps == 0 { n } else { steps };
        let mut acc = vec![0.0; steps + 1];
        for k in 0..steps {
            let (p, q) = (lp[(a + k) % n], lp[(a + k + 1) % n]);
            acc[k + 1] = acc[k] + (pts[q] - pts[p]).norm();
        }
        let total = acc[steps];
        let (c0, c1) = (SQUARE[side], SQUARE[(side + 1) % 4]);
        for (k, &s) in acc.iter().enumerate().take(steps) {
            let t = if total > 0.0 {
                s / total
            } else {
                k as f64 / steps as f64
            };
            out[(a + k) % n] = [c0[0] + (c1[0] - c0[0]) * t, c0[1] + (c1[1] - c0[1]) * t];
        }
    }
    out
}

/// Edge weights `(i, j)` with `i < j` on the edges of `tris`, in a
/// deterministic order: cotangents summed over `weighted` (triangles with a
/// factor), floored; or uniform.
fn edge_weights(
    pts: &[Vec3],
    tris: &[[usize; 3]],
    weighted: &[([usize; 3], f64)],
    w: Weights,
) -> Vec<((usize, usize), f64)> {
    // sorted edge lists rather than a hash map: faster, and the sums run in
    // a fixed order
    let mut edges: Vec<(usize, usize)> = Vec::with_capacity(3 * tris.len());
    for t in tris {
        for k in 0..3 {
            let (i, j) = (t[k], t[(k + 1) % 3]);
            edges.push((i.min(j), i.max(j)));
        }
    }
    edges.sort_unstable();
    edges.dedup();
    let mut sums = vec![0.0; edges.len()];
    if w == Weights::Cotangent {
        let mut c: Vec<((usize, usize), f64)> = Vec::with_capacity(3 * weighted.len());
        for (t, factor) in weighted {
            for k in 0..3 {
                let (i, j, o) = (t[(k + 1) % 3], t[(k + 2) % 3], t[k]);
                let (a, b) = (pts[i] - pts[o], pts[j] - pts[o]);
                let cot = a.dot(&b) / a.cross(&b).norm();
                if cot.is_finite() {
                    c.push(((i.min(j), i.max(j)), 0.5 * factor * cot));
                }
            }
        }
        c.sort_by_key(|x| x.0);
        let mut e = 0;
        for (key, v) in c {
            while e < edges.len() && edges[e] < key {
                e += 1;
            }
            if e < edges.len() && edges[e] == key {
                sums[e] += v;
            }
        }
    }
    edges
        .into_iter()
        .zip(sums)
        .map(|(e, x)| {
            let x = match w {
                Weights::Cotangent => x.max(WEIGHT_FLOOR),
                Weights::Uniform => 1.0,
            };
            (e, x)
        })
        .collect()
}

/// The triangles whose cotangents weigh the edges of a polygon mesh: a
/// triangle as it is; a quad by both of its splits at half weight each, so
/// its weights do not jump where the split's diagonal flips (near-square
/// quads); a larger polygon by its triangulation.
pub fn weight_triangles(faces: &[Vec<usize>], tris: &[[usize; 3]]) -> Vec<([usize; 3], f64)> {
    let mut out = Vec::with_capacity(tris.len() + faces.len());
    let mut k = 0;
    for f in faces {
        let n = f.len().saturating_sub(2);
        if f.len() == 4 {
            for t in [
                [f[0], f[1], f[2]],
                [f[0], f[2], f[3]],
                [f[1], f[2], f[3]],
                [f[1], f[3], f[0]],
            ] {
                out.push((t, 0.5));
            }
        } else {
            out.extend(tris[k..k + n].iter().map(|&t| (t, 1.0)));
        }
        k += n;
    }
    out
}

/// Solve for the interior with the boundary fixed.
fn solve(
    pts: &[Vec3],
    tris: &[[usize; 3]],
    weighted: &[([usize; 3], f64)],
    lp: &[usize],
    boundary_uv: &[[f64; 2]],
    w: Weights,
) -> Result<Vec<[f64; 2]>> {
    let n = pts.len();
    let mut uv = vec![[0.0; 2]; n];
    let mut fixed = vec![false; n];
    for (k, &v) in lp.iter().enumerate() {
        uv[v] = boundary_uv[k];
        fixed[v] = true;
    }
    let mut used = vec![false; n];
    for t in tris {
        for &v in t {
            used[v] = true;
        }
    }
    // interior unknowns, numbered in vertex order
    let mut index = vec![usize::MAX; n];
    let mut m = 0;
    for v in 0..n {
        if used[v] && !fixed[v] {
            index[v] = m;
            m += 1;
        }
    }
    if m == 0 {
        return Ok(uv);
    }
    let edges = edge_weights(pts, tris, weighted, w);
    let mut diag = vec![0.0; m];
    let mut rhs = vec![0.0; 2 * m];
    let mut trip = Vec::with_capacity(m + 2 * edges.len());
    for &((i, j), wij) in &edges {
        for (a, b) in [(i, j), (j, i)] {
            if index[a] == usize::MAX {
                continue;
            }
            let ia = index[a];
            diag[ia] += wij;
            if index[b] == usize::MAX {
                rhs[ia] += wij * uv[b][0];
                rhs[m + ia] += wij * uv[b][1];
            } else {
                trip.push(Triplet::new(ia, index[b], -wij));
            }
        }
    }
    for (k, &d) in diag.iter().enumerate() {
        trip.push(Triplet::new(k, k, d));
    }
    let a = SparseColMat::try_new_from_triplets(m, m, &trip)
        .map_err(|e| Error::Numerical(format!("harmonic map matrix: {e:?}")))?;
    let f = SpdFactor::new(&a)?;
    f.solve_mat_in_place(MatMut::from_column_major_slice_mut(&mut rhs, m, 2));
    for v in 0..n {
        if index[v] != usize::MAX {
            uv[v] = [rhs[index[v]], rhs[m + index[v]]];
        }
    }
    Ok(uv)
}

/// The harmonic map (see the module docs) and the weights it used.
pub fn harmonic_map(
    pts: &[Vec3],
    tris: &[[usize; 3]],
    lp: &[usize],
    corners: [usize; 4],
) -> Result<(Vec<[f64; 2]>, Weights)> {
    let weighted: Vec<([usize; 3], f64)> = tris.iter().map(|&t| (t, 1.0)).collect();
    harmonic_map_weighted(pts, tris, &weighted, lp, corners)
}

/// [`harmonic_map`] on triangles `tris` with the cotangent weights of
/// `weighted` ([`weight_triangles`]), kept on the edges of `tris`.
pub fn harmonic_map_weighted(
    pts: &[Vec3],
    tris: &[[usize; 3]],
    weighted: &[([usize; 3], f64)],
    lp: &[usize],
    corners: [usize; 4],
) -> Result<(Vec<[f64; 2]>, Weights)> {
    let boundary = square_boundary(pts, lp, corners);
    let mut on_boundary = vec![false; pts.len()];
    for &v in lp {
        on_boundary[v] = true;
    }
    let mut last = 0;
    for w in [Weights::Cotangent, Weights::Uniform] {
        let uv = solve(pts, tris, weighted, lp, &boundary, w)?;
        last = flipped(&uv, tris, &on_boundary);
        if last == 0 {
            return Ok((uv, w));
        }
    }
    Err(Error::Numerical(format!(
        "the harmonic map folds {last} triangle(s) even with uniform weights (degenerate triangles?)"
    )))
}
