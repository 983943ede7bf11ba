//! Closest points on the molds against brute-force dense sampling (paper §5.1.1):
//! plane, sphere and pseudosphere (both nappes, both sides of the surface,
//! near the cuspidal rim and near the axis), under rigid placements.

use isopanel::molds::{pseudosphere, Mold, PlacedMold};
use isopanel::Vec3;
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn random_placement(rng: &mut ChaCha8Rng) -> Isometry3<f64> {
    let axis = Vec3::new(
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
    );
    let rot = UnitQuaternion::from_scaled_axis(axis * 2.0);
    let t = Vec3::new(
        rng.random_range(-5.0..5.0),
        rng.random_range(-5.0..5.0),
        rng.random_range(-5.0..5.0),
    );
    Isometry3::from_parts(Translation3::from(t), rot)
}

/// Brute force over a point cloud: distance and nearest sample.
fn nearest(samples: &[Vec3], p: &Vec3) -> (f64, Vec3) {
    let mut best = (f64::INFINITY, Vec3::zeros());
    for s in samples {
        let d = (s - p).norm_squared();
        if d < best.0 {
            best = (d, *s);
        }
    }
    (best.0.sqrt(), best.1)
}

/// The placed mold's answer must be a point of the surface whose distance is
/// that of the nearest sample, within the sampling resolution, and never
/// more than any sample's.
fn check_against_samples(m: &PlacedMold, samples: &[Vec3], queries: &[Vec3], resolution: f64) {
    for q in queries {
        let f = m.closest(q);
        let (d_brute, foot_brute) = nearest(samples, q);
        let d = (q - f.point).norm();
        assert!(
            d <= d_brute + 1e-12,
            "analytic {d} farther than a sample {d_brute} for {q:?}"
        );
        assert!(
            d_brute - d <= resolution,
            "analytic {d} vs brute {d_brute} for {q:?}"
        );
        assert!((f.signed_distance.abs() - d).abs() < 1e-9 * (1.0 + d));
        assert!((f.normal.norm() - 1.0).abs() < 1e-12);
        // the samples themselves lie on the mold
        assert!(m.closest(&foot_brute).signed_distance.abs() < 1e-9);
    }
}

#[test]
fn plane_closest_points_match_dense_sampling() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let pl = random_placement(&mut rng);
    let m = PlacedMold::new(Mold::Plane, pl);
    let mut samples = Vec::new();
    let n = 801;
    for i in 0..n {
        for j in 0..n {
            let q = Vec3::new(
                -4.0 + 8.0 * i as f64 / (n - 1) as f64,
                -4.0 + 8.0 * j as f64 / (n - 1) as f64,
                0.0,
            );
            samples.push(m.to_world(&q));
        }
    }
    let queries: Vec<Vec3> = (0..40)
        .map(|_| {
            m.to_world(&Vec3::new(
                rng.random_range(-3.0..3.0),
                rng.random_range(-3.0..3.0),
                rng.random_range(-2.0..2.0),
            ))
        })
        .collect();
    check_against_samples(&m, &samples, &queries, 1e-2);
    for q in &queries {
        let f = m.closest(q);
        assert!(((q - f.point).dot(&f.normal) - f.signed_distance).abs() < 1e-12);
        assert!(((q - f.point).cross(&f.normal)).norm() < 1e-12);
    }
}

#[test]
fn sphere_closest_points_match_dense_sampling() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let r = 2.5;
    let m = PlacedMold::new(Mold::Sphere { radius: r }, random_placement(&mut rng));
    // Fibonacci sphere, ~2e6 points: spacing ≈ 6e-3.
    let n = 2_000_000;
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let samples: Vec<Vec3> = (0..n)
        .map(|k| {
            let z = 1.0 - 2.0 * (k as f64 + 0.5) / n as f64;
            let s = (1.0 - z * z).sqrt();
            let phi = golden * k as f64;
            m.to_world(&(Vec3::new(s * phi.cos(), s * phi.sin(), z) * r))
        })
        .collect();
    let mut queries = Vec::new();
    for _ in 0..30 {
        let dir = Vec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        )
        .normalize();
        // inside and outside, from near the centre to far out
        let rad = rng.random_range(0.2..6.0);
        queries.push(m.to_world(&(dir * rad)));
    }
    check_against_samples(&m, &samples, &queries, 2e-3);
    for q in &queries {
        let f = m.closest(q);
        let c = m.to_world(&Vec3::zeros());
        assert!((f.signed_distance - ((q - c).norm() - r)).abs() < 1e-12);
        assert!(((f.point - c).norm() - r).abs() < 1e-12);
    }
}

/// Dense samples of one meridian (both nappes) uniform in arc length
/// `s = a ln cosh t`, up to parameter `t_max`.
fn meridian_samples(a: f64, t_max: f64, n: usize) -> Vec<(f64, f64)> {
    let s_max = a * t_max.cosh().ln();
    let mut out = Vec::with_capacity(2 * n);
    for k in 0..n {
        let s = s_max * k as f64 / (n - 1) as f64;
        let t = (s / a).exp().acosh();
        let (r, y) = pseudosphere::meridian(a, t);
        out.push((r, y));
        out.push((r, -y));
    }
    out
}

