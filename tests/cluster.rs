//! Mold clustering (paper §5.1.1, "Clustering"): flat / sphere /
//! pseudosphere split, exact k-means, tolerance merging, ids, determinism —
//! on synthetic values and on panels measured by jets.

use isopanel::cluster::{assign, ClusterParams, Clustering};
use isopanel::curvature::{jets_on_grid, panel_curvature, JetOptions};
use isopanel::mesh::Grid;
use isopanel::molds::MoldKind;
use isopanel::Vec3;

/// `k_mean`, `area` of `rows × cols` panels of `res × res` vertices cut from
/// the parametrization `f` on the unit square.
fn measured_panels(
    f: impl Fn(f64, f64) -> Vec3 + Copy,
    rows: usize,
    cols: usize,
    res: usize,
) -> (Vec<f64>, Vec<f64>) {
    let mut k = Vec::new();
    let mut a = Vec::new();
    for r in 0..rows {
        for c in 0..cols {
            let (u0, u1) = (r as f64 / rows as f64, (r + 1) as f64 / rows as f64);
            let (v0, v1) = (c as f64 / cols as f64, (c + 1) as f64 / cols as f64);
            let g = Grid::from_fn(res, res, (u0, u1), (v0, v1), f);
            let pc = panel_curvature(&g, &jets_on_grid(&g, &JetOptions::default()));
            k.push(pc.k_mean);
            a.push(pc.area);
        }
    }
    (k, a)
}

fn kinds(c: &Clustering) -> Vec<MoldKind> {
    c.molds.iter().map(|m| m.kind).collect()
}

fn ids(c: &Clustering) -> Vec<&str> {
    c.molds.iter().map(|m| m.id.as_str()).collect()
}

/// Structural invariants of every clustering.
fn check_consistent(c: &Clustering, n: usize) {
    assert_eq!(c.panel_mold.len(), n);
    let mut seen = vec![false; n];
    for (m, mold) in c.molds.iter().enumerate() {
        assert!(!mold.panels.is_empty());
        assert!(mold.panels.windows(2).all(|w| w[0] < w[1]));
        for &p in &mold.panels {
            assert_eq!(c.panel_mold[p], m);
            assert!(!seen[p]);
            seen[p] = true;
        }
        match mold.kind {
            MoldKind::Plane => assert_eq!(mold.curvature, 0.0),
            MoldKind::Sphere => assert!(mold.curvature > 0.0),
            MoldKind::Pseudosphere => assert!(mold.curvature < 0.0),
            MoldKind::Revolution => panic!("k-means never makes a surface of revolution"),
        }
    }
    assert!(seen.iter().all(|&s| s));
}

#[test]
fn dome_gives_only_sphere_molds() {
    // Ellipsoidal dome 40 m × 30 m × 8 m high, the middle 28 m × 20 m,
    // 6 × 6 panels: K varies from about 3e-4 to 7e-4 m⁻².
    let dome = |u: f64, v: f64| {
        let (x, y) = (-14.0 + 28.0 * u, -10.0 + 20.0 * v);
        let s: f64 = 1.0 - x * x / 400.0 - y * y / 225.0;
        Vec3::new(x, y, 8.0 * s.sqrt())
    };
    let (k, a) = measured_panels(dome, 6, 6, 17);
    let c = assign(&k, &a, &ClusterParams::default());
    check_consistent(&c, k.len());
    let min_ka = k
        .iter()
        .zip(&a)
        .map(|(k, a)| k * a)
        .fold(f64::INFINITY, f64::min);
    eprintln!("dome: molds {:?}, min K·A {min_ka:.3e}", ids(&c));
    assert!(kinds(&c).iter().all(|&m| m == MoldKind::Sphere));
    assert!(!c.molds.is_empty() && c.molds.len() <= 5);
    // S molds ordered by increasing K.
    assert!(c.molds.windows(2).all(|w| w[0].curvature < w[1].curvature));
    assert_eq!(c.molds[0].id, "S1");
}

