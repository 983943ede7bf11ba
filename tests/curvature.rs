//! Osculating jets on analytic surfaces (`docs/design.md`, "Geometry
//! facts"): sphere, pseudosphere, cylinder, `z = xy`, on perfect grids,
//! tangentially jittered grids and random point samples. Every test prints the
//! figure it measured (`cargo test --release --test curvature -- --nocapture`).

use isopanel::curvature::{
    jets_on_grid, jets_on_points, panel_curvature, JetOptions, PointCurvature,
};
use isopanel::mesh::Grid;
use isopanel::Vec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

type Param = fn(f64, f64) -> Vec3;

const R: f64 = 10.0;
fn sphere(u: f64, v: f64) -> Vec3 {
    // u: polar angle, v: azimuth.
    R * Vec3::new(u.sin() * v.cos(), u.sin() * v.sin(), u.cos())
}

const A: f64 = 5.0;
fn pseudosphere(t: f64, phi: f64) -> Vec3 {
    let r = A / t.cosh();
    Vec3::new(r * phi.cos(), A * (t - t.tanh()), r * phi.sin())
}

const RC: f64 = 3.0;
fn cylinder(phi: f64, y: f64) -> Vec3 {
    Vec3::new(RC * phi.cos(), y, RC * phi.sin())
}

fn saddle(x: f64, y: f64) -> Vec3 {
    Vec3::new(x, y, x * y)
}

/// A `rows × cols` grid of `f` on `[u0,u1]×[v0,v1]` whose interior parameters
/// are jittered by up to `jitter` grid steps (points stay on the surface:
/// tangential jitter). Boundary vertices keep their parameters.
fn jittered_grid(
    rows: usize,
    cols: usize,
    (u0, u1): (f64, f64),
    (v0, v1): (f64, f64),
    f: Param,
    jitter: f64,
    seed: u64,
) -> (Grid, Vec<(f64, f64)>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (du, dv) = ((u1 - u0) / (rows - 1) as f64, (v1 - v0) / (cols - 1) as f64);
    let mut params = Vec::new();
    for i in 0..rows {
        for j in 0..cols {
            let mut u = u0 + du * i as f64;
            let mut v = v0 + dv * j as f64;
            if i > 0 && j > 0 && i + 1 < rows && j + 1 < cols && jitter > 0.0 {
                u += du * jitter * rng.random_range(-1.0..1.0);
                v += dv * jitter * rng.random_range(-1.0..1.0);
            }
            params.push((u, v));
        }
    }
    let pts = params.iter().map(|&(u, v)| f(u, v)).collect();
    (Grid::new(rows, cols, pts), params)
}

/// Max over interior vertices of the relative error of K against `k_true`.
fn max_rel_err_interior(g: &Grid, pc: &[PointCurvature], k_true: f64) -> f64 {
    (0..g.vertex_count())
        .filter(|&k| !g.is_boundary(k))
        .map(|k| ((pc[k].gauss - k_true) / k_true).abs())
        .fold(0.0, f64::max)
}

/// Random points with parameters uniform in the rectangle, plus exact normals
/// (from the parametrization) as hints.
fn random_points(
    n: usize,
    (u0, u1): (f64, f64),
    (v0, v1): (f64, f64),
    f: Param,
    seed: u64,
) -> (Vec<Vec3>, Vec<(f64, f64)>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let params: Vec<(f64, f64)> = (0..n)
        .map(|_| (rng.random_range(u0..u1), rng.random_range(v0..v1)))
        .collect();
    (params.iter().map(|&(u, v)| f(u, v)).collect(), params)
}

fn param_normal(f: Param, u: f64, v: f64) -> Vec3 {
    let h = 1e-6;
    let fu = (f(u + h, v) - f(u - h, v)) / (2.0 * h);
    let fv = (f(u, v + h) - f(u, v - h)) / (2.0 * h);
    fu.cross(&fv).normalize()
}

/// Points whose parameters are at least `margin` (fraction of the range)
/// inside the rectangle: their k-nearest neighbourhoods are not one-sided.
fn inner(
    params: &[(f64, f64)],
    (u0, u1): (f64, f64),
    (v0, v1): (f64, f64),
    margin: f64,
) -> Vec<usize> {
    let (mu, mv) = (margin * (u1 - u0), margin * (v1 - v0));
    (0..params.len())
        .filter(|&i| {
            let (u, v) = params[i];
            u > u0 + mu && u < u1 - mu && v > v0 + mv && v < v1 - mv
        })
        .collect()
}

