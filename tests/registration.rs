//! Registration of panels to molds (paper §4, §5.1.1): global placement, Algorithm 1
//! with and without the panel free to move, registration up to scale.

use isopanel::curvature::jets::{jets_on_grid, JetOptions};
use isopanel::curvature::panel::{panel_curvature, PanelCurvature};
use isopanel::mesh::Grid;
use isopanel::molds::{pseudosphere, Mold, PlacedMold};
use isopanel::registration::global::place;
use isopanel::Vec3;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion};

fn moved(g: &Grid, m: &Isometry3<f64>) -> Grid {
    g.map(|p| m.transform_point(&Point3::from(*p)).coords)
}

fn some_motion() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(3.0, -1.0, 7.5),
        UnitQuaternion::from_scaled_axis(Vec3::new(0.3, -1.1, 0.7)),
    )
}

/// A piece of the sphere of radius `r`: about 1.2 × 1.0 model units.
fn sphere_piece(n: usize, r: f64) -> Grid {
    let (du, dv) = (0.6 / r, 0.5 / r);
    let g = Grid::from_fn(n, n, (-du, du), (-dv, dv), |u, v| {
        Vec3::new(r * u.cos() * v.sin(), r * u.sin(), r * u.cos() * v.cos())
    });
    moved(&g, &some_motion())
}

/// A piece of the pseudosphere of scale `a`, `t ∈ [0.6, 1.4]`, `φ ∈ ±0.4`.
fn pseudosphere_piece(n: usize, a: f64) -> Grid {
    let g = Grid::from_fn(n, n, (0.6, 1.4), (-0.4, 0.4), |t, phi| {
        pseudosphere::point(a, t, phi)
    });
    moved(&g, &some_motion())
}

fn curvature_of(g: &Grid) -> PanelCurvature {
    panel_curvature(g, &jets_on_grid(g, &JetOptions::default()))
}

fn max_distance(g: &Grid, m: &PlacedMold) -> f64 {
    g.pts
        .iter()
        .map(|p| m.closest(p).signed_distance.abs())
        .fold(0.0, f64::max)
}

#[test]
fn global_sphere_fit_finds_the_sphere_of_the_panel() {
    let g = sphere_piece(32, 3.0);
    let m = place(&g, &curvature_of(&g), &Mold::Sphere { radius: 3.0 });
    let c = m.to_world(&Vec3::zeros());
    let truth = some_motion().translation.vector;
    assert!(
        (c - truth).norm() < 1e-10,
        "centre off by {}",
        (c - truth).norm()
    );
    assert!(max_distance(&g, &m) < 1e-10);
    // A radius a little off: the centre stays on the concave side.
    let m2 = place(&g, &curvature_of(&g), &Mold::Sphere { radius: 3.3 });
    assert!((m2.to_world(&Vec3::zeros()) - truth).norm() < 0.5);
}

#[test]
fn global_plane_fit_is_the_pca_plane() {
    let g = moved(
        &Grid::from_fn(16, 16, (0.0, 1.0), (0.0, 2.0), |u, v| Vec3::new(u, v, 0.0)),
        &some_motion(),
    );
    let m = place(&g, &curvature_of(&g), &Mold::Plane);
    assert!(max_distance(&g, &m) < 1e-12);
}

#[test]
fn global_pseudosphere_placement_by_principal_curvatures() {
    let a = 2.0;
    let g = pseudosphere_piece(32, a);
    let pc = curvature_of(&g);
    let start = isopanel::registration::global::place_pseudosphere_by_curvature(&g, &pc, a);
    let d0 = max_distance(&g, &start) / g.bbox_diagonal();
    let m = place(&g, &pc, &Mold::Pseudosphere { scale: a });
    let d1 = max_distance(&g, &m) / g.bbox_diagonal();
    eprintln!("pseudosphere placement: curvature start {d0:.3e}, after ICP {d1:.3e}");
    assert!(d0 < 2e-2);
    assert!(d1 < 1e-8);
}

