//! Principal axes of a point set (PCA): the centroid and the eigenvectors of
//! the covariance, ordered by decreasing variance.
//!
//! In: points. Out: [`PrincipalAxes`]. Every best-fit plane of the tool is
//! read from it — the plane mold's global placement (paper §5.1.1, "we use PCA
//! to fit a plane"), the flattening's starting projection and the report's
//! top view — with `axes[2]` as the normal. Eigenvector signs are those of
//! nalgebra's solver; callers orient them.

use crate::Vec3;
use nalgebra::{Matrix3, SymmetricEigen};

#[derive(Clone, Copy, Debug)]
pub struct PrincipalAxes {
    pub centroid: Vec3,
    /// Unit axes, largest variance first: `axes[2]` is a best-fit plane's normal.
    pub axes: [Vec3; 3],
    pub variances: [f64; 3],
}

/// Iteration bound of the eigen-solver.
pub(crate) const MAX_SWEEPS: usize = 1000;

/// PCA of `pts` (an empty slice gives a centroid at the origin; a
/// non-finite covariance gives the coordinate axes).
pub fn principal_axes(pts: &[Vec3]) -> PrincipalAxes {
    let centroid = pts.iter().sum::<Vec3>() / pts.len().max(1) as f64;
    let mut cov = Matrix3::zeros();
    for p in pts {
        let d = p - centroid;
        cov += d * d.transpose();
    }
    // Bounded iterations: a non-finite covariance (overflowing coordinates)
    // never converges, and nalgebra's unbounded solver would loop forever;
    // a 3 × 3 solve converges in a handful of sweeps.
    let eig = SymmetricEigen::try_new(cov, f64::EPSILON, MAX_SWEEPS).filter(|e| {
        e.eigenvalues.iter().all(|x| x.is_finite()) && e.eigenvectors.iter().all(|x| x.is_finite())
    });
    let Some(eig) = eig else {
        return PrincipalAxes {
            centroid,
            axes: [Vec3::x(), Vec3::y(), Vec3::z()],
            variances: [cov[(0, 0)], cov[(1, 1)], cov[(2, 2)]],
        };
    };
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    PrincipalAxes {
        centroid,
        axes: order.map(|k| eig.eigenvectors.column(k).into_owned()),
        variances: order.map(|k| eig.eigenvalues[k]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_of_a_flat_ellipse_order_by_spread() {
        let pts: Vec<Vec3> = (0..36)
            .map(|k| {
                let t = k as f64 * std::f64::consts::TAU / 36.0;
                Vec3::new(3.0 * t.cos(), t.sin(), 0.0) + Vec3::new(1.0, 2.0, 5.0)
            })
            .collect();
        let pa = principal_axes(&pts);
        assert!((pa.centroid - Vec3::new(1.0, 2.0, 5.0)).norm() < 1e-12);
        assert!(pa.axes[0].x.abs() > 1.0 - 1e-12);
        assert!(pa.axes[1].y.abs() > 1.0 - 1e-12);
        assert!(pa.axes[2].z.abs() > 1.0 - 1e-12);
        assert!(pa.variances[2].abs() < 1e-12);
    }
}
