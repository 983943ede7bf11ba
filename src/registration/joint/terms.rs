//! The joint step's own terms (paper §5.1.1, last step): how one panel's
//! registration terms see the window's shared variables, and the two terms
//! on the union of the window's design-side panels.
//!
//! In: the window's variable vector `x = [M'_0 | M'_1 | … | h]` — each
//! on-mold panel's coordinates, then one normal offset `h_u` per vertex of
//! the union grid of the design side, `M = M₀ + h·n` (seam vertices once).
//! Out: residuals and Jacobian rows over `x`:
//! - [`PanelView`]: any two-mesh term of the local registration (isometry
//!   (1), edge lengths) evaluated on `[M'_p | M_p]`, its columns of `M_p`
//!   mapped onto the offsets `h_u` of the panel's union vertices;
//! - [`SeamFair`]: fairness (3) of the displacement `h·n` over the triples
//!   of the union grid — those straddling a seam are what removes a kink;
//! - [`Offsets`]: `E_close^panel` of `M` to first order, `Σ h_u²` (`M`
//!   moves along the design normals at its design foot points).

use crate::lsq::{Rows, Term};
use crate::Vec3;

/// A term over `[M' | M]` of one panel (`M'` at 0, `M` at `3n`) seen
/// through the window's variables.
pub struct PanelView<'a> {
    pub inner: &'a dyn Term,
    /// Where this panel's `M'` starts in the window's `x`.
    pub mp_offset: usize,
    /// Where the offsets `h` start in `x`.
    pub h_offset: usize,
    /// Panel vertex → union vertex.
    pub union: &'a [usize],
    /// Union vertices on the design (`M₀`) and their design normals.
    pub base: &'a [Vec3],
    pub normals: &'a [Vec3],
    pub name: String,
}

impl PanelView<'_> {
    fn local(&self, x: &[f64]) -> Vec<f64> {
        let n = self.union.len();
        let mut v = Vec::with_capacity(6 * n);
        v.extend_from_slice(&x[self.mp_offset..self.mp_offset + 3 * n]);
        for &u in self.union {
            let p = self.base[u] + self.normals[u] * x[self.h_offset + u];
            v.extend_from_slice(&[p.x, p.y, p.z]);
        }
        v
    }
}

impl Term for PanelView<'_> {
    fn name(&self) -> &str {
        &self.name
    }

    fn eval(&self, x: &[f64], out: &mut Rows) {
        let n = self.union.len();
        let first = out.cols.len();
        self.inner.eval(&self.local(x), out);
        for e in first..out.cols.len() {
            let c = out.cols[e];
            if c < 3 * n {
                out.cols[e] = self.mp_offset + c;
            } else {
                let (k, d) = ((c - 3 * n) / 3, (c - 3 * n) % 3);
                let u = self.union[k];
                out.cols[e] = self.h_offset + u;
                out.vals[e] *= self.normals[u][d];
            }
        }
    }
}

/// Fairness (3) of the displacement `h·n` on consecutive union vertices
/// `(a, b, c)`: `h_a n_a − 2 h_b n_b + h_c n_c`, three rows per triple.
pub struct SeamFair<'a> {
    pub triples: Vec<[usize; 3]>,
    pub h_offset: usize,
    pub normals: &'a [Vec3],
}

impl Term for SeamFair<'_> {
    fn name(&self) -> &str {
        "fair_seams"
    }

    fn eval(&self, x: &[f64], out: &mut Rows) {
        let o = self.h_offset;
        for t in &self.triples {
            let (na, nb, nc) = (self.normals[t[0]], self.normals[t[1]], self.normals[t[2]]);
            let (ha, hb, hc) = (x[o + t[0]], x[o + t[1]], x[o + t[2]]);
            for d in 0..3 {
                out.push(
                    ha * na[d] - 2.0 * hb * nb[d] + hc * nc[d],
                    &[
                        (o + t[0], na[d]),
                        (o + t[1], -2.0 * nb[d]),
                        (o + t[2], nc[d]),
                    ],
                );
            }
        }
    }
}

/// `Σ h_u²` over the listed union vertices: the design side's distance to
/// the design surface to first order.
pub struct Offsets {
    pub vertices: Vec<usize>,
    pub h_offset: usize,
}

impl Term for Offsets {
    fn name(&self) -> &str {
        "close_panel"
    }

    fn eval(&self, x: &[f64], out: &mut Rows) {
        for &u in &self.vertices {
            let v = self.h_offset + u;
            out.push(x[v], &[(v, 1.0)]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::isometry::terms::iso::IsoTerm;
    use crate::lsq::jacobian_fd_error;

    #[test]
    fn jacobians() {
        // A 3 × 3 panel whose vertices are union vertices 1..10 of 12.
        let base: Vec<Vec3> = (0..12)
            .map(|k| Vec3::new(k as f64 * 0.3, (k % 4) as f64 * 0.2, 0.05 * k as f64))
            .collect();
        let normals: Vec<Vec3> = (0..12)
            .map(|k| Vec3::new(0.1 * k as f64, 0.2, 1.0).normalize())
            .collect();
        let union: Vec<usize> = (1..10).collect();
        let iso = IsoTerm::between(3, 3, 27, 0);
        let view = PanelView {
            inner: &iso,
            mp_offset: 5,
            h_offset: 32,
            union: &union,
            base: &base,
            normals: &normals,
            name: "iso".into(),
        };
        let x: Vec<f64> = (0..44).map(|k| ((k * 7919) % 13) as f64 * 0.07).collect();
        assert!(jacobian_fd_error(&view, &x, 1e-6) < 1e-7);
        let fair = SeamFair {
            triples: vec![[0, 1, 2], [3, 7, 11]],
            h_offset: 32,
            normals: &normals,
        };
        assert!(jacobian_fd_error(&fair, &x, 1e-6) < 1e-9);
        let off = Offsets {
            vertices: vec![2, 5],
            h_offset: 32,
        };
        assert!(jacobian_fd_error(&off, &x, 1e-6) < 1e-9);
    }
}
