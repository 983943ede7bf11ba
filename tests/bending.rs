//! Isometric bending guided by trajectories (paper §5.2.2): every frame stays
//! isometric to the original mesh (L-err < 1e-4) while the handles run along
//! their polylines and reach the trajectory ends.

use isopanel::isometry::bending::{bend, trajectory_ends, BendOptions, Frame, Trajectory};
use isopanel::mesh::Grid;
use isopanel::Vec3;
use std::time::Instant;

/// A piece of a unit-radius cylinder (axis x), cross-section arc length 1.
fn cylinder_piece(n: usize) -> Grid {
    Grid::from_fn(n, n, (0.0, 1.0), (-0.5, 0.5), |x, th| {
        Vec3::new(x, th.sin(), 1.0 - th.cos())
    })
}

fn report(name: &str, frames: &[Frame], secs: f64) {
    for (k, f) in frames.iter().enumerate() {
        println!(
            "{name} frame {k:2}: L-err {:.3e}  diag-err {:.3e}  handle error {:.3e}  (i-field step: L-err {:.3e}, handle error {:.3e})",
            f.l_err, f.diag_err, f.handle_error, f.predictor_l_err, f.predictor_handle_error
        );
    }
    println!("{name}: {} frames in {:.0} ms", frames.len(), secs * 1e3);
}

/// Largest distance of a handle from its trajectory end in the last frame.
fn end_distance(g: &Grid, traj: &[Trajectory], frames: &[Frame]) -> f64 {
    let last = &frames[frames.len() - 1].grid;
    traj.iter()
        .zip(trajectory_ends(g, traj))
        .map(|(t, e)| (last.pts[t.handle] - e).norm())
        .fold(0.0, f64::max)
}

fn check(g: &Grid, traj: &[Trajectory], frames: &[Frame], steps: usize, max_l_err: f64) {
    assert_eq!(frames.len(), steps + 1);
    let diag = g.bbox_diagonal();
    for (k, f) in frames.iter().enumerate() {
        assert!(f.l_err < max_l_err, "frame {k}: L-err {:e}", f.l_err);
        assert!(
            f.diag_err < 1e-4,
            "frame {k}: diagonal error {:e}",
            f.diag_err
        );
        assert!(
            f.handle_error < 1e-6 * diag,
            "frame {k}: a handle is {:e} off its trajectory point",
            f.handle_error
        );
    }
    let moved = traj
        .iter()
        .zip(trajectory_ends(g, traj))
        .map(|(t, e)| (g.pts[t.handle] - e).norm())
        .fold(0.0, f64::max);
    let d = end_distance(g, traj, frames);
    println!("handles end {d:.3e} from their trajectory ends (largest trajectory span {moved:.3})");
    assert!(
        d < 1e-6 * diag,
        "a handle ends {d:e} from its trajectory end"
    );
}

/// The two straight edges of a cylinder piece move towards each other and
/// up along two-segment polylines: the piece rolls up (radius 1 → ≈ 0.6).
#[test]
fn rolling_a_cylinder_piece_by_its_edges() {
    let n = 17;
    let g = cylinder_piece(n);
    let mut traj = Vec::new();
    for i in 0..n {
        for (j, s) in [(0usize, 1.0f64), (n - 1, -1.0)] {
            let p = g.at(i, j);
            traj.push(Trajectory {
                handle: g.idx(i, j),
                points: vec![
                    p + Vec3::new(0.0, s * 0.06, 0.08),
                    p + Vec3::new(0.0, s * 0.15, 0.13),
                ],
            });
        }
    }
    let o = BendOptions {
        steps: 8,
        ..Default::default()
    };
    let t = Instant::now();
    let frames = bend(&g, &traj, &o).unwrap();
    report("rolling", &frames, t.elapsed().as_secs_f64());
    check(&g, &traj, &frames, 8, 1e-4);
}

/// A flat sheet with one edge held in place curls up as its opposite edge
/// runs along a polyline arc (the far edge ends 0.86 from the fixed one).
#[test]
fn curling_a_flat_sheet_with_one_edge_held() {
    let n = 17;
    let g = Grid::from_fn(n, n, (0.0, 1.0), (0.0, 1.0), |x, y| Vec3::new(x, y, 0.0));
    let mut traj = Vec::new();
    for i in 0..n {
        let fixed = g.at(i, 0);
        traj.push(Trajectory {
            handle: g.idx(i, 0),
            points: vec![fixed],
        });
        let x = fixed.x;
        traj.push(Trajectory {
            handle: g.idx(i, n - 1),
            points: vec![
                Vec3::new(x, 0.97, 0.2),
                Vec3::new(x, 0.9, 0.35),
                Vec3::new(x, 0.7, 0.5),
            ],
        });
    }
    let o = BendOptions {
        steps: 10,
        ..Default::default()
    };
    let t = Instant::now();
    let frames = bend(&g, &traj, &o).unwrap();
    report("curling", &frames, t.elapsed().as_secs_f64());
    check(&g, &traj, &frames, 10, 1e-4);
}

/// Point handles (the paper's Fig. 6 setting): two edge midpoints of a
/// cylinder piece pulled towards each other. The bending concentrates
/// around the handles, where the discrete isometry's edge error is largest.
#[test]
fn two_point_handles_on_a_cylinder_piece() {
    let n = 17;
    let g = cylinder_piece(n);
    let (a, b) = (g.at(8, 0), g.at(8, n - 1));
    let traj = vec![
        Trajectory {
            handle: g.idx(8, 0),
            points: vec![
                a + Vec3::new(0.0, 0.03, 0.04),
                a + Vec3::new(0.0, 0.075, 0.065),
            ],
        },
        Trajectory {
            handle: g.idx(8, n - 1),
            points: vec![
                b + Vec3::new(0.0, -0.03, 0.04),
                b + Vec3::new(0.0, -0.075, 0.065),
            ],
        },
    ];
    let o = BendOptions {
        steps: 16,
        ..Default::default()
    };
    let t = Instant::now();
    let frames = bend(&g, &traj, &o).unwrap();
    report("point handles", &frames, t.elapsed().as_secs_f64());
    check(&g, &traj, &frames, 16, 1e-4);
}

