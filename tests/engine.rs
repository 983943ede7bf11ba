//! The least-squares engine itself: pattern and symbolic reuse, fixed
//! variables, damping on non-positive pivots, determinism.

use isopanel::isometry::mapping::{isometric_map_with, MappingOptions};
use isopanel::isometry::terms::close::PointTerm;
use isopanel::isometry::terms::fair::FairTerm;
use isopanel::isometry::terms::iso::IsoTerm;
use isopanel::lsq::{GridVars, Options, Rows, Solver, Term, Weighted};
use isopanel::mesh::Grid;
use isopanel::Vec3;

fn panel(n: usize, bend: f64) -> Grid {
    Grid::from_fn(n, n, (0.0, 1.0), (0.0, 1.0), |u, v| {
        Vec3::new(
            u,
            v,
            bend * (u - 0.5) * (v - 0.5) + 0.02 * (3.0 * u).sin() * v,
        )
    })
}

#[test]
fn one_symbolic_factorization_serves_outer_iterations_and_panels_of_one_size() {
    let mut solver = Solver::new(3 * 16 * 16, &[]);
    let o = MappingOptions {
        iterations: 6,
        ..Default::default()
    };
    let mut builds = Vec::new();
    for bend in [0.3, -0.2, 0.5] {
        let m = panel(16, bend);
        let start = m.map(|p| p + Vec3::new(0.0, 0.0, 0.01 * p.x * p.x));
        let targets = vec![(0, m.pts[0] + Vec3::new(0.02, 0.0, 0.0))];
        let (_, rep) = isometric_map_with(&mut solver, &m, &start, &targets, &[], &o).unwrap();
        assert!(rep.iterations >= 6);
        assert!(rep.timing.factorizations >= rep.iterations);
        assert!(rep.timing.factorization.as_nanos() > 0 && rep.timing.assembly.as_nanos() > 0);
        builds.push(solver.pattern_builds());
    }
    // One pattern per term list (with / without the decayed fairness terms),
    // built for the first panel and reused for the others.
    assert!(builds[0] >= 1 && builds[0] <= 3, "{builds:?}");
    assert_eq!(
        builds[2], builds[0],
        "patterns rebuilt for panels of the same size: {builds:?}"
    );
    // Different terms (no position targets): new patterns.
    let m = panel(16, 0.3);
    let (_, _) =
        isometric_map_with(&mut solver, &m, &m, &[], &[], &MappingOptions::default()).unwrap();
    assert!(solver.pattern_builds() > builds[2]);
}

#[test]
fn fixed_vertices_do_not_move_and_the_rest_converges() {
    let n = 12;
    let m = panel(n, 0.4);
    // Start: M perturbed off isometry; fix the first row, pull nothing: the
    // free part must return to an isometric shape while row 0 stays put.
    let start = m.map(|p| p + Vec3::new(0.0, 0.0, 0.03 * (4.0 * p.x).sin() * p.y));
    let fixed: Vec<usize> = (0..n).collect();
    let mut solver = Solver::new(3 * n * n, &[]);
    let o = MappingOptions {
        iterations: 30,
        ..Default::default()
    };
    let (mp, rep) = isometric_map_with(&mut solver, &m, &start, &[], &fixed, &o).unwrap();
    for &k in &fixed {
        assert_eq!(mp.pts[k], start.pts[k]);
    }
    let e_iso = rep.final_term("iso").unwrap();
    assert!(e_iso < 1e-20, "E_iso {e_iso}");
    let le = isopanel::isometry::metrics::l_err(&m, &mp);
    assert!(le < 1e-5, "L-err {le}");
    assert_eq!(solver.n_free(), 3 * n * (n - 1));
}

/// `r = x0 + x1 − 1`: JᵀJ is singular, so without damping the Cholesky
/// meets a zero pivot.
struct Sum;
impl Term for Sum {
    fn name(&self) -> &str {
        "sum"
    }
    fn eval(&self, x: &[f64], out: &mut Rows) {
        out.push(x[0] + x[1] - 1.0, &[(0, 1.0), (1, 1.0)]);
    }
}