#[test]
fn cylinder_vault_gives_only_the_flat_mold() {
    let vault = |u: f64, v: f64| {
        let phi = 0.3 + 2.5 * u;
        Vec3::new(12.0 * phi.cos(), 40.0 * v, 12.0 * phi.sin())
    };
    let (k, a) = measured_panels(vault, 5, 8, 17);
    let c = assign(&k, &a, &ClusterParams::default());
    check_consistent(&c, k.len());
    let max_ka = k
        .iter()
        .zip(&a)
        .map(|(k, a)| (k * a).abs())
        .fold(0.0, f64::max);
    eprintln!("vault: molds {:?}, max |K|·A {max_ka:.3e}", ids(&c));
    assert_eq!(ids(&c), vec!["F"]);
    assert_eq!(c.molds[0].panels.len(), 40);
}

#[test]
fn pseudosphere_piece_gives_one_pseudosphere_mold() {
    let a_scale = 6.0;
    let ps = |u: f64, v: f64| {
        let t = 0.4 + 1.2 * u;
        let phi = 1.5 * v;
        let r = a_scale / t.cosh();
        Vec3::new(r * phi.cos(), a_scale * (t - t.tanh()), r * phi.sin())
    };
    let (k, a) = measured_panels(ps, 4, 4, 17);
    let c = assign(&k, &a, &ClusterParams::default());
    check_consistent(&c, k.len());
    assert_eq!(ids(&c), vec!["N1"]);
    let exact = -1.0 / (a_scale * a_scale);
    let e = ((c.molds[0].curvature - exact) / exact).abs();
    eprintln!("pseudosphere piece: molds {:?}, K rel err {e:.3e}", ids(&c));
    assert!(e < 0.01, "{e}");
}

#[test]
fn values_near_zero_are_all_flat() {
    let k = [1e-6, -2e-6, 0.0, 5e-7, -1e-7, 3e-6];
    let a = [10.0; 6];
    let c = assign(&k, &a, &ClusterParams::default());
    check_consistent(&c, 6);
    assert_eq!(ids(&c), vec!["F"]);
    assert_eq!(c.molds[0].kind, MoldKind::Plane);
}

#[test]
fn flat_threshold_is_on_total_curvature() {
    // |K|·A just below / above 1e-3.
    let c = assign(
        &[0.99e-4, 1.01e-4, -1.01e-4],
        &[10.0; 3],
        &ClusterParams::default(),
    );
    assert_eq!(ids(&c), vec!["F", "S1", "N1"]);
    assert_eq!(c.panel_mold, vec![0, 1, 2]);
    // The same K on a larger panel is curved.
    let c = assign(&[0.99e-4], &[20.0], &ClusterParams::default());
    assert_eq!(ids(&c), vec!["S1"]);
}

#[test]
fn identical_negative_values_give_one_exact_mold() {
    let kv = -0.0123456789;
    let k = vec![kv; 37];
    let a: Vec<f64> = (0..37).map(|i| 1.0 + 0.37 * i as f64).collect();
    let c = assign(&k, &a, &ClusterParams::default());
    check_consistent(&c, 37);
    assert_eq!(ids(&c), vec!["N1"]);
    assert_eq!(c.molds[0].curvature, kv);
}

#[test]
fn more_clusters_allowed_than_distinct_values() {
    let k = [0.02, 0.01, 0.04, 0.01, 0.02, 0.04, 0.04];
    let c = assign(&k, &[1.0; 7], &ClusterParams::default());
    check_consistent(&c, 7);
    assert_eq!(ids(&c), vec!["S1", "S2", "S3"]);
    let ks: Vec<f64> = c.molds.iter().map(|m| m.curvature).collect();
    assert_eq!(ks, vec![0.01, 0.02, 0.04]);
    assert_eq!(c.molds[2].panels, vec![2, 5, 6]);
}

