//! Conjugate directions and the extremal normal-curvature ratios under an
//! isometric bending (paper §5.2.1 and Remark 6), against closed forms:
//! sphere cap → spindle and catenoid band → its ω-bending follow meridians
//! and parallels with λ known in closed form; a rigid motion gives λ ≡ 1
//! (uninformative); K < 0 is flagged everywhere; and `isopanel ratio`
//! writes its arrays in the OBJ's vertex order.

use isopanel::flex::conjugate::{conjugate_field, direction_3d, ConjugateField, Flag};
use isopanel::mesh::Grid;
use isopanel::Vec3;
use std::path::Path;

/// ∫₀ˢ f by composite 5-point Gauss–Legendre on 64 panels: for the smooth
/// integrands here the error is far below 1e-12.
fn integral(f: impl Fn(f64) -> f64, s: f64) -> f64 {
    const X: [f64; 5] = [
        0.0,
        0.538_469_310_105_683_1,
        -0.538_469_310_105_683_1,
        0.906_179_845_938_664,
        -0.906_179_845_938_664,
    ];
    const W: [f64; 5] = [
        0.568_888_888_888_888_9,
        0.478_628_670_499_366_5,
        0.478_628_670_499_366_5,
        0.236_926_885_056_189_1,
        0.236_926_885_056_189_1,
    ];
    let n = 64;
    let h = s / n as f64;
    (0..n)
        .map(|k| {
            let m = (k as f64 + 0.5) * h;
            X.iter()
                .zip(&W)
                .map(|(x, w)| w * f(m + 0.5 * h * x))
                .sum::<f64>()
                * 0.5
                * h
        })
        .sum()
}

const C: f64 = 0.7;
const OMEGA: f64 = 1.3;
const N: usize = 33;
const S: (f64, f64) = (-0.6, 0.6);
const PHI: (f64, f64) = (0.0, 1.0);

fn sphere(s: f64, p: f64) -> Vec3 {
    Vec3::new(s.cos() * p.cos(), s.cos() * p.sin(), s.sin())
}

/// The spindle r = c cos s, φ′ = φ/c: unit-speed meridian, so isometric to the sphere.
fn spindle(s: f64, p: f64) -> Vec3 {
    let z = integral(|t| (1.0 - C * C * t.sin().powi(2)).sqrt(), s);
    let (r, q) = (C * s.cos(), p / C);
    Vec3::new(r * q.cos(), r * q.sin(), z)
}

fn sphere_lambda_mer(s: f64) -> f64 {
    C * s.cos() / (1.0 - C * C * s.sin().powi(2)).sqrt()
}

/// Catenoid with unit-speed meridian: r = √(1+s²), z = asinh s.
fn catenoid(s: f64, p: f64) -> Vec3 {
    let r = (1.0 + s * s).sqrt();
    Vec3::new(r * p.cos(), r * p.sin(), s.asinh())
}

fn catenoid_rs(s: f64) -> f64 {
    s / (1.0 + s * s).sqrt()
}

/// Its ω-bending: r′ = r/ω, φ′ = ωφ, z′ from unit speed.
fn catenoid_bent(s: f64, p: f64) -> Vec3 {
    let z = integral(|t| (1.0 - (catenoid_rs(t) / OMEGA).powi(2)).sqrt(), s);
    let (r, q) = ((1.0 + s * s).sqrt() / OMEGA, OMEGA * p);
    Vec3::new(r * q.cos(), r * q.sin(), z)
}

/// λ_par of an ω-bending: II′_φφ/II_φφ = ω z′_s / z_s = √((ω² − r_s²)/(1 − r_s²)).
fn catenoid_lambda_par(s: f64) -> f64 {
    let rs = catenoid_rs(s);
    ((OMEGA * OMEGA - rs * rs) / (1.0 - rs * rs)).sqrt()
}