fn points_test(
    f: Param,
    ur: (f64, f64),
    vr: (f64, f64),
    n: usize,
    k_true: f64,
    seed: u64,
) -> (f64, f64) {
    let (pts, params) = random_points(n, ur, vr, f, seed);
    let hints: Vec<Vec3> = params.iter().map(|&(u, v)| param_normal(f, u, v)).collect();
    let pc = jets_on_points(&pts, &hints, &JetOptions::default());
    let errs: Vec<f64> = inner(&params, ur, vr, 0.1)
        .into_iter()
        .map(|i| ((pc[i].gauss - k_true) / k_true).abs())
        .collect();
    let max = errs.iter().cloned().fold(0.0, f64::max);
    let mean = errs.iter().sum::<f64>() / errs.len() as f64;
    (max, mean)
}

const SU: (f64, f64) = (0.6, 1.6);
const SV: (f64, f64) = (0.0, 1.0);

#[test]
fn sphere_grid_gauss_within_half_percent() {
    for (n, jitter) in [(32, 0.0), (16, 0.0), (32, 0.3), (16, 0.3)] {
        let (g, _) = jittered_grid(n, n, SU, SV, sphere, jitter, 1);
        let pc = jets_on_grid(&g, &JetOptions::default());
        let e = max_rel_err_interior(&g, &pc, 1.0 / (R * R));
        eprintln!("sphere grid {n}x{n} jitter {jitter}: max rel K err {e:.3e}");
        assert!(e < 0.005, "sphere {n}x{n} jitter {jitter}: {e}");
        // Boundary vertices get a one-sided (shifted) window: reported, and
        // held to 2% (they weigh a quarter or half in panel means).
        let eb = (0..g.vertex_count())
            .filter(|&k| g.is_boundary(k))
            .map(|k| (pc[k].gauss * R * R - 1.0).abs())
            .fold(0.0, f64::max);
        eprintln!("sphere grid {n}x{n} jitter {jitter}: boundary max rel K err {eb:.3e}");
        assert!(eb < 0.02, "{eb}");
        // Outward normals (the grid's orientation): k1 = k2 = -1/R.
        for k in (0..g.vertex_count()).filter(|&k| !g.is_boundary(k)) {
            assert!((pc[k].mean * R + 1.0).abs() < 0.005, "mean {}", pc[k].mean);
            assert!(pc[k].normal.dot(&g.pts[k].normalize()) > 1.0 - 1e-6);
        }
    }
}

#[test]
fn sphere_points_gauss_within_half_percent() {
    let (max, mean) = points_test(sphere, SU, SV, 3000, 1.0 / (R * R), 2);
    eprintln!("sphere random points: max rel K err {max:.3e}, mean {mean:.3e}");
    assert!(max < 0.005, "{max}");
}

const PU: (f64, f64) = (0.5, 1.5);
const PV: (f64, f64) = (0.0, 1.2);

#[test]
fn pseudosphere_grid_gauss_within_one_percent() {
    for (n, jitter) in [(32, 0.0), (16, 0.0), (32, 0.3), (16, 0.3)] {
        let (g, _) = jittered_grid(n, n, PU, PV, pseudosphere, jitter, 3);
        let pc = jets_on_grid(&g, &JetOptions::default());
        let e = max_rel_err_interior(&g, &pc, -1.0 / (A * A));
        eprintln!("pseudosphere grid {n}x{n} jitter {jitter}: max rel K err {e:.3e}");
        assert!(e < 0.01, "pseudosphere {n}x{n} jitter {jitter}: {e}");
    }
}

#[test]
fn pseudosphere_points_gauss_within_one_percent() {
    let (max, mean) = points_test(pseudosphere, PU, PV, 3000, -1.0 / (A * A), 4);
    eprintln!("pseudosphere random points: max rel K err {max:.3e}, mean {mean:.3e}");
    assert!(max < 0.01, "{max}");
}

