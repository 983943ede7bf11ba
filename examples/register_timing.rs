//! Time split of registering one 32×32 panel (10 iterations of Algorithm 1,
//! single threaded): the figures the README quotes for its speed target.
//! The panel and mold are those of `benches/register.rs` (a wave-roof bump
//! panel onto the sphere of 1.2× its curvature, its design surface a finer
//! mesh around it). Best of `N` runs (default 30), the registrar reused as
//! the pipeline reuses one per thread:
//!
//! `cargo run --release --example register_timing -- [N] [fixed]`
//!
//! (`fixed`: the design side held fixed instead of free to move).

use isopanel::registration::{PanelFit, Registrar};
use std::time::Instant;

#[path = "../benches/fixtures/register_panel.rs"]
mod fixture;

fn main() {
    let mut args = std::env::args().skip(1);
    let runs: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(30);
    let move_panel = args.next().as_deref() != Some("fixed");

    let (g, design, mold, p) = fixture::problem(move_panel);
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
        "  L-err {:.2e}, δ_mold avg {:.2e} (rel), δ_panel max {:.2e} (rel), final energy {:.6e}",
        f.metrics.l_err,
        f.metrics.delta_mold_avg_rel,
        f.metrics.delta_panel_max_rel,
        f.energy.last().copied().unwrap_or(f64::NAN)
    );
}