/// Normal curvature ratio II′(ξ,ξ)/II(ξ,ξ) of the coordinate direction
/// `k` (0 = s, 1 = φ) by central differences of the exact maps: an
/// independent check of the closed forms.
fn fd_ratio(
    f: impl Fn(f64, f64) -> Vec3,
    f2: impl Fn(f64, f64) -> Vec3,
    s: f64,
    p: f64,
    k: usize,
) -> f64 {
    let h = 1e-3;
    let curv = |g: &dyn Fn(f64, f64) -> Vec3| {
        let at = |a: f64, b: f64| g(s + a, p + b);
        let xs = (at(h, 0.0) - at(-h, 0.0)) / (2.0 * h);
        let xp = (at(0.0, h) - at(0.0, -h)) / (2.0 * h);
        let n = xs.cross(&xp).normalize();
        let (d, e) = if k == 0 { (h, 0.0) } else { (0.0, h) };
        let xx = (at(d, e) - 2.0 * at(0.0, 0.0) + at(-d, -e)) / (h * h);
        xx.dot(&n)
    };
    curv(&f2) / curv(&f)
}

/// Unit meridian and parallel tangents of a surface of revolution about z at
/// `p` (the parallel is the rotation's velocity; the meridian is ∂_s, given).
fn parallel(p: &Vec3) -> Vec3 {
    Vec3::new(-p.y, p.x, 0.0).normalize()
}

/// Angle in degrees between two lines.
fn line_angle(a: &Vec3, b: &Vec3) -> f64 {
    (a.normalize().dot(&b.normalize()).abs().min(1.0))
        .acos()
        .to_degrees()
}

#[derive(Debug, Default)]
struct Errors {
    dir: f64,
    lambda: f64,
    product: f64,
}

/// Errors of the field against meridian (λ₁) / parallel (λ₂), interior and boundary.
fn measure(
    g: &Grid,
    field: &ConjugateField,
    meridian: impl Fn(f64, f64) -> Vec3,
    lambda_mer: impl Fn(f64) -> f64,
) -> (Errors, Errors) {
    let (mut inner, mut edge) = (Errors::default(), Errors::default());
    for i in 0..g.rows {
        let s = S.0 + (S.1 - S.0) * i as f64 / (g.rows - 1) as f64;
        for j in 0..g.cols {
            let p = PHI.0 + (PHI.1 - PHI.0) * j as f64 / (g.cols - 1) as f64;
            let k = g.idx(i, j);
            let c = &field.at[k];
            let f = &field.forms[k];
            let d1 = direction_3d(f, c.dirs[0]);
            let d2 = direction_3d(f, c.dirs[1]);
            let (lm, lp) = (lambda_mer(s), 1.0 / lambda_mer(s));
            let e = if g.is_boundary(k) {
                &mut edge
            } else {
                &mut inner
            };
            e.dir = e
                .dir
                .max(line_angle(&d1, &meridian(s, p)))
                .max(line_angle(&d2, &parallel(&g.pts[k])));
            e.lambda = e
                .lambda
                .max((c.lambda[0] - lm).abs())
                .max((c.lambda[1] - lp).abs());
            e.product = e.product.max((c.lambda[0] * c.lambda[1] - 1.0).abs());
            // unit in the first form
            assert!((d1.norm() - 1.0).abs() < 1e-12 && (d2.norm() - 1.0).abs() < 1e-12);
        }
    }
    (inner, edge)
}

fn sphere_meridian(s: f64, p: f64) -> Vec3 {
    Vec3::new(-s.sin() * p.cos(), -s.sin() * p.sin(), s.cos())
}

fn catenoid_meridian(s: f64, p: f64) -> Vec3 {
    let r = (1.0 + s * s).sqrt();
    Vec3::new(catenoid_rs(s) * p.cos(), catenoid_rs(s) * p.sin(), 1.0 / r)
}

