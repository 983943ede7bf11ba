//! Isometric mapping (paper §2): bending a flat grid, tangential vs plain
//! fairness (Fig. 16), isometry up to scale (§4).

use isopanel::isometry::mapping::{isometric_map, Fairness, MappingOptions};
use isopanel::isometry::metrics::{diag_angle_err, diag_err, l_err};
use isopanel::isometry::terms::close::PlaneTerm;
use isopanel::isometry::terms::fair::FairTerm;
use isopanel::isometry::terms::iso::IsoScaleTerm;
use isopanel::lsq::{Options, Solver, Weighted};
use isopanel::mesh::Grid;
use isopanel::Vec3;

fn flat(n: usize) -> Grid {
    Grid::from_fn(n, n, (0.0, 1.0), (0.0, 1.0), |u, v| Vec3::new(u, v, 0.0))
}

/// Flat grid with a small bump so the out-of-plane direction is not a
/// stationary point of E_iso.
fn bumped(n: usize, h: f64) -> Grid {
    Grid::from_fn(n, n, (0.0, 1.0), (0.0, 1.0), |u, v| {
        Vec3::new(
            u,
            v,
            h * (std::f64::consts::PI * u).sin() * (std::f64::consts::PI * v).sin(),
        )
    })
}

/// Two opposite corners moved towards each other by `s` each (along the diagonal).
fn corner_targets(g: &Grid, s: f64) -> Vec<(usize, Vec3)> {
    let a = g.idx(0, 0);
    let b = g.idx(g.rows - 1, g.cols - 1);
    let d = (g.pts[b] - g.pts[a]).normalize();
    vec![(a, g.pts[a] + s * d), (b, g.pts[b] - s * d)]
}

/// Gaussian and mean curvature at interior vertices (two rings away from
/// the boundary) by a least-squares cubic height-function fit
/// `z = a x² + b xy + c y² + d x + e y + (cubic terms)` over the 5×5
/// neighbourhood, in the frame of the vertex normal:
/// `K = (4ac − b²)/(1 + d² + e²)²` — a simple stand-in for osculating jets.
fn quadric_curvatures(g: &Grid) -> Vec<(f64, f64)> {
    use nalgebra::{DMatrix, DVector};
    let normals = g.vertex_normals();
    let mut out = Vec::new();
    for i in 2..g.rows - 2 {
        for j in 2..g.cols - 2 {
            let c = g.at(i, j);
            let n = normals[g.idx(i, j)];
            let t1 = (g.at(i + 1, j) - g.at(i - 1, j)).normalize();
            let t1 = (t1 - n * n.dot(&t1)).normalize();
            let t2 = n.cross(&t1);
            let mut a = DMatrix::zeros(25, 9);
            let mut z = DVector::zeros(25);
            let mut r = 0;
            for di in -2i64..=2 {
                for dj in -2i64..=2 {
                    let p = g.at((i as i64 + di) as usize, (j as i64 + dj) as usize) - c;
                    let (x, y) = (p.dot(&t1), p.dot(&t2));
                    a.set_row(
                        r,
                        &nalgebra::RowDVector::from_row_slice(&[
                            x * x,
                            x * y,
                            y * y,
                            x,
                            y,
                            x * x * x,
                            x * x * y,
                            x * y * y,
                            y * y * y,
                        ]),
                    );
                    z[r] = p.dot(&n);
                    r += 1;
                }
            }
            let s = a.svd(true, true).solve(&z, 1e-14).unwrap();
            let w = 1.0 + s[3] * s[3] + s[4] * s[4];
            let k = (4.0 * s[0] * s[2] - s[1] * s[1]) / (w * w);
            let h = (s[0] + s[2]).abs();
            out.push((k, h));
        }
    }
    out
}

