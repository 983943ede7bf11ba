//! Nesting quality and time: 120 facade blanks (5 storeys × 24 irregular
//! bays, 0.6–2.2 m × 0.8–1.4 m, trapezoid with bowed edges, oriented as cut
//! parts) on 3000 × 1500 sheets, 5.2 mm apart, 10 mm from the edge,
//! rotation "90", at the default effort. Prints our sheets and utilisation
//! against the first-fit decreasing-height shelf packing of the blanks'
//! minimum-area rectangles (the target: at most 0.92× its sheets).

use criterion::{criterion_group, criterion_main, Criterion};
use isopanel::config::{Stock, StockRotation};
use isopanel::nesting::facade::facade_blanks;
use isopanel::nesting::{nest, shelf, Nesting, Rules};

fn mean(u: &[f64]) -> f64 {
    u.iter().sum::<f64>() / u.len().max(1) as f64
}

fn report(name: &str, n: &Nesting, parts: &[Vec<[f64; 2]>], rules: &Rules) {
    let u = n.utilisation(parts, rules);
    let fullest = u.iter().cloned().fold(0.0, f64::max);
    let least = u.iter().cloned().fold(1.0, f64::min);
    eprintln!(
        "{name}: {} sheets, utilisation mean {:.1} % (fullest {:.1} %, least {:.1} %)",
        n.sheets,
        100.0 * mean(&u),
        100.0 * fullest,
        100.0 * least
    );
}

fn bench(c: &mut Criterion) {
    let parts = facade_blanks(5, 24, 7);
    let rules = Rules::from_stock(&Stock {
        sheet_mm: [3000.0, 1500.0],
        rotation: StockRotation::Quarter,
        ..Stock::default()
    });
    let t = std::time::Instant::now();
    let ours = nest(&parts, &rules, &|_| {});
    let took = t.elapsed();
    let base = shelf::shelf_pack(&parts, &rules);
    eprintln!(
        "{} blanks, effort {}, {} threads: nested in {:.2} s",
        parts.len(),
        rules.effort,
        rayon::current_num_threads(),
        took.as_secs_f64()
    );
    report("ours ", &ours, &parts, &rules);
    report("shelf", &base, &parts, &rules);
    eprintln!(
        "ratio {:.3} (target <= 0.92)",
        ours.sheets as f64 / base.sheets as f64
    );
    let mut g = c.benchmark_group("nesting");
    g.sample_size(10);
    g.bench_function("nest 120 facade blanks", |b| {
        b.iter(|| nest(&parts, &rules, &|_| {}))
    });
    g.bench_function("shelf 120 facade blanks", |b| {
        b.iter(|| shelf::shelf_pack(&parts, &rules))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
