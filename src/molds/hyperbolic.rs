//! The pseudosphere as the hyperbolic upper half-plane, and its isometries
//! (Minding's theorem made explicit; paper §5.1.1, "construction of molds";
//! `docs/design.md`, "Geometry facts").
//!
//! In: points of the pseudosphere of scale `a` in canonical position (upper
//! nappe `y ≥ 0`, see [`super::pseudosphere`]), or slightly off it.
//! Out: their half-plane coordinates `z = X + iY` with `X = φ` and
//! `Y = cosh t ≥ 1`, in which the surface metric `a²(tanh² t dt² + sech² t
//! dφ²)` is `a²(dX² + dY²)/Y²`, the Poincaré half-plane metric scaled by
//! `a²`. Every orientation-preserving isometry of the half-plane is a Möbius
//! map `z ↦ (αz + β)/(γz + δ)` with real coefficients and `αδ − βγ = 1`
//! ([`Mobius`]); carried to the surface ([`move_points`]) it bends a piece
//! of the pseudosphere isometrically onto another piece of it, which is how
//! every panel of one negative mold is moved onto one common piece.
//!
//! The chart covers the part `Y > 1` of the universal cover: `X` is an
//! angle, so a moved piece must not span `2π` in `X` (it would wrap around
//! the axis and overlap itself), and its image must stay above the rim
//! `Y = 1` (the cuspidal edge, beyond which the surface does not exist).
//! Both are refused as errors. Reflections (`z ↦ −z̄`) are isometries too,
//! but they would flip a blank over: never used.
//!
//! A point off the surface is carried by its closest foot, its signed normal
//! offset kept (the on-mold panel's vertices lie within ~1e-9 of the mold).

use super::pseudosphere;
use crate::error::{Error, Result};
use crate::Vec3;

/// A point `X + iY` of the upper half-plane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HalfPlane {
    pub x: f64,
    pub y: f64,
}

impl HalfPlane {
    pub fn new(x: f64, y: f64) -> Self {
        HalfPlane { x, y }
    }
}

/// Complex product and quotient on `(re, im)` pairs.
fn mul(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0)
}

fn div(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    let n = b.0 * b.0 + b.1 * b.1;
    ((a.0 * b.0 + a.1 * b.1) / n, (a.1 * b.0 - a.0 * b.1) / n)
}

/// Hyperbolic distance (unit curvature) between two half-plane points:
/// `cosh d = 1 + |z₁ − z₂|² / (2 Y₁ Y₂)`.
pub fn distance(p: HalfPlane, q: HalfPlane) -> f64 {
    let d2 = (p.x - q.x).powi(2) + (p.y - q.y).powi(2);
    (1.0 + d2 / (2.0 * p.y * q.y)).acosh()
}

/// An orientation-preserving isometry of the half-plane,
/// `z ↦ (αz + β)/(γz + δ)`, `α, β, γ, δ` real, `αδ − βγ = 1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mobius {
    pub alpha: f64,
    pub beta: f64,
    pub gamma: f64,
    pub delta: f64,
}

impl Mobius {
    pub fn identity() -> Self {
        Mobius {
            alpha: 1.0,
            beta: 0.0,
            gamma: 0.0,
            delta: 1.0,
        }
    }

    /// The map taking `i` to `w` without turning: `z ↦ Re w + Im w · z`.
    fn from_i(w: HalfPlane) -> Self {
        let s = w.y.sqrt();
        Mobius {
            alpha: s,
            beta: w.x / s,
            gamma: 0.0,
            delta: 1.0 / s,
        }
    }

    /// The dilation `z ↦ λz` (`λ > 0`): a hyperbolic translation along the
    /// geodesic `X = 0`, moving a piece straight up (away from the rim).
    pub fn dilation(lambda: f64) -> Self {
        let s = lambda.sqrt();
        Mobius {
            alpha: s,
            beta: 0.0,
            gamma: 0.0,
            delta: 1.0 / s,
        }
    }

    /// The isometry taking `from` to `to` as `z ↦ Re to + (Im to / Im from)
    /// (z − Re from)`: at `from` its derivative is real and positive, so
    /// directions in the chart are kept.
    pub fn moving(from: HalfPlane, to: HalfPlane) -> Self {
        Mobius::from_i(to).then_after(&Mobius::from_i(from).inverse())
    }