#[test]
fn pseudosphere_meridian_closest_points_match_dense_sampling() {
    let a = 2.0;
    let t_max = 9.0;
    let n = 400_000;
    let samples = meridian_samples(a, t_max, n);
    let spacing = a * t_max.cosh().ln() / (n - 1) as f64;

    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut queries: Vec<(f64, f64, &str)> = Vec::new();
    // anywhere in a box around the mold, both nappes, both sides
    for _ in 0..150 {
        queries.push((
            rng.random_range(0.0..3.0 * a),
            rng.random_range(-4.0 * a..4.0 * a),
            "box",
        ));
    }
    // just off the surface along the normal, both sides, rim to axis
    for &t in &[1e-4, 1e-3, 0.02, 0.1, 0.5, 1.0, 2.0, 4.0, 6.0] {
        for &d in &[-0.3, -1e-2, -1e-5, 1e-5, 1e-2, 0.3] {
            let (r, y) = pseudosphere::meridian(a, t);
            let (nr, ny) = (t.tanh(), 1.0 / t.cosh());
            let side = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
            let qr = r + d * a * nr;
            if qr >= 0.0 {
                queries.push((qr, side * (y + d * a * ny), "off-surface"));
            }
        }
    }
    // near the rim: the cuspidal edge, inside, outside, above, below
    for _ in 0..60 {
        queries.push((
            a + rng.random_range(-0.05..0.05) * a,
            rng.random_range(-0.05..0.05) * a,
            "rim",
        ));
    }
    // near the axis, high up (the meridian approaches the axis)
    for _ in 0..40 {
        queries.push((
            rng.random_range(0.0..0.02) * a,
            rng.random_range(-6.0..6.0) * a,
            "axis",
        ));
    }
    for &(rho, y, what) in &queries {
        // the same query in several meridian planes
        let phi: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        let q = Vec3::new(rho * phi.cos(), y, rho * phi.sin());
        let f = pseudosphere::closest(a, &q);
        let d = (q - f.point).norm();
        let mut d_brute = f64::INFINITY;
        for &(r, yy) in &samples {
            d_brute = d_brute.min(((r - rho).powi(2) + (yy - y).powi(2)).sqrt());
        }
        assert!(
            d <= d_brute + 1e-12,
            "{what}: analytic {d} farther than a sample {d_brute} at (ρ,y)=({rho},{y})"
        );
        assert!(
            d_brute - d <= spacing,
            "{what}: analytic {d} vs brute {d_brute} at (ρ,y)=({rho},{y})"
        );
        // the foot is on the surface, in the query's meridian plane
        let fr = (f.point.x.powi(2) + f.point.z.powi(2)).sqrt();
        let t = (a / fr).max(1.0).acosh();
        let (_, fy) = pseudosphere::meridian(a, t);
        assert!(
            (fy - f.point.y.abs()).abs() < 1e-9 * a,
            "{what}: foot {:?} off surface (t={t}, y(t)={fy})",
            f.point
        );
        if rho > 1e-12 {
            assert!(q.cross(&f.point).dot(&Vec3::y()).abs() < 1e-9 * (1.0 + q.norm()));
        }
        // signed distance: positive away from the axis
        assert!((f.signed_distance.abs() - d).abs() < 1e-10 * (1.0 + d));
        if t > 1e-3 {
            assert!(((q - f.point).dot(&f.normal) - f.signed_distance).abs() < 1e-10);
        }
    }
}

#[test]
fn pseudosphere_sides_are_signed_consistently() {
    let a = 1.5;
    // Near the rim the inside is a thin cusp between the nappes, so the
    // offset stays well below the nappes' separation there.
    for &t in &[0.3, 0.8, 3.0] {
        let d = 1e-3;
        let p = pseudosphere::point(a, t, 0.7);
        let n = pseudosphere::normal(t, 0.7);
        let outside = pseudosphere::closest(a, &(p + n * d));
        let inside = pseudosphere::closest(a, &(p - n * d));
        assert!((outside.signed_distance - d).abs() < 1e-12);
        assert!((inside.signed_distance + d).abs() < 1e-12);
        assert!((inside.point - p).norm() < 1e-12);
        // the lower nappe mirrors the upper one
        let pm = Vec3::new(p.x, -p.y, p.z);
        let nm = Vec3::new(n.x, -n.y, n.z);
        let below = pseudosphere::closest(a, &(pm + nm * d));
        assert!((below.signed_distance - d).abs() < 1e-12);
        assert!((below.point - pm).norm() < 1e-12);
    }
}

#[test]
fn placed_pseudosphere_matches_dense_3d_sampling() {
    let a = 2.0;
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let m = PlacedMold::new(Mold::Pseudosphere { scale: a }, random_placement(&mut rng));
    let (ns, nphi, t_max) = (1500, 1500, 5.0);
    let mut samples = Vec::with_capacity(2 * ns * nphi);
    for (r, y) in meridian_samples(a, t_max, ns) {
        for k in 0..nphi {
            let phi = std::f64::consts::TAU * k as f64 / nphi as f64;
            samples.push(m.to_world(&Vec3::new(r * phi.cos(), y, r * phi.sin())));
        }
    }
    let queries: Vec<Vec3> = (0..12)
        .map(|_| {
            let phi: f64 = rng.random_range(0.0..std::f64::consts::TAU);
            let rho = rng.random_range(0.0..2.5 * a);
            let y = rng.random_range(-3.0 * a..3.0 * a);
            m.to_world(&Vec3::new(rho * phi.cos(), y, rho * phi.sin()))
        })
        .collect();
    // φ spacing 2πa/1500 ≈ 8e-3 at the rim
    check_against_samples(&m, &samples, &queries, 1e-2);
}