#[test]
fn closed_forms_check_by_finite_differences() {
    for s in [-0.5, 0.0, 0.3, 0.6] {
        let m = fd_ratio(sphere, spindle, s, 0.4, 0);
        let q = fd_ratio(sphere, spindle, s, 0.4, 1);
        assert!(
            (m - sphere_lambda_mer(s)).abs() < 1e-5,
            "sphere λ_mer at {s}: {m}"
        );
        assert!(
            (q - 1.0 / sphere_lambda_mer(s)).abs() < 1e-5,
            "sphere λ_par at {s}: {q}"
        );
        let m = fd_ratio(catenoid, catenoid_bent, s, 0.4, 0);
        let q = fd_ratio(catenoid, catenoid_bent, s, 0.4, 1);
        assert!(
            (q - catenoid_lambda_par(s)).abs() < 1e-5,
            "catenoid λ_par at {s}: {q}"
        );
        assert!(
            (m - 1.0 / catenoid_lambda_par(s)).abs() < 1e-5,
            "catenoid λ_mer at {s}: {m}"
        );
    }
}

/// Bounds of one closed-form case: isometry_rel, directions (degrees, both
/// inside and on the boundary), λ and λ₁λ₂ − 1 inside, the same on the
/// boundary.
struct Bounds {
    iso: f64,
    dir: f64,
    inner: f64,
    edge: f64,
}

/// The conjugate field of `f → f2` on the N×N grid against the meridian and
/// λ_mer closed forms: every vertex flagged `flag`, the errors within `b`.
fn closed_form_case(
    name: &str,
    maps: [fn(f64, f64) -> Vec3; 3],
    lambda_mer: fn(f64) -> f64,
    flag: Flag,
    b: Bounds,
) {
    let [f, f2, meridian] = maps;
    let g = Grid::from_fn(N, N, S, PHI, f);
    let g2 = Grid::from_fn(N, N, S, PHI, f2);
    let field = conjugate_field(&g, &g2, Path::new(name)).unwrap();
    let (inner, edge) = measure(&g, &field, meridian, lambda_mer);
    println!(
        "{name} {N}×{N}: isometry_rel {:.2e}\n  interior {inner:?}\n  boundary {edge:?}",
        field.isometry_rel
    );
    assert!(field.at.iter().all(|c| c.flag == flag));
    assert!(field.isometry_rel < b.iso);
    assert!(inner.dir < b.dir && edge.dir < b.dir);
    assert!(inner.lambda < b.inner && inner.product < b.inner);
    assert!(edge.lambda < b.edge && edge.product < b.edge);
}

#[test]
fn sphere_cap_to_spindle() {
    // measured: isometry_rel 1.2e-7; directions 1.2e-6° inside, 8.5e-7° on
    // the boundary; λ 3.4e-7 / 3.6e-6; λ₁λ₂ − 1 2.2e-7 / 2.3e-6 (the issue
    // asks 0.1°, 1e-4, 1e-4)
    let b = Bounds {
        iso: 3e-7,
        dir: 4e-6,
        inner: 1e-6,
        edge: 1e-5,
    };
    let maps = [sphere, spindle, sphere_meridian];
    closed_form_case(
        "sphere → spindle",
        maps,
        sphere_lambda_mer,
        Flag::Reliable,
        b,
    );
}

fn catenoid_lambda_mer(s: f64) -> f64 {
    1.0 / catenoid_lambda_par(s)
}

#[test]
fn catenoid_to_omega_bending() {
    // K < 0: flagged, yet λ and the directions are reported. Measured:
    // isometry_rel 3.3e-7; directions 2.7e-5°; λ 5.4e-7 inside, 6.3e-6 on
    // the boundary; λ₁λ₂ − 1 7.7e-7 / 8.9e-6
    let b = Bounds {
        iso: 1e-6,
        dir: 1e-4,
        inner: 2e-6,
        edge: 2e-5,
    };
    let maps = [catenoid, catenoid_bent, catenoid_meridian];
    let flag = Flag::NegativeCurvature;
    closed_form_case("catenoid → ω-bending", maps, catenoid_lambda_mer, flag, b);
}

