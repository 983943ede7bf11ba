//! `isopanel run` of the wave roof, the whole job: 20 × 20 = 400 panels of
//! 32 × 32 vertices — layout, jets, molds, global and local registration of
//! every panel, mold solids, blanks, seams, report and every output file
//! (written into a temporary directory), with the paper's k-means
//! clustering, with the fewest molds (the default), and with the fewest
//! molds but without the joint seam step (`[seams] optimize = false`), in
//! one group so their ratios are measured under the same load. Targets on
//! the 2-core development machine: the k-means run under 20 s wall; the
//! fewest-molds run within 3× the k-means run; the joint seam step (its
//! stage time is printed) under 60 s, and adding at most 50% to the run
//! (else it would not be on by default). The paper's figure for 408 panels
//! is 148 s on one core.

use criterion::{criterion_group, criterion_main, Criterion};
use isopanel::cluster::ClusterMethod;
use isopanel::config::Config;
use isopanel::pipeline::progress::Progress;
use isopanel::pipeline::run::{run, RunOptions};
use std::path::Path;
use std::time::Duration;

fn wave_roof(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/wave-roof.toml");
    let fewest = Config::load(&path).expect("configs/wave-roof.toml loads");
    let mut kmeans = fewest.clone();
    kmeans.clustering.method = ClusterMethod::Kmeans;
    let mut no_joint = fewest.clone();
    no_joint.seams.optimize = Some(false);
    let dir = tempfile::tempdir().unwrap();
    let opts = RunOptions {
        out: Some(dir.path().join("out")),
        progress: Progress::Quiet,
    };
    let mut g = c.benchmark_group("run");
    g.sample_size(10);
    g.warm_up_time(Duration::from_secs(1));
    g.measurement_time(Duration::from_secs(150));
    for (name, cfg) in [
        ("kmeans", &kmeans),
        ("fewest", &fewest),
        ("fewest, no joint seam step", &no_joint),
    ] {
        let first = run(cfg, &opts).expect("the wave roof runs");
        let s = &first.report.summary;
        assert_eq!(s.panels, 400);
        eprintln!(
            "wave roof, {name}: {} molds, {} of {} pass; L-err {:.2e}; stages {:?}",
            s.molds,
            s.panels - s.failed,
            s.panels,
            s.l_err,
            first
                .timings
                .iter()
                .map(|(n, d)| format!("{n} {:.2} s", d.as_secs_f64()))
                .collect::<Vec<_>>()
        );
        g.bench_function(format!("wave-roof 20x20 panels of 32x32, {name}"), |b| {
            b.iter(|| run(cfg, &opts).expect("the wave roof runs"))
        });
    }
    g.finish();
}

criterion_group!(benches, wave_roof);
criterion_main!(benches);
