//! Step 3 of flexible planar-quad meshes (paper §5.2.1; docs/flex.md, step 3):
//! the families smoothed by angle doubling, coordinates whose level sets
//! follow a family (docs/flex.md), and the conjugate net on Φ and
//! Φ′. Ground truths: a plane (the coordinate is exactly linear), a
//! translation surface `x = a(u) + b(v)` (its parameter lines are conjugate,
//! and the net along them has planar faces) sampled on a grid turned 20° in
//! `(u, v)`, and a rotational grid (already aligned: the net is the grid).

use std::path::Path;
use std::time::Instant;

use isopanel::flex::net::conjugate_net;
use isopanel::flex::smooth::smooth_family;
use isopanel::mesh::Grid;
use isopanel::param::direction_coords::direction_coord;
use isopanel::Vec3;

fn file() -> &'static Path {
    Path::new("phi.obj")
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

fn deg(rad: f64) -> f64 {
    rad.to_degrees()
}

/// Angle between two lines (sign-agnostic), radians.
fn line_angle(a: Vec3, b: Vec3) -> f64 {
    a.cross(&b).norm().atan2(a.dot(&b).abs())
}

// ---------------------------------------------------------------- smoothing

/// A doubly curved sheet over `[0,1]²` and its exact tangents.
fn sheet(u: f64, v: f64) -> Vec3 {
    Vec3::new(u, v, 0.3 * (2.0 * u).sin() * (1.5 * v).cos() + 0.2 * u * v)
}
fn sheet_tangents(u: f64, v: f64) -> [Vec3; 2] {
    [
        Vec3::new(1.0, 0.0, 0.6 * (2.0 * u).cos() * (1.5 * v).cos() + 0.2 * v),
        Vec3::new(
            0.0,
            1.0,
            -0.45 * (2.0 * u).sin() * (1.5 * v).sin() + 0.2 * u,
        ),
    ]
}
/// A smooth family in the parameter plane.
fn family(u: f64, v: f64) -> [f64; 2] {
    let a = 0.3 + 0.3 * u - 0.2 * v;
    [a.cos(), a.sin()]
}

/// Largest 3-D angle of `got` against [`family`] on the sheet grid, and
/// whether the signs are consistent with it (all dots of one sign).
fn family_error(n: usize, got: &[[f64; 2]]) -> (f64, bool) {
    let mut worst = 0.0f64;
    let (mut pos, mut neg) = (0, 0);
    for i in 0..n {
        for j in 0..n {
            let (u, v) = (i as f64 / (n - 1) as f64, j as f64 / (n - 1) as f64);
            let [xu, xv] = sheet_tangents(u, v);
            let d = family(u, v);
            let g = got[i * n + j];
            let want = d[0] * xu + d[1] * xv;
            let have = g[0] * xu + g[1] * xv;
            worst = worst.max(line_angle(want, have));
            if want.dot(&have) > 0.0 {
                pos += 1;
            } else {
                neg += 1;
            }
        }
    }
    (worst, pos == 0 || neg == 0)
}

#[test]
fn smoothing_restores_a_family_under_low_confidence_noise() {
    let n = 33;
    let g = Grid::from_fn(n, n, (0.0, 1.0), (0.0, 1.0), sheet);
    let mut rng = Lcg(7);
    let mut dirs = Vec::with_capacity(n * n);
    let mut w = Vec::with_capacity(n * n);
    let mut noisy = 0;
    for i in 0..n {
        for j in 0..n {
            let (u, v) = (i as f64 / (n - 1) as f64, j as f64 / (n - 1) as f64);
            if rng.next() < 0.1 {
                // a wild direction with low confidence
                let a = std::f64::consts::PI * rng.next();
                dirs.push([a.cos(), a.sin()]);
                w.push(1e-4);
                noisy += 1;
            } else {
                dirs.push(family(u, v));
                w.push(1.0 + rng.next());
            }
        }
    }
    let t = Instant::now();
    let s = smooth_family(&g, &dirs, &w, 0.05, file()).expect("smoothed");
    let dt = t.elapsed().as_secs_f64();
    let (err, one_sign) = family_error(n, &s);
    eprintln!(
        "smoothing: {noisy} noisy vertices of {}; largest error {:.4}° ({dt:.4} s at {n}×{n})",
        n * n,
        deg(err)
    );
    // measured 0.013° (the bound: 0.1°)
    assert!(deg(err) < 0.05, "{}", deg(err));
    assert!(one_sign);
    // unit 3-D length
    let [xu, xv] = sheet_tangents(0.5, 0.5);
    let k = (n / 2) * n + n / 2;
    assert!(((s[k][0] * xu + s[k][1] * xv).norm() - 1.0).abs() < 1e-2);

    // the same data without smoothing strength keeps the noise
    let raw = smooth_family(&g, &dirs, &w, 0.0, file()).expect("unsmoothed");
    let (raw_err, _) = family_error(n, &raw);
    assert!(deg(raw_err) > 10.0, "{}", deg(raw_err));
}

