//! Flexible planar-quad meshes (paper §5.2.1): the terms, the least squares
//! over `M_0 … M_T`, a net's own flexion and the metrics, against closed
//! forms (T2.2 rotational meshes, T2.3 Miura-ori, T2.4 a generic PQ mesh).

use isopanel::flex::metrics::{
    dihedral_change_deg, flex_jacobian, flex_metrics, planarity, procrustes_rel, rigidity_max,
    sigma7_over_sigma1, smallest_singular, voss, FlexMetrics,
};
use isopanel::flex::own::own_flexion;
use isopanel::flex::solve::{
    interpolated, residual, solve_path, Drive, FlexOptions, FlexPath, FlexProblem,
};
use isopanel::flex::terms::{DriveTerm, PlanarFaces, RigidFaces};
use isopanel::lsq::jacobian_fd_error;
use isopanel::mesh::Grid;
use isopanel::registration::global::rigid_fit;
use isopanel::{Error, Vec3};
use nalgebra::{DMatrix, Point3};
use std::time::Instant;

/// Deterministic noise in [-1, 1) (an LCG).
fn noise(seed: u64, len: usize) -> Vec<f64> {
    let mut s = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
    (0..len)
        .map(|_| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        })
        .collect()
}

fn perturbed(g: &Grid, size: f64, seed: u64) -> Grid {
    let z = noise(seed, 3 * g.pts.len());
    let mut h = g.clone();
    for (v, p) in h.pts.iter_mut().enumerate() {
        *p += size * Vec3::new(z[3 * v], z[3 * v + 1], z[3 * v + 2]);
    }
    h
}

/// Largest vertex distance of `b` to `a` after the best rigid fit, over
/// `a`'s bounding-box diagonal.
fn aligned_max(a: &Grid, b: &Grid) -> f64 {
    let iso = rigid_fit(&a.pts, &b.pts);
    a.pts
        .iter()
        .zip(&b.pts)
        .map(|(p, q)| (iso.transform_point(&Point3::from(*p)).coords - q).norm())
        .fold(0.0, f64::max)
        / a.bbox_diagonal()
}

// ---------- T2.2: a rotational PQ mesh R_z(jα)(r_i, 0, h_i) ----------

/// A catenoid profile `r = cosh s`, `h = s`, `s ∈ [−0.5, 0.5]`.
fn profile(rows: usize) -> (Vec<f64>, Vec<f64>) {
    let s: Vec<f64> = (0..rows)
        .map(|i| -0.5 + i as f64 / (rows - 1) as f64)
        .collect();
    (s.iter().map(|s| s.cosh()).collect(), s)
}

fn rotational(r: &[f64], h: &[f64], cols: usize, alpha: f64) -> Grid {
    let mut pts = Vec::new();
    for i in 0..r.len() {
        for j in 0..cols {
            let a = j as f64 * alpha;
            pts.push(Vec3::new(r[i] * a.cos(), r[i] * a.sin(), h[i]));
        }
    }
    Grid::new(r.len(), cols, pts)
}

/// The closed-form flexion of the rotational mesh `(r, h, α)` at `α′`:
/// `r′ = r sin(α/2)/sin(α′/2)`, `Δh′ = ±√(ℓ² − Δr′²)` with the sign of `Δh`.
fn rotational_flexed(r: &[f64], h: &[f64], cols: usize, alpha: f64, alpha2: f64) -> Grid {
    let k = (alpha / 2.0).sin() / (alpha2 / 2.0).sin();
    let r2: Vec<f64> = r.iter().map(|r| r * k).collect();
    let mut h2 = vec![h[0]];
    for i in 0..r.len() - 1 {
        let l2 = (r[i + 1] - r[i]).powi(2) + (h[i + 1] - h[i]).powi(2);
        let dh = (l2 - (r2[i + 1] - r2[i]).powi(2)).sqrt();
        h2.push(h2[i] + dh.copysign(h[i + 1] - h[i]));
    }
    rotational(&r2, &h2, cols, alpha2)
}