/// Reversing one parameter flips both normals (II and II′ change sign):
/// λ and the flags stay the same.
#[test]
fn orientation_does_not_change_the_ratios() {
    let n = 17;
    let back = (PHI.1, PHI.0);
    let a = conjugate_field(
        &Grid::from_fn(n, n, S, PHI, sphere),
        &Grid::from_fn(n, n, S, PHI, spindle),
        Path::new("forward"),
    )
    .unwrap();
    let b = conjugate_field(
        &Grid::from_fn(n, n, S, back, sphere),
        &Grid::from_fn(n, n, S, back, spindle),
        Path::new("reversed"),
    )
    .unwrap();
    assert!(a.forms[0].second[0][0] * b.forms[n - 1].second[0][0] < 0.0);
    for i in 0..n {
        for j in 0..n {
            let (p, q) = (&a.at[i * n + j], &b.at[i * n + n - 1 - j]);
            assert_eq!(p.flag, q.flag);
            for k in 0..2 {
                assert!((p.lambda[k] - q.lambda[k]).abs() < 1e-10, "{p:?} {q:?}");
            }
        }
    }
}

#[test]
fn rigid_motion_is_uninformative() {
    let g = Grid::from_fn(N, N, S, PHI, sphere);
    let rot = nalgebra::Rotation3::from_euler_angles(0.3, -0.7, 1.1);
    let t = Vec3::new(2.0, -1.0, 0.5);
    let g2 = g.map(|p| rot * p + t);
    let field = conjugate_field(&g, &g2, Path::new("rigid")).unwrap();
    let worst = field
        .at
        .iter()
        .flat_map(|c| c.lambda)
        .map(|l| (l - 1.0).abs())
        .fold(0.0, f64::max);
    println!(
        "rigid motion: max |λ − 1| = {worst:.2e}, isometry_rel {:.2e}",
        field.isometry_rel
    );
    // measured 1.4e-11 (the issue asks 1e-6)
    assert!(worst < 1e-10);
    assert!(field
        .at
        .iter()
        .all(|c| c.flag == Flag::Uninformative && c.unreliable()));
}

/// Catenoid → helicoid (the associate family at θ = π/2, an isometry of
/// minimal surfaces): II′ is II turned by 90° in the tangent plane, so
/// `det(II′ − λ II) = 0` has no real root.
#[test]
fn negative_curvature_is_flagged_everywhere() {
    let cat = |t: f64, p: f64| Vec3::new(t.cosh() * p.cos(), t.cosh() * p.sin(), t);
    let hel = |t: f64, p: f64| Vec3::new(t.sinh() * p.sin(), -t.sinh() * p.cos(), p);
    let g = Grid::from_fn(N, N, (-0.8, 0.8), (0.0, 1.5), cat);
    let g2 = Grid::from_fn(N, N, (-0.8, 0.8), (0.0, 1.5), hel);
    let field = conjugate_field(&g, &g2, Path::new("helicoid")).unwrap();
    println!(
        "catenoid → helicoid: isometry_rel {:.2e}",
        field.isometry_rel
    );
    assert!(field.isometry_rel < 1e-6);
    assert!(field
        .at
        .iter()
        .all(|c| c.flag == Flag::Complex && c.lambda[0].is_nan()));
    // a hyperbolic paraboloid moved rigidly: flagged (uninformative) at every vertex too
    let hyp = |x: f64, y: f64| Vec3::new(x, y, 0.5 * x * y);
    let g = Grid::from_fn(N, N, (-1.0, 1.0), (-1.0, 1.0), hyp);
    let rot = nalgebra::Rotation3::from_euler_angles(0.2, 0.1, -0.4);
    let field = conjugate_field(&g, &g.map(|p| rot * p), Path::new("hypar")).unwrap();
    assert!(field.at.iter().all(|c| c.unreliable()));
}

