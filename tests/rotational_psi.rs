//! Steps 3–5 of the rotational paneling (paper §5.1.2; docs/rotational.md) on the catenoid–helicoid
//! associate family with c = 1,
//! `X_θ(u,v) = cos θ (sinh v sin u, −sinh v cos u, u) + sin θ (cosh v cos u, cosh v sin u, v)`:
//! its metric is `cosh²v (du² + dv²)`, so `(u, v)` are exactly the Killing
//! coordinates `(φ, τ)` and `X_θ(u0 + j h, v0 + i h)` is an exactly aligned
//! grid (row i a parallel, along u; column j along v). Every member is
//! isometric to the catenoid; the family `r = ρ/ω` is `r = cosh v / ω`.

use isopanel::mesh::Grid;
use isopanel::rotational::bands::{canonical_block, greedy_bands, Band};
use isopanel::rotational::profile::{
    alpha_for_omega, alpha_for_omega_chord, construct, construct_from_radius, default_alpha,
    Breakdown, Psi,
};
use isopanel::rotational::strips::{congruent_strips, strip_spread, StripOptions, StripTargets};
use isopanel::Vec3;
use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};

const V0: f64 = 0.2;
const U0: f64 = 0.3;

fn x_theta(theta: f64, u: f64, v: f64) -> Vec3 {
    let (c, s) = (theta.cos(), theta.sin());
    c * Vec3::new(v.sinh() * u.sin(), -v.sinh() * u.cos(), u)
        + s * Vec3::new(v.cosh() * u.cos(), v.cosh() * u.sin(), v)
}

/// `n × n` nodes over v ∈ [0.2, 1.2], step h = 1/(n−1), row i at
/// `v = V0 + i h`, column j at `u = U0 + j h + shear(i)`, moved in `(u, v)`
/// by `wobble(u, v)`.
fn grid(
    theta: f64,
    n: usize,
    shear: impl Fn(usize) -> f64,
    wobble: impl Fn(f64, f64) -> (f64, f64),
) -> Grid {
    let h = 1.0 / (n - 1) as f64;
    let pts = (0..n)
        .flat_map(|i| (0..n).map(move |j| (i, j)))
        .map(|(i, j)| {
            let (u, v) = (U0 + j as f64 * h + shear(i), V0 + i as f64 * h);
            let (du, dv) = wobble(u, v);
            x_theta(theta, u + du, v + dv)
        })
        .collect();
    Grid::new(n, n, pts)
}

fn aligned(theta: f64, n: usize) -> Grid {
    grid(theta, n, |_| 0.0, |_, _| (0.0, 0.0))
}

/// Mean chord of parallel `i`.
fn mean_edge(g: &Grid, i: usize) -> f64 {
    (0..g.cols - 1)
        .map(|j| (g.at(i, j + 1) - g.at(i, j)).norm())
        .sum::<f64>()
        / (g.cols - 1) as f64
}

/// Ψ of an (already congruent) grid from its middle parallel.
fn psi_of(g: &Grid, alpha: f64) -> Result<Psi, Breakdown> {
    let start = (g.rows - 1) / 2;
    construct(&StripTargets::of_grid(g), start, mean_edge(g, start), alpha)
}

/// `v` of a point of `X_θ`: its horizontal radius² is `sinh²v + sin²θ`.
fn v_of(theta: f64, p: &Vec3) -> f64 {
    (p.x * p.x + p.y * p.y - theta.sin().powi(2))
        .max(0.0)
        .sqrt()
        .asinh()
}

/// Largest spread of `v` along a parallel.
fn v_spread(theta: f64, g: &Grid) -> f64 {
    (0..g.rows)
        .map(|i| {
            let vs: Vec<f64> = (0..g.cols).map(|j| v_of(theta, &g.at(i, j))).collect();
            let lo = vs.iter().cloned().fold(f64::INFINITY, f64::min);
            let hi = vs.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            hi - lo
        })
        .fold(0.0, f64::max)
}

/// Smooth resampling-like error along the surface, amplitude `a` in (u, v).
fn wobble(a: f64) -> impl Fn(f64, f64) -> (f64, f64) {
    move |u, v| {
        (
            a * (2.3 * u + 1.1 * v).sin(),
            a * (1.7 * u - 2.9 * v + 0.4).cos(),
        )
    }
}

