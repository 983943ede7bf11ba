//! The joint step's own terms (paper §5.1.1, last step): the two terms on
//! the union of the window's design-side panels. (Each panel's two-mesh
//! terms see the window's shared offsets through
//! [`crate::registration::along_normals::AlongNormals`].)
//!
//! In: the window's variable vector `x = [M'_0 | M'_1 | … | h]` — each
//! on-mold panel's coordinates, then one normal offset `h_u` per vertex of
//! the union grid of the design side, `M = M₀ + h·n` (seam vertices once).
//! Out: residuals and Jacobian rows over `x`:
//! - [`SeamFair`]: fairness (3) of the displacement `h·n` over the triples
//!   of the union grid — those straddling a seam are what removes a kink;
//! - [`Offsets`]: `E_close^panel` of `M` to first order, `Σ h_u²` (`M`
//!   moves along the design normals at its design foot points).

use crate::lsq::{Rows, Term};
use crate::Vec3;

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
    use crate::lsq::jacobian_fd_error;

    #[test]
    fn jacobians() {
        let normals: Vec<Vec3> = (0..12)
            .map(|k| Vec3::new(0.1 * k as f64, 0.2, 1.0).normalize())
            .collect();
        let x: Vec<f64> = (0..44).map(|k| ((k * 7919) % 13) as f64 * 0.07).collect();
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