    /// The rotation by `theta` (counter-clockwise in the `(X, Y)` chart)
    /// about `centre`.
    pub fn rotation(centre: HalfPlane, theta: f64) -> Self {
        let (s, c) = (0.5 * theta).sin_cos();
        let about_i = Mobius {
            alpha: c,
            beta: s,
            gamma: -s,
            delta: c,
        };
        let m = Mobius::from_i(centre);
        m.then_after(&about_i).then_after(&m.inverse())
    }

    pub fn inverse(&self) -> Self {
        Mobius {
            alpha: self.delta,
            beta: -self.beta,
            gamma: -self.gamma,
            delta: self.alpha,
        }
    }

    /// `self ∘ first`: apply `first`, then `self`.
    pub fn then_after(&self, first: &Mobius) -> Self {
        Mobius {
            alpha: self.alpha * first.alpha + self.beta * first.gamma,
            beta: self.alpha * first.beta + self.beta * first.delta,
            gamma: self.gamma * first.alpha + self.delta * first.gamma,
            delta: self.gamma * first.beta + self.delta * first.delta,
        }
    }

    pub fn apply(&self, z: HalfPlane) -> HalfPlane {
        let num = (self.alpha * z.x + self.beta, self.alpha * z.y);
        let den = (self.gamma * z.x + self.delta, self.gamma * z.y);
        let (x, y) = div(num, den);
        HalfPlane { x, y }
    }

    /// The complex derivative `1/(γz + δ)²` at `z` as `(re, im)`: the map's
    /// differential is multiplication by it (a rotation and a scaling by
    /// `Im f(z) / Im z`, which the metric's `1/Y²` undoes).
    pub fn derivative(&self, z: HalfPlane) -> (f64, f64) {
        let den = (self.gamma * z.x + self.delta, self.gamma * z.y);
        div((1.0, 0.0), mul(den, den))
    }
}

/// A point near the upper nappe: half-plane coordinates of its closest
/// foot and its signed normal offset (model units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChartPoint {
    pub z: HalfPlane,
    pub offset: f64,
}

/// Half-plane coordinates of a canonical point `q` of (or near) the upper
/// nappe of the pseudosphere of scale `scale`; `X` is the angle `φ` taken
/// on the branch nearest `x_ref` (so a piece gets continuous coordinates).
pub fn to_chart(scale: f64, q: &Vec3, x_ref: f64) -> ChartPoint {
    let f = pseudosphere::closest(scale, q);
    let r = (f.point.x * f.point.x + f.point.z * f.point.z).sqrt();
    let phi = f.point.z.atan2(f.point.x);
    let tau = std::f64::consts::TAU;
    let x = x_ref + (phi - x_ref + std::f64::consts::PI).rem_euclid(tau) - std::f64::consts::PI;
    // r = a sech t, so Y = cosh t = a / r (the rim foot gives Y = 1).
    let y = if r > 0.0 {
        (scale / r).max(1.0)
    } else {
        f64::INFINITY
    };
    ChartPoint {
        z: HalfPlane { x, y },
        offset: f.signed_distance,
    }
}

/// The canonical point of chart coordinates `c` (inverse of [`to_chart`]):
/// the surface point at `(X, Y)` moved by the offset along the normal.
pub fn from_chart(scale: f64, c: &ChartPoint) -> Vec3 {
    let y = c.z.y.max(1.0);
    let t = y.acosh();
    pseudosphere::point(scale, t, c.z.x) + pseudosphere::normal(t, c.z.x) * c.offset
}

/// `(∂P/∂X, ∂P/∂Y)` of the surface point `P(X, Y)`: orthogonal, both of
/// length `a / Y` (the chart is conformal).
pub fn tangents(scale: f64, z: HalfPlane) -> (Vec3, Vec3) {
    let (a, x, y) = (scale, z.x, z.y);
    let (s, c) = x.sin_cos();
    let root = (y * y - 1.0).max(0.0).sqrt();
    let dx = Vec3::new(-a / y * s, 0.0, a / y * c);
    let dy = Vec3::new(-a / (y * y) * c, a * root / (y * y), -a / (y * y) * s);
    (dx, dy)
}

