//! The pseudosphere mold of scale `a` (Gaussian curvature `−1/a²`) about the
//! `y` axis, both nappes: meridian `r(t) = a sech t`, `y(t) = ±a (t − tanh t)`,
//! `t ≥ 0`, rim circle `r = a` at `t = 0` (`docs/design.md`, "Geometry facts").
//!
//! Closest point: by rotational symmetry the foot lies in the meridian plane
//! of the query `q`, so the 3-D problem is the 1-D one of the closest point
//! on the tractrix to `(ρ, h) = (√(x²+z²), |y|)`. Along the meridian the
//! unit tangent is `T = (−sech t, tanh t)` and `½ d/dt |c(t) − q|² =
//! a tanh t · g(t)` with
//!
//! `g(t) = ρ sech t + (a t − h) tanh t − a`,
//!
//! and at every root of `g`, `g' = (a − ρ sech t) / tanh t`. Hence for
//! `ρ < a` (inside the rim cylinder) `g` has exactly one root, a minimum;
//! for `ρ ≥ a` roots beyond `t* = acosh(ρ/a)` are minima, those before are
//! maxima, at most one of each, and the minimum competes with the rim
//! `t = 0` (the cuspidal edge). Each root is found by a safeguarded Newton
//! iteration (Newton inside a sign bracket, bisection when Newton leaves it
//! or stalls), which is exact near the rim (`t → 0`) and near the axis
//! (`t → ∞`, where the meridian becomes vertical).

use super::MoldFoot;
use crate::Vec3;

/// Meridian point `(r, y)` of the upper nappe at parameter `t ≥ 0`.
pub fn meridian(scale: f64, t: f64) -> (f64, f64) {
    (scale / t.cosh(), scale * (t - t.tanh()))
}

/// Surface point of the upper (`y ≥ 0`) nappe at meridian parameter `t` and
/// angle `phi` about the axis (`phi = 0` in the `x`-`y` half-plane `x > 0`).
pub fn point(scale: f64, t: f64, phi: f64) -> Vec3 {
    let (r, y) = meridian(scale, t);
    Vec3::new(r * phi.cos(), y, r * phi.sin())
}

/// Outward unit normal of the upper nappe at `(t, phi)`.
pub fn normal(t: f64, phi: f64) -> Vec3 {
    let (th, sh) = (t.tanh(), 1.0 / t.cosh());
    Vec3::new(th * phi.cos(), sh, th * phi.sin())
}

/// Principal curvatures `(k_meridian, k_parallel)` at `t` for the outward
/// normal: `1/(a sinh t)` and `−sinh t / a`; their product is `−1/a²`.
pub fn principal_curvatures(scale: f64, t: f64) -> (f64, f64) {
    let s = t.sinh();
    (1.0 / (scale * s), -s / scale)
}

/// Meridian parameter where `|k_parallel / k_meridian| = sinh² t = ratio`.
pub fn t_for_ratio(ratio: f64) -> f64 {
    ratio.abs().sqrt().asinh()
}

/// Where the closest meridian point lies.
#[derive(Clone, Copy, Debug, PartialEq)]
enum MeridianFoot {
    /// On the cuspidal rim `t = 0`.
    Rim,
    /// At an interior meridian parameter `t > 0`.
    Interior(f64),
}

/// Closest point on the pseudosphere of scale `scale` in canonical position.
/// Points on the axis are equidistant from a whole parallel; they are sent
/// to the half-plane `phi = 0`.
pub fn closest(scale: f64, q: &Vec3) -> MoldFoot {
    let a = scale;
    let rho = (q.x * q.x + q.z * q.z).sqrt();
    let side = if q.y < 0.0 { -1.0 } else { 1.0 };
    let h = q.y.abs();
    let e = if rho > 0.0 {
        Vec3::new(q.x / rho, 0.0, q.z / rho)
    } else {
        Vec3::x()
    };
    let y_axis = Vec3::y();
    match meridian_foot(a, rho, h) {
        MeridianFoot::Rim => {
            let point = e * a;
            let d = q - point;
            let dist = d.norm();
            // The rim is a cuspidal edge: the distance direction is the only normal.
            let normal = if dist > 0.0 { d / dist } else { y_axis * side };
            MoldFoot {
                point,
                normal,
                signed_distance: dist,
            }
        }
        MeridianFoot::Interior(t) => {
            let (r, y) = meridian(a, t);
            let point = e * r + y_axis * (side * y);
            let normal = e * t.tanh() + y_axis * (side / t.cosh());
            MoldFoot {
                point,
                normal,
                signed_distance: (q - point).dot(&normal),
            }
        }
    }
}