#[test]
fn pseudosphere_principal_curvatures_and_directions() {
    let (g, params) = jittered_grid(32, 32, PU, PV, pseudosphere, 0.3, 5);
    let pc = jets_on_grid(&g, &JetOptions::default());
    let (mut ek, mut ed) = (0.0f64, 0.0f64);
    for k in (0..g.vertex_count()).filter(|&k| !g.is_boundary(k)) {
        let (t, phi) = params[k];
        // |k_meridian| = 1/(a sinh t), |k_parallel| = sinh t / a, opposite signs.
        let (km, kp) = (1.0 / (A * t.sinh()), t.sinh() / A);
        let c = &pc[k];
        assert!(c.k1 > 0.0 && c.k2 < 0.0);
        let (big, small) = if c.k1.abs() >= c.k2.abs() {
            (c.k1.abs(), c.k2.abs())
        } else {
            (c.k2.abs(), c.k1.abs())
        };
        let (tb, ts) = (km.max(kp), km.min(kp));
        ek = ek
            .max(((big - tb) / tb).abs())
            .max(((small - ts) / ts).abs());
        // The principal direction of |k| = 1/(a sinh t) is the meridian.
        let h = 1e-6;
        let meridian = (pseudosphere(t + h, phi) - pseudosphere(t - h, phi)).normalize();
        let dm = if (c.k1.abs() - km).abs() < (c.k2.abs() - km).abs() {
            c.d1
        } else {
            c.d2
        };
        ed = ed.max(1.0 - dm.dot(&meridian).abs());
        assert!((c.gauss - c.k1 * c.k2).abs() < 1e-9 * c.gauss.abs());
        assert!(c.d1.dot(&c.normal).abs() < 1e-9 && c.d1.dot(&c.d2).abs() < 1e-9);
    }
    eprintln!(
        "pseudosphere jittered 32x32: max rel |k| err {ek:.3e}, max 1-|cos| direction {ed:.3e}"
    );
    assert!(ek < 0.01, "{ek}");
    assert!(ed < 1e-4, "{ed}");
}

const CU: (f64, f64) = (0.0, 1.5);
const CV: (f64, f64) = (0.0, 4.0);

fn cylinder_check(pts: &[Vec3], pc: &[PointCurvature], label: &str, idx: &[usize]) {
    let (mut ek, mut eg, mut ed) = (0.0f64, 0.0f64, 0.0f64);
    for &k in idx {
        let c = &pc[k];
        eg = eg.max(c.gauss.abs() * RC * RC);
        let p = pts[k];
        let circle = Vec3::new(-p.z, 0.0, p.x).normalize();
        // The curved direction is the one with the larger |k|.
        let (kb, ks, db) = if c.k1.abs() >= c.k2.abs() {
            (c.k1, c.k2, c.d1)
        } else {
            (c.k2, c.k1, c.d2)
        };
        ek = ek.max((kb.abs() * RC - 1.0).abs()).max(ks.abs() * RC);
        ed = ed.max(1.0 - db.dot(&circle).abs());
    }
    eprintln!("cylinder {label}: max |K|R² {eg:.3e}, max |k|-err·R {ek:.3e}, max 1-|cos| circle dir {ed:.3e}");
    assert!(eg < 1e-3, "{label}: {eg}");
    assert!(ek < 5e-3, "{label}: {ek}");
    assert!(ed < 1e-6, "{label}: {ed}");
}

#[test]
fn cylinder_flat_gauss_and_principal_circle_direction() {
    for (n, jitter) in [(32, 0.0), (32, 0.3), (16, 0.3)] {
        let (g, _) = jittered_grid(n, n, CU, CV, cylinder, jitter, 6);
        let pc = jets_on_grid(&g, &JetOptions::default());
        let idx: Vec<usize> = (0..g.vertex_count())
            .filter(|&k| !g.is_boundary(k))
            .collect();
        cylinder_check(&g.pts, &pc, &format!("grid {n}x{n} jitter {jitter}"), &idx);
    }
    let (pts, params) = random_points(3000, CU, CV, cylinder, 7);
    let hints: Vec<Vec3> = params
        .iter()
        .map(|&(u, v)| param_normal(cylinder, u, v))
        .collect();
    let pc = jets_on_points(&pts, &hints, &JetOptions::default());
    cylinder_check(&pts, &pc, "random points", &inner(&params, CU, CV, 0.1));
}