use isopanel::mesh::trimesh::SurfaceIndex;
use isopanel::molds::MoldKind;
use isopanel::registration::global::place_pseudosphere_by_curvature;
use isopanel::registration::{
    register, register_to, register_up_to_scale, DesignSurface, PanelFit, Registrar,
    RegistrationParams,
};

fn env_params(mut p: RegistrationParams) -> RegistrationParams {
    if let Ok(v) = std::env::var("LF_FLOOR") {
        p.fair_floor = v.parse().unwrap();
    }
    p
}

fn report(name: &str, f: &PanelFit) {
    let m = &f.metrics;
    eprintln!(
        "{name}: iterations {} converged {} | δ_mold max {:.2e} avg {:.2e} | δ_panel max {:.2e} avg {:.2e} (normalized) | L-err {:.2e} diag-err {:.2e}",
        m.iterations,
        m.converged,
        m.delta_mold_max_rel,
        m.delta_mold_avg_rel,
        m.delta_panel_max_rel,
        m.delta_panel_avg_rel,
        m.l_err,
        m.diag_err
    );
}

/// `mold` moved by a small rigid motion about `about`.
fn displaced(m: &PlacedMold, shift: Vec3, angle: Vec3, about: Vec3) -> PlacedMold {
    let d = Isometry3::from_parts(
        Translation3::from(about + shift),
        UnitQuaternion::from_scaled_axis(angle),
    ) * Isometry3::from_parts(Translation3::from(-about), UnitQuaternion::identity());
    PlacedMold::new(m.mold.clone(), d * m.placement)
}

fn centroid(g: &Grid) -> Vec3 {
    g.pts.iter().sum::<Vec3>() / g.pts.len() as f64
}

/// A piece of a cone of half-angle 0.5 rad (developable).
fn cone_piece(n: usize) -> Grid {
    let alpha: f64 = 0.5;
    let g = Grid::from_fn(n, n, (2.0, 3.0), (-0.4, 0.4), |u, th| {
        Vec3::new(
            u * alpha.sin() * th.cos(),
            u * alpha.sin() * th.sin(),
            u * alpha.cos(),
        )
    });
    moved(&g, &some_motion())
}

/// A piece of a cylinder of radius 1.5 bent along an arc (developable).
fn cylinder_piece(n: usize) -> Grid {
    Grid::from_fn(n, n, (-0.5, 0.5), (0.0, 1.2), |a, y| {
        Vec3::new(1.5 * a.sin(), y, 1.5 * a.cos())
    })
}

fn sample_panel(name: &str, u: (f64, f64), v: (f64, f64), n: usize) -> Grid {
    let s = isopanel::mesh::samples::surface(name).unwrap();
    Grid::from_fn(n, n, u, v, |a, b| s.eval(a, b))
}

/// The sample's surface around a panel, finer than the panel, as a mesh.
fn design_around(name: &str, u: (f64, f64), v: (f64, f64)) -> SurfaceIndex {
    let (du, dv) = (0.3 * (u.1 - u.0), 0.3 * (v.1 - v.0));
    SurfaceIndex::from_grid(&sample_panel(
        name,
        (u.0 - du, u.1 + du),
        (v.0 - dv, v.1 + dv),
        97,
    ))
}

/// `λ_iso E_iso + λ_close^mold E_close^mold` after the last step: the part
/// of (10) measuring how isometric and how close to the mold the result is.
fn fit_energy(f: &PanelFit, p: &RegistrationParams) -> f64 {
    let term = |name: &str| {
        f.terms
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, e)| *e)
            .unwrap()
    };
    p.lambda_iso * term("iso") + p.lambda_close_mold * term("close_mold")
}