/// The closest meridian point to `(rho, h)`, `h ≥ 0` (see module docs).
fn meridian_foot(a: f64, rho: f64, h: f64) -> MeridianFoot {
    // g > 0 beyond hi: there (a t − h) ≥ 2a and tanh t ≥ tanh 2.
    let hi = h / a + 2.0;
    // Two start points, each exact for points on the surface: the meridian
    // point at the same height (good where the meridian is steep, near the
    // axis) and at the same radius (good where it is flat, near the rim).
    let at_height = {
        // y(t) ≈ a t³/3 near the rim, ≈ a (t − 1) far up.
        let c = (3.0 * h / a).cbrt();
        if c < 1.5 {
            c
        } else {
            h / a + 1.0
        }
    };
    let (lo, guess) = if rho < a {
        let at_radius = (a / rho.max(a * 1e-300)).acosh();
        (0.0, better_guess(a, rho, h, at_height, at_radius))
    } else {
        let t_star = (rho / a).acosh();
        if h <= a * t_star {
            return MeridianFoot::Rim;
        }
        (t_star, at_height.max(t_star))
    };
    let t = root(a, rho, h, lo, hi, guess);
    if rho < a {
        return MeridianFoot::Interior(t);
    }
    let d_rim = (rho - a).powi(2) + h * h;
    let (r, y) = meridian(a, t);
    let d_t = (r - rho).powi(2) + (y - h).powi(2);
    if d_t <= d_rim {
        MeridianFoot::Interior(t)
    } else {
        MeridianFoot::Rim
    }
}

/// Of two start points, the one where `|g|` is smaller.
fn better_guess(a: f64, rho: f64, h: f64, t1: f64, t2: f64) -> f64 {
    let g1 = g_and_dg(a, rho, h, t1).0.abs();
    let g2 = g_and_dg(a, rho, h, t2).0.abs();
    if g1 <= g2 {
        t1
    } else {
        t2
    }
}

/// `g(t)` and `g'(t)` of the module docs.
#[inline]
fn g_and_dg(a: f64, rho: f64, h: f64, t: f64) -> (f64, f64) {
    let sech = 1.0 / t.cosh();
    let tanh = t.tanh();
    let lin = a * t - h;
    let g = rho * sech + lin * tanh - a;
    let dg = (a - rho * sech) * tanh + lin * sech * sech;
    (g, dg)
}

/// The upward root of `g` in `[lo, hi]`, where `g(lo) ≤ 0 < g(hi)`:
/// Newton from `guess`, falling back to bisection whenever the Newton step
/// leaves the bracket or does not halve the step before it.
fn root(a: f64, rho: f64, h: f64, mut lo: f64, mut hi: f64, guess: f64) -> f64 {
    let mut t = if guess > lo && guess < hi {
        guess
    } else {
        0.5 * (lo + hi)
    };
    let mut dx_old = hi - lo;
    let mut dx = dx_old;
    let (mut g, mut dg) = g_and_dg(a, rho, h, t);
    for _ in 0..200 {
        if g < 0.0 {
            lo = t;
        } else if g > 0.0 {
            hi = t;
        } else {
            return t;
        }
        let newton_ok = dg > 0.0 && {
            let tn = t - g / dg;
            tn > lo && tn < hi && (2.0 * g).abs() <= (dx_old * dg).abs()
        };
        dx_old = dx;
        if newton_ok {
            dx = g / dg;
            t -= dx;
        } else {
            dx = 0.5 * (hi - lo);
            t = lo + dx;
        }
        if dx.abs() <= 4.0 * f64::EPSILON * t.max(1e-3) || hi - lo <= f64::EPSILON * hi {
            return t;
        }
        (g, dg) = g_and_dg(a, rho, h, t);
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn curvature_product_is_minus_one_over_a_squared() {
        for &t in &[0.1, 0.7, 2.0, 5.0] {
            let (km, kp) = principal_curvatures(2.0, t);
            assert!((km * kp + 0.25).abs() < 1e-14);
            assert!((t_for_ratio((kp / km).abs()) - t).abs() < 1e-12);
        }
    }

    #[test]
    fn points_on_the_surface_are_their_own_feet() {
        for &t in &[1e-3, 0.05, 0.5, 1.5, 4.0, 12.0] {
            for &phi in &[0.0, 1.0, -2.5] {
                let p = point(3.0, t, phi);
                let f = closest(3.0, &p);
                assert!((f.point - p).norm() < 1e-11 * (1.0 + p.norm()), "t={t}");
                assert!(f.signed_distance.abs() < 1e-11);
                assert!((f.normal - normal(t, phi)).norm() < 1e-6);
            }
        }
    }
}