// ---- CLI: `isopanel bend SPEC.toml` ----

fn isopanel(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_isopanel"))
        .args(args)
        .output()
        .expect("run isopanel")
}

/// A flat 9×9 sheet (2 m) written as OBJ, and a spec curling it: the
/// j = 0 edge held (by `ij`), the j = 8 edge moved (by OBJ vertex number).
fn write_job(dir: &std::path::Path, extra: &str) -> std::path::PathBuf {
    let n = 9;
    let g = Grid::from_fn(n, n, (0.0, 2.0), (0.0, 2.0), |x, y| Vec3::new(x, y, 0.0));
    std::fs::create_dir_all(dir.join("meshes")).unwrap();
    isopanel::mesh::io::write_obj_grid(&dir.join("meshes/sheet.obj"), &g).unwrap();
    let mut s = String::from("mesh = \"meshes/sheet.obj\"\noutput = \"frames\"\nsteps = 4\n");
    s.push_str(extra);
    for i in 0..n {
        let x = 2.0 * i as f64 / (n - 1) as f64;
        s.push_str(&format!(
            "[[handles]]\nij = [{i}, 0]\ntrajectory = [[{x}, 0.0, 0.0]]\n"
        ));
        s.push_str(&format!(
            "[[handles]]\nvertex = {}\ntrajectory = [[{x}, 1.94, 0.4], [{x}, 1.8, 0.7], [{x}, 1.4, 1.0]]\n",
            i * n + n
        ));
    }
    let spec = dir.join("bend.toml");
    std::fs::write(&spec, s).unwrap();
    spec
}

#[test]
fn cli_bend_writes_frames_and_errors() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write_job(dir.path(), "");
    let r = isopanel(&["bend", spec.to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&r.stdout);
    println!("{stdout}{}", String::from_utf8_lossy(&r.stderr));
    assert_eq!(r.status.code(), Some(0));
    let out = dir.path().join("frames");
    for k in 0..=4 {
        let f = isopanel::mesh::io::read_obj_grid(&out.join(format!("frame_{k:03}.obj"))).unwrap();
        assert_eq!((f.rows, f.cols), (9, 9));
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("frames.json")).unwrap()).unwrap();
    let frames = json["frames"].as_array().unwrap();
    assert_eq!(frames.len(), 5);
    for f in frames {
        let (l, d) = (
            f["l_err"].as_f64().unwrap(),
            f["diag_err"].as_f64().unwrap(),
        );
        assert!(
            l < 1e-4 && d < 1e-4,
            "frame {}: L-err {l}, diag-err {d}",
            f["frame"]
        );
    }
    assert!(json["max_l_err"].as_f64().unwrap() < 1e-4);
    // the moved edge ends on its trajectory ends (model units: 2 m sheet)
    let ends = json["end_distance"].as_array().unwrap();
    assert_eq!(ends.len(), 18);
    assert!(ends.iter().all(|d| d.as_f64().unwrap() < 1e-6));
    // the last frame's moved-edge vertex (OBJ vertex 9 = grid (0, 8)) sits at [0, 1.4, 1.0]
    let last = isopanel::mesh::io::read_obj_grid(&out.join("frame_004.obj")).unwrap();
    assert!((last.at(0, 8) - Vec3::new(0.0, 1.4, 1.0)).norm() < 1e-6);
}

#[test]
fn cli_bend_refuses_bad_specs() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write_job(dir.path(), "stpes = 3\n");
    let r = isopanel(&["bend", spec.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&r.stderr);
    println!("{err}");
    assert_eq!(r.status.code(), Some(2));
    assert!(err.contains("bend.toml") && err.contains("stpes"));

    let bad = dir.path().join("bad.toml");
    std::fs::write(
        &bad,
        "mesh = \"meshes/sheet.obj\"\n[[handles]]\nij = [3, 9]\ntrajectory = [[0, 0, 0]]\n",
    )
    .unwrap();
    let r = isopanel(&["bend", bad.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&r.stderr);
    println!("{err}");
    assert_eq!(r.status.code(), Some(2));
    assert!(err.contains("handles[0].ij") && err.contains("9×9"));

    std::fs::write(
        &bad,
        "mesh = \"meshes/sheet.obj\"\n[[handles]]\nvertex = 100\ntrajectory = []\n",
    )
    .unwrap();
    let r = isopanel(&["bend", bad.to_str().unwrap()]);
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("handles[0].trajectory"));

    std::fs::write(
        &bad,
        "mesh = \"missing.obj\"\n[[handles]]\nvertex = 1\ntrajectory = [[0, 0, 1]]\n",
    )
    .unwrap();
    let r = isopanel(&["bend", bad.to_str().unwrap()]);
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("missing.obj"));

    let tri = dir.path().join("tri.obj");
    std::fs::write(&tri, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    std::fs::write(
        &bad,
        "mesh = \"tri.obj\"\n[[handles]]\nvertex = 1\ntrajectory = [[0, 0, 1]]\n",
    )
    .unwrap();
    let r = isopanel(&["bend", bad.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2));
    assert!(err.contains("tri.obj") && err.contains("quads"), "{err}");
}
