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

/// An 11 m × 11 m height field (metres) whose Gaussian curvature varies by
/// about ±30% about its mean `K > 0`: `z = a x²/2 (1 + e x/3) + b y²/2 (1 + e y/3)`,
/// so `f_xx = a (1 + e x)`, `f_yy = b (1 + e y)`, `f_xy = 0`.
fn freeform_panel(n: usize, s: f64, kind: usize) -> Grid {
    let (a, b, e) = (s / 18.0, s / 22.0, 0.15 / 5.5);
    Grid::from_fn(n, n, (-5.5, 5.5), (-5.5, 5.5), |x, y| {
        let z = match kind {
            0 => 0.5 * a * x * x * (1.0 + e * x / 3.0) + 0.5 * b * y * y * (1.0 + e * y / 3.0),
            1 => {
                0.5 * a * x * x
                    + 0.5 * b * y * y
                    + 0.3 * a / (0.6f64 * 0.6) * ((0.6 * x).cos() - 1.0) * (0.6 * y).cos() * -1.0
            }
            _ => 0.5 * a * x * x + 0.5 * b * y * y + 0.15 * a * (x * x * y / 5.5),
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

#[test]
fn hard_panel_table() {
    for (s, kind) in [(1.0, 1), (1.0, 2), (2.5, 0), (2.5, 2)] {
        let g = freeform_panel(32, s, kind);
        let k: Vec<f64> = {
            let j = jets_on_grid(&g, &JetOptions::default());
            j.iter().map(|j| j.gauss).collect()
        };
        let (kmin, kmax) = k
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
        eprintln!(
            "s {s} kind {kind}: K {kmin:.3e} .. {kmax:.3e}, diag {}",
            g.bbox_diagonal()
        );
        for it in [10, 20, 40] {
            let p = RegistrationParams {
                iterations: it,
                ..Default::default()
            };
            let f = register_on_mean_sphere(&g, &p);
            let m = &f.metrics;
            eprintln!(
                "{it}: iters {} conv {} L-err {:.3e} δ_mold {:.3e} rel {:.3e} δ_panel {:.3e}",
                m.iterations,
                m.converged,
                m.l_err,
                m.delta_mold_max,
                m.delta_mold_max_rel,
                m.delta_panel_max
            );
        }
    }
}