#[test]
fn saddle_origin_gauss_minus_one() {
    let opts = JetOptions::default();
    for (n, jitter) in [(21, 0.0), (21, 0.3), (11, 0.3)] {
        let (g, _) = jittered_grid(n, n, (-0.5, 0.5), (-0.5, 0.5), saddle, jitter, 8);
        let o = g.idx(n / 2, n / 2);
        // Keep the origin a sample point.
        let mut g = g;
        g.pts[o] = Vec3::zeros();
        let pc = jets_on_grid(&g, &opts);
        let e = (pc[o].gauss + 1.0).abs();
        eprintln!(
            "z=xy grid {n}x{n} jitter {jitter}: K(0) = {:.6}, rel err {e:.3e}",
            pc[o].gauss
        );
        assert!(e < 0.01, "{e}");
        // Principal curvatures ±1 along the diagonals.
        assert!((pc[o].k1 - 1.0).abs() < 0.01 && (pc[o].k2 + 1.0).abs() < 0.01);
        let diag = Vec3::new(1.0, 1.0, 0.0).normalize();
        assert!(pc[o].d1.dot(&diag).abs() > 1.0 - 1e-4);
    }
    let (mut pts, _) = random_points(2000, (-0.5, 0.5), (-0.5, 0.5), saddle, 9);
    pts[0] = Vec3::zeros();
    let hints = vec![Vec3::z(); pts.len()];
    let pc = jets_on_points(&pts, &hints, &opts);
    let e = (pc[0].gauss + 1.0).abs();
    eprintln!(
        "z=xy random points: K(0) = {:.6}, rel err {e:.3e}",
        pc[0].gauss
    );
    assert!(e < 0.01, "{e}");
    // The same sample rotated in space, with a hint tilted by 0.3 rad: the
    // PCA frame is no longer the graph's, the height function not a polynomial.
    let rot = nalgebra::Rotation3::from_euler_angles(0.7, -0.4, 1.1);
    let tilt = nalgebra::Rotation3::from_euler_angles(0.3, 0.0, 0.0);
    let rp: Vec<Vec3> = pts.iter().map(|p| rot * p).collect();
    let rh = vec![rot * (tilt * Vec3::z()); pts.len()];
    let pc = jets_on_points(&rp, &rh, &opts);
    let e = (pc[0].gauss + 1.0).abs();
    eprintln!(
        "z=xy rotated random points: K(0) = {:.6}, rel err {e:.3e}",
        pc[0].gauss
    );
    assert!(e < 0.01, "{e}");
    assert!((pc[0].normal - rot * Vec3::z()).norm() < 1e-6);
}

#[test]
fn normals_follow_the_hint_orientation() {
    let (g, _) = jittered_grid(16, 16, SU, SV, sphere, 0.0, 10);
    let flipped = Grid::new(g.rows, g.cols, {
        // Reversing the rows flips the grid's normals (inward).
        let mut p = Vec::new();
        for i in (0..g.rows).rev() {
            for j in 0..g.cols {
                p.push(g.at(i, j));
            }
        }
        p
    });
    let pc = jets_on_grid(&flipped, &JetOptions::default());
    for k in (0..flipped.vertex_count()).filter(|&k| !flipped.is_boundary(k)) {
        assert!(pc[k].normal.dot(&flipped.pts[k].normalize()) < -1.0 + 1e-6);
        // Inward normal: the sphere bends towards it, k = +1/R.
        assert!((pc[k].k1 * R - 1.0).abs() < 5e-3 && (pc[k].k2 * R - 1.0).abs() < 5e-3);
    }
}

#[test]
fn jets_are_deterministic_across_thread_counts() {
    let (g, _) = jittered_grid(40, 40, PU, PV, pseudosphere, 0.3, 11);
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let a = one.install(|| jets_on_grid(&g, &JetOptions::default()));
    let b = jets_on_grid(&g, &JetOptions::default());
    assert_eq!(a, b);
    let hints = g.vertex_normals();
    let c = one.install(|| jets_on_points(&g.pts, &hints, &JetOptions::default()));
    let d = jets_on_points(&g.pts, &hints, &JetOptions::default());
    assert_eq!(c, d);
}

#[test]
fn panel_summary_on_a_sphere_piece() {
    let (g, _) = jittered_grid(32, 32, SU, SV, sphere, 0.0, 12);
    let pc = jets_on_grid(&g, &JetOptions::default());
    let p = panel_curvature(&g, &pc);
    // Exact area of the patch: R² (cos u0 − cos u1) (v1 − v0).
    let exact = R * R * (SU.0.cos() - SU.1.cos()) * (SV.1 - SV.0);
    let ea = (p.area - exact).abs() / exact;
    let ek = (p.k_mean * R * R - 1.0).abs();
    eprintln!("sphere panel: area rel err {ea:.3e}, k_mean rel err {ek:.3e}");
    assert!(ea < 2e-3, "{ea}");
    assert!(ek < 1e-3, "{ek}");
    assert!((p.k1 * R + 1.0).abs() < 1e-3 && (p.k2 * R + 1.0).abs() < 1e-3);
    // Centre: mean of the 4 central vertices; normal radial there.
    assert!((p.centre.norm() - R).abs() < 0.01 * R);
    assert!(p.normal.dot(&p.centre.normalize()) > 1.0 - 1e-4);
    assert!(p.d1.dot(&p.normal).abs() < 1e-12 && (p.d1.cross(&p.d2) - p.normal).norm() < 1e-12);
}

