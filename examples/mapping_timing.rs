//! Time split of one isometric mapping of a 32×32 grid (10 outer
//! iterations, single threaded): assembly, numeric factorization and solve
//! per iteration, the fraction in factorization, and the factor's size —
//! the figures `docs/performance.md` quotes. Best of `N` runs (default 30; `cargo run
//! --release --example mapping_timing -- N`), reusing one solver as the
//! pipeline does for panels of one size. Two problems: bending a flat grid
//! by pulling two corners together (the isometry test), and pulling the
//! corners of a cylinder piece (a start close to the result).

use isopanel::isometry::mapping::{isometric_map_with, MappingOptions};
use isopanel::isometry::metrics::{diag_err, l_err};
use isopanel::lsq::{Solver, Timing};
use isopanel::mesh::Grid;
use isopanel::Vec3;
use std::time::{Duration, Instant};

fn corner_targets(g: &Grid, s: f64) -> Vec<(usize, Vec3)> {
    let (a, b) = (0, g.vertex_count() - 1);
    let d = (g.pts[b] - g.pts[a]).normalize();
    vec![(a, g.pts[a] + s * d), (b, g.pts[b] - s * d)]
}

fn main() {
    let runs: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(30);
    let n = 32;
    let pi = std::f64::consts::PI;
    let flat = Grid::from_fn(n, n, (0.0, 1.0), (0.0, 1.0), |u, v| Vec3::new(u, v, 0.0));
    let bumped = Grid::from_fn(n, n, (0.0, 1.0), (0.0, 1.0), |u, v| {
        Vec3::new(u, v, 0.02 * (pi * u).sin() * (pi * v).sin())
    });
    let cyl = Grid::from_fn(n, n, (0.0, 1.0), (0.0, 1.0), |u, v| {
        Vec3::new(u.sin(), v, 1.0 - u.cos())
    });
    scenario(
        "bend a flat grid (corners pulled 0.1)",
        &flat,
        &bumped,
        &corner_targets(&flat, 0.1),
        runs,
    );
    scenario(
        "pull a cylinder piece (corners pulled 0.05)",
        &cyl,
        &cyl,
        &corner_targets(&cyl, 0.05),
        runs,
    );
}

fn scenario(name: &str, m: &Grid, start: &Grid, targets: &[(usize, Vec3)], runs: usize) {
    let o = MappingOptions {
        iterations: 10,
        ..Default::default()
    };
    let mut solver = Solver::new(3 * m.vertex_count(), &[]);
    let t0 = Instant::now();
    let (_, first) = isometric_map_with(&mut solver, m, start, targets, &[], &o).unwrap();
    let first_wall = t0.elapsed();
    let mut best: Option<(Duration, Timing, usize)> = None;
    let mut last = None;
    let cpu0 = cpu_seconds();
    for _ in 0..runs {
        let t = Instant::now();
        let (mp, rep) = isometric_map_with(&mut solver, m, start, targets, &[], &o).unwrap();
        let wall = t.elapsed();
        if best.as_ref().is_none_or(|b| wall < b.0) {
            best = Some((wall, rep.timing, rep.iterations));
        }
        last = Some(mp);
    }
    let cpu = cpu_seconds()
        .zip(cpu0)
        .map(|(c1, c0)| (c1 - c0) / runs as f64);
    let (wall, t, its) = best.unwrap();
    let mp = last.unwrap();
    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    let per = |d: Duration| ms(d) / its as f64;
    println!(
        "{name}: 32×32 grid, {} unknowns, 10 outer iterations (best of {runs})",
        solver.n_free()
    );
    println!(
        "  first call (with pattern + symbolic analysis): {:.2} ms (symbolic {:.2} ms)",
        ms(first_wall),
        ms(first.timing.symbolic)
    );
    println!("  wall time per mapping: {:.2} ms (best run)", ms(wall));
    if let Some(c) = cpu {
        println!(
            "  CPU time per mapping:  {:.2} ms (mean over runs)",
            c * 1e3
        );
    }
    println!(
        "  LM steps {its}, numeric factorizations {}, term evaluations {}",
        t.factorizations, t.evaluations
    );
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
    if let (Some((nnz_a, nnz_l)), Some((ns, flops))) = (solver.nnz(), solver.factor_stats()) {
        println!(
            "  last pattern: JᵀJ lower nnz {nnz_a}, L nnz {nnz_l}, {ns} supernodes, {:.1} Mflop per factorization",
            flops / 1e6
        );
    }
    println!(
        "  result after 10 iterations: L-err {:.2e}, diag_err {:.2e}",
        l_err(m, &mp),
        diag_err(m, &mp)
    );
}

/// User + system CPU seconds of this process (Linux `/proc/self/stat`).
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}