#[test]
fn sphere_piece_onto_its_sphere_from_a_displaced_start() {
    let r = 3.0;
    let g = sphere_piece(32, r);
    let truth = PlacedMold::new(
        Mold::Sphere { radius: r },
        Isometry3::from_parts(
            Translation3::from(some_motion().translation.vector),
            UnitQuaternion::identity(),
        ),
    );
    let diag = g.bbox_diagonal();
    let start = displaced(
        &truth,
        Vec3::new(0.01, -0.02, 0.015) * diag,
        Vec3::new(0.02, 0.01, -0.03),
        centroid(&g),
    );
    assert!(
        max_distance(&g, &start) / diag > 1e-2,
        "the start is displaced"
    );
    for move_panel in [true, false] {
        let p = env_params(RegistrationParams {
            move_panel,
            ..Default::default()
        });
        let f = register(&g, &start, None, &p).unwrap();
        report(&format!("sphere R=3 move_panel={move_panel}"), &f);
        assert!(f.metrics.delta_mold_max_rel < 1e-6);
        assert!(f.metrics.l_err < 1e-6);
        assert!(f.metrics.converged);
        assert!(f.metrics.iterations <= 10);
        // The metrics agree with the grids.
        assert!(
            (isopanel::isometry::metrics::l_err(&f.design, &f.on_mold) - f.metrics.l_err).abs()
                < 1e-15
        );
    }
}

#[test]
fn developable_panels_unroll_exactly_onto_the_plane() {
    for (name, g) in [("cone", cone_piece(32)), ("cylinder", cylinder_piece(32))] {
        let pc = curvature_of(&g);
        let plane = place(&g, &pc, &Mold::Plane);
        assert!(
            max_distance(&g, &plane) / g.bbox_diagonal() > 1e-2,
            "curved panel"
        );
        let p = env_params(RegistrationParams::default());
        let f = register(&g, &plane, None, &p).unwrap();
        report(name, &f);
        assert!(f.metrics.delta_mold_max_rel < 1e-6, "{name}: planar");
        assert!(f.metrics.l_err < 1e-4, "{name}: its own unrolling");
        assert!(f.metrics.converged);
        // The paper's constant weights do not unroll it (cone: measured L-err 7.0e-3; `docs/design.md`, "Deviations from the paper").
        let paper = register(&g, &plane, None, &RegistrationParams::paper()).unwrap();
        report(&format!("{name} (paper's constant weights)"), &paper);
        if name == "cone" {
            assert!(paper.metrics.l_err > 10.0 * f.metrics.l_err);
        }
    }
}

#[test]
fn pseudosphere_piece_onto_its_pseudosphere_from_the_curvature_placement() {
    let a = 2.0;
    let g = pseudosphere_piece(32, a);
    let pc = curvature_of(&g);
    let start = place_pseudosphere_by_curvature(&g, &pc, a);
    let d0 = max_distance(&g, &start) / g.bbox_diagonal();
    assert!(d0 > 1e-3, "the curvature placement alone is {d0:.2e} off");
    let p = env_params(RegistrationParams::default());
    let f = register(&g, &start, None, &p).unwrap();
    report("pseudosphere a=2", &f);
    assert!(f.metrics.delta_mold_avg_rel < 1e-5);
    assert!(f.metrics.l_err < 1e-4);
    assert!(f.metrics.converged);
    // No sliding along the meridian: the middle vertex keeps its meridian
    // parameter on the mold (the mold's symmetry lets it rotate about the
    // axis, which is harmless).
    let mid = g.idx(16, 16);
    let t_of = |q: &Vec3| {
        let c = start.to_canonical(q);
        (a / (c.x * c.x + c.z * c.z).sqrt()).max(1.0).acosh()
    };
    let (t_before, t_after) = (t_of(&g.pts[mid]), t_of(&f.on_mold.pts[mid]));
    let slide = a * (t_after.cosh().ln() - t_before.cosh().ln()).abs() / g.bbox_diagonal();
    eprintln!("pseudosphere: meridian slide of the middle vertex {slide:.2e} of the diagonal");
    assert!(slide < 1e-2);
}

