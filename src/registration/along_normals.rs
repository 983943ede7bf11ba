//! The design side moving along fixed normals, `M = M₀ + h·n` (the
//! registration with the design side free, §5.1.1; `docs/design.md`,
//! "Registration"): one offset per design vertex instead of three
//! coordinates. Tangential moves of `M` would only reparametrize the same
//! piece of design surface.
//!
//! In: a term over one panel's `[M' | M]` (`M'` at 0, `M` at `3n`: the
//! two-mesh terms of the local registration), where that panel's `M'` and
//! offsets live in the solver's `x`, and the design vertices `M₀` with
//! their normals. Out: the inner term's residuals, its Jacobian columns of
//! `M` mapped onto the offsets (`∂r/∂h = ⟨∂r/∂v, n⟩`). The local step has
//! one panel (`x = [M' | h]`); the joint seam step a window of panels whose
//! seam vertices share their offsets (`x = [M'_0 | … | h]`).

use crate::lsq::{Rows, Term};
use crate::Vec3;

/// [`Term`] on `[M' | M₀ + h·n]` of one panel.
pub struct AlongNormals<'a> {
    pub inner: &'a dyn Term,
    /// Where this panel's `M'` starts in `x`.
    pub mp_offset: usize,
    /// Where the offsets start in `x`.
    pub h_offset: usize,
    /// Panel vertex → offset (and design vertex) index.
    pub index: &'a [usize],
    /// Design vertices `M₀` and their normals, by offset index.
    pub base: &'a [Vec3],
    pub normals: &'a [Vec3],
}

/// `M₀ + h·n`, vertex by vertex.
pub fn moved(base: &[Vec3], normals: &[Vec3], h: &[f64]) -> Vec<Vec3> {
    base.iter()
        .zip(normals)
        .zip(h)
        .map(|((p, n), h)| p + n * *h)
        .collect()
}

impl Term for AlongNormals<'_> {
    fn name(&self) -> &str {
        self.inner.name()
    }

    fn eval(&self, x: &[f64], out: &mut Rows) {
        let n = self.index.len();
        let mut local = Vec::with_capacity(6 * n);
        local.extend_from_slice(&x[self.mp_offset..self.mp_offset + 3 * n]);
        for &u in self.index {
            let p = self.base[u] + self.normals[u] * x[self.h_offset + u];
            local.extend_from_slice(&[p.x, p.y, p.z]);
        }
        let first = out.cols.len();
        self.inner.eval(&local, out);
        for e in first..out.cols.len() {
            let c = out.cols[e];
            if c < 3 * n {
                out.cols[e] = self.mp_offset + c;
            } else {
                let (k, d) = ((c - 3 * n) / 3, (c - 3 * n) % 3);
                let u = self.index[k];
                out.cols[e] = self.h_offset + u;
                out.vals[e] *= self.normals[u][d];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::isometry::terms::iso::IsoTerm;
    use crate::lsq::jacobian_fd_error;

    #[test]
    fn jacobian() {
        // A 3 × 3 panel whose vertices are offsets 1..10 of 12.
        let base: Vec<Vec3> = (0..12)
            .map(|k| Vec3::new(k as f64 * 0.3, (k % 4) as f64 * 0.2, 0.05 * k as f64))
            .collect();
        let normals: Vec<Vec3> = (0..12)
            .map(|k| Vec3::new(0.1 * k as f64, 0.2, 1.0).normalize())
            .collect();
        let index: Vec<usize> = (1..10).collect();
        let iso = IsoTerm::between(3, 3, 27, 0);
        let t = AlongNormals {
            inner: &iso,
            mp_offset: 5,
            h_offset: 32,
            index: &index,
            base: &base,
            normals: &normals,
        };
        let x: Vec<f64> = (0..44).map(|k| ((k * 7919) % 13) as f64 * 0.07).collect();
        assert!(jacobian_fd_error(&t, &x, 1e-6) < 1e-7);
    }
}
