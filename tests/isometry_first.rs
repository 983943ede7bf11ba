//! Isometry first (`docs/design.md`, "Registration"): on hard panels the
//! registration stays isometric as it iterates, returns its best-merit
//! iterate, keeps the design side within `delta_panel_max`, and finds the
//! isometric fit where one exists.

use isopanel::curvature::jets::{jets_on_grid, JetOptions};
use isopanel::curvature::panel::panel_curvature;
use isopanel::mesh::Grid;
use isopanel::registration::global::fit_sphere;
use isopanel::registration::{PanelFit, Registrar, RegistrationParams};
use isopanel::Vec3;

/// An 11 m × 11 m height field (metres), curvature scaled by `s`:
/// `z = a x²/2 + b y²/2 + 0.15 a x² y / 5.5` (`mixed`: f_xx = a (1 + 0.3 y/5.5),
/// f_xy = 0.3 a x/5.5, so K varies by about ±30% about its mean > 0), or
/// `z = a x²/2 (1 + e x/3) + b y²/2 (1 + e y/3)` (f_xx = a (1 + e x),
/// f_yy = b (1 + e y)).
fn freeform_panel(n: usize, s: f64, mixed: bool) -> Grid {
    let (a, b, e) = (s / 18.0, s / 22.0, 0.15 / 5.5);
    Grid::from_fn(n, n, (-5.5, 5.5), (-5.5, 5.5), |x, y| {
        let z = if mixed {
            0.5 * a * x * x + 0.5 * b * y * y + 0.15 * a * (x * x * y / 5.5)
        } else {
            0.5 * a * x * x * (1.0 + e * x / 3.0) + 0.5 * b * y * y * (1.0 + e * y / 3.0)
        };
        Vec3::new(x, y, z)
    })
}

/// `isopanel register --panel P --mold sphere:R` with `R = 1/√K_mean`.
fn register_on_mean_sphere(g: &Grid, p: &RegistrationParams) -> PanelFit {
    let pc = panel_curvature(g, &jets_on_grid(g, &JetOptions::default()));
    assert!(pc.k_mean > 0.0);
    let mold = fit_sphere(g, 1.0 / pc.k_mean.sqrt());
    Registrar::new().register(g, &mold, None, p).unwrap()
}

fn report(label: &str, f: &PanelFit) {
    let m = &f.metrics;
    eprintln!(
        "{label}: iterations {} converged {} restarted {} | L-err {:.3e} δ_mold {:.3e} δ_panel {:.3e} (model units) | merit {:.3e} first settled {:.3e}\n  history {:?}",
        m.iterations, m.converged, f.restarted, m.l_err, m.delta_mold_max, m.delta_panel_max, f.merit, f.merit_first_settled, f.merit_history
    );
}

/// The hard panel: the mixed `freeform_panel` (K from 1.26e-3 to 2.91e-3 per
/// m², by the panel's jets, about its area-weighted mean 2.19e-3).
fn hard_panel() -> Grid {
    freeform_panel(32, 1.0, true)
}

#[test]
fn l_err_does_not_rise_with_more_iterations() {
    let g = hard_panel();
    // At least 10 m across, K > 0 varying by at least ±30% about its mean.
    assert!(g.bbox_diagonal() > 15.0);
    let k: Vec<f64> = jets_on_grid(&g, &JetOptions::default())
        .iter()
        .map(|j| j.gauss)
        .collect();
    let (lo, hi) = k
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    let mean = panel_curvature(&g, &jets_on_grid(&g, &JetOptions::default())).k_mean;
    eprintln!("K {lo:.3e} .. {hi:.3e}, mean {mean:.3e}");
    assert!(lo > 0.0 && lo < 0.7 * mean && hi > 1.3 * mean);
    let l: Vec<f64> = [10, 20, 40]
        .iter()
        .map(|&it| {
            let p = RegistrationParams {
                iterations: it,
                ..Default::default()
            };
            let f = register_on_mean_sphere(&g, &p);
            report(&format!("hard panel, {it} iterations"), &f);
            assert!(f.metrics.delta_mold_max_rel < 1e-7);
            f.metrics.l_err
        })
        .collect();
    // Measured: 2.04e-4, 1.97e-4 (converged at 14), 1.97e-4; before the
    // edge-length isometry 2.6e-4, 2.6e-4, 7.3e-4.
    assert!(l[0] <= 2.2e-4, "{l:?}");
    assert!(l[1] <= l[0] && l[2] <= l[1], "{l:?}");
}

#[test]
fn the_best_merit_iterate_is_returned() {
    let g = hard_panel();
    let f = register_on_mean_sphere(
        &g,
        &RegistrationParams {
            iterations: 40,
            ..Default::default()
        },
    );
    report("hard panel, best iterate", &f);
    assert_eq!(f.merit_history.len(), f.metrics.iterations);
    assert!(
        f.merit <= f.merit_first_settled,
        "{} > {}",
        f.merit,
        f.merit_first_settled
    );
    // No δ bounds given: the merit is L-err / l_err_max, the best of the history.
    assert!((f.merit - f.metrics.l_err / 1e-3).abs() < 1e-12);
    let best = f
        .merit_history
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    assert!(
        (f.merit - best).abs() <= 1e-9 * best,
        "{} vs best {best}",
        f.merit
    );
}