// ---- CLI: `isopanel ratio PHI.obj PHI2.obj -o DIR` ----

fn isopanel(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_isopanel"))
        .args(args)
        .output()
        .expect("run isopanel")
}

/// The OBJ vertex of grid vertex k: a fixed scramble (k ↦ 7k mod n), so the
/// file's vertex order is not the grid's.
fn scramble(k: usize, n: usize) -> usize {
    (7 * k) % n
}

fn write_scrambled_obj(path: &Path, g: &Grid) {
    let n = g.vertex_count();
    assert_ne!(n % 7, 0);
    let mut pts = vec![Vec3::zeros(); n];
    for (k, p) in g.pts.iter().enumerate() {
        pts[scramble(k, n)] = *p;
    }
    let mut s = String::new();
    for p in &pts {
        s.push_str(&format!("v {:e} {:e} {:e}\n", p.x, p.y, p.z));
    }
    for f in g.faces() {
        let o: Vec<usize> = f.iter().map(|&k| scramble(k, n) + 1).collect();
        s.push_str(&format!("f {} {} {} {}\n", o[0], o[1], o[2], o[3]));
    }
    std::fs::write(path, s).unwrap();
}

#[test]
fn cli_ratio_writes_arrays_in_obj_order() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("phi.obj"), dir.path().join("phi2.obj"));
    let n = 17;
    let g = Grid::from_fn(n, n, S, PHI, sphere);
    let g2 = Grid::from_fn(n, n, S, PHI, spindle);
    write_scrambled_obj(&a, &g);
    write_scrambled_obj(&b, &g2);
    let out = dir.path().join("out");
    let r = isopanel(&[
        "ratio",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    println!(
        "{}{}",
        String::from_utf8_lossy(&r.stdout),
        String::from_utf8_lossy(&r.stderr)
    );
    assert_eq!(r.status.code(), Some(0));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("ratio.json")).unwrap()).unwrap();
    assert_eq!(
        (json["rows"].as_u64(), json["cols"].as_u64()),
        (Some(17), Some(17))
    );
    assert_eq!(json["flagged"].as_u64(), Some(0));
    assert!(json["isometry_rel"].as_f64().unwrap() < 5e-6); // measured 1.9e-6
    let arr = |k: &str| json[k].as_array().unwrap().clone();
    let (l1, l2, flag, reason, d1, d2) = (
        arr("lambda1"),
        arr("lambda2"),
        arr("flag"),
        arr("reason"),
        arr("dir1"),
        arr("dir2"),
    );
    for x in [&l1, &l2, &flag, &reason, &d1, &d2] {
        assert_eq!(x.len(), n * n);
    }
    // OBJ vertex v is grid vertex k with scramble(k) = v; its s is known
    let mut worst = 0.0f64;
    for k in 0..n * n {
        let v = scramble(k, n * n);
        let s = S.0 + (S.1 - S.0) * (k / n) as f64 / (n - 1) as f64;
        let lm = sphere_lambda_mer(s);
        worst = worst
            .max((l1[v].as_f64().unwrap() - lm).abs())
            .max((l2[v].as_f64().unwrap() - 1.0 / lm).abs());
        assert_eq!(flag[v].as_bool(), Some(false));
        assert_eq!(reason[v].as_str(), Some("reliable"));
        let p = g.pts[k];
        let dir = |d: &serde_json::Value| {
            let d = d.as_array().unwrap();
            Vec3::new(
                d[0].as_f64().unwrap(),
                d[1].as_f64().unwrap(),
                d[2].as_f64().unwrap(),
            )
        };
        assert!(line_angle(&dir(&d2[v]), &parallel(&p)) < 0.5);
    }
    println!("17×17 CLI: max λ error {worst:.2e}");
    assert!(worst < 1.5e-4); // measured 5.8e-5 on this coarse grid
    let vtk = std::fs::read_to_string(out.join("ratio.vtk")).unwrap();
    for name in [
        "VECTORS dir1",
        "VECTORS dir2",
        "SCALARS lambda1",
        "SCALARS lambda2",
        "SCALARS flag",
    ] {
        assert!(vtk.contains(name), "{name}");
    }
    assert!(!std::fs::read_dir(&out).unwrap().any(|e| e
        .unwrap()
        .file_name()
        .to_string_lossy()
        .ends_with(".tmp")));
}

