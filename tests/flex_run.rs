//! `isopanel flex` end to end (paper §5.2.1): the catenoid and its
//! ω-bending give an exactly flexible rotational net that matches the
//! closed form; the shipped freeform bending (`configs/flex-bend.toml`)
//! gives near-planar, rigid faces that really move; the command's outputs,
//! names and refusals.

use std::path::Path;
use std::process::Command;

use isopanel::flex::pipeline::{flex_pair, FlexJob};
use isopanel::mesh::io::{read_obj_grid, write_obj_grid};
use isopanel::mesh::Grid;
use isopanel::registration::global::rigid_fit;
use isopanel::Vec3;

fn isopanel(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_isopanel"))
        .args(args)
        .output()
        .expect("run isopanel")
}

/// `∫_a^b f` by composite Simpson with `n` (even) intervals.
fn simpson(f: impl Fn(f64) -> f64, a: f64, b: f64, n: usize) -> f64 {
    let h = (b - a) / n as f64;
    let mut s = f(a) + f(b);
    for k in 1..n {
        s += f(a + k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 };
    }
    s * h / 3.0
}

/// The catenoid `(cosh t cos φ, cosh t sin φ, t)` on `t ∈ [−0.5, 0.5]`,
/// `φ ∈ [0, 1]` (rows along the meridians' parameter t, columns along φ),
/// and its ω-bending `φ′ = ωφ`, `r′ = r/ω`, `z′` by unit speed.
fn catenoid_pair(rows: usize, cols: usize, omega: f64) -> (Grid, Grid) {
    let (t0, t1) = (-0.5, 0.5);
    let phi = Grid::from_fn(rows, cols, (t0, t1), (0.0, 1.0), |t, p| {
        Vec3::new(t.cosh() * p.cos(), t.cosh() * p.sin(), t)
    });
    let dz = |t: f64| (t.cosh().powi(2) - (t.sinh() / omega).powi(2)).sqrt();
    let phi2 = Grid::from_fn(rows, cols, (t0, t1), (0.0, 1.0), |t, p| {
        let r = t.cosh() / omega;
        let z = simpson(dz, 0.0, t, 2000);
        Vec3::new(r * (omega * p).cos(), r * (omega * p).sin(), z)
    });
    (phi, phi2)
}

/// The angle `α` between consecutive meridian planes of a rotational net,
/// measured on `g`: a parallel is a regular polygon, whose turning angle
/// at a vertex is `α`. Mean over the interior vertices of every row.
fn measured_alpha(g: &Grid) -> f64 {
    let (mut s, mut n) = (0.0, 0.0);
    for i in 0..g.rows {
        for j in 1..g.cols - 1 {
            let a = g.at(i, j) - g.at(i, j - 1);
            let b = g.at(i, j + 1) - g.at(i, j);
            s += a.angle(&b);
            n += 1.0;
        }
    }
    s / n
}

/// The closed-form flexion of the rotational net `m0` (`R_z(jα)(r_i, 0,
/// h_i)`) to the turning angle `alpha`: `r_i′ = r_i sin(α/2)/sin(α′/2)`, the
/// legs kept. Profile read off `m0`'s first two columns.
fn rotational_closed_form(m0: &Grid, alpha: f64) -> Grid {
    let a0 = measured_alpha(m0);
    // r_i from the parallel edge: |v_{i,1} − v_{i,0}| = 2 r_i sin(α/2)
    let r: Vec<f64> = (0..m0.rows)
        .map(|i| (m0.at(i, 1) - m0.at(i, 0)).norm() / (2.0 * (a0 / 2.0).sin()))
        .collect();
    let r2: Vec<f64> = r
        .iter()
        .map(|ri| ri * (a0 / 2.0).sin() / (alpha / 2.0).sin())
        .collect();
    let mut h2 = vec![0.0];
    for i in 0..m0.rows - 1 {
        let leg = (m0.at(i + 1, 0) - m0.at(i, 0)).norm();
        // the sign of the height step as on m0 (its profile runs upwards)
        h2.push(h2[i] + (leg * leg - (r2[i + 1] - r2[i]).powi(2)).sqrt());
    }
    let mut pts = Vec::with_capacity(m0.vertex_count());
    for i in 0..m0.rows {
        for j in 0..m0.cols {
            let p = alpha * j as f64;
            pts.push(Vec3::new(r2[i] * p.cos(), r2[i] * p.sin(), h2[i]));
        }
    }
    Grid::new(m0.rows, m0.cols, pts)
}