/// `α′` measured on a rotational mesh: per row, the chord `c` of one step
/// and `D` of the whole row give `D/c = sin(mα′/2)/sin(α′/2)`; mean over rows.
fn measure_alpha(g: &Grid) -> f64 {
    let m = (g.cols - 1) as f64;
    let mut sum = 0.0;
    for i in 0..g.rows {
        let c = (g.at(i, 1) - g.at(i, 0)).norm();
        let d = (g.at(i, g.cols - 1) - g.at(i, 0)).norm();
        let q = d / c;
        let (mut lo, mut hi) = (1e-12, 2.0 * std::f64::consts::PI / m);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if (m * mid / 2.0).sin() / (mid / 2.0).sin() > q {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        sum += 0.5 * (lo + hi);
    }
    sum / g.rows as f64
}

// ---------- T2.3: Miura-ori ----------
//
// v_ij = (iA, jB + W[i odd], H[j odd]). Every face is a parallelogram with
// sides (A, ±W, 0) and (0, B, ±H): its 6 distances are fixed by
// a² = A² + W², b² = B² + H² and the dot product ±WB = ±ab cos γ. So the
// one-parameter family is H ∈ (0, b): B = √(b² − H²), W = ab cos γ / B,
// A = √(a² − W²) (H = 0 is the flat sheet, A = 0 the folded stack).

const MIURA: (f64, f64, f64) = (1.0, 1.0, 0.5); // a, b, cos γ (γ = 60°)

fn miura(rows: usize, cols: usize, h: f64) -> Grid {
    let (a, b, cg) = MIURA;
    let bb = (b * b - h * h).sqrt();
    let w = a * b * cg / bb;
    let aa = (a * a - w * w).sqrt();
    let mut pts = Vec::new();
    for i in 0..rows {
        for j in 0..cols {
            pts.push(Vec3::new(
                i as f64 * aa,
                j as f64 * bb + if i % 2 == 1 { w } else { 0.0 },
                if j % 2 == 1 { h } else { 0.0 },
            ));
        }
    }
    Grid::new(rows, cols, pts)
}

/// The fold `H` measured on a Miura mesh: row 0's even vertices are `2B`
/// apart, `H = √(b² − B²)`.
fn measure_fold(g: &Grid) -> f64 {
    let m = 2 * ((g.cols - 1) / 2);
    let bb = (g.at(0, m) - g.at(0, 0)).norm() / m as f64;
    (MIURA.1 * MIURA.1 - bb * bb).sqrt()
}

// ---------- T2.4: a generic PQ mesh from random Cauchy data ----------

/// First row and column random; each next vertex in the plane of its three
/// predecessors, `v_{i+1,j+1} = v_{i+1,j} + v_{i,j+1} − v_{ij} + α e₁ + β e₂`
/// with random `α, β` (not a translational net).
fn generic_pq(rows: usize, cols: usize, seed: u64) -> Grid {
    let z = noise(seed, 4 * (rows + cols) + 2 * rows * cols);
    let h = 1.0 / (rows.max(cols) - 1) as f64;
    let mut p = vec![Vec3::zeros(); rows * cols];
    for j in 1..cols {
        let t = z[4 * j];
        p[j] = p[j - 1] + h * Vec3::new(1.0, 0.1 * z[4 * j + 1], 0.3 * t);
    }
    for i in 1..rows {
        let t = z[4 * (cols + i)];
        p[i * cols] = p[(i - 1) * cols] + h * Vec3::new(0.1 * z[4 * (cols + i) + 1], 1.0, 0.3 * t);
    }
    let mut k = 4 * (rows + cols);
    for i in 0..rows - 1 {
        for j in 0..cols - 1 {
            let o = p[i * cols + j];
            let e1 = p[(i + 1) * cols + j] - o;
            let e2 = p[i * cols + j + 1] - o;
            p[(i + 1) * cols + j + 1] = o + (1.0 + 0.15 * z[k]) * e1 + (1.0 + 0.15 * z[k + 1]) * e2;
            k += 2;
        }
    }
    Grid::new(rows, cols, p)
}

// ---------- the terms ----------

#[test]
fn term_jacobians() {
    let g0 = generic_pq(3, 4, 3);
    let g1 = perturbed(&g0, 0.05, 4);
    let g2 = perturbed(&g0, 0.05, 5);
    let x: Vec<f64> = [&g0, &g1, &g2].iter().flat_map(|g| g.to_flat()).collect();
    let rigid = RigidFaces::new(3, 4, vec![1, 2], 0.4);
    let e = jacobian_fd_error(&rigid, &x, 1e-6);
    eprintln!("fd rigid {e:.2e}");
    // Measured 8.7e-11.
    assert!(e < 1e-9, "rigid {e:e}");
    let planar = PlanarFaces::new(3, 4, vec![0, 2], 0.4);
    let e = jacobian_fd_error(&planar, &x, 1e-6);
    eprintln!("fd planar {e:.2e}");
    // Measured 1.3e-11.
    assert!(e < 1e-9, "planar {e:e}");
    let mut d = vec![0.0; 36];
    d[5] = 0.6;
    d[30] = -0.8;
    let drive = DriveTerm::new(12, &d, vec![(1, 0.1), (2, -0.3)]);
    let e = jacobian_fd_error(&drive, &x, 1e-6);
    assert!(e < 1e-9, "drive {e:e}");
}

// ---------- metrics ----------

#[test]
fn metrics_closed_forms() {
    // A planar mesh, and a twisted quad: v2 = v[1][1] lifted by t.
    let m = miura(5, 6, 0.4);
    assert!(planarity(&m).1 <= 1e-14, "{:?}", planarity(&m));
    let t = 0.3;
    let q = Grid::new(
        2,
        2,
        vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(1.0, 1.0, t),
        ],
    );
    // Diagonals (1,1,t) and (1,−1,0): distance t/√(2t²+4); mean edge (2 + 2√(1+t²))/4.
    let want = t / (2.0 * t * t + 4.0).sqrt() / ((2.0 + 2.0 * (1.0 + t * t).sqrt()) / 4.0);
    let (avg, max) = planarity(&q);
    assert!((max - want).abs() < 1e-15 && (avg - want).abs() < 1e-15);

    // Voss: a planar lattice of 70° parallelograms and a cylinder are Voss
    // nets; a Miura vertex has angles (γ, γ, π−γ, π−γ): |ω₁−ω₃| = |ω₂−ω₄| = |2γ − π|.
    let (c, s) = (70f64.to_radians().cos(), 70f64.to_radians().sin());
    let lattice = Grid::from_fn(5, 6, (0.0, 1.0), (0.0, 1.2), |u, v| {
        Vec3::new(u + c * v, s * v, 0.0)
    });
    assert!(voss(&lattice).1 < 1e-12, "{:?}", voss(&lattice));
    let cyl = Grid::from_fn(5, 6, (0.0, 1.0), (0.0, 1.5), |u, v| {
        Vec3::new(v.cos(), v.sin(), u)
    });
    assert!(voss(&cyl).1 < 1e-12);
    let (va, vm) = voss(&miura(5, 6, 0.4));
    assert!((vm - 60.0).abs() < 1e-9, "{va} {vm}");
    // ω₂ − ω₄ = 2γ − π as well.
    assert!((va - 60.0).abs() < 1e-9, "{va}");
    // The rotational mesh is not Voss (its mirror symmetry gives ω₁ = ω₂).
    let (r, h) = profile(9);
    let rot = rotational(&r, &h, 9, 0.1);
    assert!(voss(&rot).1 > 1.0, "{:?}", voss(&rot));

    // A rigid motion changes no dihedral angle and no distance.
    let iso = nalgebra::Isometry3::new(Vec3::new(0.3, -1.0, 2.0), Vec3::new(0.4, 0.2, -0.7));
    let moved = m.map(|p| iso.transform_point(&Point3::from(*p)).coords);
    assert!(dihedral_change_deg(&m, &moved) < 1e-12);
    assert!(rigidity_max(&[m.clone(), moved.clone()]) < 1e-14);
    assert!(procrustes_rel(&moved, &m) < 1e-14);
    // Folding the Miura from H = 0.4 to 0.5 changes the fold angles.
    assert!(dihedral_change_deg(&m, &miura(5, 6, 0.5)) > 5.0);
}

