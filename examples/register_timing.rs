//! Profile helper (temporary).
use isopanel::curvature::jets::{jets_on_grid, JetOptions};
use isopanel::curvature::panel::panel_curvature;
use isopanel::mesh::samples;
use isopanel::mesh::trimesh::SurfaceIndex;
use isopanel::mesh::Grid;
use isopanel::molds::{Mold, MoldKind};
use isopanel::registration::{place, Registrar, RegistrationParams};
fn panel_of(name: &str, u: (f64, f64), v: (f64, f64), n: usize) -> Grid {
    let s = samples::surface(name).unwrap();
    Grid::from_fn(n, n, u, v, |a, b| s.eval(a, b))
}
fn main() {
    let (u, v) = ((0.7, 0.75), (0.7, 0.75));
    let g = panel_of("wave-roof", u, v, 32);
    let design = SurfaceIndex::from_grid(&panel_of("wave-roof", (0.68, 0.77), (0.68, 0.77), 97));
    let pc = panel_curvature(&g, &jets_on_grid(&g, &JetOptions::default()));
    let mold = place(
        &g,
        &pc,
        &Mold::with_curvature(MoldKind::Sphere, 1.2 * pc.k_mean),
    );
    let p = RegistrationParams {
        iterations: 10,
        move_panel: true,
        energy_threshold: 0.0,
        step_tolerance: 0.0,
        ..Default::default()
    };
    let mut reg = Registrar::new();
    let runs: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(50);
    let mut best = f64::INFINITY;
    for _ in 0..runs {
        let t = std::time::Instant::now();
        let f = reg.register(&g, &mold, Some(&design), &p).unwrap();
        best = best.min(t.elapsed().as_secs_f64());
        std::hint::black_box(f);
    }
    println!("best {:.2} ms", best * 1e3);
}