#[test]
fn smoothing_gives_random_signs_one_sign() {
    let n = 33;
    let g = Grid::from_fn(n, n, (0.0, 1.0), (0.0, 1.0), sheet);
    let mut rng = Lcg(99);
    let dirs: Vec<[f64; 2]> = (0..n * n)
        .map(|k| {
            let (u, v) = (
                (k / n) as f64 / (n - 1) as f64,
                (k % n) as f64 / (n - 1) as f64,
            );
            let d = family(u, v);
            let s = if rng.next() < 0.5 { -1.0 } else { 1.0 };
            [s * d[0], s * d[1]]
        })
        .collect();
    let flips = dirs
        .iter()
        .enumerate()
        .filter(|(k, d)| {
            let f = family(
                (k / n) as f64 / (n - 1) as f64,
                (k % n) as f64 / (n - 1) as f64,
            );
            d[0] * f[0] + d[1] * f[1] < 0.0
        })
        .count();
    let s = smooth_family(&g, &dirs, &vec![1.0; n * n], 0.05, file()).expect("smoothed");
    let (err, one_sign) = family_error(n, &s);
    eprintln!(
        "signs: {flips} of {} flipped in; out: one sign {one_sign}, error {:.4}°",
        n * n,
        deg(err)
    );
    assert!(flips > 400 && flips < 600);
    assert!(one_sign);
    // measured 0.0015°
    assert!(deg(err) < 0.01, "{}", deg(err));
    // vertex 0 points to increasing u
    let [xu, xv] = sheet_tangents(0.0, 0.0);
    assert!((s[0][0] * xu + s[0][1] * xv).dot(&xu) > 0.0);
}

// --------------------------------------------------------- direction_coord

#[test]
fn direction_coord_on_a_plane_is_linear() {
    // a tilted plane on an uneven grid; a constant family in it
    let n = 17;
    let e1 = Vec3::new(1.0, 0.0, 0.3);
    let e2 = Vec3::new(0.0, 1.0, -0.2);
    let g = Grid::from_fn(n, n, (0.0, 1.0), (0.0, 1.0), |u, v| {
        let (a, b) = (u + 0.15 * u * u + 0.05 * v, v - 0.1 * v * v * u);
        a * e1 + b * e2
    });
    let nrm = e1.cross(&e2).normalize();
    let xi = (e1 + 0.5 * e2).normalize();
    let perp = nrm.cross(&xi);
    // lengths vary: only the direction matters
    let dirs: Vec<Vec3> = (0..n * n)
        .map(|k| (1.0 + 0.5 * (k % 3) as f64) * xi)
        .collect();
    let t = direction_coord(&g.pts, &g.triangles(), &dirs, 1e-3, file()).expect("t");
    let err = g
        .pts
        .iter()
        .zip(&t)
        .map(|(p, &t)| (t - perp.dot(&(p - g.pts[0]))).abs())
        .fold(0.0, f64::max);
    eprintln!("plane: t off linear by {err:.2e}");
    assert!(err <= 1e-10, "{err}");
}

// ------------------------------------------------- the net, general case

/// The translation surface `a(u) + b(v)`: its parameter lines are
/// conjugate (`x_uv = 0`), so a net along them has planar faces.
fn translation(u: f64, v: f64) -> Vec3 {
    Vec3::new(
        u + 0.2 * v,
        v + 0.1 * (2.0 * u).sin(),
        0.5 * u * u - 0.4 * v * v + 0.15 * v * v * v,
    )
}
fn translation_du(u: f64, _v: f64) -> Vec3 {
    Vec3::new(1.0, 0.2 * (2.0 * u).cos(), u)
}
fn translation_dv(_u: f64, v: f64) -> Vec3 {
    Vec3::new(0.2, 1.0, -0.8 * v + 0.45 * v * v)
}

