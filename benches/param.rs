//! Parametrization speed (`docs/performance.md`): the harmonic map of a
//! 100 352-triangle design (the wave roof resampled on a 225 × 225 grid,
//! every quad cut in two) onto the square, and its resampling into
//! 20 × 20 panels of 32 × 32 points on the smooth surface over the map.

use criterion::{criterion_group, criterion_main, Criterion};
use isopanel::mesh::layout::split_grid;
use isopanel::mesh::{samples, Grid, PolyMesh};
use isopanel::param::{disk_surface, Method};
use std::hint::black_box;
use std::path::Path;

fn design() -> PolyMesh {
    let s = samples::surface("wave-roof").expect("sample");
    let n = 225;
    let g = Grid::from_fn(n, n, (0.0, 1.0), (0.0, 1.0), |u, v| s.eval(u, v));
    let mut faces = Vec::with_capacity(2 * (n - 1) * (n - 1));
    for i in 0..n - 1 {
        for j in 0..n - 1 {
            let q = g.face(i, j);
            faces.push(vec![q[0], q[1], q[2]]);
            faces.push(vec![q[0], q[2], q[3]]);
        }
    }
    PolyMesh {
        vertices: g.pts,
        faces,
        groups: vec![],
        uv: None,
    }
}

fn harmonic(c: &mut Criterion) {
    let mesh = design();
    assert_eq!(mesh.faces.len(), 100_352);
    let file = Path::new("design.obj");
    let mut group = c.benchmark_group("param");
    group.sample_size(10);
    group.bench_function("harmonic map, 100k triangles", |b| {
        b.iter(|| disk_surface(black_box(&mesh), Method::Harmonic(None), file).unwrap())
    });
    let surface = disk_surface(&mesh, Method::Harmonic(None), file).unwrap();
    group.bench_function("resample 20x20 panels of 32x32", |b| {
        b.iter(|| split_grid(black_box(&surface), 20, 20, 32))
    });
    group.bench_function("harmonic map + resampling, 100k triangles", |b| {
        b.iter(|| {
            let s = disk_surface(black_box(&mesh), Method::Harmonic(None), file).unwrap();
            split_grid(&s, 20, 20, 32)
        })
    });
    group.finish();
}

criterion_group!(benches, harmonic);
criterion_main!(benches);
