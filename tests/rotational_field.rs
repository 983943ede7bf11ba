//! Steps 1–2 of paneling with molds of rotational symmetry (paper §5.1.2):
//! the near-Killing field with its dimension gate, and the grid aligned with
//! it. Ground truth: the catenoid–helicoid associate family (c = 1),
//! `X_θ(u,v) = cos θ (sinh v sin u, −sinh v cos u, u) + sin θ (cosh v cos u,
//! cosh v sin u, v)`, metric `cosh²v (du² + dv²)`, exact Killing field
//! `∂_u X_θ`, at θ = π/4 on a 32² grid whose parameter lines are rotated 30°
//! in the (u, v) plane (docs/rotational.md).

use std::f64::consts::FRAC_PI_4;
use std::path::Path;

use isopanel::isometry::killing::{killing_fields, KillingOptions};
use isopanel::mesh::Grid;
use isopanel::param::killing_coords::killing_coords;
use isopanel::rotational::aligned::aligned_grid;
use isopanel::rotational::field::{rotational_field, RotationalField};
use isopanel::Vec3;

const THETA: f64 = FRAC_PI_4;

fn associate(u: f64, v: f64) -> Vec3 {
    let (c, s) = (THETA.cos(), THETA.sin());
    c * Vec3::new(v.sinh() * u.sin(), -v.sinh() * u.cos(), u)
        + s * Vec3::new(v.cosh() * u.cos(), v.cosh() * u.sin(), v)
}

fn associate_du(u: f64, v: f64) -> Vec3 {
    let (c, s) = (THETA.cos(), THETA.sin());
    c * Vec3::new(v.sinh() * u.cos(), v.sinh() * u.sin(), 1.0)
        + s * Vec3::new(-v.cosh() * u.sin(), v.cosh() * u.cos(), 0.0)
}

/// Side of the square in (u, v): rotated 30° its v-extent is
/// `L (cos 30° + sin 30°) = 0.98`, inside v ∈ [0.2, 1.2].
const SIDE: f64 = 0.98 / 1.366_025_403_784_438_6;

/// (u, v) of node (i, j) of the rotated n×n grid.
fn rotated_uv(n: usize, i: usize, j: usize) -> (f64, f64) {
    let (a, b) = (
        SIDE * (i as f64 / (n - 1) as f64 - 0.5),
        SIDE * (j as f64 / (n - 1) as f64 - 0.5),
    );
    let (c, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
    (c * a - s * b, 0.7 + s * a + c * b)
}

fn rotated_grid(n: usize) -> (Grid, Vec<(f64, f64)>) {
    let uv: Vec<(f64, f64)> = (0..n)
        .flat_map(|i| (0..n).map(move |j| rotated_uv(n, i, j)))
        .collect();
    let pts = uv.iter().map(|&(u, v)| associate(u, v)).collect();
    (Grid::new(n, n, pts), uv)
}

/// `(u, v)` at a fractional index position, bilinear in the grid's cells.
fn uv_at(n: usize, uv: &[(f64, f64)], rc: [f64; 2]) -> (f64, f64) {
    let (r, c) = (
        rc[0].clamp(0.0, (n - 1) as f64),
        rc[1].clamp(0.0, (n - 1) as f64),
    );
    let (i, j) = (
        (r.floor() as usize).min(n - 2),
        (c.floor() as usize).min(n - 2),
    );
    let (x, y) = (r - i as f64, c - j as f64);
    let at = |i: usize, j: usize| uv[i * n + j];
    let mix = |f: fn((f64, f64)) -> f64| {
        (1.0 - x) * ((1.0 - y) * f(at(i, j)) + y * f(at(i, j + 1)))
            + x * ((1.0 - y) * f(at(i + 1, j)) + y * f(at(i + 1, j + 1)))
    };
    (mix(|p| p.0), mix(|p| p.1))
}

fn file() -> &'static Path {
    Path::new("skin.obj")
}