const TURN: f64 = 20.0 * std::f64::consts::PI / 180.0;
const SIDE: f64 = 1.0;

/// `(u, v)` of the turned grid's parameters `(s, t) ∈ [0,1]²`.
fn turned(s: f64, t: f64) -> (f64, f64) {
    let (a, b) = (SIDE * (s - 0.5), SIDE * (t - 0.5));
    (
        TURN.cos() * a - TURN.sin() * b,
        TURN.sin() * a + TURN.cos() * b,
    )
}

/// Edges of `m` against the families, planarity, squareness.
struct NetFigures {
    dir_max: f64,
    dir_avg: f64,
    planarity_avg: f64,
    planarity_max: f64,
    square_max: f64,
}

/// `i_along_u`: the net's edges `(i, j)–(i+1, j)` follow `∂_u` (else `∂_v`).
fn net_figures(m: &Grid, params: &[[f64; 2]], i_along_u: bool) -> NetFigures {
    let (mut dmax, mut dsum, mut dn) = (0.0f64, 0.0, 0usize);
    let uv = |k: usize| turned(params[k][0], params[k][1]);
    let mut edge = |a: usize, b: usize, du: bool| {
        let (ua, va) = uv(a);
        let (ub, vb) = uv(b);
        let (u, v) = (0.5 * (ua + ub), 0.5 * (va + vb));
        let want = if du {
            translation_du(u, v)
        } else {
            translation_dv(u, v)
        };
        let e = line_angle(m.pts[b] - m.pts[a], want);
        dmax = dmax.max(e);
        dsum += e;
        dn += 1;
    };
    for i in 0..m.rows {
        for j in 0..m.cols {
            if i + 1 < m.rows {
                edge(m.idx(i, j), m.idx(i + 1, j), i_along_u);
            }
            if j + 1 < m.cols {
                edge(m.idx(i, j), m.idx(i, j + 1), !i_along_u);
            }
        }
    }
    let (mut psum, mut pmax, mut smax) = (0.0, 0.0f64, 0.0f64);
    for f in m.faces() {
        let p = f.map(|k| m.pts[k]);
        let (d1, d2) = (p[2] - p[0], p[3] - p[1]);
        let c = d1.cross(&d2);
        let dist = (p[1] - p[0]).dot(&c).abs() / c.norm();
        let l = [0, 1, 2, 3].map(|k| (p[(k + 1) % 4] - p[k]).norm());
        let mean = l.iter().sum::<f64>() / 4.0;
        psum += dist / mean;
        pmax = pmax.max(dist / mean);
        // i-edges (v0v1, v3v2) against j-edges (v1v2, v0v3)
        smax = smax.max(((l[0] + l[2]) / (l[1] + l[3]) - 1.0).abs());
    }
    NetFigures {
        dir_max: dmax,
        dir_avg: dsum / dn as f64,
        planarity_avg: psum / m.face_count() as f64,
        planarity_max: pmax,
        square_max: smax,
    }
}