#[test]
fn sparse_singular_values_match_dense_svd() {
    for (name, g) in [
        ("rotational", {
            let (r, h) = profile(5);
            rotational(&r, &h, 6, 0.15)
        }),
        ("generic", generic_pq(5, 5, 11)),
        ("miura", miura(5, 5, 0.4)),
    ] {
        let (m, e) = flex_jacobian(&g).unwrap();
        let nv = 3 * g.vertex_count();
        let mut j = DMatrix::<f64>::zeros(m, nv);
        for (r, c, v) in e {
            j[(r, c)] += v;
        }
        let mut dense: Vec<f64> = j
            .svd(false, false)
            .singular_values
            .iter()
            .copied()
            .collect();
        dense.sort_by(f64::total_cmp);
        let s = smallest_singular(&g, 8).unwrap();
        let s1 = dense[dense.len() - 1];
        eprintln!("{name}: σ1 rel err {:.2e}", (s.sigma1 - s1).abs() / s1);
        assert!((s.sigma1 - s1).abs() < 1e-10 * s1, "{name}: σ1");
        let mut worst = 0.0f64;
        for (k, (got, want)) in s.values.iter().zip(&dense).enumerate() {
            let err = (got - want).abs() / s1;
            worst = worst.max(err);
            // Measured ≤ 1.9e-16.
            assert!(err < 1e-14, "{name}: σ_{} {got} vs {want}", k + 1);
        }
        eprintln!("{name}: σ1..σ8 against dense, worst {worst:.2e} of σ1");
        eprintln!(
            "{name}: sparse σ7/σ1 = {:.3e}, dense {:.3e}, σ8/σ1 {:.3e}",
            s.values[6] / s.sigma1,
            dense[6] / s1,
            dense[7] / s1
        );
    }
}

