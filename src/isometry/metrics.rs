//! Isometry error measures between two grids of the same size.
//!
//! In: `M` and `M'`. Out: `l_err = ‖L' − L‖ / ‖L‖` over the edge-length
//! vectors (`Grid::edges` order; the paper's L-err, Fig. 17) and
//! `diag_err`, the largest relative length error of a face diagonal — the
//! quantities E_iso (1) actually constrains, so it is the sharper measure.

use crate::mesh::Grid;

fn check(m: &Grid, mp: &Grid) {
    assert_eq!(
        (m.rows, m.cols),
        (mp.rows, mp.cols),
        "isometry metrics need grids of the same size"
    );
}

/// `‖L' − L‖ / ‖L‖` of the edge lengths.
pub fn l_err(m: &Grid, mp: &Grid) -> f64 {
    check(m, mp);
    let (mut num, mut den) = (0.0, 0.0);
    for (a, b) in m.edges() {
        let l = (m.pts[a] - m.pts[b]).norm();
        let lp = (mp.pts[a] - mp.pts[b]).norm();
        num += (lp - l) * (lp - l);
        den += l * l;
    }
    if den > 0.0 {
        (num / den).sqrt()
    } else {
        0.0
    }
}

/// Largest `|d' − d| / d` over both diagonals of every face.
pub fn diag_err(m: &Grid, mp: &Grid) -> f64 {
    check(m, mp);
    let mut worst = 0.0f64;
    for f in m.faces() {
        for (a, b) in [(f[0], f[2]), (f[1], f[3])] {
            let d = (m.pts[a] - m.pts[b]).norm();
            let dp = (mp.pts[a] - mp.pts[b]).norm();
            if d > 0.0 {
                worst = worst.max((dp - d).abs() / d);
            }
        }
    }
    worst
}

/// Largest absolute difference of the angle between the face diagonals, in
/// radians (the third invariant of (1)).
pub fn diag_angle_err(m: &Grid, mp: &Grid) -> f64 {
    check(m, mp);
    let ang = |g: &Grid, f: [usize; 4]| {
        let a = g.pts[f[0]] - g.pts[f[2]];
        let b = g.pts[f[1]] - g.pts[f[3]];
        a.angle(&b)
    };
    m.faces()
        .into_iter()
        .map(|f| (ang(m, f) - ang(mp, f)).abs())
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Vec3;

    #[test]
    fn rigid_motion_has_zero_error_and_scaling_does_not() {
        let g = Grid::from_fn(5, 6, (0.0, 1.0), (0.0, 2.0), |u, v| {
            Vec3::new(u, v, u * v * 0.3)
        });
        let r = nalgebra::Rotation3::from_euler_angles(0.3, -0.2, 1.1);
        let h = g.map(|p| r * p + Vec3::new(1.0, 2.0, 3.0));
        assert!(l_err(&g, &h) < 1e-14);
        assert!(diag_err(&g, &h) < 1e-14);
        assert!(diag_angle_err(&g, &h) < 1e-7);
        let s = g.map(|p| p * 1.01);
        assert!((l_err(&g, &s) - 0.01).abs() < 1e-12);
        assert!((diag_err(&g, &s) - 0.01).abs() < 1e-12);
    }
}
