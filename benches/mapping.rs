//! One isometric mapping of a 32×32 grid, 10 outer iterations, single
//! threaded (the speed target: under 20 ms; the paper: 60–80 ms).
//! `fresh` includes building the pattern and the symbolic factorization;
//! `reused` is the per-panel cost when a solver serves panels of one size.

use criterion::{criterion_group, criterion_main, Criterion};
use isopanel::isometry::mapping::{isometric_map, isometric_map_with, MappingOptions};
use isopanel::lsq::Solver;
use isopanel::mesh::Grid;
use isopanel::Vec3;
use std::hint::black_box;

/// The bending problem of the isometry tests: a flat 32×32 grid with a
/// small bump, two opposite corners pulled 0.1 towards each other.
fn problem() -> (Grid, Grid, Vec<(usize, Vec3)>) {
    let n = 32;
    let m = Grid::from_fn(n, n, (0.0, 1.0), (0.0, 1.0), |u, v| Vec3::new(u, v, 0.0));
    let start = Grid::from_fn(n, n, (0.0, 1.0), (0.0, 1.0), |u, v| {
        let pi = std::f64::consts::PI;
        Vec3::new(u, v, 0.02 * (pi * u).sin() * (pi * v).sin())
    });
    let (a, b) = (0, n * n - 1);
    let d = (m.pts[b] - m.pts[a]).normalize();
    let targets = vec![(a, m.pts[a] + 0.1 * d), (b, m.pts[b] - 0.1 * d)];
    (m, start, targets)
}

fn mapping(c: &mut Criterion) {
    let (m, start, targets) = problem();
    let o = MappingOptions {
        iterations: 10,
        ..Default::default()
    };
    let mut g = c.benchmark_group("isometric_map_32x32_10it");
    g.sample_size(30);
    g.bench_function("fresh", |b| {
        b.iter(|| black_box(isometric_map(&m, &start, &targets, &[], &o).unwrap()))
    });
    let mut solver = Solver::new(3 * m.vertex_count(), &[]);
    g.bench_function("reused", |b| {
        b.iter(|| {
            black_box(isometric_map_with(&mut solver, &m, &start, &targets, &[], &o).unwrap())
        })
    });
    // A start close to the result: a cylinder piece with its corners pulled.
    let cyl = Grid::from_fn(32, 32, (0.0, 1.0), (0.0, 1.0), |u, v| {
        Vec3::new(u.sin(), v, 1.0 - u.cos())
    });
    let (a, b) = (0, cyl.vertex_count() - 1);
    let d = (cyl.pts[b] - cyl.pts[a]).normalize();
    let near = vec![(a, cyl.pts[a] + 0.05 * d), (b, cyl.pts[b] - 0.05 * d)];
    let mut solver = Solver::new(3 * cyl.vertex_count(), &[]);
    g.bench_function("cylinder_reused", |bch| {
        bch.iter(|| black_box(isometric_map_with(&mut solver, &cyl, &cyl, &near, &[], &o).unwrap()))
    });
    g.finish();
}

criterion_group!(benches, mapping);
criterion_main!(benches);
