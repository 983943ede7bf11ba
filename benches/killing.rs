//! Near-Killing fields of a 32×32 grid (assembly of K, shift-invert sparse
//! Cholesky, Krylov–Schur for 4 eigenpairs) and one trajectory-bending step
//! of a 17×17 grid (i-field step + isometry restoration).

use criterion::{criterion_group, criterion_main, Criterion};
use isopanel::isometry::bending::{bend, BendOptions, Trajectory};
use isopanel::isometry::killing::{killing_fields, KillingOptions};
use isopanel::mesh::Grid;
use isopanel::Vec3;

fn sphere_piece(n: usize) -> Grid {
    Grid::from_fn(n, n, (0.0, 1.0), (0.0, 1.0), |u, v| {
        let (a, b) = (u + 0.3 * v, v - 0.25 * u);
        let (th, ph) = (0.7 + 0.8 * a, 0.9 * b);
        Vec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos())
    })
}

fn benches(c: &mut Criterion) {
    let g = sphere_piece(32);
    let o = KillingOptions::default();
    c.bench_function("killing_fields 32x32 (4 eigenpairs)", |b| {
        b.iter(|| killing_fields(&g, &o).unwrap())
    });

    let n = 17;
    let cyl = Grid::from_fn(n, n, (0.0, 1.0), (-0.5, 0.5), |x, th| {
        Vec3::new(x, th.sin(), 1.0 - th.cos())
    });
    let mut traj = Vec::new();
    for i in 0..n {
        for (j, s) in [(0usize, 1.0f64), (n - 1, -1.0)] {
            let p = cyl.at(i, j);
            traj.push(Trajectory {
                handle: cyl.idx(i, j),
                points: vec![p + Vec3::new(0.0, s * 0.02, 0.02)],
            });
        }
    }
    let bo = BendOptions {
        steps: 1,
        ..Default::default()
    };
    c.bench_function("bend 17x17, one step", |b| {
        b.iter(|| bend(&cyl, &traj, &bo).unwrap())
    });
}

criterion_group! {
    name = killing;
    config = Criterion::default().sample_size(10);
    targets = benches
}
criterion_main!(killing);