#[test]
fn bending_a_flat_grid_by_two_corners_is_isometric_and_developable() {
    let m = flat(32);
    let start = bumped(32, 0.02);
    let targets = corner_targets(&m, 0.1);
    // Default schedule: tangential fairness plus plain smoothing while the
    // shape forms, both decaying once it has settled.
    let o = MappingOptions {
        iterations: 25,
        ..Default::default()
    };
    let (mp, rep) = isometric_map(&m, &start, &targets, &[], &o).unwrap();
    let le = l_err(&m, &mp);
    let de = diag_err(&m, &mp);
    let ae = diag_angle_err(&m, &mp);
    let curv = quadric_curvatures(&mp);
    let kmax = curv.iter().fold(0.0f64, |a, v| a.max(v.0.abs()));
    let hmax = curv.iter().fold(0.0f64, |a, v| a.max(v.1));
    let mut ks: Vec<f64> = curv.iter().map(|v| v.0.abs()).collect();
    ks.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let kmed = ks[ks.len() / 2];
    // The estimator's own floor: an exact cylinder of similar curvature,
    // rulings along the grid's anti-diagonal like the bent sheet.
    let exact = Grid::from_fn(32, 32, (0.0, 1.0), (0.0, 1.0), |u, v| {
        let (s, t) = ((u + v) / 2f64.sqrt(), (v - u) / 2f64.sqrt());
        let r = 0.5;
        Vec3::new(r * (s / r).sin(), t, r * (1.0 - (s / r).cos()))
    });
    let floor = quadric_curvatures(&exact)
        .iter()
        .fold(0.0f64, |a, v| a.max(v.0.abs()));
    let corner_miss = targets
        .iter()
        .map(|(v, p)| (mp.pts[*v] - p).norm())
        .fold(0.0, f64::max);
    let zspan = mp.pts.iter().map(|p| p.z).fold(f64::NEG_INFINITY, f64::max)
        - mp.pts.iter().map(|p| p.z).fold(f64::INFINITY, f64::min);
    eprintln!("energy: {:?}", rep.energy);
    eprintln!("iso: {:?}", rep.term_history("iso"));
    eprintln!(
        "L-err {le:.3e} diag_err {de:.3e} angle_err {ae:.3e} max|K| {kmax:.3e} median|K| {kmed:.3e} (estimator floor {floor:.3e}) max|H| {hmax:.3e} corner miss {corner_miss:.3e} z-span {zspan:.3}"
    );
    assert!(le < 1e-4, "L-err {le}");
    assert!(de < 1e-6, "diag_err {de}");
    assert!(ae < 1e-6, "diagonal angle error {ae}");
    assert!(
        corner_miss < 1e-6,
        "corners miss their targets by {corner_miss}"
    );
    // It really bent: the corners came 0.2 closer, so the sheet left the plane.
    assert!(zspan > 0.1, "z-span {zspan}");
    // Developable: K ≈ 0 compared with H² (what a doubly curved bending of
    // the same size would show): typically at the estimator's floor, and
    // nowhere above 5% of H² (the free corners, where the shape is least
    // constrained, are the worst).
    assert!(hmax > 0.5, "max |H| {hmax}: not bent");
    assert!(
        kmed < floor,
        "median |K| {kmed} above the estimator floor {floor}"
    );
    assert!(kmax < 0.05 * hmax * hmax, "max |K| {kmax}, max |H| {hmax}");
}

/// A piece of a circular cylinder of radius `r` whose unrolling is
/// `[0, 1] × [0, 1]`.
fn cylinder(n: usize, r: f64) -> Grid {
    Grid::from_fn(n, n, (0.0, 1.0), (0.0, 1.0), |u, v| {
        Vec3::new(r * (u / r).sin(), v, r * (1.0 - (u / r).cos()))
    })
}