#[test]
fn non_positive_pivots_raise_the_damping() {
    let mut s = Solver::new(2, &[]);
    let mut x = vec![3.0, 5.0];
    let o = Options {
        damping_factor: 0.0,
        ..Default::default()
    };
    let r = s.minimize(&[Weighted::new(1.0, &Sum)], &mut x, &o).unwrap();
    assert!(r.rejected > 0, "expected a rejected factorization");
    assert!((x[0] + x[1] - 1.0).abs() < 1e-12, "{x:?}");
    // The minimum-norm-like damped step moves both equally.
    assert!((x[0] - x[1] + 2.0).abs() < 1e-9, "{x:?}");
}

#[test]
fn same_input_same_bytes() {
    let m = panel(10, 0.3);
    let fair = FairTerm::new(10, 10, 0);
    let iso = IsoTerm::to_reference(&m, 0);
    let pts = PointTerm::new(vec![(0, Vec3::new(0.05, 0.0, 0.0))], 0);
    let run = || {
        let mut x = m.map(|p| p * 1.01).to_flat();
        let mut s = Solver::new(x.len(), &[]);
        let terms = [
            Weighted::new(1.0, &iso),
            Weighted::new(1e-3, &fair),
            Weighted::new(1.0, &pts),
        ];
        let r = s
            .minimize(
                &terms,
                &mut x,
                &Options {
                    max_iterations: 8,
                    ..Default::default()
                },
            )
            .unwrap();
        (x, r.energy)
    };
    let (a, ea) = run();
    let (b, eb) = run();
    assert_eq!(
        a.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        b.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
    );
    assert_eq!(ea, eb);
    // Monotone decrease of the accepted energies.
    assert!(ea.windows(2).all(|w| w[1] <= w[0]), "{ea:?}");
}

#[test]
fn nested_dissection_order_gives_the_same_minimizer() {
    let m = panel(14, 0.3);
    let start = m.map(|p| Vec3::new(p.x * 1.02, p.y, p.z * 0.8));
    let o = MappingOptions {
        iterations: 12,
        ..Default::default()
    };
    let mut amd = Solver::new(3 * 14 * 14, &[]);
    let mut nd = Solver::new(3 * 14 * 14, &[]);
    nd.set_grid(Some(GridVars::coords(14, 14, 0)));
    nd.set_grid_nested_dissection(2);
    let (a, _) = isometric_map_with(&mut amd, &m, &start, &[], &[0, 1, 14], &o).unwrap();
    let (b, _) = isometric_map_with(&mut nd, &m, &start, &[], &[0, 1, 14], &o).unwrap();
    let d = a
        .pts
        .iter()
        .zip(&b.pts)
        .map(|(p, q)| (p - q).norm())
        .fold(0.0, f64::max);
    assert!(d < 1e-9, "orderings disagree by {d}");
}

#[test]
fn solver_can_move_to_a_worker_thread() {
    fn send<T: Send>(_: &T) {}
    let s = Solver::new(3, &[]);
    send(&s);
    let h = std::thread::spawn(move || s.n_free());
    assert_eq!(h.join().unwrap(), 3);
}

#[test]
fn residuals_only_buffers_keep_the_residuals() {
    // The engine's last trial point of a call is evaluated without its
    // Jacobian: the residuals must be those of a full evaluation.
    let m = panel(8, 0.3);
    let x: Vec<f64> = m
        .to_flat()
        .iter()
        .enumerate()
        .map(|(i, v)| v * (1.0 + 0.01 * ((i * 7919) % 13) as f64))
        .collect();
    let term = IsoTerm::to_reference(&m, 0);
    let (mut full, mut res) = (Rows::new(), Rows::residuals_only());
    term.eval(&x, &mut full);
    term.eval(&x, &mut res);
    assert_eq!(full.residuals(), res.residuals());
    assert!(full.entries() > 0);
    assert_eq!(res.entries(), 0);
    assert!(res.row(0).0.is_empty() && res.row(0).1.is_empty());
    assert_eq!(full.row(0).0.len(), full.row(0).1.len());
    assert!(!full.row(0).0.is_empty());
    assert_eq!(res.len(), full.len());
}