#[test]
fn t1_1_associate_surface_has_exactly_one_killing_field_and_it_is_d_du() {
    let (g, uv) = rotated_grid(32);
    let f = rotational_field(&g, file()).expect("one near-Killing field");
    eprintln!(
        "T1.1: eigenvalues {:?}, ω₁/ω₂ = {:.2e}, dimension {}",
        f.eigenvalues, f.ratio, f.dimension
    );
    assert_eq!(f.dimension, 1);
    // measured 7.1e-5 (a numpy experiment: 1e-7); the bound
    assert!(f.ratio <= 1e-4, "ω₁/ω₂ = {:e}", f.ratio);
    // best scalar fit s·∂_u X to w, relative max error
    let t: Vec<Vec3> = uv.iter().map(|&(u, v)| associate_du(u, v)).collect();
    let s = f.w.iter().zip(&t).map(|(w, t)| w.dot(t)).sum::<f64>()
        / t.iter().map(|t| t.norm_squared()).sum::<f64>();
    let err =
        f.w.iter()
            .zip(&t)
            .map(|(w, t)| (w - s * t).norm())
            .fold(0.0, f64::max)
            / t.iter().map(|t| (s * t).norm()).fold(0.0, f64::max);
    eprintln!("T1.1: field vs ∂_u X_θ, relative max error {err:.2e} (scale {s:.4})");
    // measured 6.5e-4 (a numpy experiment: 1.8e-5); the bound
    assert!(err <= 1e-3, "field error {err:e}");
    // why the gate refines killing_fields' estimate (field.rs docs): that
    // says 3 here, with a gap after ω₃ that does not grow with resolution
    let raw = killing_fields(&g, &KillingOptions::default()).expect("eigenpairs");
    let half = Grid::new(
        16,
        16,
        (0..16)
            .flat_map(|i| (0..16).map(move |j| (2 * i, 2 * j)))
            .map(|(i, j)| g.at(i, j))
            .collect(),
    );
    let coarse = killing_fields(&half, &KillingOptions::default()).expect("eigenpairs");
    let growth = raw.gaps[2] / coarse.gaps[2];
    eprintln!(
        "T1.1: killing_fields alone: dimension {}, gaps {:?}; growth of the gap after ω₃ from 16² to 32²: {growth:.2}",
        raw.dimension, raw.gaps
    );
    assert!(growth < 2.0, "{growth}");
    let rms = (f.w.iter().map(|w| w.norm_squared()).sum::<f64>() / f.w.len() as f64).sqrt();
    assert!((rms - 1.0).abs() < 1e-12);
}

#[test]
fn t1_2_aligned_grid_rows_are_parallels_with_square_steps() {
    let n = 32;
    let (g, uv) = rotated_grid(n);
    let f = rotational_field(&g, file()).expect("one near-Killing field");
    let a = aligned_grid(&g, &f, 31, file()).expect("aligned grid");
    let m = &a.grid;
    eprintln!(
        "T1.2: aligned grid {}×{}, step {:.5}, phi0 {:.4}, tau0 {:.4}",
        m.rows, m.cols, a.step, a.phi0, a.tau0
    );
    assert_eq!(m.rows, 32);
    assert!(m.cols >= 8, "{} columns", m.cols);
    assert_eq!(a.params.len(), m.vertex_count());

    // v is constant along each parallel (row), u along each column
    let nuv: Vec<(f64, f64)> = a.params.iter().map(|&rc| uv_at(n, &uv, rc)).collect();
    let std = |xs: &[f64]| {
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / xs.len() as f64).sqrt()
    };
    let row_std = (0..m.rows)
        .map(|i| {
            std(&(0..m.cols)
                .map(|j| nuv[i * m.cols + j].1)
                .collect::<Vec<_>>())
        })
        .fold(0.0, f64::max);
    eprintln!("T1.2: max over parallels of std(v) = {row_std:.2e}");
    // measured 2.9e-5 (issue: ≤ 1e-4)
    assert!(row_std <= 6e-5, "std of v along a parallel {row_std:e}");

    // square steps: along each parallel Δu, across Δv·… — in the conformal
    // metric cosh²v(du²+dv²) the Killing coordinates are (u, v) up to one
    // common scale, so Δu per column equals Δv per row
    let du = (nuv[m.cols - 1].0 - nuv[0].0) / (m.cols - 1) as f64;
    let dv = (nuv[(m.rows - 1) * m.cols].1 - nuv[0].1) / (m.rows - 1) as f64;
    let square = (du.abs() - dv.abs()).abs() / dv.abs();
    eprintln!("T1.2: Δu per column {du:.6}, Δv per row {dv:.6}, relative difference {square:.2e}");
    // measured 6.0e-4
    assert!(square <= 1.2e-3, "steps not square: {du} vs {dv}");

    // orientation: i with τ, j with φ (the field's direction), normals on the
    // design's side
    let w_mid = f.w[(n / 2) * n + n / 2];
    let row_dir = m.at(m.rows / 2, m.cols / 2 + 1) - m.at(m.rows / 2, m.cols / 2);
    assert!(row_dir.dot(&w_mid) > 0.0, "j does not run along the field");
    let design_n = g.face_normal(g.face(n / 2, n / 2));
    let aligned_n = m.face_normal(m.face(m.rows / 2, m.cols / 2));
    assert!(
        design_n.dot(&aligned_n) > 0.9,
        "normals on opposite sides: {design_n:?} vs {aligned_n:?}"
    );
    for f in m.faces() {
        let nf = m.face_normal(f);
        // the associate surface's normal at the node, oriented like the design's
        let (u, v) = nuv[f[0]];
        let xu = associate_du(u, v);
        let h = 1e-6;
        let xv = (associate(u, v + h) - associate(u, v - h)) / (2.0 * h);
        let mut ns = xu.cross(&xv).normalize();
        if ns.dot(&design_n) < 0.0 {
            ns = -ns;
        }
        assert!(
            nf.dot(&ns) > 0.99,
            "aligned face normal off the design's side"
        );
    }

    // deterministic
    let b = aligned_grid(&g, &f, 31, file()).expect("aligned grid");
    assert_eq!(a.grid, b.grid);
    assert_eq!(a.params, b.params);
}