/// Largest distance of `b` to `a` after the best rigid fit of `a` onto
/// `b`, over `b`'s bounding-box diagonal.
fn aligned_distance(a: &Grid, b: &Grid) -> f64 {
    let iso = rigid_fit(&a.pts, &b.pts);
    a.pts
        .iter()
        .zip(&b.pts)
        .map(|(p, q)| (iso.transform_point(&(*p).into()).coords - q).norm())
        .fold(0.0, f64::max)
        / b.bbox_diagonal()
}

#[test]
fn catenoid_to_its_omega_bending_flexes_exactly_as_the_closed_form() {
    let (phi, phi2) = catenoid_pair(17, 17, 1.5);
    let job = FlexJob {
        quads: 16,
        steps: 4,
        ..FlexJob::default()
    };
    let run = flex_pair(&phi, &phi2, &job, Path::new("catenoid")).unwrap();
    let m = &run.metrics;
    println!(
        "catenoid: net {}x{} from input {}, residual {:.3e} (rigidity {:.3e}, planarity max {:.3e}), \
         σ7/σ1 {:.3e}, end {:.3e}, procrustes {:.3e}, stages {:?}",
        run.net.m.rows,
        run.net.m.cols,
        run.net.from_input,
        run.path.residual,
        m.rigidity_max,
        m.planarity_max,
        m.sigma7_over_sigma1,
        run.end_distance,
        m.procrustes_rel,
        run.path
            .stages
            .iter()
            .map(|s| (s.name.as_str(), s.iterations, s.residual))
            .collect::<Vec<_>>()
    );
    // meridians and parallels are the common conjugate directions: the net
    // is the input grid itself
    assert!(run.net.from_input);
    // the issue asks ≤ 1e-10 and a closed-form match ≤ 1e-8; measured
    // 2.8e-15 and 1.3e-15 (bounds near them)
    assert!(run.path.residual <= 1e-13, "residual {}", run.path.residual);
    assert!(
        run.end_distance <= 1e-3,
        "end distance {}",
        run.end_distance
    );
    assert!(m.procrustes_rel >= 1e-2, "procrustes {}", m.procrustes_rel);
    let m0 = &run.path.positions[0];
    let mut worst = 0.0f64;
    for (k, mk) in run.path.positions.iter().enumerate() {
        let alpha = measured_alpha(mk);
        let d = aligned_distance(&rotational_closed_form(m0, alpha), mk);
        println!("  M_{k}: α = {alpha:.9}, closed form within {d:.3e}");
        worst = worst.max(d);
    }
    assert!(worst <= 1e-13, "closed form off by {worst}");
    // the flexion turns the meridian planes from α towards ωα
    let (a0, at) = (
        measured_alpha(m0),
        measured_alpha(run.path.positions.last().unwrap()),
    );
    assert!(at / a0 > 1.4, "α went from {a0} to {at}");
}

/// `isopanel bend configs/flex-bend.toml` into `dir/bend`, then
/// `isopanel flex` of its first and last frames into `dir/flex`.
fn freeform(dir: &Path) -> serde_json::Value {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let bend = dir.join("bend");
    let r = isopanel(&[
        "bend",
        root.join("configs/flex-bend.toml").to_str().unwrap(),
        "-o",
        bend.to_str().unwrap(),
    ]);
    assert_eq!(
        r.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );
    let flex = dir.join("flex");
    let r = isopanel(&[
        "flex",
        bend.join("frame_000.obj").to_str().unwrap(),
        bend.join("frame_008.obj").to_str().unwrap(),
        "-o",
        flex.to_str().unwrap(),
    ]);
    println!(
        "{}{}",
        String::from_utf8_lossy(&r.stdout),
        String::from_utf8_lossy(&r.stderr)
    );
    assert_eq!(r.status.code(), Some(0));
    for k in 0..=4 {
        let g = read_obj_grid(&flex.join(format!("net-{k:03}.obj"))).unwrap();
        assert!(g.rows >= 3 && g.cols >= 3);
    }
    assert!(flex.join("directions.vtk").is_file());
    serde_json::from_str(&std::fs::read_to_string(flex.join("metrics.json")).unwrap()).unwrap()
}