#[test]
fn t1_3_strips_become_congruent_and_stay_aligned() {
    let theta = FRAC_PI_4;
    let g = grid(theta, 32, |_| 0.0, wobble(1e-3));
    let s = congruent_strips(&g, &StripOptions::default()).expect("strips");
    let (va, vb) = (v_spread(theta, &g), v_spread(theta, &s.grid));
    eprintln!(
        "T1.3: spread {:.2e} -> {:.2e}, moved_max {:.2e}, v-spread along parallels {:.2e} -> {:.2e}",
        s.spread_before, s.spread_after, s.moved_max, va, vb
    );
    assert!(s.spread_before > 1e-3);
    assert!(
        s.spread_after <= 1e-6,
        "spread after {:.3e}",
        s.spread_after
    );
    assert!((strip_spread(&s.grid) - s.spread_after).abs() < 1e-15);
    // The nodes move about as much as the perturbation, no more: no sliding.
    // (measured 1.2e-3 for a perturbation of 1e-3 in (u, v), |X_u| ≤ 1.8).
    assert!(s.moved_max <= 3e-3, "moved {:.3e}", s.moved_max);
    // Alignment is kept (measured: v-spread 1.5e-3 before, 5.1e-4 after).
    assert!(
        vb <= 1e-3 && vb < va,
        "alignment lost: {vb:.3e} vs {va:.3e}"
    );
    // The targets are the strip means of the result, in the grid's units.
    let t = StripTargets::of_grid(&s.grid);
    for i in 0..t.len() {
        let scale = t.s0[i].abs();
        assert!((t.s0[i] - s.targets.s0[i]).abs() <= 1e-6 * scale);
        assert!((t.s1[i] - s.targets.s1[i]).abs() <= 1e-6 * scale);
        assert!((t.g[i] - s.targets.g[i]).abs() <= 1e-6 * scale);
    }
    // Scale-free: the same grid ten times larger gives the same spreads.
    let big = congruent_strips(&g.map(|p| p * 10.0), &StripOptions::default()).expect("strips");
    assert!((big.spread_after - s.spread_after).abs() <= 1e-3 * s.spread_after.max(1e-12) + 1e-12);
    assert!((big.moved_max - 10.0 * s.moved_max).abs() <= 1e-6 * big.moved_max + 1e-12);
}

#[test]
fn t1_4_catenoid_reproduces_itself() {
    let n = 32;
    let h = 1.0 / (n - 1) as f64;
    let g = aligned(FRAC_PI_2, n);
    let start = (n - 1) / 2;
    let alpha = default_alpha(&g, start);
    assert!(
        (alpha - h).abs() < 1e-12,
        "turning angle {alpha} vs step {h}"
    );
    let psi = psi_of(&g, h).expect("catenoid");
    let mut err = 0.0f64;
    for i in 0..n {
        let v = V0 + i as f64 * h;
        let vs = V0 + start as f64 * h;
        err = err.max((psi.r[i] - v.cosh()).abs());
        err = err.max((psi.h[i] - (v - vs)).abs());
        err = err.max(psi.beta[i].abs());
    }
    // Ψ's grid is the catenoid grid turned by −u0 about the axis.
    let back = psi.grid(n).map(|p| {
        let (s, c) = U0.sin_cos();
        Vec3::new(
            c * p.x - s * p.y,
            s * p.x + c * p.y,
            p.z + V0 + start as f64 * h,
        )
    });
    let node_err = back
        .pts
        .iter()
        .zip(&g.pts)
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, f64::max);
    eprintln!("T1.4 catenoid: r, h, β error {err:.2e}, node error {node_err:.2e}");
    assert!(err <= 1e-10 && node_err <= 1e-10);
    let prof = psi.profile();
    assert_eq!(prof.len(), n);
    assert_eq!(prof[3], [psi.r[3], psi.h[3]]);
}