#[test]
fn net_on_a_turned_translation_surface_follows_its_conjugate_lines() {
    let n = 33;
    let phi = Grid::from_fn(n, n, (0.0, 1.0), (0.0, 1.0), |s, t| {
        let (u, v) = turned(s, t);
        translation(u, v)
    });
    // Φ′: a similarity of Φ, so M′ must be that similarity of M
    let sim = |p: &Vec3| Vec3::new(1.5 * p.y + 0.3, -1.5 * p.x, 1.5 * p.z - 2.0);
    let phi2 = phi.map(sim);
    // ∂_u, ∂_v in the turned grid's (s, t): the inverse rotation
    let f1 = vec![[TURN.cos(), -TURN.sin()]; n * n];
    let f2 = vec![[TURN.sin(), TURN.cos()]; n * n];
    let t = Instant::now();
    let net = conjugate_net(&phi, &phi2, [&f1, &f2], 24, file()).expect("a net");
    let dt = t.elapsed().as_secs_f64();
    let m = &net.m;
    let fig = net_figures(m, &net.params, true);
    eprintln!(
        "translation surface, 20° turned, {n}×{n}: net {}×{} ({dt:.3} s); edges off the \
         families avg {:.4}° max {:.4}°; planarity avg {:.2e} max {:.2e}; squareness max {:.3}",
        m.rows,
        m.cols,
        deg(fig.dir_avg),
        deg(fig.dir_max),
        fig.planarity_avg,
        fig.planarity_max,
        fig.square_max
    );
    assert!(!net.from_input);
    assert_eq!(m.rows.max(m.cols), 25);
    assert!(m.rows.min(m.cols) >= 15, "{}×{}", m.rows, m.cols);
    // measured: edges avg 0.016° max 0.096°, planarity avg 5.5e-6 max 3.0e-5,
    // squareness 2.7 %
    assert!(deg(fig.dir_max) < 0.15, "{}", deg(fig.dir_max));
    assert!(fig.planarity_avg < 1e-5, "{}", fig.planarity_avg);
    assert!(fig.planarity_max < 6e-5, "{}", fig.planarity_max);
    assert!(fig.square_max < 0.04, "{}", fig.square_max);
    // nodes on both splines at the same parameters
    for (k, p) in m.pts.iter().enumerate() {
        let (u, v) = turned(net.params[k][0], net.params[k][1]);
        assert!((p - translation(u, v)).norm() < 1e-4, "node {k}");
        assert!((net.m2.pts[k] - sim(p)).norm() < 1e-12, "node {k}");
    }
    // faces' normals on Φ's side, unit normals
    for (fi, f) in m.faces().into_iter().enumerate() {
        let c = m.face_normal(f);
        assert!(c.dot(&net.normals[f[0]]) > 0.9, "face {fi}");
        let (u, v) = turned(net.params[f[0]][0], net.params[f[0]][1]);
        let exact = {
            // Φ's own orientation: x_s × x_t = x_u × x_v (a rotation)
            translation_du(u, v)
                .cross(&translation_dv(u, v))
                .normalize()
        };
        assert!((net.normals[f[0]] - exact).norm() < 1e-3);
        assert!((net.normals2[f[0]].norm() - 1.0).abs() < 1e-12);
    }
    // deterministic
    let t = Instant::now();
    let again = conjugate_net(&phi, &phi2, [&f1, &f2], 24, file()).expect("a net");
    eprintln!("again: {:.3} s", t.elapsed().as_secs_f64());
    assert_eq!(again.m, net.m);
    assert_eq!(again.params, net.params);
}

/// The figures of the turned translation surface's net at `n × n`, with
/// `3(n−1)/4` quads along the longer side.
fn turned_net(n: usize) -> NetFigures {
    let phi = Grid::from_fn(n, n, (0.0, 1.0), (0.0, 1.0), |s, t| {
        let (u, v) = turned(s, t);
        translation(u, v)
    });
    let f1 = vec![[TURN.cos(), -TURN.sin()]; n * n];
    let f2 = vec![[TURN.sin(), TURN.cos()]; n * n];
    let net = conjugate_net(&phi, &phi, [&f1, &f2], 3 * (n - 1) / 4, file()).expect("a net");
    net_figures(&net.m, &net.params, true)
}

