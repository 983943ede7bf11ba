//! Common pieces (`docs/design.md`, "Molds" and "Registration"): a panel
//! registered on its own placement of a pseudosphere, moved by the exact
//! hyperbolic isometry onto the piece centred at sinh t = 1 and refined with
//! the design side fixed, keeps an isometric, on-mold fit.

use isopanel::config::Fabrication;
use isopanel::curvature::jets::{jets_on_grid, JetOptions};
use isopanel::curvature::panel::panel_curvature;
use isopanel::mesh::Grid;
use isopanel::molds::hyperbolic::to_chart;
use isopanel::molds::{pseudosphere, Mold, MoldKind, PlacedMold};
use isopanel::pipeline::pieces::onto_piece;
use isopanel::registration::global::squared_distance;
use isopanel::registration::{place, DesignSurface, PanelFit, Registrar, RegistrationParams};
use nalgebra::Isometry3;

/// The exact piece of the pseudosphere a = 8 m, t ∈ [0.5, 0.7], φ-width
/// 0.3 rad, 32×32, in canonical position.
fn exact_piece() -> Grid {
    Grid::from_fn(32, 32, (0.5, 0.7), (-0.15, 0.15), |t, phi| {
        pseudosphere::point(8.0, t, phi)
    })
}

/// Own-mold registration (curvature + ICP placement, Algorithm 1 with the
/// design side fixed), then the move onto the common piece and the refinement.
fn own_then_piece(panel: &Grid, lambda_fair: f64) -> (PanelFit, PanelFit) {
    let mold = Mold::Pseudosphere { scale: 8.0 };
    let exact = PlacedMold::new(mold.clone(), Isometry3::identity());
    let pc = panel_curvature(panel, &jets_on_grid(panel, &JetOptions::default()));
    let placed = place(panel, &pc, &mold);
    // The placement of an exact piece is exact.
    let rms = (squared_distance(panel, &placed) / panel.vertex_count() as f64).sqrt();
    assert!(rms < 1e-12 * panel.bbox_diagonal(), "placement rms {rms:e}");
    let params = RegistrationParams {
        move_panel: false,
        lambda_fair,
        ..RegistrationParams::default()
    };
    let own = Registrar::new()
        .register_to(panel, &placed, Some(&exact as &dyn DesignSurface), &params)
        .unwrap();
    let moved = onto_piece(
        MoldKind::Pseudosphere,
        &[&own],
        &Fabrication::default(),
        1000.0,
        &params,
    );
    let [moved] = &moved[..] else {
        panic!("one panel in, one out")
    };
    assert!(moved.error.is_none(), "{:?}", moved.error);
    (own, moved.fit.clone())
}

#[test]
fn an_exact_pseudosphere_piece_moves_to_the_common_piece_isometrically() {
    let panel = exact_piece();
    // The pipeline's weights. Fairness bends M' off the isometry edge by edge
    // in the own-mold registration (L-err 6.6e-6: the checkerboard energy
    // holds only the diagonals); the refinement holds the edges as well.
    let (own, fit) = own_then_piece(&panel, RegistrationParams::default().lambda_fair);
    let (m0, m) = (&own.metrics, &fit.metrics);
    eprintln!(
        "own mold: L-err {:.3e}, δ_mold,max {:.3e}; on the common piece: L-err {:.3e}, \
         δ_mold,max {:.3e}, δ_mold,avg {:.3e} (normalized), {} iterations in all",
        m0.l_err,
        m0.delta_mold_max_rel,
        m.l_err,
        m.delta_mold_max_rel,
        m.delta_mold_avg_rel,
        m.iterations
    );
    // Measured: L-err 1.13e-7 (own mold 6.6e-6), δ_mold,max 2e-13.
    assert!(m.l_err <= 1e-6, "L-err {:e}", m.l_err);
    assert!(
        m.delta_mold_max_rel <= 1e-6,
        "δ_mold,max {:e}",
        m.delta_mold_max_rel
    );
    assert!(m.converged);
    // The design side is the input, untouched.
    let changed = panel
        .pts
        .iter()
        .zip(&fit.design.pts)
        .map(|(a, b)| (a - b).norm())
        .fold(0.0f64, f64::max);
    assert_eq!(changed, 0.0);
    // The panel's centre sits at the piece's centre, φ = 0, cosh t = √2.
    let q = fit.mold.to_canonical(&fit.on_mold.centre());
    let c = to_chart(8.0, &q, 0.0).z;
    assert!(c.x.abs() < 1e-6, "φ {}", c.x);
    assert!(
        (c.y - std::f64::consts::SQRT_2).abs() < 1e-6,
        "cosh t {}",
        c.y
    );
    // Placed back next to its design panel (only the bending differs).
    let off = (fit.on_mold.centre() - panel.centre()).norm();
    assert!(off < 1e-3 * panel.bbox_diagonal(), "centre moved {off}");
}

#[test]
fn without_fairness_the_own_mold_fit_is_exact_and_the_move_keeps_it_isometric() {
    let (own, fit) = own_then_piece(&exact_piece(), 0.0);
    let (m0, m) = (&own.metrics, &fit.metrics);
    eprintln!(
        "fairness off: own mold L-err {:.3e}, on the common piece {:.3e}",
        m0.l_err, m.l_err
    );
    // Measured: 3.9e-15 on the own mold (v' = v is the answer), 1.11e-7
    // after the move (the discrete chords change by ~1e-6 and are restored).
    assert!(m0.l_err <= 1e-13, "{:e}", m0.l_err);
    assert!(m.l_err <= 2e-7, "{:e}", m.l_err);
    assert!(m.delta_mold_max_rel <= 1e-9, "{:e}", m.delta_mold_max_rel);
}

#[test]
fn a_piece_that_would_wrap_around_the_axis_is_an_error_not_a_panic() {
    // A band near the rim spanning most of the parallel (5 rad of 2π):
    // raised to sinh t = 1 its φ-range grows by cosh t, past 2π.
    let a = 1.0;
    let panel = Grid::from_fn(9, 9, (0.3, 0.35), (-2.5, 2.5), |t, phi| {
        pseudosphere::point(a, t, phi)
    });
    let fit = Registrar::new()
        .refine_from(
            &panel,
            &panel,
            &PlacedMold::new(Mold::Pseudosphere { scale: a }, Isometry3::identity()),
            &RegistrationParams::default(),
        )
        .unwrap();
    let moved = onto_piece(
        MoldKind::Pseudosphere,
        &[&fit],
        &Fabrication::default(),
        1000.0,
        &RegistrationParams::default(),
    );
    let e = moved[0].error.as_deref().expect("refused");
    assert!(e.contains("around the axis"), "{e}");
    assert!(!moved[0].fit.metrics.converged);
}
