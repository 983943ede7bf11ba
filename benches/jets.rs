//! Osculating jets at scale: a 317×317 grid (~100k
//! vertices) of a freeform roof, the same surface as a 100k point cloud, and
//! the pipeline's shape of work — 400 panels of 32×32, parallel over panels.

use criterion::{criterion_group, criterion_main, Criterion};
use isopanel::curvature::{jets_on_grid, jets_on_points, panel_curvature, JetOptions};
use isopanel::mesh::Grid;
use isopanel::Vec3;
use rayon::prelude::*;
use std::hint::black_box;

/// A 60 m × 40 m wave roof with domes, saddles and near-flat parts.
fn roof(u: f64, v: f64) -> Vec3 {
    let (x, y) = (60.0 * u, 40.0 * v);
    let z = 8.0 + 3.0 * (x / 9.0).sin() * (y / 7.0).cos() + 0.002 * (x - 30.0) * (x - 30.0);
    Vec3::new(x, y, z)
}

fn bench_jets(c: &mut Criterion) {
    let opts = JetOptions::default();
    let g = Grid::from_fn(317, 317, (0.0, 1.0), (0.0, 1.0), roof);
    let mut group = c.benchmark_group("jets");
    group.sample_size(10);
    group.bench_function("grid_317x317", |b| {
        b.iter(|| black_box(jets_on_grid(black_box(&g), &opts)))
    });
    let hints = g.vertex_normals();
    group.bench_function("points_100k", |b| {
        b.iter(|| black_box(jets_on_points(black_box(&g.pts), &hints, &opts)))
    });
    let panels: Vec<Grid> = (0..400)
        .map(|p| {
            let (r, c) = ((p / 20) as f64, (p % 20) as f64);
            Grid::from_fn(
                32,
                32,
                (r / 20.0, (r + 1.0) / 20.0),
                (c / 20.0, (c + 1.0) / 20.0),
                roof,
            )
        })
        .collect();
    group.bench_function("panels_400x32x32", |b| {
        b.iter(|| {
            let s: Vec<_> = panels
                .par_iter()
                .map(|p| panel_curvature(p, &jets_on_grid(p, &opts)))
                .collect();
            black_box(s)
        })
    });
    group.finish();
}

criterion_group!(benches, bench_jets);
criterion_main!(benches);
