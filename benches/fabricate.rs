//! Fabrication outputs per panel and per mold: flattening a 32×32 on-mold
//! panel (reused solver, as the pipeline does per thread), the blank offset,
//! a cut DXF, and a sphere / pseudosphere mold STL at 0.01 mm faceting.

use criterion::{criterion_group, criterion_main, Criterion};
use isopanel::fabricate::dxf::part_dxf_bytes;
use isopanel::fabricate::flatten::{offset_outline, FlattenOptions, Flattener};
use isopanel::fabricate::mold_stl::{pseudosphere_mold, sphere_mold, CapSize, PanelSide};
use isopanel::fabricate::part::Part;
use isopanel::mesh::Grid;
use isopanel::Vec3;

fn sphere_piece() -> Grid {
    let r = 3000.0;
    Grid::from_fn(32, 32, (-0.13, 0.13), (-0.13, 0.13), |u, v| {
        Vec3::new(r * u.sin() * v.cos(), r * v.sin(), r * u.cos() * v.cos())
    })
}

fn bench(c: &mut Criterion) {
    let g = sphere_piece();
    let opts = FlattenOptions::default();
    let mut fl = Flattener::new();
    c.bench_function("flatten 32x32 sphere piece", |b| {
        b.iter(|| fl.flatten(&g, &opts).unwrap())
    });
    let outline = fl.flatten(&g, &opts).unwrap().outline();
    c.bench_function("offset_outline 124 points", |b| {
        b.iter(|| offset_outline(&outline, 15.0).unwrap())
    });
    let cut = Part {
        panel_id: "R01C01".into(),
        mold_id: "S1".into(),
        outline: offset_outline(&outline, 15.0).unwrap(),
        drill: Vec::new(),
        marks: vec![(outline.clone(), true)],
        labels: Vec::new(),
    };
    c.bench_function("cut dxf bytes", |b| {
        b.iter(|| part_dxf_bytes(&cut).unwrap())
    });
    let mut slow = c.benchmark_group("molds");
    slow.sample_size(10);
    slow.bench_function("sphere mold R=5 m, footprint 1.2 m, to STL bytes", |b| {
        b.iter(|| {
            sphere_mold(5000.0, CapSize::FootprintRadius(1200.0), 3.0, true, 20.0)
                .unwrap()
                .solid
                .stl_bytes()
        })
    });
    slow.bench_function(
        "pseudosphere mold a=3 m, t 0.6..1.4, ±0.4 rad, to STL bytes",
        |b| {
            b.iter(|| {
                pseudosphere_mold(3000.0, [0.6, 1.4], 0.4, 3.0, PanelSide::Outside, 20.0)
                    .unwrap()
                    .solid
                    .stl_bytes()
            })
        },
    );
    slow.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
