//! The least-squares solve behind two coordinate constructions (docs/rotational.md, docs/flex.md): scalar
//! functions on a triangulated surface whose gradients best match given
//! per-triangle 1-forms (Killing coordinates, §5.1.2; coordinates along a
//! direction field, §5.2.1).
//!
//! In: vertex positions, triangles and one per-vertex vector field (checked
//! here: sizes, face indices, finite values, no zero-area triangle), then
//! per triangle an optional metric `M_T` and `C` target vectors `g_T^c`.
//! Out: per vertex `C` values `u^c`, the minimizers of
//!
//! ```text
//! min Σ_T A_T [ ∇uᵀ M_T ∇u − 2 ∇u·g_T ]    (M_T = I: Σ_T A_T |∇u − g_T|² + const)
//! ```
//!
//! with one pinned vertex (the smallest index a triangle uses, value 0).
//! `∇λ_k`, the gradients of the barycentric coordinates in each triangle's
//! plane, give the normal equations `L u = b`, `L_ab = Σ_T A_T ∇λ_aᵀ M_T
//! ∇λ_b`, `b_a = Σ_T A_T ∇λ_a·g_T`: positive definite on a connected mesh
//! once the pin is removed (sparse Cholesky, all right-hand sides at once).
//! Vertices no triangle uses get 0.

use std::path::Path;

use faer::sparse::{SparseColMat, Triplet};
use faer::MatMut;

use crate::lsq::sparse::SpdFactor;
use crate::{Error, Result, Vec3};

/// Triangles with less than this fraction of the mean area count as
/// degenerate.
const DEGENERATE_AREA: f64 = 1e-12;

/// One triangle's geometry: area, unit normal by its winding, gradients of
/// its barycentric coordinates.
#[derive(Clone, Copy, Debug)]
pub(crate) struct TriFrame {
    pub area: f64,
    pub normal: Vec3,
    pub grad: [Vec3; 3],
}

/// Check a triangulated surface with one `field` vector per vertex (`what`
/// names the field in messages) and return every triangle's [`TriFrame`].
pub(crate) fn tri_frames(
    pts: &[Vec3],
    tris: &[[usize; 3]],
    field: &[Vec3],
    what: &str,
    file: &Path,
) -> Result<Vec<TriFrame>> {
    let n = pts.len();
    if field.len() != n {
        return Err(Error::input(
            file,
            format!(
                "the {what} has {} vectors for {n} vertices; give one per vertex",
                field.len()
            ),
        ));
    }
    if tris.is_empty() {
        return Err(Error::input(file, "the surface has no faces"));
    }
    if let Some(t) = tris.iter().find(|t| t.iter().any(|&v| v >= n)) {
        return Err(Error::input(
            file,
            format!(
                "a face refers to vertex {} of {n}; fix the face indices",
                t.iter().max().copied().unwrap_or(0) + 1
            ),
        ));
    }
    if pts
        .iter()
        .chain(field)
        .any(|p| !p.iter().all(|c| c.is_finite()))
    {
        return Err(Error::input(
            file,
            format!("non-finite vertex coordinates or {what} vectors; fix the input"),
        ));
    }
    let area2: Vec<f64> = tris
        .iter()
        .map(|t| {
            (pts[t[1]] - pts[t[0]])
                .cross(&(pts[t[2]] - pts[t[0]]))
                .norm()
        })
        .collect();
    let mean2 = area2.iter().sum::<f64>() / tris.len() as f64;
    if let Some(k) = area2
        .iter()
        .position(|&a| a.is_nan() || a <= DEGENERATE_AREA * mean2)
    {
        return Err(Error::input(
            file,
            format!(
                "triangle {} (vertices {}, {}, {}) has zero area; remove degenerate faces",
                k + 1,
                tris[k][0] + 1,
                tris[k][1] + 1,
                tris[k][2] + 1
            ),
        ));
    }
    Ok(tris
        .iter()
        .zip(&area2)
        .map(|(t, &a2)| {
            let p = t.map(|v| pts[v]);
            let normal = (p[1] - p[0]).cross(&(p[2] - p[0])) / a2;
            // ∇λ_k = n × (edge opposite k, counter-clockwise) / (2A)
            let grad = [0, 1, 2].map(|k| normal.cross(&(p[(k + 2) % 3] - p[(k + 1) % 3])) / a2);
            TriFrame {
                area: a2 / 2.0,
                normal,
                grad,
            }
        })
        .collect())
}

/// The pinned solve of the module docs: `metric[k]` is `M_T` of triangle
/// `k` (`None`: the identity), `targets[k]` its `C` vectors `g_T`.
/// `disconnected` is the message for a singular system (a mesh in more than
/// one piece). Values come back per vertex.
pub(crate) fn pinned_solve<const C: usize>(
    n: usize,
    tris: &[[usize; 3]],
    frames: &[TriFrame],
    metric: Option<&[nalgebra::Matrix3<f64>]>,
    targets: &[[Vec3; C]],
    file: &Path,
    disconnected: &str,
) -> Result<Vec<[f64; C]>> {
    // unknowns: used vertices but the pinned one, in vertex order
    let mut used = vec![false; n];
    tris.iter().flatten().for_each(|&v| used[v] = true);
    let pin = used.iter().position(|&u| u).unwrap_or(0);
    let mut index = vec![usize::MAX; n];
    let mut m = 0;
    for v in 0..n {
        if used[v] && v != pin {
            index[v] = m;
            m += 1;
        }
    }
    let mut out = vec![[0.0; C]; n];
    if m == 0 {
        return Ok(out);
    }
    let mut trip = Vec::with_capacity(9 * tris.len());
    let mut rhs = vec![0.0; C * m];
    for (k, (t, d)) in tris.iter().zip(frames).enumerate() {
        let mg = metric.map(|mt| d.grad.map(|g| mt[k] * g));
        for a in 0..3 {
            let ia = index[t[a]];
            if ia == usize::MAX {
                continue;
            }
            for c in 0..C {
                rhs[c * m + ia] += d.area * d.grad[a].dot(&targets[k][c]);
            }
            for b in 0..3 {
                let ib = index[t[b]];
                if ib != usize::MAX {
                    let gb = mg.as_ref().map_or(&d.grad[b], |g| &g[b]);
                    trip.push(Triplet::new(ia, ib, d.area * d.grad[a].dot(gb)));
                }
            }
        }
    }
    let a = SparseColMat::try_new_from_triplets(m, m, &trip)
        .map_err(|e| Error::Numerical(format!("pinned Laplacian: {e:?}")))?;
    let f = SpdFactor::new(&a).map_err(|_| Error::input(file, disconnected))?;
    f.solve_mat_in_place(MatMut::from_column_major_slice_mut(&mut rhs, m, C));
    for v in 0..n {
        if index[v] != usize::MAX {
            for c in 0..C {
                out[v][c] = rhs[c * m + index[v]];
            }
        }
    }
    Ok(out)
}