/// Panels of the built-in freeform samples registered to the mold of a
/// curvature near their own (as a cluster centre would be).
/// A sample name and a parameter rectangle `(u, v)` on it.
type SamplePatch = (&'static str, (f64, f64), (f64, f64));

fn freeform_cases() -> Vec<SamplePatch> {
    vec![
        ("dome", (0.45, 0.52), (0.45, 0.53)),
        ("hypar", (0.6, 0.68), (0.3, 0.38)),
        ("wave-roof", (0.5, 0.55), (0.5, 0.55)),
        ("wave-roof", (0.7, 0.75), (0.7, 0.75)),
    ]
}

#[test]
fn freeform_panels_fit_the_mold_of_a_nearby_curvature() {
    for (name, u, v) in freeform_cases() {
        let g = sample_panel(name, u, v, 32);
        let design = design_around(name, u, v);
        let pc = curvature_of(&g);
        let kind = if pc.k_mean > 0.0 {
            MoldKind::Sphere
        } else {
            MoldKind::Pseudosphere
        };
        for factor in [1.0, 1.2] {
            let mold = place(&g, &pc, &Mold::with_curvature(kind, factor * pc.k_mean));
            // δ_panel bounded by 1e-3 of the panel diagonal.
            let tol = 1e-3 * g.bbox_diagonal();
            let free = env_params(RegistrationParams {
                delta_panel_max: Some(tol),
                ..Default::default()
            });
            let fixed = RegistrationParams {
                move_panel: false,
                ..free.clone()
            };
            let f_free = register(&g, &mold, Some(&design), &free).unwrap();
            let f_fixed = register(&g, &mold, Some(&design), &fixed).unwrap();
            let label = format!("{name} K={:.2e} mold K×{factor}", pc.k_mean);
            report(&format!("{label} move_panel"), &f_free);
            report(&format!("{label} fixed"), &f_fixed);
            for f in [&f_free, &f_fixed] {
                // Fig. 17's ranges.
                assert!(f.metrics.l_err <= 1.6e-3, "{label}");
                assert!(f.metrics.delta_mold_avg_rel <= 3e-4, "{label}");
                assert!(f.metrics.converged, "{label}");
            }
            let (e_free, e_fixed) = (fit_energy(&f_free, &free), fit_energy(&f_fixed, &fixed));
            eprintln!("{label}: fit energy free {e_free:.3e} fixed {e_fixed:.3e}");
            if factor != 1.0 {
                // Where the mold's curvature is off, moving the panel helps.
                assert!(e_free < e_fixed, "{label}: moving the panel must help");
            }
            assert!(f_free.metrics.delta_panel_max <= tol, "{label}");
            assert!(f_fixed.design == g, "{label}: fixed means fixed");
        }
    }
}

#[test]
fn up_to_scale_finds_the_curvature() {
    let p = RegistrationParams::default();
    let g = sphere_piece(32, 3.0);
    let (f, k) = register_up_to_scale(&g, MoldKind::Sphere, &p).unwrap();
    report("up to scale, sphere R=3", &f);
    eprintln!(
        "K = {k:.9} (1/9 = {:.9}), rel {:.2e}",
        1.0 / 9.0,
        k * 9.0 - 1.0
    );
    assert!((k * 9.0 - 1.0).abs() < 5e-3);
    assert!(f.metrics.l_err < 1e-4);
    assert!(f.metrics.delta_mold_max_rel < 1e-5);

    let g = pseudosphere_piece(32, 2.0);
    let (f, k) = register_up_to_scale(&g, MoldKind::Pseudosphere, &p).unwrap();
    report("up to scale, pseudosphere a=2", &f);
    eprintln!("K = {k:.9} (−1/4), rel {:.2e}", k / -0.25 - 1.0);
    assert!((k / -0.25 - 1.0).abs() < 1e-2);
    assert!(f.metrics.l_err < 1e-4);
    assert!(matches!(f.mold.mold, Mold::Pseudosphere { scale } if (scale - 2.0).abs() < 0.02));

    assert!(register_up_to_scale(&g, MoldKind::Plane, &p).is_err());
}

#[test]
fn a_reused_registrar_gives_the_same_bytes() {
    // Solvers are reused across panels of the same size; the result must
    // not depend on what the solver saw before.
    let p = RegistrationParams::default();
    let panels = [sphere_piece(32, 3.0), cone_piece(32), sphere_piece(32, 2.5)];
    let molds: Vec<PlacedMold> = panels
        .iter()
        .zip([
            Mold::Sphere { radius: 3.0 },
            Mold::Plane,
            Mold::Sphere { radius: 2.5 },
        ])
        .map(|(g, m)| place(g, &curvature_of(g), &m))
        .collect();
    let mut shared = Registrar::new();
    let reused: Vec<PanelFit> = panels
        .iter()
        .zip(&molds)
        .map(|(g, m)| shared.register(g, m, None, &p).unwrap())
        .collect();
    let fresh = register(&panels[2], &molds[2], None, &p).unwrap();
    assert_eq!(reused[2].on_mold, fresh.on_mold);
    assert_eq!(reused[2].design, fresh.design);
    assert_eq!(reused[2].energy, fresh.energy);
}

#[test]
fn analytic_design_surfaces_work_too() {
    let g = sphere_piece(16, 3.0);
    let truth = PlacedMold::new(
        Mold::Sphere { radius: 3.0 },
        Isometry3::from_parts(
            Translation3::from(some_motion().translation.vector),
            UnitQuaternion::identity(),
        ),
    );
    let f = register_to(
        &g,
        &truth,
        Some(&truth as &dyn DesignSurface),
        &RegistrationParams::default(),
    )
    .unwrap();
    assert!(f.metrics.delta_panel_max_rel < 1e-6);
    assert!(f.metrics.l_err < 1e-6);
}

#[test]
fn bad_parameters_are_refused() {
    let g = sphere_piece(8, 3.0);
    let m = place(&g, &curvature_of(&g), &Mold::Sphere { radius: 3.0 });
    for p in [
        RegistrationParams {
            lambda_iso: 0.0,
            ..Default::default()
        },
        RegistrationParams {
            fair_decay: 1.5,
            ..Default::default()
        },
        RegistrationParams {
            iterations: 0,
            ..Default::default()
        },
        RegistrationParams {
            epsilon: f64::NAN,
            ..Default::default()
        },
    ] {
        let e = register(&g, &m, None, &p).unwrap_err();
        assert_eq!(e.exit_code(), 2, "{e}");
    }
}

/// An OBJ of grid `g` with its vertices in reversed file order.
fn write_shuffled_obj(path: &std::path::Path, g: &Grid) {
    use std::fmt::Write;
    let n = g.pts.len();
    let file_index = |k: usize| n - k; // 1-based, reversed
    let mut s = String::new();
    for k in (0..n).rev() {
        let p = g.pts[k];
        writeln!(s, "v {:.17} {:.17} {:.17}", p.x, p.y, p.z).unwrap();
    }
    for f in g.faces() {
        let idx: Vec<String> = f.iter().map(|&v| file_index(v).to_string()).collect();
        writeln!(s, "f {}", idx.join(" ")).unwrap();
    }
    std::fs::write(path, s).unwrap();
}

fn face_lines(path: &std::path::Path) -> Vec<String> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter(|l| l.starts_with("f "))
        .map(String::from)
        .collect()
}

