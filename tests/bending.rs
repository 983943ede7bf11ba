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
