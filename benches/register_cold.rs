//! A cold single registration, as `isopanel register` does it once per
//! process: a fresh [`Registrar`] (so every sparsity pattern, ordering and
//! symbolic factorization is built anew), the panel's jets and mean
//! curvature, the global placement, and Algorithm 1 (paper §4) with the
//! default parameters and the panel's own shape as the design surface.
//! The panel is the 32×32 wave-roof bump of `benches/register.rs`, onto the
//! sphere of 1.2× its mean curvature. Target: a cold `register` process
//! costs at most 40 ms of CPU; the warm registration inside `run` 13 ms.
//! Prints the split of one cold call. The bench uses the binary's
//! allocator (mimalloc, see `src/main.rs`), so its memory behaves as in
//! the CLI; the first touch of fresh pages, which only a new process pays,
//! is in the per-process figure of `docs/performance.md`, "Cold
//! registration", not in these in-process samples.

use criterion::{criterion_group, criterion_main, Criterion};
use isopanel::curvature::jets::{jets_on_grid, JetOptions};
use isopanel::curvature::panel::panel_curvature;
use isopanel::mesh::Grid;
use isopanel::molds::Mold;
use isopanel::registration::{place, PanelFit, Registrar, RegistrationParams};
use std::time::Duration;

#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

#[path = "fixtures/register_panel.rs"]
mod fixture;

/// What `isopanel register --panel P --mold sphere:R` computes.
fn cold(g: &Grid, mold: &Mold) -> PanelFit {
    let pc = panel_curvature(g, &jets_on_grid(g, &JetOptions::default()));
    let placed = place(g, &pc, mold);
    Registrar::new()
        .register(
            g,
            &placed,
            None,
            // The figures are for 10 iterations (the default cap is 30).
            &RegistrationParams {
                iterations: 10,
                ..Default::default()
            },
        )
        .unwrap()
}

fn bench(c: &mut Criterion) {
    let (g, _, placed, _) = fixture::problem(true);
    let mold = placed.mold;
    let f = cold(&g, &mold);
    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    let e = &f.timing.engine;
    eprintln!(
        "cold register 32x32: {:.2} ms = closest points {:.2} + symbolic {:.2} + assembly {:.2} + factorization {:.2} + solve {:.2} (+ rest); {} iterations, L-err {:.2e}",
        ms(f.timing.total),
        ms(f.timing.closest),
        ms(e.symbolic),
        ms(e.assembly),
        ms(e.factorization),
        ms(e.solve),
        f.metrics.iterations,
        f.metrics.l_err,
    );
    let mut group = c.benchmark_group("register_cold");
    group.sample_size(20);
    group.measurement_time(Duration::from_secs(8));
    group.bench_function("32x32_fresh_registrar", |b| b.iter(|| cold(&g, &mold)));
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