#[test]
fn aligned_grid_rejects_bad_requests_as_input_errors() {
    // a strip narrow along the parallels, with the exact field ∂_u X
    let g = Grid::from_fn(6, 24, (0.0, 0.1), (0.2, 1.2), associate);
    let w: Vec<Vec3> = (0..6)
        .flat_map(|i| (0..24).map(move |j| (0.1 * i as f64 / 5.0, 0.2 + j as f64 / 23.0)))
        .map(|(u, v)| associate_du(u, v))
        .collect();
    let f = RotationalField {
        w,
        eigenvalues: vec![],
        ratio: 0.0,
        dimension: 1,
    };
    let ok = aligned_grid(&g, &f, 20, file()).expect("20 rows fit");
    eprintln!(
        "narrow strip: {}×{} aligned grid",
        ok.grid.rows, ok.grid.cols
    );
    for (q, what) in [(0, "at least one quad"), (2, "narrower")] {
        let e = aligned_grid(&g, &f, q, file()).unwrap_err();
        eprintln!("{e}");
        assert_eq!(e.exit_code(), 2);
        assert!(e.to_string().contains(what), "{e}");
    }
    // a field of another grid
    let (g8, _) = rotated_grid(8);
    let e = aligned_grid(&g8, &f, 4, file()).unwrap_err();
    assert_eq!(e.exit_code(), 2);
    assert!(e.to_string().contains("vectors for a grid"), "{e}");
}

#[test]
fn t1_6_generic_freeform_is_refused_with_the_ratio() {
    let g = Grid::from_fn(32, 32, (-1.0, 1.0), (-1.0, 1.0), |x, y| {
        Vec3::new(
            x,
            y,
            0.3 * (2.0 * x).sin() * (3.0 * y).cos() + 0.2 * x * y * y,
        )
    });
    let e = rotational_field(&g, file()).unwrap_err();
    let msg = e.to_string();
    eprintln!("T1.6: {msg}");
    assert_eq!(e.exit_code(), 2);
    assert!(msg.starts_with("skin.obj: "), "{msg}");
    assert!(msg.contains("dimension estimate 0"), "{msg}");
    assert!(msg.contains("ω₁/ω₂ = "), "{msg}");
    assert!(
        msg.contains("molds.family = \"constant-curvature\""),
        "{msg}"
    );
}

#[test]
fn sphere_piece_is_refused_as_constant_curvature() {
    let g = Grid::from_fn(24, 24, (0.0, 1.0), (0.0, 1.0), |a, b| {
        let (th, ph) = (0.7 + 0.8 * (a + 0.3 * b), 0.9 * (b - 0.25 * a));
        Vec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos())
    });
    let e = rotational_field(&g, file()).unwrap_err();
    let msg = e.to_string();
    eprintln!("dimension 3: {msg}");
    assert_eq!(e.exit_code(), 2);
    assert!(msg.contains("constant Gaussian curvature"), "{msg}");
    assert!(
        msg.contains("molds.family = \"constant-curvature\""),
        "{msg}"
    );
}

#[test]
fn axis_point_in_the_patch_is_refused() {
    // a paraboloid of revolution around its apex: one Killing field, the
    // rotation, vanishing at the apex
    let g = Grid::from_fn(24, 24, (-1.0, 1.0), (-1.0, 1.0), |x, y| {
        Vec3::new(x, y, 0.5 * (x * x + y * y))
    });
    let f = rotational_field(&g, file()).expect("one near-Killing field");
    let e = aligned_grid(&g, &f, 8, file()).unwrap_err();
    let msg = e.to_string();
    eprintln!("axis point: {msg}");
    assert_eq!(e.exit_code(), 2);
    assert!(msg.contains("axis point"), "{msg}");
}

#[test]
fn killing_coords_refuses_a_folded_image() {
    let n = 16;
    let (g, uv) = rotated_grid(n);
    let w: Vec<Vec3> = uv.iter().map(|&(u, v)| associate_du(u, v)).collect();
    let mut tris = g.triangles();
    let c = killing_coords(&g.pts, &tris, &w, file()).expect("exact field");
    assert_eq!(c.len(), g.vertex_count());
    // one face wound the other way: its image folds over its neighbours
    tris[100].swap(0, 1);
    let e = killing_coords(&g.pts, &tris, &w, file()).unwrap_err();
    let msg = e.to_string();
    eprintln!("flipped: {msg}");
    assert_eq!(e.exit_code(), 2);
    assert!(
        msg.contains("fold over") && msg.contains("triangle 101"),
        "{msg}"
    );
}