#[test]
fn the_design_side_stays_within_delta_panel_max() {
    let g = hard_panel();
    // Unbounded, the design side of this panel ends 23.7 mm from the design.
    let free = register_on_mean_sphere(&g, &RegistrationParams::default());
    assert!(free.metrics.delta_panel_max > 0.020);
    // Bounded, it stays within and the fit passes (measured: L-err 1.5e-5
    // at 10 mm, 2.2e-5 at 3 mm; merit 0.995).
    for tol_mm in [10.0, 3.0] {
        let p = RegistrationParams {
            delta_panel_max: Some(tol_mm / 1000.0),
            ..project_tolerances()
        };
        let f = register_on_mean_sphere(&g, &p);
        report(&format!("hard panel, δ_panel ≤ {tol_mm} mm"), &f);
        assert!(f.metrics.delta_panel_max <= tol_mm / 1000.0);
        assert!(f.metrics.l_err <= 3e-5, "{}", f.metrics.l_err);
        assert!(f.merit <= 1.0);
    }
    // Tolerances it cannot meet: still a fit, within the δ_panel bound,
    // with a merit over 1 (measured 34.8: L-err 3.5e-4 against 1e-5).
    let p = RegistrationParams {
        delta_panel_max: Some(0.001),
        delta_mold_max: Some(0.00001),
        l_err_max: 1e-5,
        ..Default::default()
    };
    let f = register_on_mean_sphere(&g, &p);
    report("hard panel, tight tolerances", &f);
    assert!(f.metrics.delta_panel_max <= 0.001);
    assert!(f.merit > 10.0 && f.merit <= f.merit_first_settled);
}

/// A `size × size` piece of the sphere of radius `r` (metres), its interior
/// pushed along the normals by `bump · sin(πu) sin(πv)`.
fn bumped_sphere_piece(n: usize, r: f64, size: f64, bump: f64) -> Grid {
    let a = 0.5 * size / r;
    Grid::from_fn(n, n, (-a, a), (-a, a), |u, v| {
        let mut w = (std::f64::consts::PI * (u + a) / (2.0 * a)).sin()
            * (std::f64::consts::PI * (v + a) / (2.0 * a)).sin();
        if std::env::var("SIN2").is_ok() {
            w = w * w;
        }
        let d = Vec3::new(u.cos() * v.sin(), u.sin(), u.cos() * v.cos());
        d * (r + bump * w)
    })
}

#[test]
fn a_feasible_isometric_fit_is_found() {
    let r = 10.0;
    let g = bumped_sphere_piece(32, r, 3.0, 0.003);
    let mold = isopanel::molds::PlacedMold::new(
        isopanel::molds::Mold::Sphere { radius: r },
        nalgebra::Isometry3::identity(),
    );
    let p = RegistrationParams {
        delta_panel_max: Some(0.010),
        delta_mold_max: Some(0.0005),
        ..Default::default()
    };
    let f = Registrar::new().register(&g, &mold, None, &p).unwrap();
    report("bumped sphere piece", &f);
    assert!(f.metrics.l_err <= 1e-5);
    assert!(f.metrics.delta_panel_max <= 0.0035);
    // Found by moving the design side onto the sphere (measured 2.86 mm,
    // L-err 3.7e-6).
    assert!(f.metrics.delta_panel_max > 0.002);
}

/// The project's default tolerances in metres: 10 mm, 0.5 mm, 1e-3.
fn project_tolerances() -> RegistrationParams {
    RegistrationParams {
        delta_panel_max: Some(0.010),
        delta_mold_max: Some(0.0005),
        l_err_max: 1e-3,
        ..Default::default()
    }
}

#[test]
fn a_failing_panel_is_restarted_with_the_design_side_fixed() {
    // Curvature 2.5× the hard panel's (K from 3.4e-3 to 1.6e-2 per m²): it
    // fails either way, and fits better with the design side fixed
    // (measured: merit 3.04 free, 2.88 fixed).
    let g = freeform_panel(32, 2.5, false);
    let p = project_tolerances();
    let f = register_on_mean_sphere(&g, &p);
    report("steep panel", &f);
    let fixed = register_on_mean_sphere(
        &g,
        &RegistrationParams {
            move_panel: false,
            ..p.clone()
        },
    );
    report("steep panel, design side fixed", &fixed);
    assert!(f.restarted);
    assert!(f.metrics.converged);
    // The better of the two runs, no worse than its first settled iterate.
    assert!(f.merit <= fixed.merit * (1.0 + 1e-12));
    assert!(f.merit > 1.0 && f.merit <= f.merit_first_settled);
    // Measured: merit 2.88 (L-err 2.88e-3), first settled 2.90.
    assert!(f.merit < 2.95, "{}", f.merit);
    assert!(f.design == g, "the fixed run's fit is kept");
    assert!(f.metrics.delta_panel_max <= 0.010);
}

#[test]
fn edge_lengths_between_two_variable_meshes() {
    use isopanel::isometry::terms::edge::EdgeLengthTerm;
    use isopanel::lsq::{jacobian_fd_error, Rows, Term};
    let (rows, cols) = (4, 5);
    let a = Grid::from_fn(rows, cols, (0.0, 1.0), (0.0, 1.2), |u, v| {
        Vec3::new(u, v, 0.3 * u * v)
    });
    let b = a.map(|p| Vec3::new(p.x * 1.01, p.y, p.z - 0.1 * p.x));
    // x = [M' | M]: M' (b) at 0, M (a) at 3n.
    let mut x = b.to_flat();
    x.extend(a.to_flat());
    let t = EdgeLengthTerm::between(rows, cols, 3 * rows * cols, 0);
    assert!(jacobian_fd_error(&t, &x, 1e-6) < 1e-6);
    // Zero where the two meshes are congruent.
    let mut same = a.to_flat();
    same.extend(a.to_flat());
    let mut r = Rows::new();
    t.eval(&same, &mut r);
    assert!(r.residuals().iter().all(|v| v.abs() < 1e-15));
    assert_eq!(r.len(), a.edges().len());
}