// ---------- T2.2 ----------

#[test]
fn rotational_mesh_flexes_exactly() {
    for size in [9, 33] {
        let (r, h) = profile(size);
        let alpha = 0.1;
        let m0 = rotational(&r, &h, size, alpha);
        let steps = 4;
        let closed: Vec<Grid> = (0..=steps)
            .map(|k| rotational_flexed(&r, &h, size, alpha, alpha + 0.01 * k as f64))
            .collect();
        let rig = rigidity_max(&closed);
        let pl = closed.iter().map(|g| planarity(g).1).fold(0.0, f64::max);
        let s7 = sigma7_over_sigma1(&m0).unwrap();
        eprintln!(
            "rotational {size}² closed form: rigidity {rig:.2e}, planarity {pl:.2e}, σ7/σ1 {s7:.2e}"
        );
        assert!(rig <= 1e-14 && pl <= 1e-14);
        // Measured ≤ 1.5e-15 (the brief asks ≤ 1e-9).
        assert!(s7 <= 1e-13);
        assert!((measure_alpha(&closed[3]) - 0.13).abs() < 1e-12);

        // From M_0 fixed and the closed form perturbed by 1e-3.
        let mut init = vec![m0.clone()];
        init.extend((1..=steps).map(|k| perturbed(&closed[k], 1e-3, 100 + k as u64)));
        let before = residual(&init);
        let t0 = Instant::now();
        let path = solve_path(
            &FlexProblem {
                init: &init,
                start_planes: None,
                end_planes: None,
                fix_first: true,
                drive: None,
            },
            &FlexOptions::default(),
        )
        .unwrap();
        eprintln!(
            "rotational {size}² solve: residual {before:.2e} → {:.2e} in {:?}, stages {:?}",
            path.residual,
            t0.elapsed(),
            path.stages
        );
        // Measured ≤ 6e-15 (9², 33²; the issue asks ≤ 1e-10).
        assert!(path.residual <= 1e-12);
        assert_eq!(path.positions[0], m0);
        for (k, g) in path.positions.iter().enumerate().skip(1) {
            let a = measure_alpha(g);
            let want = rotational_flexed(&r, &h, size, alpha, a);
            let d = aligned_max(&want, g);
            eprintln!("  M_{k}: α = {a:.9}, closed-form match {d:.2e}");
            // Measured ≤ 1.3e-15 (33², M_4; the issue asks ≤ 1e-8).
            assert!(d <= 1e-13, "M_{k}: {d:e}");
        }
    }
}