/// The whole of steps 1–4 from the rotated grid (the Ψ figure): the
/// field, the aligned grid re-evaluated on the exact surface at its nodes'
/// interpolated (u, v) (as the run re-evaluates the smooth design), the
/// congruent strips, Ψ at ω = 1 (meridians Δu apart, Δu measured along the
/// middle parallel). Returns max|r_i − cosh v_i| and the meridian's largest
/// radial distance from the best-placed catenary `r = cosh(±z − z₀)`.
fn psi_from_rotated_grid(n: usize) -> (f64, f64) {
    use isopanel::rotational::profile::construct;
    use isopanel::rotational::strips::{congruent_strips, StripOptions};
    let (g, uv) = rotated_grid(n);
    let f = rotational_field(&g, file()).expect("one near-Killing field");
    let a = aligned_grid(&g, &f, n - 1, file()).expect("aligned grid");
    let (rows, cols) = (a.grid.rows, a.grid.cols);
    let node_uv: Vec<(f64, f64)> = a.params.iter().map(|&p| uv_at(n, &uv, p)).collect();
    let m0 = Grid::new(
        rows,
        cols,
        node_uv.iter().map(|&(u, v)| associate(u, v)).collect(),
    );
    let s = congruent_strips(&m0, &StripOptions::default()).expect("strips");
    let start = rows / 2;
    let du = (node_uv[start * cols + cols - 1].0 - node_uv[start * cols].0) / (cols - 1) as f64;
    let edge = (0..cols - 1)
        .map(|j| (s.grid.at(start, j + 1) - s.grid.at(start, j)).norm())
        .sum::<f64>()
        / (cols - 1) as f64;
    let psi = construct(&s.targets, start, edge, du.abs()).expect("a real Ψ at ω = 1");
    let v_row: Vec<f64> = (0..rows)
        .map(|i| (0..cols).map(|j| node_uv[i * cols + j].1).sum::<f64>() / cols as f64)
        .collect();
    let r_err = (0..rows)
        .map(|i| (psi.r[i] - v_row[i].cosh()).abs())
        .fold(0.0, f64::max);
    // The catenary's offset along the axis by golden section, either way up.
    let dist = |sign: f64, z0: f64| {
        (0..rows)
            .map(|i| (psi.r[i] - (sign * psi.h[i] - z0).cosh()).abs())
            .fold(0.0, f64::max)
    };
    let best = [1.0, -1.0]
        .iter()
        .map(|&sign| {
            let (mut lo, mut hi) = (-3.0, 3.0);
            for _ in 0..200 {
                let (a, b) = (lo + 0.382 * (hi - lo), lo + 0.618 * (hi - lo));
                if dist(sign, a) < dist(sign, b) {
                    hi = b;
                } else {
                    lo = a;
                }
            }
            dist(sign, 0.5 * (lo + hi))
        })
        .fold(f64::INFINITY, f64::min);
    (r_err, best)
}

#[test]
fn t1_4_psi_from_the_rotated_grid_is_the_catenoid_to_second_order() {
    let figures: Vec<(usize, f64, f64)> = [16, 32, 64]
        .iter()
        .map(|&n| {
            let (r, c) = psi_from_rotated_grid(n);
            eprintln!(
                "T1.4 from the rotated grid, n = {n}: max|r − cosh v| {r:.2e}, catenary {c:.2e}"
            );
            (n, r, c)
        })
        .collect();
    // Measured 1.15e-2 / 7.2e-4 / 6.0e-5 (radii) and 1.4e-2 / 9.3e-4 /
    // 7.3e-5 (catenary) at n = 16 / 32 / 64: faster than h² (the field's
    // error falls like h⁴). The issue asks ≤ 1e-3 and ≤ 3e-3 at n = 32.
    let (_, r32, c32) = figures[1];
    let (_, r64, c64) = figures[2];
    assert!(r32 <= 1e-3, "radii {r32:e}");
    assert!(c32 <= 2e-3, "catenary {c32:e}");
    assert!(r64 <= 1.5e-4 && c64 <= 2e-4, "n = 64: {r64:e}, {c64:e}");
    // At least second order: each halving of h divides the errors by 4 or more.
    for w in figures.windows(2) {
        assert!(w[0].1 / w[1].1 > 4.0, "radii {:e} → {:e}", w[0].1, w[1].1);
        assert!(
            w[0].2 / w[1].2 > 4.0,
            "catenary {:e} → {:e}",
            w[0].2,
            w[1].2
        );
    }
}