#[test]
fn noisy_families_smoothed_then_netted() {
    // the families of the turned translation surface with ±2° noise and
    // random signs at every vertex, smoothed, then the net
    let n = 33;
    let phi = Grid::from_fn(n, n, (0.0, 1.0), (0.0, 1.0), |s, t| {
        let (u, v) = turned(s, t);
        translation(u, v)
    });
    let mut rng = Lcg(11);
    let mut noisy = |a0: f64| -> Vec<[f64; 2]> {
        (0..n * n)
            .map(|_| {
                let a = a0 + (rng.next() - 0.5) * 4f64.to_radians();
                let s = if rng.next() < 0.5 { -1.0 } else { 1.0 };
                [s * a.cos(), s * a.sin()]
            })
            .collect()
    };
    let (r1, r2) = (noisy(-TURN), noisy(std::f64::consts::FRAC_PI_2 - TURN));
    let w = vec![1.0; n * n];
    let t = Instant::now();
    // strength: measured max edge error 0.94° at μ = 1, 0.56° at 100, 2.1°
    // at 1000 (strong smoothing pulls z towards bilinear in the grid's
    // indices, and the frames turn with the surface)
    let mu = 100.0;
    let f1 = smooth_family(&phi, &r1, &w, mu, file()).expect("family 1");
    let f2 = smooth_family(&phi, &r2, &w, mu, file()).expect("family 2");
    let ts = t.elapsed().as_secs_f64();
    let net = conjugate_net(&phi, &phi, [&f1, &f2], 24, file()).expect("a net");
    let fig = net_figures(&net.m, &net.params, true);
    eprintln!(
        "noisy families (±2°), smoothed ({ts:.4} s for two) and netted: edges off avg {:.4}° \
         max {:.4}°, planarity avg {:.2e} max {:.2e}",
        deg(fig.dir_avg),
        deg(fig.dir_max),
        fig.planarity_avg,
        fig.planarity_max
    );
    // measured avg 0.085°, max 0.56° (on the border, where the smoothing
    // window is one-sided)
    assert!(deg(fig.dir_avg) < 0.1, "{}", deg(fig.dir_avg));
    assert!(deg(fig.dir_max) < 0.7, "{}", deg(fig.dir_max));
}

#[test]
fn net_planarity_is_second_order() {
    let f: Vec<(usize, NetFigures)> = [17, 33, 65].map(|n| (n, turned_net(n))).into();
    for (n, g) in &f {
        eprintln!(
            "n = {n}: edges off avg {:.4}° max {:.4}°, planarity avg {:.2e} max {:.2e}, \
             squareness {:.3}",
            deg(g.dir_avg),
            deg(g.dir_max),
            g.planarity_avg,
            g.planarity_max,
            g.square_max
        );
    }
    // measured planarity avg 2.4e-5, 5.5e-6, 1.3e-6: halving h divides it
    // by about four
    for k in 0..2 {
        let r = f[k].1.planarity_avg / f[k + 1].1.planarity_avg;
        assert!(r > 3.0, "n = {} → {}: ratio {r}", f[k].0, f[k + 1].0);
    }
}

#[test]
fn net_with_families_swapped_and_flipped_is_the_same_lines() {
    let n = 25;
    let phi = Grid::from_fn(n, n, (0.0, 1.0), (0.0, 1.0), |s, t| {
        let (u, v) = turned(s, t);
        translation(u, v)
    });
    // family 1 along ∂_v now, with random signs
    let mut rng = Lcg(3);
    let f1: Vec<[f64; 2]> = (0..n * n)
        .map(|_| {
            let s = if rng.next() < 0.5 { -1.0 } else { 1.0 };
            [s * TURN.sin(), s * TURN.cos()]
        })
        .collect();
    let f2 = vec![[-TURN.cos(), TURN.sin()]; n * n];
    let net = conjugate_net(&phi, &phi, [&f1, &f2], 16, file()).expect("a net");
    let m = &net.m;
    // i-edges follow family 1 (∂_v) now
    let fig = net_figures(m, &net.params, false);
    eprintln!(
        "swapped families, {n}×{n}: net {}×{}, edges off avg {:.4}° max {:.4}°, planarity avg \
         {:.2e} max {:.2e}",
        m.rows,
        m.cols,
        deg(fig.dir_avg),
        deg(fig.dir_max),
        fig.planarity_avg,
        fig.planarity_max
    );
    // measured avg 0.021°, max 0.114°, planarity max 5.6e-5
    assert!(deg(fig.dir_max) < 0.2, "{}", deg(fig.dir_max));
    assert!(fig.planarity_max < 1e-4, "{}", fig.planarity_max);
    for f in m.faces() {
        assert!(m.face_normal(f).dot(&net.normals[f[0]]) > 0.9);
    }
}

// --------------------------------------------------- the net, aligned input

