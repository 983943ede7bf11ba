//! Mesh layer speed: exact closest-point queries on the design surface (the
//! registration asks ~1000 per panel per iteration), building the index, and
//! the 20 × 20 split of the wave roof into 32 × 32 panels.

use criterion::{criterion_group, criterion_main, Criterion};
use isopanel::mesh::layout::{split_grid, GridSurface};
use isopanel::mesh::samples;
use isopanel::mesh::{SurfaceIndex, TriMesh};
use isopanel::Vec3;
use std::hint::black_box;

fn closest(c: &mut Criterion) {
    let g = samples::sample_grid("wave-roof").expect("sample");
    let index = SurfaceIndex::new(TriMesh::from_grid(&g));
    // a 32 × 32 panel's vertices, lifted 5 cm off the surface
    let panel = &split_grid(&GridSurface::new(g.clone()), 20, 20, 32)[187].grid;
    let normals = panel.vertex_normals();
    let queries: Vec<Vec3> = panel
        .pts
        .iter()
        .zip(&normals)
        .map(|(p, n)| p + n * 0.05)
        .collect();
    c.bench_function("closest 1024 queries (wave roof, 51k triangles)", |b| {
        b.iter(|| {
            let mut s = 0.0;
            for q in &queries {
                s += index.closest(black_box(q)).distance;
            }
            s
        })
    });
    c.bench_function("build SurfaceIndex (wave roof, 51k triangles)", |b| {
        b.iter(|| SurfaceIndex::new(TriMesh::from_grid(black_box(&g))))
    });
}

fn split(c: &mut Criterion) {
    let g = samples::sample_grid("wave-roof").expect("sample");
    c.bench_function("GridSurface + split wave roof 20x20 panels of 32x32", |b| {
        b.iter(|| {
            let s = GridSurface::new(black_box(g.clone()));
            split_grid(&s, 20, 20, 32)
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = closest, split
}
criterion_main!(benches);