#[test]
fn freeform_bending_gives_planar_rigid_faces_that_move() {
    let dir = tempfile::tempdir().unwrap();
    let j = freeform(dir.path());
    println!("{}", serde_json::to_string_pretty(&j).unwrap());
    let f = |k: &str| {
        j[k].as_f64()
            .unwrap_or_else(|| panic!("metrics.json lacks {k}"))
    };
    assert_eq!(j["positions"].as_u64(), Some(5));
    // the targets: planarity avg ≤ 1e-3 (the paper: 7e-4), rigidity
    // ≤ 1e-5, M_T within 1e-3 of Φ′, moved at least 1e-2
    assert!(
        f("planarity_avg") <= 1e-3,
        "planarity avg {}",
        f("planarity_avg")
    );
    assert!(f("rigidity_max") <= 1e-5, "rigidity {}", f("rigidity_max"));
    assert!(
        f("end_distance") <= 1e-3,
        "end distance {}",
        f("end_distance")
    );
    assert!(
        f("procrustes_rel") >= 1e-2,
        "procrustes {}",
        f("procrustes_rel")
    );
    // regression bounds near the figures measured (7.2e-5, 4.0e-4, 2.0e-6,
    // 6.3e-4, 1.32e-2; shortest edge 0.48 of the mean)
    assert!(f("planarity_avg") <= 1.5e-4 && f("planarity_max") <= 8e-4);
    assert!(f("rigidity_max") <= 4e-6);
    assert!(f("edge_min_rel") >= 0.4);
    // a flexion, not two rigid states: M_k moves about k/T of the way
    let path: Vec<f64> = j["procrustes_path"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(path.len(), 5);
    for (k, p) in path.iter().enumerate() {
        let share = p / path[4];
        assert!(
            (share - k as f64 / 4.0).abs() <= 0.1,
            "M_{k} moved {share} of the way: {path:?}"
        );
    }
    assert!(f("sigma7_over_sigma1").is_finite());
}

#[test]
fn flex_refuses_what_it_cannot_use_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (phi, phi2) = catenoid_pair(9, 9, 1.25);
    write_obj_grid(&d.join("phi.obj"), &phi).unwrap();
    write_obj_grid(&d.join("phi2.obj"), &phi2).unwrap();
    let small = Grid::from_fn(7, 9, (0.0, 1.0), (0.0, 1.0), |u, v| Vec3::new(u, v, u * v));
    write_obj_grid(&d.join("small.obj"), &small).unwrap();
    // a rigid motion of Φ: no conjugate directions to follow
    let moved = phi.map(|p| Vec3::new(-p.y, p.x, p.z + 1.0));
    write_obj_grid(&d.join("moved.obj"), &moved).unwrap();
    // Φ scaled: not isometric
    let scaled = phi.map(|p| p * 1.3);
    write_obj_grid(&d.join("scaled.obj"), &scaled).unwrap();
    std::fs::write(d.join("phi.stl"), "solid x\nendsolid x\n").unwrap();
    let s = |p: &str| d.join(p).to_str().unwrap().to_string();
    let out = s("out");
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec![s("phi.obj"), s("small.obj")], "small.obj"),
        (vec![s("phi.obj"), s("moved.obj")], "rigid motion"),
        (vec![s("phi.obj"), s("scaled.obj")], "not isometric"),
        (vec![s("phi.obj"), s("phi.stl")], "OBJ"),
        (vec![s("phi.obj")], "two grids"),
        (
            vec![s("phi.obj"), s("phi2.obj"), "--steps".into(), "0".into()],
            "--steps",
        ),
        (
            vec![s("phi.obj"), s("phi2.obj"), "--quads".into(), "1".into()],
            "--quads",
        ),
        (
            vec!["--net".into(), s("phi.obj"), "--amount".into(), "-1".into()],
            "--amount",
        ),
    ];
    for (args, needle) in cases {
        let mut a: Vec<&str> = vec!["flex"];
        a.extend(args.iter().map(|s| s.as_str()));
        a.extend(["-o", out.as_str()]);
        let r = isopanel(&a);
        let err = String::from_utf8_lossy(&r.stderr);
        println!("{a:?}: {err}");
        assert_eq!(r.status.code(), Some(2), "{a:?}");
        assert!(err.contains(needle), "{a:?}: {err}");
        assert_eq!(err.lines().count(), 1, "one line: {err}");
        assert!(!d.join("out").exists(), "{a:?} wrote its folder");
    }
}

/// A Miura-ori sheet, `v_ij = A_i + B_j` with zig-zags `A_i = (i a, s[i odd],
/// 0)` and `B_j = (0, j b, h[j odd])`: parallelogram faces, one degree of
/// freedom of rigid folding.
fn miura(rows: usize, cols: usize) -> Grid {
    let (a, s, b, h) = (1.0, 0.4, 1.0, 0.5);
    let mut pts = Vec::new();
    for i in 0..rows {
        for j in 0..cols {
            pts.push(Vec3::new(
                i as f64 * a,
                j as f64 * b + s * (i % 2) as f64,
                h * (j % 2) as f64,
            ));
        }
    }
    Grid::new(rows, cols, pts)
}

