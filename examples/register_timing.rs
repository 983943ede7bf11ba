//! Time split of registering one 32×32 panel (10 iterations of Algorithm 1,
//! single threaded): the figures the README quotes for issue 4's target.
//! The panel and mold are those of `benches/register.rs` (a wave-roof bump
//! panel onto the sphere of 1.2× its curvature, its design surface a finer
//! mesh around it). Best of `N` runs (default 30), the registrar reused as
//! the pipeline reuses one per thread:
//!
//! `cargo run --release --example register_timing -- [N] [fixed]`
//!
//! (`fixed`: the design side held fixed instead of free to move).

use isopanel::curvature::jets::{jets_on_grid, JetOptions};
use isopanel::curvature::panel::panel_curvature;
use isopanel::mesh::samples;
use isopanel::mesh::trimesh::SurfaceIndex;
use isopanel::mesh::Grid;
use isopanel::molds::{Mold, MoldKind};
use isopanel::registration::{place, PanelFit, Registrar, RegistrationParams};
use std::time::Instant;

fn panel_of(name: &str, u: (f64, f64), v: (f64, f64), n: usize) -> Grid {
    let s = samples::surface(name).unwrap();
    Grid::from_fn(n, n, u, v, |a, b| s.eval(a, b))
}

fn main() {
    let mut args = std::env::args().skip(1);
    let runs: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(30);
    let move_panel = args.next().as_deref() != Some("fixed");

    let g = panel_of("wave-roof", (0.7, 0.75), (0.7, 0.75), 32);
    let design = SurfaceIndex::from_grid(&panel_of("wave-roof", (0.68, 0.77), (0.68, 0.77), 97));
    let pc = panel_curvature(&g, &jets_on_grid(&g, &JetOptions::default()));
    let mold = place(
        &g,
        &pc,
        &Mold::with_curvature(MoldKind::Sphere, 1.2 * pc.k_mean),
    );
    // Exactly 10 outer iterations: no early stop.
    let p = RegistrationParams {
        iterations: 10,
        move_panel,
        energy_threshold: 0.0,
        step_tolerance: 0.0,
        ..Default::default()
    };
    let mut reg = Registrar::new();
    reg.register(&g, &mold, Some(&design), &p).unwrap();
    let mut best: Option<(f64, PanelFit)> = None;
    for _ in 0..runs.max(1) {
        let t = Instant::now();
        let f = reg.register(&g, &mold, Some(&design), &p).unwrap();
        let wall = t.elapsed().as_secs_f64();
        if best.as_ref().is_none_or(|(b, _)| wall < *b) {
            best = Some((wall, f));
        }
    }
    let (wall, f) = best.expect("at least one run");
    let ms = |d: std::time::Duration| d.as_secs_f64() * 1e3;
    let e = &f.timing.engine;
    println!(
        "register 32×32, 10 iterations, design side {} (best of {runs}): {:.2} ms wall",
        if move_panel { "free" } else { "fixed" },
        wall * 1e3
    );
    println!(
        "  closest points {:.2} ms, assembly {:.2} ms ({} evaluations), factorization {:.2} ms ({} factorizations), solve {:.2} ms, rest (terms, metrics) {:.2} ms",
        ms(f.timing.closest),
        ms(e.assembly),
        e.evaluations,
        ms(e.factorization),
        e.factorizations,
        ms(e.solve),
        wall * 1e3 - ms(f.timing.closest) - ms(e.assembly) - ms(e.factorization) - ms(e.solve)
    );
    for (what, n, a, l) in reg.solver_sizes() {
        println!("  solver {what}: {n} unknowns, JᵀJ lower nnz {a}, factor nnz {l}");
    }
    println!(
        "  L-err {:.2e}, δ_mold avg {:.2e} (rel), δ_panel max {:.2e} (rel)",
        f.metrics.l_err, f.metrics.delta_mold_avg_rel, f.metrics.delta_panel_max_rel
    );
}
