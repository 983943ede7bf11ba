//! The final joint optimization against seam kinks (paper §5.1.1 last
//! step, `docs/design.md`, "Joint seam optimization").

use isopanel::curvature::jets::{jets_on_grid, JetOptions};
use isopanel::curvature::panel::panel_curvature;
use isopanel::mesh::trimesh::SurfaceIndex;
use isopanel::mesh::Grid;
use isopanel::molds::{Mold, MoldKind};
use isopanel::registration::global::place;
use isopanel::registration::joint::{Joint, JointParams};
use isopanel::registration::{register, DesignSurface, PanelFit, RegistrationParams};
use isopanel::report::seams::{seams, SeamOptions, Seams};
use isopanel::Vec3;

fn height(x: f64, y: f64) -> f64 {
    0.3 * x * x + 0.45 * y * y + 0.35 * x * x * x / 3.0 + 0.15 * x * y * y
}

/// The design surface and the two panels `[−1, 0]` and `[0, 1]` × `[−½, ½]`
/// (rows along y, columns along x; the seam is x = 0).
fn two_panels(n: usize) -> (SurfaceIndex, Vec<Grid>) {
    let f = |y: f64, x: f64| Vec3::new(x, y, height(x, y));
    let design = SurfaceIndex::from_grid(&Grid::from_fn(121, 241, (-0.6, 0.6), (-1.1, 1.1), f));
    let a = Grid::from_fn(n, n, (-0.5, 0.5), (-1.0, 0.0), f);
    let b = Grid::from_fn(n, n, (-0.5, 0.5), (0.0, 1.0), f);
    (design, vec![a, b])
}

/// Each panel registered onto the sphere of its own mean K.
fn registered(design: &SurfaceIndex, panels: &[Grid], p: &RegistrationParams) -> Vec<PanelFit> {
    panels
        .iter()
        .map(|g| {
            let pc = panel_curvature(g, &jets_on_grid(g, &JetOptions::default()));
            let mold = place(g, &pc, &Mold::with_curvature(MoldKind::Sphere, pc.k_mean));
            register(g, &mold, Some(design), p).unwrap()
        })
        .collect()
}

fn kinks(fits: &[PanelFit]) -> Seams {
    let d: Vec<Grid> = fits.iter().map(|f| f.design.clone()).collect();
    seams(&d, &SeamOptions::default())
}

fn joint(
    fits: &[PanelFit],
    bases: &[Grid],
    at: &[(usize, usize)],
    design: &SurfaceIndex,
    p: &RegistrationParams,
    jp: JointParams,
) -> Vec<PanelFit> {
    let ok = vec![true; fits.len()];
    let d: Vec<&dyn DesignSurface> = vec![design; fits.len()];
    let mut j = Joint::new(fits, bases, at, &ok, &d, p, jp).unwrap();
    for _ in 0..jp.sweeps {
        j.sweep().unwrap();
    }
    j.finish(&d).0
}

fn figures(name: &str, fits: &[PanelFit]) {
    let s = kinks(fits);
    for (i, f) in fits.iter().enumerate() {
        eprintln!(
            "{name} panel {i}: L-err {:.3e}, δ_mold {:.3e}, δ_panel {:.3e}",
            f.metrics.l_err, f.metrics.delta_mold_max, f.metrics.delta_panel_max
        );
    }
    eprintln!(
        "{name}: jet kink mean {:.4}° max {:.4}°, face kink max {:.4}°",
        s.kink_jet_mean_deg(),
        s.seams[0].kink_jet_max_deg,
        s.seams[0].kink_max_deg
    );
}

#[test]
fn two_panels_paper_weights() {
    let (design, panels) = two_panels(17);
    let unmoved: Vec<Grid> = panels.clone();
    let s0 = seams(&unmoved, &SeamOptions::default());
    eprintln!("design itself: jet kink mean {:.4}° max {:.4}°, face {:.4}°", s0.kink_jet_mean_deg(), s0.seams[0].kink_jet_max_deg, s0.seams[0].kink_max_deg);
    for (name, p) in [
        ("paper", RegistrationParams::paper()),
        ("default", RegistrationParams::default()),
    ] {
        let fits = registered(&design, &panels, &p);
        figures(&format!("{name} local"), &fits);
        let after = joint(&fits, &panels, &[(0, 0), (0, 1)], &design, &p, JointParams::default());
        figures(&format!("{name} joint"), &after);
    }
}