#[test]
fn t1_4_helicoid_family_radii_are_second_order() {
    let theta = FRAC_PI_4;
    let mut errs = Vec::new();
    // Regression bounds, about 2× the measured 1.8e-4, 4.3e-5, 1.0e-5
    // (radii) and 4.4e-4, 9.9e-5, 2.4e-5 (catenary), with the smooth start;
    // the issue asks for 1e-3 and 3e-3 at n = 32.
    let bounds = [(4e-4, 9e-4), (9e-5, 2e-4), (2.2e-5, 5e-5)];
    for (n, (r_max, cat_max)) in [16, 32, 64].into_iter().zip(bounds) {
        let g = aligned(theta, n);
        let h = 1.0 / (n - 1) as f64;
        // The exact screw grid has congruent strips already.
        assert!(strip_spread(&g) < 1e-12);
        let psi = psi_of(&g, alpha_for_omega(1.0, h)).expect("ω = 1 is real");
        let r_err = (0..n)
            .map(|i| (psi.r[i] - (V0 + i as f64 * h).cosh()).abs())
            .fold(0.0, f64::max);
        // The catenary through the start node: r = cosh(z − z₀).
        let start = (n - 1) / 2;
        let z0 = psi.h[start] - psi.r[start].acosh();
        let cat = psi
            .profile()
            .iter()
            .map(|[r, z]| (r - (z - z0).cosh()).abs())
            .fold(0.0, f64::max);
        eprintln!("T1.4 θ=π/4 n={n}: max|r − cosh v| {r_err:.2e}, catenary distance {cat:.2e}");
        assert!(r_err <= r_max && cat <= cat_max);
        errs.push(r_err);
    }
    // O(h²): halving h divides the error by about 4.
    assert!(
        errs[0] / errs[1] > 3.0 && errs[1] / errs[2] > 3.0,
        "{errs:?}"
    );
}

#[test]
fn t1_4_omega_family() {
    let n = 32;
    let h = 1.0 / (n - 1) as f64;
    let g = aligned(FRAC_PI_4, n);
    let err_of = |psi: &Psi, reference: &dyn Fn(f64) -> f64| {
        (0..n)
            .map(|i| (psi.r[i] - reference(V0 + i as f64 * h)).abs())
            .fold(0.0, f64::max)
    };
    // α = ω·h (what ω means). Measured 5.7e-5, 5.0e-5, 2.0e-4. At ω = 3 the
    // floor is not the start: with α = 3h the discrete Ψ has radii
    // `chord / (2 sin(α/2))`, i.e. `cosh v · sin(h/2)/sin(3h/2)`, which is
    // `cosh v/ω · (1 + (ω²−1)h²/24)`, 2.09e-4 above cosh v/3 at v = 1.2 even
    // for the exact catenoid grid. Against that reference the ω = 3 radii
    // are within 1.4e-5 (`chord ref` below), so the
    // bound there is pinned to that floor, not to the start.
    for (omega, bound, chord_bound) in [
        (0.9, 1.2e-4, 1.2e-4),
        (1.5, 1e-4, 1e-4),
        (3.0, 2.5e-4, 4e-5),
    ] {
        let alpha = alpha_for_omega(omega, h);
        let psi = psi_of(&g, alpha).expect("real for ω ≥ tanh 1.2");
        let err = err_of(&psi, &|v| v.cosh() / omega);
        let chord_ref = (0.5 * h).sin() / (0.5 * alpha).sin();
        let err_chord = err_of(&psi, &|v| v.cosh() * chord_ref);
        eprintln!(
            "T1.4 ω={omega}, α = ω·h: max|r − cosh v/ω| {err:.2e}, chord ref {err_chord:.2e}"
        );
        assert!(err <= bound && err_chord <= chord_bound);
        assert!((psi.alpha / h - omega).abs() < 1e-12);
    }
    // The figure, ≤ 2e-4 for all three, with the chord-consistent
    // α (`2 sin(α/2) = ω·2 sin(h/2)`, α/h = ω to a relative (ω²−1)h²/24):
    // measured 4.7e-5, 2.8e-5, 1.4e-5.
    for (omega, bound) in [(0.9, 1e-4), (1.5, 6e-5), (3.0, 3e-5)] {
        let psi = psi_of(&g, alpha_for_omega_chord(omega, h)).expect("real for ω ≥ tanh 1.2");
        let err = err_of(&psi, &|v| v.cosh() / omega);
        eprintln!(
            "T1.4 ω={omega}, chord α: max|r − cosh v/ω| {err:.2e}, α/h {:.6}",
            psi.alpha / h
        );
        assert!(err <= bound && err <= 2e-4);
        let rel = (omega * omega - 1.0).abs() * h * h / 24.0;
        assert!((psi.alpha / h / omega - 1.0).abs() <= 1.1 * rel + 1e-12);
    }
    // The smooth start against the edge-based one (`construct_from_radius`
    // with `2 r₀ sin(α/2) = edge`) and the exact `r₀ = cosh v_mid/ω`: both
    // leave an alternating error (measured at ω = 1.5: 8.4e-5 and 6.9e-5
    // vs 5.0e-5).
    let start = (n - 1) / 2;
    let t = StripTargets::of_grid(&g);
    let alpha = alpha_for_omega(1.5, h);
    let edge_r0 = mean_edge(&g, start) / (2.0 * (0.5 * alpha).sin());
    let exact_r0 = (V0 + start as f64 * h).cosh() / 1.5;
    let smooth = err_of(&psi_of(&g, alpha).expect("smooth"), &|v| v.cosh() / 1.5);
    for r0 in [edge_r0, exact_r0] {
        let psi = construct_from_radius(&t, start, r0, alpha).expect("real");
        let err = err_of(&psi, &|v| v.cosh() / 1.5);
        eprintln!("T1.4 ω=1.5, start r₀ = {r0:.6}: {err:.2e} (smooth start {smooth:.2e})");
        assert!(smooth < err);
    }
    // Below tanh v = 0.83 at the top the meridian cannot stay real.
    for omega in [0.5, 0.75] {
        match psi_of(&g, alpha_for_omega(omega, h)) {
            Ok(_) => panic!("ω = {omega} should break down"),
            Err(b) => {
                eprintln!("T1.4 ω={omega}: {b}");
                assert!(b.what.contains("larger ω"));
                // tanh v = ω at rows 10.8 and 24.0 of the grid (v = 0.55,
                // 0.97); ω = 0.5 fails at once above the start parallel 15.
                assert!(b.strip >= 10 && b.strip < n - 1);
            }
        }
    }
}