#[test]
fn tangential_fairness_ends_lower_than_plain_on_a_curved_target() {
    // The paper's Fig. 16 experiment: the same mapping with constant weights,
    // once with E_fair and once with E_fair^tang. M is a curved cylinder
    // piece; two opposite corners are pulled towards each other, so M' is
    // curved as well and plain fairness cannot reach zero.
    let m = cylinder(32, 1.0);
    let targets = corner_targets(&m, 0.05);
    let run = |fairness| {
        let o = MappingOptions {
            fairness,
            decay: 1.0,
            lambda_smooth: 0.0,
            iterations: 10,
            ..Default::default()
        };
        isometric_map(&m, &m, &targets, &[], &o).unwrap()
    };
    let (mp_t, rep_t) = run(Fairness::Tangential);
    let (mp_p, rep_p) = run(Fairness::Plain);
    let hist = |r: &isopanel::lsq::Report, n: &str| {
        r.term_history(n)
            .iter()
            .map(|v| format!("{v:.3e}"))
            .collect::<Vec<_>>()
            .join(" ")
    };
    eprintln!("tangential: E_fair^tang {}", hist(&rep_t, "fair_tang"));
    eprintln!("tangential: E_iso       {}", hist(&rep_t, "iso"));
    eprintln!("plain:      E_fair      {}", hist(&rep_p, "fair"));
    eprintln!("plain:      E_iso       {}", hist(&rep_p, "iso"));
    let et = rep_t.final_term("fair_tang").unwrap();
    let ep = rep_p.final_term("fair").unwrap();
    let (lt, lp) = (l_err(&m, &mp_t), l_err(&m, &mp_p));
    eprintln!("final: E_fair^tang {et:.3e} vs E_fair {ep:.3e}; L-err {lt:.3e} vs {lp:.3e}");
    assert!(et < 0.5 * ep, "tangential {et} vs plain {ep}");
    // With constant weights plain fairness biases the isometry; tangential
    // fairness does much less.
    assert!(lt < lp, "L-err tangential {lt} vs plain {lp}");
}

#[test]
fn sphere_of_radius_three_matched_to_the_unit_sphere_gives_kappa2_one_ninth() {
    // M: a sphere piece of radius 3 (gnomonic grid). M' starts as M and is
    // pulled onto the unit sphere by tangent-plane closeness (8) with foot
    // points p/|p| refreshed each outer iteration; κ² is a variable (§4).
    let n = 32;
    let m = Grid::from_fn(n, n, (-0.4, 0.4), (-0.4, 0.4), |u, v| {
        3.0 * Vec3::new(u, v, 1.0).normalize()
    });
    let nv = m.vertex_count();
    let k2 = 3 * nv;
    let mut x = m.to_flat();
    x.push(1.0);
    let iso = IsoScaleTerm::new(&m, 0, k2);
    let fair = FairTerm::new(n, n, 0);
    let feet = |x: &[f64]| -> Vec<(usize, Vec3, Vec3)> {
        (0..nv)
            .map(|k| {
                let p = Vec3::new(x[3 * k], x[3 * k + 1], x[3 * k + 2]).normalize();
                (k, p, p)
            })
            .collect()
    };
    let mut close = PlaneTerm::new(feet(&x), 0, 0.0).named("close_mold");
    let mut solver = Solver::new(3 * nv + 1, &[]);
    let mut lambda_fair = 0.01;
    let mut kappa2 = vec![x[k2]];
    for _ in 0..15 {
        close.set_feet(feet(&x));
        let terms = [
            Weighted::new(1.0, &iso),
            Weighted::new(lambda_fair, &fair),
            Weighted::new(1.0, &close),
        ];
        solver.step(&terms, &mut x).unwrap();
        lambda_fair = (lambda_fair * 0.1f64).max(1e-12);
        kappa2.push(x[k2]);
    }
    let mp = m.with_flat(&x);
    let radius_err = mp
        .pts
        .iter()
        .map(|p| (p.norm() - 1.0).abs())
        .fold(0.0, f64::max);
    eprintln!("κ² history {kappa2:?}");
    eprintln!(
        "κ² = {:.9} (1/9 = {:.9}), max |r - 1| = {radius_err:.2e}",
        x[k2],
        1.0 / 9.0
    );
    assert!((x[k2] * 9.0 - 1.0).abs() < 5e-3, "κ² = {}", x[k2]);
    assert!(radius_err < 1e-6, "M' off the unit sphere by {radius_err}");
    assert_eq!(
        solver.pattern_builds(),
        1,
        "pattern rebuilt between outer iterations"
    );
    let _ = Options::default();
}