/// A flat 12×12 reference pulled towards a spherical cap it cannot be
/// isometric to: the minimum keeps a residual (the setting of a settled
/// registration, where the damping sits at its residual floor).
fn conflicted() -> (Grid, Vec<(usize, Vec3)>) {
    let n = 12;
    let m = Grid::from_fn(n, n, (0.0, 1.0), (0.0, 1.0), |u, v| Vec3::new(u, v, 0.0));
    let cap = m.map(|p| {
        let (u, v) = (p.x - 0.5, p.y - 0.5);
        Vec3::new(p.x, p.y, 0.3 * (1.0 - u * u - v * v))
    });
    (m, cap.pts.iter().copied().enumerate().collect())
}

/// 25 single steps of a driver (`Solver::step`) with the damping's
/// residual floor on; `reuse` is `Options::reuse_factor`.
fn settle(reuse: f64) -> (Vec<f64>, f64, usize, usize) {
    let (m, targets) = conflicted();
    let iso = IsoTerm::to_reference(&m, 0);
    let close = PointTerm::new(targets, 0);
    let terms = [Weighted::new(1.0, &iso), Weighted::new(0.1, &close)];
    let mut s = Solver::new(3 * m.vertex_count(), &[]);
    s.set_options(Options {
        residual_damping: 1.0,
        reuse_factor: reuse,
        ..Default::default()
    });
    let mut x = m.to_flat();
    let (mut energy, mut factorizations, mut reused) = (f64::NAN, 0, 0);
    for _ in 0..25 {
        let r = s.step(&terms, &mut x).unwrap();
        energy = *r.energy.last().unwrap();
        factorizations += r.timing.factorizations;
        reused += r.timing.reused;
    }
    (x, energy, factorizations, reused)
}

#[test]
fn a_settled_run_reuses_its_factorization_and_reaches_the_same_minimum() {
    let (xa, ea, fa, ra) = settle(Options::default().reuse_factor);
    let (xb, eb, fb, rb) = settle(0.0);
    eprintln!("reuse: E {ea:.12e}, {fa} factorizations, {ra} reused; never: E {eb:.12e}, {fb}");
    assert_eq!(rb, 0);
    assert!(ra >= 5, "only {ra} of 25 steps reused a factorization");
    assert!(fa + 5 <= fb, "{fa} factorizations with reuse, {fb} without");
    assert!((ea - eb).abs() <= 1e-9 * eb, "energies {ea:e} vs {eb:e}");
    let d = xa
        .iter()
        .zip(&xb)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(d < 1e-7, "minimizers differ by {d:e}");
}

#[test]
fn a_new_run_never_reuses_an_earlier_factorization() {
    // Two problems whose normal matrices differ by far less than the reuse
    // tolerance: the second `minimize` must still factor afresh, or its
    // result would depend on what the solver solved before (thread count).
    let (m, targets) = conflicted();
    let shifted: Vec<(usize, Vec3)> = targets
        .iter()
        .map(|(k, p)| (*k, p + Vec3::new(1e-9, 0.0, 0.0)))
        .collect();
    let iso = IsoTerm::to_reference(&m, 0);
    let (c1, c2) = (PointTerm::new(targets, 0), PointTerm::new(shifted, 0));
    let solve = |s: &mut Solver, close: &PointTerm, steps: usize| {
        let terms = [Weighted::new(1.0, &iso), Weighted::new(0.1, close)];
        let mut x = m.to_flat();
        let o = Options {
            max_iterations: steps,
            ..Default::default()
        };
        let r = s.minimize(&terms, &mut x, &o).unwrap();
        (
            x.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            r.timing.reused,
        )
    };
    // One step leaves the factor of the start point at the starting
    // damping: exactly what the second run's first step would factor.
    let n = 3 * m.vertex_count();
    for steps in [1, 6] {
        let mut used = Solver::new(n, &[]);
        solve(&mut used, &c1, 1);
        let (after, reused) = solve(&mut used, &c2, steps);
        let (fresh, reused_fresh) = solve(&mut Solver::new(n, &[]), &c2, steps);
        if steps == 1 {
            // The run's first step has no factor of its own to reuse.
            assert_eq!(reused, 0);
        }
        // Later steps may reuse the run's own factors, as a fresh run does.
        assert_eq!(reused, reused_fresh, "{steps} steps");
        assert_eq!(after, fresh, "{steps} steps");
    }
}