#[test]
fn t1_4_twist_comes_back() {
    let n = 32;
    let h = 1.0 / (n - 1) as f64;
    let shear = |i: usize| 0.2 * (0.7 * i as f64).sin() + 0.01 * i as f64;
    let g = grid(FRAC_PI_2, n, shear, |_, _| (0.0, 0.0));
    let psi = psi_of(&g, h).expect("sheared catenoid");
    let start = (n - 1) / 2;
    let err = (0..n)
        .map(|i| (psi.beta[i] - (shear(i) - shear(start))).abs())
        .fold(0.0, f64::max);
    let r_err = (0..n)
        .map(|i| (psi.r[i] - (V0 + i as f64 * h).cosh()).abs())
        .fold(0.0, f64::max);
    eprintln!("T1.4 sheared catenoid: β error {err:.2e}, r error {r_err:.2e}");
    assert!(err <= 1e-12 && r_err <= 1e-10);
}

/// Panel rows every `k` strips over `n` parallels, the last one shorter.
fn panel_rows(n: usize, k: usize) -> Vec<(usize, usize)> {
    let mut v = Vec::new();
    let mut a = 0;
    while a < n - 1 {
        v.push((a, (a + k).min(n - 1)));
        a += k;
    }
    v
}

#[test]
fn t1_5_blocks_of_a_band_coincide() {
    let n = 32;
    let h = 1.0 / (n - 1) as f64;
    // Ψ with a twist (sheared catenoid) and Ψ of the θ = π/4 member after step 3.
    let sheared = grid(FRAC_PI_2, n, |i| 0.05 * i as f64, |_, _| (0.0, 0.0));
    let s = congruent_strips(
        &grid(FRAC_PI_4, n, |_| 0.0, wobble(1e-3)),
        &StripOptions::default(),
    )
    .expect("strips");
    let start = (n - 1) / 2;
    let psis = [
        psi_of(&sheared, h).expect("sheared"),
        construct(&s.targets, start, mean_edge(&s.grid, start), h).expect("strips"),
    ];
    let rows = panel_rows(n, 5);
    let mut worst = 0.0f64;
    for psi in &psis {
        // Millable: the band's radii within 0.3 (monotone under shrinking).
        let fits = |a: usize, b: usize| {
            let r = &psi.r[a..=b];
            let lo = r.iter().cloned().fold(f64::INFINITY, f64::min);
            let hi = r.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            hi - lo <= 0.3
        };
        let bands = greedy_bands(&rows, fits);
        assert!(bands.len() > 1 && bands.len() < rows.len(), "{bands:?}");
        for band in &bands {
            let piece = canonical_block(psi, band.rows, (0, 6));
            for &k in &band.panel_rows {
                let (a, b) = rows[k];
                let first = canonical_block(psi, (a, b), (0, 6));
                for c in [1, 4, 13, 29] {
                    let other = canonical_block(psi, (a, b), (c, c + 6));
                    for (p, q) in first.pts.iter().zip(&other.pts) {
                        worst = worst.max((p - q).norm());
                    }
                }
                // In the band's mold: the piece's rows a..=b turned by β_a − β_A.
                let turn = psi.beta[a] - psi.beta[band.rows.0];
                let (sn, cs) = turn.sin_cos();
                for i in 0..first.rows {
                    for j in 0..first.cols {
                        let p = first.at(i, j);
                        let p = Vec3::new(cs * p.x - sn * p.y, sn * p.x + cs * p.y, p.z);
                        let q = piece.at(i + a - band.rows.0, j);
                        worst = worst.max((p - q).norm());
                    }
                }
            }
        }
        eprintln!("T1.5: {} panel rows -> {} bands", rows.len(), bands.len());
    }
    eprintln!("T1.5: blocks of one band coincide to {worst:.2e}");
    assert!(worst <= 1e-9);
}