#[test]
fn rotational_own_flexion() {
    for (rows, cols) in [(9, 9), (33, 33)] {
        let (r, h) = profile(rows);
        let alpha = 0.1;
        let m0 = rotational(&r, &h, cols, alpha);
        let t0 = Instant::now();
        let s7 = sigma7_over_sigma1(&m0).unwrap();
        eprintln!(
            "rotational {rows}×{cols}: σ7/σ1 {s7:.2e} in {:?}",
            t0.elapsed()
        );
        let t0 = Instant::now();
        let path = own_flexion(&m0, 4, 0.1, &FlexOptions::default()).unwrap();
        let dt = t0.elapsed();
        let met = flex_metrics(&path.positions).unwrap();
        let last = &path.positions[4];
        eprintln!(
            "rotational {rows}×{cols} own flexion in {dt:?}: residual {:.2e}, procrustes {:.3e}, \
             dihedral {:.2}°, σ7/σ1 {:.2e}, α_T {:.6}, stages {:?}",
            path.residual,
            met.procrustes_rel,
            met.dihedral_change_deg,
            met.sigma7_over_sigma1,
            measure_alpha(last),
            path.stages
        );
        // Measured: residual ≤ 1.4e-13, procrustes 2.5e-2 (9²) and 4.1e-2 (33²).
        assert!(path.residual <= 1e-12);
        assert!(met.procrustes_rel >= 1e-2);
        assert!(met.sigma7_over_sigma1 <= 1e-13);
        let mut worst = 0.0f64;
        for (k, g) in path.positions.iter().enumerate().skip(1) {
            let a = measure_alpha(g);
            let d = aligned_max(&rotational_flexed(&r, &h, cols, alpha, a), g);
            worst = worst.max(d);
            // Measured ≤ 1.2e-15 (9²), 2.1e-13 (33²).
            assert!(d <= 1e-12, "{rows}×{cols} M_{k}: α {a}, match {d:e}");
        }
        let moved = m0
            .pts
            .iter()
            .zip(&last.pts)
            .map(|(a, b)| (a - b).norm())
            .fold(0.0, f64::max)
            / m0.bbox_diagonal();
        eprintln!("  closed-form match ≤ {worst:.2e}, largest move of M_T {moved:.3}");
    }
}

// ---------- T2.3 ----------