#[test]
fn flex_net_folds_a_miura_sheet_along_its_own_flexion() {
    let dir = tempfile::tempdir().unwrap();
    let net = dir.path().join("miura.obj");
    write_obj_grid(&net, &miura(7, 7)).unwrap();
    let out = dir.path().join("out");
    let r = isopanel(&[
        "flex",
        "--net",
        net.to_str().unwrap(),
        "--steps",
        "3",
        "-o",
        out.to_str().unwrap(),
    ]);
    println!(
        "{}{}",
        String::from_utf8_lossy(&r.stdout),
        String::from_utf8_lossy(&r.stderr)
    );
    assert_eq!(r.status.code(), Some(0));
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    println!("{}", serde_json::to_string_pretty(&j).unwrap());
    assert_eq!(j["positions"].as_u64(), Some(4));
    assert!(j["end_distance"].is_null());
    assert!(j["residual"].as_f64().unwrap() <= 1e-10);
    assert!(j["rigidity_max"].as_f64().unwrap() <= 1e-10);
    assert!(j["procrustes_rel"].as_f64().unwrap() >= 1e-2);
    // M_0 is the given net, untouched
    let m0 = read_obj_grid(&out.join("net-000.obj")).unwrap();
    let given = miura(7, 7);
    let off = m0
        .pts
        .iter()
        .zip(&given.pts)
        .map(|(p, q)| (p - q).norm())
        .fold(0.0, f64::max);
    assert!(off <= 1e-12, "M_0 moved by {off}");
    for k in 1..=3 {
        let mk = read_obj_grid(&out.join(format!("net-{k:03}.obj"))).unwrap();
        assert!(
            aligned_distance(&m0, &mk) > 1e-3,
            "M_{k} is M_0 moved rigidly"
        );
    }
}

#[test]
fn flex_net_on_a_translational_net_finds_no_flexion_and_says_so() {
    // The paraboloid's own grid is a translational net a_i + b_j: planar
    // faces and infinitesimally flexible (σ₇/σ₁ ~ 1e-11), yet it has no
    // finite flexion: everything is written, a warning names the residual,
    // exit 1.
    let dir = tempfile::tempdir().unwrap();
    let g = Grid::from_fn(9, 9, (-3.0, 3.0), (-2.0, 2.0), |x, y| {
        Vec3::new(x, y, 1.5 - x * x / 16.0 - y * y / 12.0)
    });
    let net = dir.path().join("cap.obj");
    write_obj_grid(&net, &g).unwrap();
    let out = dir.path().join("out");
    let r = isopanel(&[
        "flex",
        "--net",
        net.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    println!("{}{err}", String::from_utf8_lossy(&r.stdout));
    assert_eq!(r.status.code(), Some(1));
    assert!(err.contains("no flexion found"), "{err}");
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    assert!(j["sigma7_over_sigma1"].as_f64().unwrap() < 1e-8);
    assert!(j["residual"].as_f64().unwrap() > 1e-6);
}

#[test]
fn ratio_writes_only_into_its_own_folder() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (phi, phi2) = catenoid_pair(9, 9, 1.25);
    write_obj_grid(&d.join("phi.obj"), &phi).unwrap();
    write_obj_grid(&d.join("phi2.obj"), &phi2).unwrap();
    let s = |p: &str| d.join(p).to_str().unwrap().to_string();
    // a folder someone else made is not written into
    std::fs::create_dir(d.join("theirs")).unwrap();
    std::fs::write(d.join("theirs/keep.txt"), "mine").unwrap();
    for out in [vec!["-o".to_string(), s("theirs")], vec![]] {
        let mut a = vec!["ratio".to_string(), s("phi.obj"), s("phi2.obj")];
        a.extend(out);
        let a: Vec<&str> = a.iter().map(|x| x.as_str()).collect();
        let r = isopanel(&a);
        let err = String::from_utf8_lossy(&r.stderr);
        println!("{a:?}: {err}");
        assert_eq!(r.status.code(), Some(2));
        assert_eq!(err.lines().count(), 1, "{err}");
    }
    assert!(!d.join("theirs/ratio.json").exists());
    // its own folder: written, with the marker, and replaced on a rerun
    for _ in 0..2 {
        let r = isopanel(&["ratio", &s("phi.obj"), &s("phi2.obj"), "-o", &s("mine")]);
        assert_eq!(r.status.code(), Some(0));
    }
    assert!(d.join("mine/ratio.json").is_file() && d.join("mine/.isopanel-output").is_file());
}