/// Deterministic pseudo-random numbers in [0, 1).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Fewest contiguous groups of panel rows, each a single row or fitting.
fn brute_force(rows: &[(usize, usize)], fits: &dyn Fn(usize, usize) -> bool) -> usize {
    let m = rows.len();
    let mut best = vec![usize::MAX; m + 1];
    best[0] = 0;
    for end in 1..=m {
        for begin in 0..end {
            let ok = end - begin == 1 || fits(rows[begin].0, rows[end - 1].1);
            if ok && best[begin] != usize::MAX {
                best[end] = best[end].min(best[begin] + 1);
            }
        }
    }
    best[m]
}

#[test]
fn t1_5_greedy_is_minimal() {
    let mut rng = Lcg(7);
    for case in 0..300 {
        // Random panel rows over random parallels, a random profile.
        let m = 1 + (rng.next() * 8.0) as usize;
        let mut rows = Vec::new();
        let mut a = 0;
        for _ in 0..m {
            let b = a + 1 + (rng.next() * 4.0) as usize;
            rows.push((a, b));
            a = b;
        }
        let w: Vec<f64> = (0..=a).map(|_| rng.next()).collect();
        let tol = rng.next() * 0.8;
        let range = |a: usize, b: usize| {
            let s = &w[a..=b];
            let lo = s.iter().cloned().fold(f64::INFINITY, f64::min);
            let hi = s.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            hi - lo <= tol
        };
        let len = 2 + case % 7;
        let short = |a: usize, b: usize| b - a <= len;
        let preds: [&dyn Fn(usize, usize) -> bool; 2] = [&range, &short];
        for fits in preds {
            let bands = greedy_bands(&rows, fits);
            assert_eq!(
                bands.len(),
                brute_force(&rows, fits),
                "case {case}: {rows:?}"
            );
            // Every panel row once, in order, bands contiguous and fitting.
            let served: Vec<usize> = bands.iter().flat_map(|b| b.panel_rows.clone()).collect();
            assert_eq!(served, (0..m).collect::<Vec<_>>());
            for b in &bands {
                assert!(b.panel_rows.len() == 1 || fits(b.rows.0, b.rows.1));
                assert_eq!(b.rows.0, rows[b.panel_rows[0]].0);
                assert_eq!(b.rows.1, rows[*b.panel_rows.last().unwrap()].1);
            }
        }
    }
    // A predicate that fits single panel rows only: one band per row.
    let rows = panel_rows(32, 5);
    let single = |a: usize, b: usize| rows.contains(&(a, b));
    let bands = greedy_bands(&rows, single);
    assert_eq!(bands.len(), rows.len());
    assert!(bands.iter().zip(&rows).enumerate().all(|(k, (b, r))| *b
        == Band {
            rows: *r,
            panel_rows: vec![k]
        }));
}