#[test]
fn cli_ratio_refuses_bad_inputs() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("phi.obj"), dir.path().join("other.obj"));
    isopanel::mesh::io::write_obj_grid(&a, &Grid::from_fn(9, 9, S, PHI, sphere)).unwrap();
    isopanel::mesh::io::write_obj_grid(&b, &Grid::from_fn(9, 7, S, PHI, spindle)).unwrap();
    let out = dir.path().join("out");
    let r = isopanel(&[
        "ratio",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    println!("{err}");
    assert_eq!(r.status.code(), Some(2));
    assert!(err.contains("phi.obj") && err.contains("other.obj"));
    assert!(!out.join("ratio.json").exists());

    // same size, other vertex numbering: not the same connectivity
    let c = dir.path().join("scrambled.obj");
    write_scrambled_obj(&c, &Grid::from_fn(9, 9, S, PHI, spindle));
    let r = isopanel(&[
        "ratio",
        a.to_str().unwrap(),
        c.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    println!("{err}");
    assert_eq!(r.status.code(), Some(2));
    assert!(
        err.contains("phi.obj") && err.contains("scrambled.obj") && err.contains("connectivity")
    );
    assert!(!out.join("ratio.json").exists());

    let stl = dir.path().join("phi.stl");
    std::fs::write(&stl, "solid x\nendsolid x\n").unwrap();
    let r = isopanel(&[
        "ratio",
        stl.to_str().unwrap(),
        a.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    println!("{err}");
    assert_eq!(r.status.code(), Some(2));
    assert!(err.contains("phi.stl"));
    assert!(!out.join("ratio.json").exists());
}

/// A vertex on no face keeps its place in the arrays (null, flagged,
/// `not-on-grid`); a translated copy is uninformative everywhere.
#[test]
fn cli_ratio_keeps_unused_vertices_in_place() {
    let dir = tempfile::tempdir().unwrap();
    let g = Grid::from_fn(9, 9, S, PHI, sphere);
    let write = |path: &Path, shift: f64| {
        let mut s = String::from("v 9 9 9\n");
        for p in &g.pts {
            s.push_str(&format!("v {:e} {:e} {:e}\n", p.x + shift, p.y, p.z));
        }
        for f in g.faces() {
            s.push_str(&format!(
                "f {} {} {} {}\n",
                f[0] + 2,
                f[1] + 2,
                f[2] + 2,
                f[3] + 2
            ));
        }
        std::fs::write(path, s).unwrap();
    };
    let (a, b) = (dir.path().join("a.obj"), dir.path().join("b.obj"));
    write(&a, 0.0);
    write(&b, 1.5);
    let out = dir.path().join("out");
    let r = isopanel(&[
        "ratio",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(
        r.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("ratio.json")).unwrap()).unwrap();
    let l1 = json["lambda1"].as_array().unwrap();
    assert_eq!(l1.len(), 82);
    assert!(l1[0].is_null() && json["dir1"][0].is_null());
    assert_eq!(json["flag"][0].as_bool(), Some(true));
    assert_eq!(json["reason"][0].as_str(), Some("not-on-grid"));
    assert_eq!(json["flagged"].as_u64(), Some(81));
    for v in 1..82 {
        assert_eq!(json["reason"][v].as_str(), Some("uninformative"));
        assert!((l1[v].as_f64().unwrap() - 1.0).abs() < 1e-10);
    }
}