#[test]
fn cli_register_writes_panels_and_metrics() {
    let dir = tempfile::tempdir().unwrap();
    let panel = dir.path().join("panel.obj");
    let g = sphere_piece(16, 3.0);
    write_shuffled_obj(&panel, &g);
    let out = dir.path().join("out");
    let bin = env!("CARGO_BIN_EXE_isopanel");
    let run = std::process::Command::new(bin)
        .args(["register", "--panel"])
        .arg(&panel)
        .args(["--mold", "sphere:3", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    for key in [
        "delta_panel_max",
        "delta_panel_avg",
        "delta_mold_max",
        "delta_mold_avg",
        "delta_panel_max_rel",
        "delta_panel_avg_rel",
        "delta_mold_max_rel",
        "delta_mold_avg_rel",
        "l_err",
        "diag_err",
        "iterations",
        "converged",
        "energy",
    ] {
        assert!(m.get(key).is_some(), "metrics.json lacks {key}");
    }
    assert!(m.get("curvature").is_none());
    assert!(m["l_err"].as_f64().unwrap() < 1e-6);
    assert!(m["delta_mold_max_rel"].as_f64().unwrap() < 1e-6);
    assert_eq!(m["converged"], serde_json::json!(true));
    assert!(m["energy"].as_array().unwrap().len() >= 2);
    // Both panels keep the input's connectivity and vertex order: the
    // face lines are the input's, and on-mold vertices lie on the sphere
    // of radius 3 (the mold was fitted to the panel itself).
    for name in ["on-mold.obj", "placed.obj"] {
        assert_eq!(face_lines(&out.join(name)), face_lines(&panel), "{name}");
    }
    let placed = isopanel::mesh::io::read_obj(&out.join("placed.obj")).unwrap();
    let input = isopanel::mesh::io::read_obj(&panel).unwrap();
    for (a, b) in placed.vertices.iter().zip(&input.vertices) {
        assert!(
            (a - b).norm() < 1e-6,
            "the panel on its own design stays put"
        );
    }

    // Up to scale: the curvature key.
    let out2 = dir.path().join("scale");
    let run = std::process::Command::new(bin)
        .args(["register", "--panel"])
        .arg(&panel)
        .args(["--mold", "sphere", "--up-to-scale", "-o"])
        .arg(&out2)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out2.join("metrics.json")).unwrap()).unwrap();
    let k = m["curvature"].as_f64().unwrap();
    assert!((k * 9.0 - 1.0).abs() < 5e-3, "K = {k}");

    // Bad --mold syntax: exit 2 with a message naming the option.
    for bad in ["cylinder:2", "sphere:-1", "sphere:abc", "plane:3", "sphere"] {
        let run = std::process::Command::new(bin)
            .args(["register", "--panel"])
            .arg(&panel)
            .args(["--mold", bad, "-o"])
            .arg(dir.path().join("bad"))
            .output()
            .unwrap();
        assert_eq!(run.status.code(), Some(2), "--mold {bad}");
        let err = String::from_utf8_lossy(&run.stderr);
        assert!(err.contains("--mold"), "--mold {bad}: {err}");
    }
    // A missing panel file: exit 2 naming the file.
    let run = std::process::Command::new(bin)
        .args([
            "register",
            "--panel",
            "/nonexistent/panel.obj",
            "--mold",
            "plane",
            "-o",
        ])
        .arg(dir.path().join("bad"))
        .output()
        .unwrap();
    assert_eq!(run.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&run.stderr).contains("panel.obj"));
}