#[test]
fn miura_returns_to_its_folding() {
    let closed: Vec<Grid> = (0..=4)
        .map(|k| miura(9, 9, 0.4 + 0.05 * k as f64))
        .collect();
    let rig = rigidity_max(&closed);
    let pl = closed.iter().map(|g| planarity(g).1).fold(0.0, f64::max);
    let s7 = sigma7_over_sigma1(&closed[0]).unwrap();
    eprintln!("miura closed form: rigidity {rig:.2e}, planarity {pl:.2e}, σ7/σ1 {s7:.2e}");
    assert!(rig <= 1e-14 && pl <= 1e-14);
    assert!(s7 <= 1e-13);
    assert!((measure_fold(&closed[2]) - 0.5).abs() < 1e-13);

    let mut init = vec![closed[0].clone()];
    init.extend((1..=4).map(|k| perturbed(&closed[k], 1e-3, 200 + k as u64)));
    let t0 = Instant::now();
    let path = solve_path(
        &FlexProblem {
            init: &init,
            start_planes: None,
            end_planes: None,
            fix_first: true,
            drive: None,
        },
        &FlexOptions::default(),
    )
    .unwrap();
    eprintln!(
        "miura 9×9 solve: residual {:.2e} → {:.2e} in {:?}, stages {:?}",
        residual(&init),
        path.residual,
        t0.elapsed(),
        path.stages
    );
    // Measured 1.2e-15 (the issue asks ≤ 1e-10).
    assert!(path.residual <= 1e-12);
    let mut worst = 0.0f64;
    for (k, g) in path.positions.iter().enumerate().skip(1) {
        let hk = measure_fold(g);
        let d = aligned_max(&miura(9, 9, hk), g);
        worst = worst.max(d);
        // Measured ≤ 4.3e-16.
        assert!(d <= 1e-13, "M_{k}: H {hk}, match {d:e}");
    }
    eprintln!("  closed-form match ≤ {worst:.2e}");

    let t0 = Instant::now();
    let own = own_flexion(&closed[0], 4, 0.1, &FlexOptions::default()).unwrap();
    let met = flex_metrics(&own.positions).unwrap();
    eprintln!(
        "miura own flexion in {:?}: residual {:.2e}, procrustes {:.3e}, H_T {:.6}, stages {:?}",
        t0.elapsed(),
        own.residual,
        met.procrustes_rel,
        measure_fold(&own.positions[4]),
        own.stages
    );
    // Measured: residual 1.2e-15, procrustes 2.3e-2.
    assert!(own.residual <= 1e-12);
    assert!(met.procrustes_rel >= 1e-2);
    let mut worst = 0.0f64;
    for (k, g) in own.positions.iter().enumerate().skip(1) {
        let hk = measure_fold(g);
        let d = aligned_max(&miura(9, 9, hk), g);
        worst = worst.max(d);
        // Measured ≤ 4.0e-16.
        assert!(d <= 1e-13, "own M_{k}: H {hk}, match {d:e}");
    }
    eprintln!("  own closed-form match ≤ {worst:.2e}");
}

// ---------- T2.4 ----------

#[test]
fn generic_pq_mesh_does_not_flex() {
    let g = generic_pq(9, 9, 42);
    assert!(planarity(&g).1 < 1e-13, "{:?}", planarity(&g));
    let s7 = sigma7_over_sigma1(&g).unwrap();
    let t0 = Instant::now();
    let path = own_flexion(&g, 4, 0.1, &FlexOptions::default()).unwrap();
    eprintln!(
        "generic 9×9: σ7/σ1 {s7:.3e}, own-flexion residual {:.3e} in {:?}, stages {:?}",
        path.residual,
        t0.elapsed(),
        path.stages
    );
    // Measured: σ7/σ1 5.0e-3, residual 8.4e-3 (the issue asks ≥ 1e-4).
    assert!(s7 >= 1e-3);
    assert!(path.residual >= 1e-3);
}

// ---------- input errors ----------