#[test]
fn at_most_the_requested_number_of_molds() {
    // 12 well-separated negative values, 5 molds at most; and 2 for K > 0.
    let mut k: Vec<f64> = (1..=12).map(|i| -0.001 * (1.5f64).powi(i)).collect();
    k.extend([0.01, 0.02, 0.03, 0.05]);
    let p = ClusterParams {
        positive_molds: 2,
        ..ClusterParams::default()
    };
    let c = assign(&k, &vec![1.0; k.len()], &p);
    check_consistent(&c, k.len());
    assert_eq!(ids(&c), vec!["S1", "S2", "N1", "N2", "N3", "N4", "N5"]);
    // N ordered by increasing |K|.
    let n: Vec<f64> = c.molds[2..].iter().map(|m| m.curvature.abs()).collect();
    assert!(n.windows(2).all(|w| w[0] < w[1]));
    // Exact k-means of {0.01, 0.02, 0.03, 0.05} into 2: {0.01, 0.02, 0.03}, {0.05}.
    assert!((c.molds[0].curvature - 0.02).abs() < 1e-15);
    assert_eq!(c.molds[1].curvature, 0.05);
}

#[test]
fn merge_tolerance_joins_close_clusters_only() {
    let p = ClusterParams::default(); // 1 %
                                      // 0.9 % apart: one mold, K = weighted mean.
    let c = assign(&[-1.0, -1.009, -1.0, -1.009], &[1.0, 1.0, 3.0, 3.0], &p);
    assert_eq!(ids(&c), vec!["N1"]);
    assert!((c.molds[0].curvature + 1.0045).abs() < 1e-12);
    // 1.1 % apart: two molds.
    let c = assign(&[-1.0, -1.011, -1.0, -1.011], &[1.0; 4], &p);
    assert_eq!(ids(&c), vec!["N1", "N2"]);
    assert_eq!(c.molds[0].curvature, -1.0);
    assert_eq!(c.molds[1].curvature, -1.011);
    // A chain of clusters 0.5 % apart collapses step by step.
    let k: Vec<f64> = (0..5).map(|i| 2.0 * 1.005f64.powi(i)).collect();
    let c = assign(&k, &[1.0; 5], &p);
    check_consistent(&c, 5);
    assert!(c.molds.len() < 5, "{:?}", ids(&c));
    // With tolerance 0 nothing merges.
    let p0 = ClusterParams {
        merge_tolerance: 0.0,
        ..p
    };
    assert_eq!(assign(&k, &[1.0; 5], &p0).molds.len(), 5);
}

#[test]
fn zero_molds_of_a_sign_send_its_panels_to_the_flat_mold() {
    let p = ClusterParams {
        negative_molds: 0,
        ..ClusterParams::default()
    };
    let c = assign(&[0.1, -0.1, -0.2], &[1.0; 3], &p);
    assert_eq!(ids(&c), vec!["F", "S1"]);
    assert_eq!(c.panel_mold, vec![1, 0, 0]);
}

#[test]
fn unmeasurable_curvature_is_flat() {
    let c = assign(&[f64::NAN, 0.1], &[1.0, 1.0], &ClusterParams::default());
    assert_eq!(ids(&c), vec!["F", "S1"]);
    assert_eq!(c.molds[0].panels, vec![0]);
}

#[test]
fn deterministic_and_independent_of_panel_order() {
    // A mixed field of 300 values from a fixed pseudo-random sequence.
    let mut s = 12345u64;
    let mut next = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let k: Vec<f64> = (0..300).map(|_| 0.02 * (next() - 0.4).powi(3)).collect();
    let a: Vec<f64> = (0..300).map(|_| 1.0 + next()).collect();
    let p = ClusterParams::default();
    let c1 = assign(&k, &a, &p);
    let c2 = assign(&k, &a, &p);
    assert_eq!(c1, c2);
    check_consistent(&c1, 300);
    assert!(kinds(&c1).contains(&MoldKind::Sphere) && kinds(&c1).contains(&MoldKind::Pseudosphere));
    // Reversed input: the same molds (ids and curvatures).
    let kr: Vec<f64> = k.iter().rev().copied().collect();
    let ar: Vec<f64> = a.iter().rev().copied().collect();
    let c3 = assign(&kr, &ar, &p);
    assert_eq!(ids(&c1), ids(&c3));
    for (m1, m3) in c1.molds.iter().zip(&c3.molds) {
        assert!((m1.curvature - m3.curvature).abs() <= 1e-15 * m1.curvature.abs());
        assert_eq!(m1.panels.len(), m3.panels.len());
    }
    eprintln!("mixed 300: molds {:?}", ids(&c1));
}