/// `R_z(jα)(r_i, 0, h_i)`, a rotational grid.
fn rotational(rows: usize, cols: usize, scale: f64) -> Grid {
    let alpha = 0.08;
    let pts = (0..rows)
        .flat_map(|i| (0..cols).map(move |j| (i, j)))
        .map(|(i, j)| {
            let s = i as f64 / (rows - 1) as f64;
            let (r, h) = (
                scale * (1.0 + 0.4 * (2.0 * s).sin()),
                scale * (1.3 * s + 0.2 * s * s),
            );
            let a = j as f64 * alpha;
            Vec3::new(r * a.cos(), r * a.sin(), h)
        })
        .collect();
    Grid::new(rows, cols, pts)
}

#[test]
fn aligned_input_is_the_net_bit_for_bit() {
    let (rows, cols) = (33, 25);
    let phi = rotational(rows, cols, 1.0);
    let phi2 = rotational(rows, cols, 0.8);
    let along_u = vec![[1.0, 0.0]; rows * cols];
    let along_v = vec![[0.0, -2.0]; rows * cols];
    // every quad kept
    let net = conjugate_net(&phi, &phi2, [&along_u, &along_v], 32, file()).expect("net");
    assert!(net.from_input);
    assert_eq!(net.m, phi);
    assert_eq!(net.m2, phi2);
    assert_eq!(net.params[net.m.idx(32, 24)], [1.0, 1.0]);
    // families the other way round, and fewer quads: stride 32/10 = 3, rows
    // 0, 3, …, 30 and columns 0, 3, …, 24
    let net = conjugate_net(&phi, &phi2, [&along_v, &along_u], 10, file()).expect("net");
    assert!(net.from_input);
    assert_eq!((net.m.rows, net.m.cols), (11, 9));
    for a in 0..11 {
        for b in 0..9 {
            assert_eq!(net.m.at(a, b), phi.at(3 * a, 3 * b));
            assert_eq!(net.m2.at(a, b), phi2.at(3 * a, 3 * b));
            let p = net.params[net.m.idx(a, b)];
            assert_eq!(p, [(3 * a) as f64 / 32.0, (3 * b) as f64 / 24.0]);
        }
    }
    for f in net.m.faces() {
        assert!(net.m.face_normal(f).dot(&net.normals[f[0]]) > 0.9);
        assert!(net.m2.face_normal(f).dot(&net.normals2[f[0]]) > 0.9);
    }
    // 0.02° off the axis is not aligned: the general case
    // (dv x_v against x_u, which are orthogonal here, at one vertex)
    let off = 0.02f64.to_radians();
    let xu = (phi.at(17, 12) - phi.at(16, 12)) * 32.0;
    let xv = (phi.at(16, 13) - phi.at(16, 12)) * 24.0;
    let dv = off.tan() * xu.norm() / xv.norm();
    let near = vec![[1.0, dv]; rows * cols];
    let net = conjugate_net(&phi, &phi2, [&near, &along_v], 16, file()).expect("net");
    assert!(!net.from_input);
}

#[test]
fn refusals_name_the_file() {
    let (rows, cols) = (9, 9);
    let phi = rotational(rows, cols, 1.0);
    let u = vec![[1.0, 0.0]; rows * cols];
    let v = vec![[0.0, 1.0]; rows * cols];
    let mut vanish = u.clone();
    vanish[40] = [0.0, 0.0];
    let small = rotational(2, 9, 1.0);
    let (us, vs) = (vec![[1.0, 0.0]; 18], vec![[0.0, 1.0]; 18]);
    let diag = vec![[1.0, 1.0]; rows * cols];
    let cases = [
        (
            "vanish",
            conjugate_net(&phi, &phi, [&vanish, &v], 8, file()),
        ),
        (
            "parallel",
            conjugate_net(&phi, &phi, [&diag, &diag], 8, file()),
        ),
        ("quads", conjugate_net(&phi, &phi, [&u, &v], 1, file())),
        ("2x2", conjugate_net(&small, &small, [&us, &vs], 8, file())),
        ("size", conjugate_net(&phi, &small, [&u, &v], 8, file())),
        (
            "length",
            conjugate_net(&phi, &phi, [&u[1..], &v], 8, file()),
        ),
    ];
    for (what, r) in cases {
        let e = r.unwrap_err();
        eprintln!("{what}: {e}");
        assert_eq!(e.exit_code(), 2, "{what}: {e}");
        assert!(e.to_string().starts_with("phi.obj: "), "{what}: {e}");
    }
}