#[test]
fn bad_input_is_refused() {
    let o = FlexOptions::default();
    let is_input = |r: isopanel::Result<_>| matches!(r, Err(Error::Input { .. }));
    let m = miura(5, 5, 0.4);
    // Too small, non-finite, not planar, bad steps and amounts.
    assert!(is_input(own_flexion(&miura(2, 5, 0.4), 4, 0.1, &o)));
    let mut nan = m.clone();
    nan.pts[3].y = f64::NAN;
    assert!(is_input(own_flexion(&nan, 4, 0.1, &o)));
    let twisted = perturbed(&m, 1e-2, 9);
    assert!(is_input(own_flexion(&twisted, 4, 0.1, &o)));
    assert!(is_input(own_flexion(&m, 0, 0.1, &o)));
    assert!(is_input(own_flexion(&m, 4, f64::NAN, &o)));
    let flat = Grid::new(3, 3, vec![Vec3::zeros(); 9]);
    assert!(is_input(own_flexion(&flat, 4, 0.1, &o)));
    // solve_path: one position, mismatched sizes, wrong plane and drive counts.
    let p = |init: &[Grid]| {
        solve_path(
            &FlexProblem {
                init,
                start_planes: None,
                end_planes: None,
                fix_first: true,
                drive: None,
            },
            &o,
        )
    };
    assert!(is_input(p(std::slice::from_ref(&m))));
    assert!(is_input(p(&[m.clone(), miura(5, 6, 0.4)])));
    let planes = vec![(Vec3::zeros(), Vec3::z()); 3];
    let two = [m.clone(), m.clone()];
    assert!(is_input(solve_path(
        &FlexProblem {
            init: &two,
            start_planes: Some(&planes),
            end_planes: None,
            fix_first: false,
            drive: None,
        },
        &o
    )));
    let drive = Drive {
        direction: vec![1.0; 5],
        amounts: vec![0.1],
    };
    assert!(is_input(solve_path(
        &FlexProblem {
            init: &two,
            start_planes: None,
            end_planes: None,
            fix_first: true,
            drive: Some(&drive),
        },
        &o
    )));
    let bad_o = FlexOptions {
        epsilon: -1.0,
        ..FlexOptions::default()
    };
    assert!(is_input(solve_path(
        &FlexProblem {
            init: &two,
            start_planes: None,
            end_planes: None,
            fix_first: true,
            drive: None,
        },
        &bad_o
    )));
    assert!(matches!(flex_metrics(&[]), Err(Error::Input { .. })));
    // Tiny grids: fewer Jacobian rows (7) than wanted vectors (11), no panic.
    assert!(sigma7_over_sigma1(&miura(2, 2, 0.4)).is_ok());
    assert!(sigma7_over_sigma1(&miura(2, 3, 0.4)).is_ok());
    let mut short = m.clone();
    short.pts.pop();
    assert!(matches!(
        flex_metrics(&[short.clone()]),
        Err(Error::Input { .. })
    ));
    assert!(matches!(
        smallest_singular(&short, 7),
        Err(Error::Input { .. })
    ));
    assert_eq!(planarity(&short), (0.0, 0.0));
    assert!(rigidity_max(&[m.clone(), short.clone()]).is_infinite());
    assert!(is_input(own_flexion(&short, 4, 0.1, &o)));
    assert!(matches!(smallest_singular(&m, 0), Err(Error::Input { .. })));
}

// ---------- the pipeline's case: M_0 free, M_0 near Φ, M_T near Φ′ ----------

/// Tangent planes `(foot, unit normal)` at the vertices of `g`.
fn planes_of(g: &Grid) -> Vec<(Vec3, Vec3)> {
    g.pts.iter().copied().zip(g.vertex_normals()).collect()
}

/// Largest distance of `g`'s vertices to their planes, over `g`'s diagonal.
fn plane_distance(g: &Grid, planes: &[(Vec3, Vec3)]) -> f64 {
    g.pts
        .iter()
        .zip(planes)
        .map(|(p, (f, n))| (p - f).dot(n).abs())
        .fold(0.0, f64::max)
        / g.bbox_diagonal()
}

/// The pipeline's problem: `M_0` free near the tangent planes of `m0`,
/// `M_T` near those of `mt`, from the paper's interpolation between
/// `m0_init` and `mt`; the path, its metrics and `M_T`'s distance to its
/// planes.
fn between_planes(
    m0: &Grid,
    m0_init: &Grid,
    mt: &Grid,
    steps: usize,
    o: &FlexOptions,
) -> (FlexPath, FlexMetrics, f64) {
    let (start, end) = (planes_of(m0), planes_of(mt));
    let init = interpolated(m0_init, mt, steps);
    let problem = FlexProblem {
        init: &init,
        start_planes: Some(&start),
        end_planes: Some(&end),
        fix_first: false,
        drive: None,
    };
    let path = solve_path(&problem, o).unwrap();
    let met = flex_metrics(&path.positions).unwrap();
    let end_distance = plane_distance(&path.positions[steps], &end);
    (path, met, end_distance)
}

