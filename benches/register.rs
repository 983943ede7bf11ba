//! Registering one 32×32 panel (10 iterations of Algorithm 1, the design
//! side free to move) on one thread — the speed target (< 40 ms;
//! the paper: 0.3–0.4 s). The registrar is reused across calls as the
//! pipeline reuses one per thread, so the symbolic factorization is paid
//! once per pattern. Prints the split into closest-point queries,
//! assembly, factorization and solve.

use criterion::{criterion_group, criterion_main, Criterion};
use isopanel::registration::{PanelFit, Registrar, RegistrationParams};
use std::time::Duration;

#[path = "fixtures/register_panel.rs"]
mod fixture;

fn split(name: &str, fits: &[PanelFit]) {
    let n = fits.len() as f64;
    let ms = |d: Duration| d.as_secs_f64() * 1e3 / n;
    let t = |f: fn(&PanelFit) -> Duration| ms(fits.iter().map(f).sum());
    eprintln!(
        "{name}: per panel {:.2} ms = closest points {:.2} + assembly {:.2} + factorization {:.2} + solve {:.2} + symbolic {:.3} (+ rest); {} factorizations",
        t(|f| f.timing.total),
        t(|f| f.timing.closest),
        t(|f| f.timing.engine.assembly),
        t(|f| f.timing.engine.factorization),
        t(|f| f.timing.engine.solve),
        t(|f| f.timing.engine.symbolic),
        fits[0].timing.engine.factorizations,
    );
}

fn bench(c: &mut Criterion) {
    let (g, design, mold, p) = fixture::problem(true);
    let mut reg = Registrar::new();
    let fits: Vec<PanelFit> = (0..20)
        .map(|_| reg.register(&g, &mold, Some(&design), &p).unwrap())
        .collect();
    assert_eq!(fits[0].metrics.iterations, 10);
    split("register 32x32, 10 iterations, panel free", &fits[1..]);
    for (what, n, a, l) in reg.solver_sizes() {
        eprintln!("  solver {what}: {n} unknowns, JᵀJ lower nnz {a}, factor nnz {l}");
    }
    eprintln!(
        "  L-err {:.2e}, δ_mold avg {:.2e} (rel), δ_panel max {:.2e} (rel)",
        fits[0].metrics.l_err,
        fits[0].metrics.delta_mold_avg_rel,
        fits[0].metrics.delta_panel_max_rel
    );

    let mut group = c.benchmark_group("register");
    group.sample_size(20);
    group.measurement_time(Duration::from_secs(8));
    group.bench_function("32x32_10_iterations_panel_free", |b| {
        b.iter(|| reg.register(&g, &mold, Some(&design), &p).unwrap())
    });
    // The pipeline's setting: stop once converged.
    let default = RegistrationParams::default();
    let f = reg.register(&g, &mold, Some(&design), &default).unwrap();
    eprintln!(
        "  default settings: converged {} after {} iterations, L-err {:.2e}",
        f.metrics.converged, f.metrics.iterations, f.metrics.l_err
    );
    group.bench_function("32x32_default_until_converged", |b| {
        b.iter(|| reg.register(&g, &mold, Some(&design), &default).unwrap())
    });
    let fixed = RegistrationParams {
        move_panel: false,
        ..p.clone()
    };
    group.bench_function("32x32_10_iterations_panel_fixed", |b| {
        b.iter(|| reg.register(&g, &mold, Some(&design), &fixed).unwrap())
    });
    group.finish();
    let fits: Vec<PanelFit> = (0..10)
        .map(|_| reg.register(&g, &mold, Some(&design), &fixed).unwrap())
        .collect();
    split("register 32x32, 10 iterations, panel fixed", &fits);
}

criterion_group!(benches, bench);
criterion_main!(benches);
