//! Time split of one isometric mapping of a 32×32 grid (10 outer
//! iterations, single threaded): assembly, numeric factorization and solve
//! per iteration, the fraction in factorization, and the factor's size.
//! Best of `N` runs (default 30; `cargo run --release --example
//! mapping_timing -- N`), reusing one solver as the pipeline does.

use isopanel::isometry::engine::{Solver, Timing};
use isopanel::isometry::mapping::{isometric_map_with, MappingOptions};
use isopanel::isometry::metrics::{diag_err, l_err};
use isopanel::mesh::Grid;
use isopanel::Vec3;
use std::time::{Duration, Instant};

fn main() {
    let runs: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(30);
    let n = 32;
    let m = Grid::from_fn(n, n, (0.0, 1.0), (0.0, 1.0), |u, v| Vec3::new(u, v, 0.0));
    let start = Grid::from_fn(n, n, (0.0, 1.0), (0.0, 1.0), |u, v| {
        let pi = std::f64::consts::PI;
        Vec3::new(u, v, 0.02 * (pi * u).sin() * (pi * v).sin())
    });
    let (a, b) = (0, n * n - 1);
    let d = (m.pts[b] - m.pts[a]).normalize();
    let targets = vec![(a, m.pts[a] + 0.1 * d), (b, m.pts[b] - 0.1 * d)];
    let o = MappingOptions {
        iterations: 10,
        ..Default::default()
    };

    let mut solver = Solver::new(3 * m.vertex_count(), &[]);
    let t0 = Instant::now();
    let (_, first) = isometric_map_with(&mut solver, &m, &start, &targets, &[], &o).unwrap();
    let first_wall = t0.elapsed();
    let mut best: Option<(Duration, Timing, usize)> = None;
    let mut last = None;
    let cpu0 = cpu_seconds();
    for _ in 0..runs {
        let t = Instant::now();
        let (mp, rep) = isometric_map_with(&mut solver, &m, &start, &targets, &[], &o).unwrap();
        let wall = t.elapsed();
        if best.as_ref().is_none_or(|b| wall < b.0) {
            best = Some((wall, rep.timing, rep.iterations));
        }
        last = Some(mp);
    }
    let cpu = cpu_seconds().map(|c1| (c1 - cpu0.unwrap_or(0.0)) / runs as f64);
    let (wall, t, its) = best.unwrap();
    let mp = last.unwrap();
    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    let (nnz_a, nnz_l) = solver.nnz().unwrap();
    println!(
        "isometric mapping, 32×32 grid, {} unknowns, 10 outer iterations (best of {runs})",
        solver.n_free()
    );
    println!(
        "  first call (with symbolic analysis): {:.2} ms (symbolic {:.2} ms)",
        ms(first_wall),
        ms(first.timing.symbolic)
    );
    println!(
        "  wall time per mapping:      {:.2} ms (best run)",
        ms(wall)
    );
    if let Some(c) = cpu {
        println!(
            "  CPU time per mapping:       {:.2} ms (mean; not inflated by other processes)",
            c * 1e3
        );
    }
    println!(
        "  LM steps {its}, numeric factorizations {}, term evaluations {}",
        t.factorizations, t.evaluations
    );
    let per = |d: Duration| ms(d) / its as f64;
    println!(
        "  per iteration: assembly {:.3} ms, factorization {:.3} ms, solve {:.3} ms",
        per(t.assembly),
        per(t.factorization),
        per(t.solve)
    );
    let total = t.assembly + t.factorization + t.solve;
    println!(
        "  fraction in numeric factorization: {:.0}%",
        100.0 * t.factorization.as_secs_f64() / total.as_secs_f64()
    );
    if let Some((ns, flops)) = solver.factor_stats() {
        println!("  JᵀJ lower nnz {nnz_a}, L nnz {nnz_l}, {ns} supernodes, {:.1} Mflop per factorization ({:.1} GFlop/s)", flops / 1e6, flops / (t.factorization.as_secs_f64() / t.factorizations as f64) / 1e9);
    }
    println!(
        "  result: L-err {:.2e}, diag_err {:.2e}",
        l_err(&m, &mp),
        diag_err(&m, &mp)
    );
}

/// User + system CPU seconds of this process (Linux `/proc/self/stat`).
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}