#[test]
fn rotational_path_between_planes() {
    let (r, h) = profile(9);
    let (alpha, alpha_t, steps) = (0.1, 0.14, 4);
    let m0 = rotational(&r, &h, 9, alpha);
    let mt = rotational_flexed(&r, &h, 9, alpha, alpha_t);
    // With fairness on (it stays out of the restores), and strong fairness,
    // whose first solve ends on a non-flexible M_0 whose restore would make
    // the M_k rigid copies of M_0 (Procrustes 3e-11, 3e-2 off Φ′) but for
    // the joint stage. Bounds: end distance measured 1.4e-16, 1.4e-5,
    // 6.8e-5, 4.2e-4.
    let cases = [
        (0.0, true, 0.0, 1e-12),
        (1e-4, false, 0.0, 1e-4),
        (1e-4, false, 1e-4, 2e-4),
        (1e-4, false, 1e-3, 1e-3),
    ];
    for (noise_size, exact, fair, end_bound) in cases {
        let m0_init = perturbed(&m0, noise_size, 300);
        let o = FlexOptions {
            lambda_fair: fair,
            ..FlexOptions::default()
        };
        let t0 = Instant::now();
        let (path, met, end_distance) = between_planes(&m0, &m0_init, &mt, steps, &o);
        eprintln!(
            "planes, M_0 noise {noise_size:e}, fair {fair:e}: residual {:.2e} in {:?}, end distance {end_distance:.2e}, \
             procrustes {:.3e}, start moved {:.2e}, stages {:?}",
            path.residual,
            t0.elapsed(),
            met.procrustes_rel,
            aligned_max(&m0, &path.positions[0]),
            path.stages
        );
        // Measured: residual 1.7e-15 (exact), ≤ 7.4e-13 (noisy); procrustes
        // 1.43e-2…1.46e-2.
        assert!(path.residual <= 1e-11);
        assert!(end_distance <= end_bound);
        assert!(met.procrustes_rel >= 1e-2);
        if exact {
            // A planar net on Φ does not move, and the path is the closed form.
            assert!(aligned_max(&m0, &path.positions[0]) <= 1e-12);
            for (k, g) in path.positions.iter().enumerate().skip(1) {
                let a = measure_alpha(g);
                let d = aligned_max(&rotational_flexed(&r, &h, 9, alpha, a), g);
                eprintln!("  M_{k}: α {a:.9}, match {d:.2e}");
                // Measured ≤ 4.5e-16.
                assert!(d <= 1e-13, "M_{k}: α {a}, match {d:e}");
            }
            assert!((measure_alpha(&path.positions[steps]) - alpha_t).abs() < 1e-6);
        }
    }
}

#[test]
#[ignore = "about a minute: run with --ignored for the 33×33 figures"]
fn rotational_path_between_planes_33() {
    // The pipeline's size: 33×33, T = 4, M_0 free with 1e-4 noise (joint
    // stage). Not exactly flexible: the joint restore creeps (see solve.rs).
    let (r, h) = profile(33);
    let (alpha, alpha_t, steps) = (0.1, 0.14, 4);
    let m0 = rotational(&r, &h, 33, alpha);
    let mt = rotational_flexed(&r, &h, 33, alpha, alpha_t);
    let m0_init = perturbed(&m0, 1e-4, 301);
    let t0 = Instant::now();
    let o = FlexOptions::default();
    let (path, met, end_distance) = between_planes(&m0, &m0_init, &mt, steps, &o);
    eprintln!(
        "planes 33²: residual {:.2e} in {:?}, end distance {end_distance:.2e}, procrustes {:.3e}, \
         planarity avg {:.2e}, stages {:?}",
        path.residual,
        t0.elapsed(),
        met.procrustes_rel,
        met.planarity_avg,
        path.stages
    );
    // Measured: residual 2.3e-9 (the restore budget ends it), end distance
    // 5.9e-4, procrustes 8.3e-2, 81 s (735 LM steps, 16k unknowns).
    assert!(path.residual <= 5e-9);
    assert!(end_distance <= 1e-3);
    assert!(met.procrustes_rel >= 1e-2);
}
