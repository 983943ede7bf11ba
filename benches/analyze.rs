//! `analyze` of the wave roof split into 20 × 20 = 400 panels of 32 × 32
//! vertices: layout, jets, panel curvature and clustering (no file output).
//! Target: under 2 s in release mode on 2 cores.

use criterion::{criterion_group, criterion_main, Criterion};
use isopanel::config::Config;
use isopanel::pipeline::analyze::analyze;
use std::path::Path;

fn wave_roof(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/wave-roof.toml");
    let cfg = Config::load(&path).expect("configs/wave-roof.toml loads");
    let a = analyze(&cfg).expect("wave roof analyses");
    assert_eq!(a.panels.len(), 400);
    let mut g = c.benchmark_group("analyze");
    g.sample_size(10);
    g.bench_function("wave-roof 20x20 panels of 32x32", |b| {
        b.iter(|| analyze(&cfg).expect("wave roof analyses"))
    });
    g.finish();
}

criterion_group!(benches, wave_roof);
criterion_main!(benches);