#[test]
fn up_to_scale_recovers_the_curvature_from_a_poor_start() {
    // The mold's size is the unknown: started 20–25% off, K must still come
    // out within the tolerances (0.5% sphere, 1% pseudosphere).
    let p = RegistrationParams::default();
    let g = sphere_piece(32, 3.0);
    for f in [0.8, 1.25] {
        let (fit, k) = Registrar::new()
            .register_up_to_scale_from(&g, MoldKind::Sphere, f / 9.0, &p)
            .unwrap();
        eprintln!(
            "sphere R=3 from K = {f}/9: K·9 = {:.6} after {} iterations, L-err {:.2e}",
            k * 9.0,
            fit.metrics.iterations,
            fit.metrics.l_err
        );
        assert!((k * 9.0 - 1.0).abs() < 5e-3, "K·9 = {}", k * 9.0);
        assert!(fit.metrics.l_err < 1e-4);
        assert!(fit.metrics.delta_mold_max_rel < 1e-5);
        assert!(matches!(fit.mold.mold, Mold::Sphere { radius } if (radius - 3.0).abs() < 0.015));
    }
    let g = pseudosphere_piece(32, 2.0);
    for f in [0.8, 1.25] {
        let (fit, k) = Registrar::new()
            .register_up_to_scale_from(&g, MoldKind::Pseudosphere, -f / 4.0, &p)
            .unwrap();
        eprintln!(
            "pseudosphere a=2 from K = −{f}/4: −4K = {:.6} after {} iterations, L-err {:.2e}",
            -4.0 * k,
            fit.metrics.iterations,
            fit.metrics.l_err
        );
        assert!((k / -0.25 - 1.0).abs() < 1e-2, "K = {k}");
        assert!(fit.metrics.l_err < 1e-4);
    }
}