#[test]
fn panel_directions_on_a_cylinder_piece() {
    let (g, _) = jittered_grid(33, 33, CU, CV, cylinder, 0.0, 13);
    let pc = jets_on_grid(&g, &JetOptions::default());
    let p = panel_curvature(&g, &pc);
    let centre = g.at(16, 16);
    let circle = Vec3::new(-centre.z, 0.0, centre.x).normalize();
    assert!((p.centre - centre).norm() < 1e-12);
    assert!(p.k_mean.abs() * p.area < 1e-6, "{}", p.k_mean);
    // This parametrization's normals point to the axis: the surface bends
    // towards them along the circle, k1 = +1/R there, and k2 = 0 along the axis.
    assert!(p.normal.dot(&centre) < 0.0);
    assert!(
        (p.k1 * RC - 1.0).abs() < 1e-3 && p.k2.abs() * RC < 1e-3,
        "{} {}",
        p.k1,
        p.k2
    );
    assert!(p.d1.dot(&circle).abs() > 1.0 - 1e-9);
    assert!(p.d2.dot(&Vec3::y()).abs() > 1.0 - 1e-9);
}

#[test]
fn reorientation_pass_keeps_the_accuracy() {
    let opts = JetOptions {
        refits: 1,
        ..JetOptions::default()
    };
    let (g, _) = jittered_grid(16, 16, SU, SV, sphere, 0.3, 14);
    let e = max_rel_err_interior(&g, &jets_on_grid(&g, &opts), 1.0 / (R * R));
    let e0 = max_rel_err_interior(&g, &jets_on_grid(&g, &JetOptions::default()), 1.0 / (R * R));
    let (h, _) = jittered_grid(16, 16, PU, PV, pseudosphere, 0.3, 15);
    let f = max_rel_err_interior(&h, &jets_on_grid(&h, &opts), -1.0 / (A * A));
    let f0 = max_rel_err_interior(
        &h,
        &jets_on_grid(&h, &JetOptions::default()),
        -1.0 / (A * A),
    );
    eprintln!("refits 1 vs 0, jittered 16x16: sphere {e:.3e} vs {e0:.3e}, pseudosphere {f:.3e} vs {f0:.3e}");
    assert!(e < 0.005 && f < 0.01, "{e} {f}");
}

#[test]
fn degree_three_is_less_accurate_than_four() {
    // Why the default degree is 4: on a 16×16 sphere piece degree 3 errs
    // about 50× more (measured 1.4e-2 against 2.5e-4).
    let (g, _) = jittered_grid(16, 16, SU, SV, sphere, 0.0, 16);
    let d3 = JetOptions {
        degree: 3,
        ..JetOptions::default()
    };
    let e3 = max_rel_err_interior(&g, &jets_on_grid(&g, &d3), 1.0 / (R * R));
    let e4 = max_rel_err_interior(&g, &jets_on_grid(&g, &JetOptions::default()), 1.0 / (R * R));
    eprintln!("sphere 16x16: degree 3 max rel K err {e3:.3e}, degree 4 {e4:.3e}");
    assert!(e4 < 0.1 * e3, "{e3} {e4}");
}

#[test]
fn small_grids_lower_the_degree_and_degenerate_input_gives_nan() {
    // A 3×3 grid can only determine a quadratic jet.
    let g = Grid::from_fn(3, 3, (1.0, 1.1), (0.0, 0.1), sphere);
    let pc = jets_on_grid(&g, &JetOptions::default());
    let e = (pc[4].gauss * R * R - 1.0).abs();
    eprintln!("sphere 3x3 (degree 2): centre rel K err {e:.3e}");
    assert!(e < 0.01, "{e}");
    // Collinear points: no surface, NaN curvature, the hint as normal.
    let line: Vec<Vec3> = (0..30).map(|i| Vec3::new(i as f64, 0.0, 0.0)).collect();
    let pc = jets_on_points(&line, &vec![Vec3::z(); 30], &JetOptions::default());
    assert!(pc.iter().all(|c| c.gauss.is_nan() && c.normal == Vec3::z()));
    // Panel means skip such vertices.
    let (g, _) = jittered_grid(8, 8, SU, SV, sphere, 0.0, 17);
    let mut pc = jets_on_grid(&g, &JetOptions::default());
    let before = panel_curvature(&g, &pc).k_mean;
    pc[20].gauss = f64::NAN;
    pc[20].k1 = f64::NAN;
    pc[20].k2 = f64::NAN;
    let after = panel_curvature(&g, &pc).k_mean;
    assert!(after.is_finite() && (after - before).abs() < 1e-3 * before);
}