/// Carry canonical points of the upper nappe by the surface isometry of `m`
/// (see module docs); `x_ref` picks the branch of `φ` (e.g. the piece's
/// centre). Refuses an image that reaches the rim (`Y < 1`) or spans `2π`
/// about the axis.
pub fn move_points(scale: f64, pts: &[Vec3], m: &Mobius, x_ref: f64) -> Result<Vec<Vec3>> {
    let moved: Vec<ChartPoint> = pts
        .iter()
        .map(|q| {
            let c = to_chart(scale, q, x_ref);
            ChartPoint {
                z: m.apply(c.z),
                offset: c.offset,
            }
        })
        .collect();
    check_image(&moved)?;
    Ok(moved.iter().map(|c| from_chart(scale, c)).collect())
}

/// The image of a move must lie above the rim and not wrap around the axis.
pub fn check_image(pts: &[ChartPoint]) -> Result<()> {
    let (mut lo, mut hi, mut ymin) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY);
    for c in pts {
        lo = lo.min(c.z.x);
        hi = hi.max(c.z.x);
        ymin = ymin.min(c.z.y);
    }
    if !(ymin.is_finite() && lo.is_finite() && hi.is_finite()) {
        return Err(Error::Numerical(
            "the hyperbolic move of a pseudosphere panel gave non-finite coordinates".into(),
        ));
    }
    if ymin < 1.0 {
        return Err(Error::Numerical(format!(
            "the hyperbolic move would take a pseudosphere panel across the rim \
             (cosh t = {ymin:.6} < 1), where the surface ends"
        )));
    }
    if hi - lo >= std::f64::consts::TAU {
        return Err(Error::Numerical(format!(
            "the hyperbolic move would wrap a pseudosphere panel around the axis \
             ({:.0}° about it)",
            (hi - lo).to_degrees()
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample_move() -> Mobius {
        let to = HalfPlane::new(0.0, std::f64::consts::SQRT_2);
        Mobius::rotation(to, 0.7).then_after(&Mobius::moving(HalfPlane::new(0.4, 1.2), to))
    }

    /// The first fundamental form of the moved surface, `Jᵀ J` with
    /// `J = DP(f(z)) · Df(z)`, equals that of the surface at `z`.
    #[test]
    fn the_move_preserves_the_metric() {
        let (a, m) = (8.0, sample_move());
        for &(x, y) in &[(0.3, 1.1), (0.45, 1.25), (-0.2, 1.6), (0.5, 3.0)] {
            let z = HalfPlane::new(x, y);
            let (px, py) = tangents(a, z);
            let g0 = [px.dot(&px), px.dot(&py), py.dot(&py)];
            let (re, im) = m.derivative(z);
            let (qx, qy) = tangents(a, m.apply(z));
            // Df: ∂X ↦ (re, im), ∂Y ↦ (−im, re) in the chart.
            let jx = qx * re + qy * im;
            let jy = qx * (-im) + qy * re;
            let g1 = [jx.dot(&jx), jx.dot(&jy), jy.dot(&jy)];
            let scale = g0[0];
            for k in 0..3 {
                assert!(
                    (g1[k] - g0[k]).abs() <= 1e-12 * scale,
                    "z = {z:?}: {g0:?} vs {g1:?}"
                );
            }
        }
    }

    #[test]
    fn maps_compose_and_invert() {
        let z = HalfPlane::new(0.2, 1.3);
        let (p, q, r) = (
            HalfPlane::new(0.1, 1.5),
            HalfPlane::new(-0.3, 2.0),
            HalfPlane::new(0.0, 1.2),
        );
        let two = Mobius::moving(q, r).then_after(&Mobius::moving(p, q));
        let one = Mobius::moving(p, r);
        let (a, b) = (two.apply(z), one.apply(z));
        assert!((a.x - b.x).abs() < 1e-14 && (a.y - b.y).abs() < 1e-14);
        let rot = Mobius::rotation(q, 0.4).then_after(&Mobius::rotation(q, 0.9));
        let (a, b) = (rot.apply(z), Mobius::rotation(q, 1.3).apply(z));
        assert!((a.x - b.x).abs() < 1e-14 && (a.y - b.y).abs() < 1e-14);
        let back = sample_move().inverse().then_after(&sample_move()).apply(z);
        assert!((back.x - z.x).abs() < 1e-14 && (back.y - z.y).abs() < 1e-14);
        // Distances are kept, the centre of a rotation stays put.
        let m = sample_move();
        let d0 = distance(p, z);
        assert!((distance(m.apply(p), m.apply(z)) - d0).abs() < 1e-13);
        let c = Mobius::rotation(q, 2.0).apply(q);
        assert!((c.x - q.x).abs() < 1e-15 && (c.y - q.y).abs() < 1e-15);
        // A positive angle turns +X towards +Y.
        let (re, im) = Mobius::rotation(q, 0.5).derivative(q);
        assert!((im.atan2(re) - 0.5).abs() < 1e-14);
    }

    #[test]
    fn chart_round_trips_points_off_the_surface() {
        let a = 8.0;
        for &(t, phi, d) in &[(0.5, 0.1, 0.0), (0.7, -0.15, 1e-3), (1.4, 2.9, -2e-3)] {
            let q = pseudosphere::point(a, t, phi) + pseudosphere::normal(t, phi) * d;
            let c = to_chart(a, &q, 0.0);
            assert!((c.z.x - phi).abs() < 1e-12 && (c.z.y - t.cosh()).abs() < 1e-10);
            assert!((c.offset - d).abs() < 1e-11);
            assert!((from_chart(a, &c) - q).norm() < 1e-10);
        }
        // The branch of φ nearest the reference.
        let q = pseudosphere::point(a, 0.6, 3.1);
        assert!((to_chart(a, &q, -3.0).z.x - (3.1 - std::f64::consts::TAU)).abs() < 1e-12);
    }

    /// A 32×32 grid of the exact piece a = 8, t ∈ [0.5, 0.7], |φ| ≤ 0.15,
    /// moved to sinh t = 1: its vertices stay on the surface and its chord
    /// lengths change only by the chords' second-order difference from arcs.
    #[test]
    fn chords_of_a_moved_grid_barely_change() {
        let a = 8.0;
        let n = 32;
        let pts: Vec<Vec3> = (0..n * n)
            .map(|k| {
                let (i, j) = (k / n, k % n);
                let t = 0.5 + 0.2 * i as f64 / (n - 1) as f64;
                let phi = -0.15 + 0.3 * j as f64 / (n - 1) as f64;
                pseudosphere::point(a, t, phi)
            })
            .collect();
        let from = HalfPlane::new(0.0, 0.6f64.cosh());
        let to = HalfPlane::new(0.0, std::f64::consts::SQRT_2);
        let m = Mobius::moving(from, to);
        let moved = move_points(a, &pts, &m, 0.0).unwrap();
        let mut worst = 0.0f64;
        for k in 0..n * n {
            let (i, j) = (k / n, k % n);
            assert!(pseudosphere::closest(a, &moved[k]).signed_distance.abs() < 1e-12);
            for (di, dj) in [(0, 1), (1, 0)] {
                if i + di < n && j + dj < n {
                    let l = k + di * n + dj;
                    let l0 = (pts[k] - pts[l]).norm();
                    let l1 = (moved[k] - moved[l]).norm();
                    worst = worst.max((l1 - l0).abs() / l0);
                }
            }
        }
        assert!(
            worst > 1e-9 && worst < 5e-6,
            "relative chord change {worst:e}"
        );
    }

    #[test]
    fn moves_across_the_rim_or_around_the_axis_are_refused() {
        let a = 1.0;
        let pts = [
            pseudosphere::point(a, 0.3, 0.0),
            pseudosphere::point(a, 0.4, 0.1),
        ];
        let down = Mobius::dilation(0.8);
        let e = move_points(a, &pts, &down, 0.0).unwrap_err();
        assert!(e.to_string().contains("rim"), "{e}");
        let wide = [
            pseudosphere::point(a, 3.0, -0.2),
            pseudosphere::point(a, 3.0, 0.2),
        ];
        let e = move_points(a, &wide, &Mobius::dilation(20.0), 0.0).unwrap_err();
        assert!(e.to_string().contains("axis"), "{e}");
    }
}
