//! Linearized isometry / orthogonality constraint (4),(6) for a velocity field
//! (paper §3.1, §4).
//!
//! In: a base grid `at` (the mesh the field lives on), the offset of the
//! field's variables in the engine's vector, and an optional origin. The
//! field is `w = x[offset..offset+3|V|] − origin` (`origin = None`: `w = x`).
//! Out: three residuals per face `f = (v0, v1, v2, v3)`, linear in `w`:
//!
//! ```text
//! ⟨v0−v2, w0−w2⟩,  ⟨v1−v3, w1−w3⟩,  ⟨v0−v2, w1−w3⟩ + ⟨w0−w2, v1−v3⟩
//! ```
//!
//! `E_orth = Σ r²` is the paper's (6); `w` is an i-velocity field iff all
//! residuals vanish. Killing fields use `origin = None`; Algorithm 1 and
//! trajectory bending use `origin = current M'` so that `x = v' + w'`.
//! [`orth_matrix`] is the matrix `C` of (6), read off this term's rows.

use crate::lsq::{Rows, Term};
use crate::mesh::Grid;
use crate::Vec3;
use faer::sparse::SparseColMat;

/// The orthogonality term (4) of a velocity field at a fixed base grid.
#[derive(Clone, Debug)]
pub struct OrthTerm {
    faces: Vec<[usize; 4]>,
    /// Face diagonals `(v0−v2, v1−v3)` of the base grid.
    diagonals: Vec<[Vec3; 2]>,
    offset: usize,
    origin: Option<Vec<f64>>,
}

impl OrthTerm {
    /// The constraint (4) at `at`, for `w = x[offset..] − origin`.
    /// `origin`, when given, must hold `3|V|` values.
    pub fn new(at: &Grid, offset: usize, origin: Option<Vec<f64>>) -> Self {
        if let Some(o) = &origin {
            assert_eq!(o.len(), 3 * at.vertex_count(), "origin size mismatch");
        }
        let faces = at.faces();
        let diagonals = faces
            .iter()
            .map(|f| {
                let p = &at.pts;
                [p[f[0]] - p[f[2]], p[f[1]] - p[f[3]]]
            })
            .collect();
        OrthTerm {
            faces,
            diagonals,
            offset,
            origin,
        }
    }

    /// Number of field variables (`3|V|`) this term reads.
    pub fn field_len(&self) -> usize {
        3 * (self.faces.iter().flatten().max().map_or(0, |&m| m + 1))
    }

    /// The field vector of vertex `k` at `x`.
    #[inline]
    fn w(&self, x: &[f64], k: usize) -> Vec3 {
        let b = self.offset + 3 * k;
        let w = Vec3::new(x[b], x[b + 1], x[b + 2]);
        match &self.origin {
            Some(o) => w - Vec3::new(o[3 * k], o[3 * k + 1], o[3 * k + 2]),
            None => w,
        }
    }
}

impl Term for OrthTerm {
    fn name(&self) -> &str {
        "orth"
    }

    fn eval(&self, x: &[f64], out: &mut Rows) {
        let var = |k: usize, c: usize| self.offset + 3 * k + c;
        let mut e = [(0usize, 0.0f64); 12];
        for (f, [d0, d1]) in self.faces.iter().zip(&self.diagonals) {
            let w02 = self.w(x, f[0]) - self.w(x, f[2]);
            let w13 = self.w(x, f[1]) - self.w(x, f[3]);

            for c in 0..3 {
                e[c] = (var(f[0], c), d0[c]);
                e[3 + c] = (var(f[2], c), -d0[c]);
            }
            out.push(d0.dot(&w02), &e[..6]);

            for c in 0..3 {
                e[c] = (var(f[1], c), d1[c]);
                e[3 + c] = (var(f[3], c), -d1[c]);
            }
            out.push(d1.dot(&w13), &e[..6]);

            // ⟨d0, w1−w3⟩ + ⟨w0−w2, d1⟩
            for c in 0..3 {
                e[c] = (var(f[1], c), d0[c]);
                e[3 + c] = (var(f[3], c), -d0[c]);
                e[6 + c] = (var(f[0], c), d1[c]);
                e[9 + c] = (var(f[2], c), -d1[c]);
            }
            out.push(d0.dot(&w13) + w02.dot(d1), &e);
        }
    }
}

/// The matrix `C ∈ R^{3|F|×3|V|}` of (6) at grid `g`: row `3f+k` is the
/// `k`-th residual of face `f` (row-major faces), column `3v+c` coordinate
/// `c` of vertex `v`. Read off [`OrthTerm`]'s Jacobian, so `C w` equals the
/// term's residuals at `x = w`.
pub fn orth_matrix(g: &Grid) -> SparseColMat<usize, f64> {
    let term = OrthTerm::new(g, 0, None);
    crate::lsq::sparse::linear_jacobian(&term, 3 * g.vertex_count())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn residuals_match_definition_and_jacobian() {
        let g = Grid::from_fn(3, 4, (0.0, 1.0), (0.0, 1.5), |u, v| {
            Vec3::new(u, v, 0.3 * u * u - 0.2 * u * v)
        });
        let n = 3 * g.vertex_count();
        let w: Vec<f64> = (0..n)
            .map(|i| ((i * 7919) % 13) as f64 * 0.1 - 0.6)
            .collect();
        let origin: Vec<f64> = (0..n).map(|i| (i % 5) as f64 * 0.01).collect();
        let x: Vec<f64> = w.iter().zip(&origin).map(|(a, b)| a + b).collect();
        let term = OrthTerm::new(&g, 0, Some(origin));
        let mut rows = Rows::new();
        term.eval(&x, &mut rows);
        assert_eq!(rows.len(), 3 * g.face_count());
        // residual = J · w (the term is linear in w)
        for r in 0..rows.len() {
            let jw: f64 = (rows.ptr[r]..rows.ptr[r + 1])
                .map(|k| rows.vals[k] * w[rows.cols[k]])
                .sum();
            assert!((jw - rows.res[r]).abs() < 1e-14);
        }
        // first face by hand
        let f = g.face(0, 0);
        let wv = |k: usize| Vec3::new(w[3 * k], w[3 * k + 1], w[3 * k + 2]);
        let (d0, d1) = (g.pts[f[0]] - g.pts[f[2]], g.pts[f[1]] - g.pts[f[3]]);
        let r2 = d0.dot(&(wv(f[1]) - wv(f[3]))) + (wv(f[0]) - wv(f[2])).dot(&d1);
        assert!((rows.res[2] - r2).abs() < 1e-14);
        assert_eq!(term.field_len(), n);
    }
}
