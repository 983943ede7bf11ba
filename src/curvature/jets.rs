//! Osculating jets (Cazals & Pouget 2003): per-vertex Gaussian curvature,
//! principal curvatures and directions, and normal — the "intrinsic patch
//! analysis" of paper §5.1.1.
//!
//! In: sample points with a neighbourhood each (grid rings for
//! [`jets_on_grid`], the `k` nearest points via a kiddo k-d tree for
//! [`jets_on_points`]) and a normal hint per point (used for the first frame
//! and for orientation).
//! Out: one [`PointCurvature`] per point, in input order.
//!
//! Per point `p`:
//! 1. a local frame `(t1, t2, n)` with `n` the first normal estimate (grid:
//!    the grid vertex normal; points: the PCA normal of the neighbourhood);
//! 2. neighbour offsets `q − p` in that frame, divided by the neighbourhood's
//!    in-plane radius `s` so the monomials are `O(1)` (conditioning);
//! 3. least squares for the height function `z = f(x, y) = Σ_{1≤i+j≤d} a_ij x^i y^j`
//!    (normal equations from 2-D moments on fixed-size stack arrays, Cholesky). The jet has
//!    no constant term: the samples lie on the design surface, so the surface
//!    passes through `p` exactly and one fewer unknown improves accuracy;
//! 4. optionally ([`JetOptions::refits`]) the fitted normal `(−f_x, −f_y, 1)/W`
//!    re-orients the frame and the fit is repeated (Cazals & Pouget's
//!    re-orientation pass; measured to gain little here, off by default);
//! 5. curvature from the fit with the full first and second fundamental
//!    forms of the graph `(x, y, f(x, y))`:
//!    `K = (f_xx f_yy − f_xy²) / (1 + f_x² + f_y²)²`, principal curvatures and
//!    directions as eigenpairs of the shape operator `I⁻¹ II`, mapped to 3-D.
//!
//! Sign convention: the normal is oriented like the hint; a principal
//! curvature is positive where the surface bends towards the normal (a sphere
//! with outward normals has `k1 = k2 = −1/R`, `mean = −1/R`, `gauss = 1/R²`).
//! A neighbourhood too degenerate for even a quadratic fit yields NaN
//! curvatures (and the hint as normal).
//!
//! Default: degree 4, 24 neighbours (the 5×5 window on grids). Measured
//! (tests/curvature.rs), max relative K error at interior vertices: sphere
//! 32×32 1.4e-5 (jittered 1.7e-5), 16×16 2.5e-4; pseudosphere 32×32 4.7e-4,
//! 16×16 3.1e-3; degree 3 errs ~50× more (16×16 sphere 1.4e-2). Cost ≈ 1.5 µs
//! per vertex on one core.

use crate::mesh::Grid;
use crate::Vec3;
use rayon::prelude::*;

/// Jet fitting parameters.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct JetOptions {
    /// Degree `d` of the fitted height function, 2..=4 (clamped into that
    /// range; lowered where a neighbourhood cannot determine it).
    pub degree: usize,
    /// Neighbourhood size. Points: the `k` nearest other points. Grids: the
    /// smallest square ring window `(2r+1)²` with at least `neighbours + 1`
    /// vertices (24 → the 2-ring, 5×5), shifted inwards at the boundary so every
    /// vertex gets a full window.
    pub neighbours: usize,
    /// Re-orientation passes: refit in the frame of the fitted normal
    /// (Cazals & Pouget). Because curvature is read with the full first and
    /// second fundamental forms of the graph, a tilted frame costs almost no
    /// accuracy (tests/curvature.rs: max K errors change by < 25%, either
    /// way), while each pass doubles the cost — so the default is 0.
    pub refits: usize,
}

impl Default for JetOptions {
    fn default() -> Self {
        JetOptions {
            degree: 4,
            neighbours: 24,
            refits: 0,
        }
    }
}

/// Differential quantities at one point (see the module doc for signs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointCurvature {
    /// Unit normal of the fitted surface, oriented like the hint.
    pub normal: Vec3,
    /// Maximal principal curvature.
    pub k1: f64,
    /// Minimal principal curvature, `k2 <= k1`.
    pub k2: f64,
    /// Unit principal direction of `k1` (tangent).
    pub d1: Vec3,
    /// Unit principal direction of `k2`; `(d1, d2, normal)` is right-handed.
    pub d2: Vec3,
    /// Gaussian curvature `K = k1·k2`.
    pub gauss: f64,
    /// Mean curvature `(k1 + k2)/2`.
    pub mean: f64,
}

impl PointCurvature {
    fn degenerate(hint: &Vec3) -> Self {
        let n = if hint.norm() > 0.0 {
            hint.normalize()
        } else {
            Vec3::z()
        };
        let (t1, t2) = tangent_basis(&n);
        PointCurvature {
            normal: n,
            k1: f64::NAN,
            k2: f64::NAN,
            d1: t1,
            d2: t2,
            gauss: f64::NAN,
            mean: f64::NAN,
        }
    }
}

/// Number of jet coefficients of degree `d` without the constant term.
pub const fn unknowns(d: usize) -> usize {
    (d + 1) * (d + 2) / 2 - 1
}

/// Jets on a structured quad grid, neighbourhoods from grid rings; normals
/// oriented like `g.vertex_normals()`. Parallel over vertices, output in
/// vertex order (deterministic).
pub fn jets_on_grid(g: &Grid, opts: &JetOptions) -> Vec<PointCurvature> {
    let all: Vec<usize> = (0..g.pts.len()).collect();
    jets_on_grid_at(g, opts, &all)
}

/// [`jets_on_grid`] at the grid vertices `at` only (in that order): e.g. the
/// one-sided jets of a panel's boundary, where its window lies inside.
pub fn jets_on_grid_at(g: &Grid, opts: &JetOptions, at: &[usize]) -> Vec<PointCurvature> {
    let hints = g.vertex_normals();
    let mut r = 1usize;
    while (2 * r + 1) * (2 * r + 1) < opts.neighbours + 1 {
        r += 1;
    }
    let wr = (2 * r + 1).min(g.rows);
    let wc = (2 * r + 1).min(g.cols);
    // A window of wr distinct rows cannot determine powers of degree ≥ wr.
    let degree = opts.degree.clamp(2, 4).min(wr.min(wc) - 1).max(1);
    at.par_iter()
        .with_min_len(64)
        .map_init(
            || Vec::with_capacity(wr * wc),
            |buf: &mut Vec<Vec3>, &k| {
                let (i, j) = (k / g.cols, k % g.cols);
                let i0 = i.saturating_sub(r).min(g.rows - wr);
                let j0 = j.saturating_sub(r).min(g.cols - wc);
                buf.clear();
                for ii in i0..i0 + wr {
                    for jj in j0..j0 + wc {
                        if (ii, jj) != (i, j) {
                            buf.push(g.at(ii, jj));
                        }
                    }
                }
                let hint = hints[k];
                jet_at(&g.pts[k], buf, &hint, &hint, degree, opts.refits)
            },
        )
        .collect()
}

/// Jets on a point sample: neighbourhood = the `opts.neighbours` nearest other
/// points (kiddo k-d tree), first normal = PCA of the neighbourhood oriented
/// like `normal_hints[i]`. Parallel, output in input order (deterministic).
///
/// Panics if `normal_hints.len() != points.len()`.
pub fn jets_on_points(
    points: &[Vec3],
    normal_hints: &[Vec3],
    opts: &JetOptions,
) -> Vec<PointCurvature> {
    assert_eq!(
        points.len(),
        normal_hints.len(),
        "one normal hint per point"
    );
    if points.is_empty() {
        return Vec::new();
    }
    let coords: Vec<[f64; 3]> = points.iter().map(|p| [p.x, p.y, p.z]).collect();
    let tree: kiddo::ImmutableKdTree<f64, 3> =
        kiddo::ImmutableKdTree::new_from_slice(&coords).expect("k-d tree over the sample points");
    let k = (opts.neighbours + 1).min(points.len());
    let kq = std::num::NonZeroUsize::new(k).expect("at least one point");
    let degree = opts.degree.clamp(2, 4);
    (0..points.len())
        .into_par_iter()
        .with_min_len(64)
        .map_init(
            || Vec::with_capacity(k),
            |buf: &mut Vec<Vec3>, i| {
                let found = tree
                    .query(&coords[i])
                    .nearest_n::<kiddo::SquaredEuclidean<f64>>(kq)
                    .execute();
                buf.clear();
                // The query point itself (and exact duplicates) carry no information.
                buf.extend(
                    found
                        .iter()
                        .map(|q| points[q.item as usize])
                        .filter(|q| *q != points[i]),
                );
                let n0 = pca_normal(&points[i], buf, &normal_hints[i]);
                jet_at(&points[i], buf, &n0, &normal_hints[i], degree, opts.refits)
            },
        )
        .collect()
}

/// Smallest-variance direction of the neighbourhood around `p`, oriented like
/// `hint` (the hint itself if the neighbourhood is degenerate).
fn pca_normal(p: &Vec3, nbrs: &[Vec3], hint: &Vec3) -> Vec3 {
    if nbrs.len() < 2 {
        return *hint;
    }
    let c = nbrs.iter().sum::<Vec3>() / nbrs.len() as f64;
    let mut cov = nalgebra::Matrix3::<f64>::zeros();
    for q in nbrs.iter().chain(std::iter::once(p)) {
        let d = q - c;
        cov += d * d.transpose();
    }
    // Bounded sweeps (the same epsilon as `SymmetricEigen::new`, so a
    // converging solve gives the same bits): a non-finite covariance would
    // otherwise loop forever.
    let Some(eig) =
        nalgebra::SymmetricEigen::try_new(cov, f64::EPSILON, crate::mesh::pca::MAX_SWEEPS)
    else {
        return *hint;
    };
    let imin = (0..3)
        .min_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]))
        .unwrap_or(2);
    let n: Vec3 = eig.eigenvectors.column(imin).into_owned();
    if !n.iter().all(|x| x.is_finite()) || n.norm() == 0.0 {
        return *hint;
    }
    if n.dot(hint) < 0.0 {
        -n
    } else {
        n
    }
}

/// A deterministic orthonormal tangent basis `(t1, t2)` with `t1 × t2 = n`.
fn tangent_basis(n: &Vec3) -> (Vec3, Vec3) {
    // The coordinate axis least aligned with n keeps the cross product well-sized.
    let a = if n.x.abs() <= n.y.abs() && n.x.abs() <= n.z.abs() {
        Vec3::x()
    } else if n.y.abs() <= n.z.abs() {
        Vec3::y()
    } else {
        Vec3::z()
    };
    let t1 = a.cross(n).normalize();
    let t2 = n.cross(&t1);
    (t1, t2)
}

/// First and second derivatives of the fitted height function at the origin
/// of its frame (in model units).
#[derive(Clone, Copy, Debug)]
struct Derivs {
    fx: f64,
    fy: f64,
    fxx: f64,
    fxy: f64,
    fyy: f64,
}

/// The jet pipeline at one point: fit, (re-orient and refit)×`refits`, read curvature.
fn jet_at(
    p: &Vec3,
    nbrs: &[Vec3],
    n0: &Vec3,
    hint: &Vec3,
    degree: usize,
    refits: usize,
) -> PointCurvature {
    let n0 = if n0.norm() > 0.0 && n0.iter().all(|x| x.is_finite()) {
        n0.normalize()
    } else {
        Vec3::z()
    };
    let mut frame = tangent_basis(&n0);
    let mut n = n0;
    let mut d = match fit_height(p, nbrs, &frame, &n, degree) {
        Some(d) => d,
        None => return PointCurvature::degenerate(hint),
    };
    for _ in 0..refits {
        let w = (1.0 + d.fx * d.fx + d.fy * d.fy).sqrt();
        let nn = ((n - frame.0 * d.fx - frame.1 * d.fy) / w).normalize();
        let (t1, t2) = tangent_basis(&nn);
        match fit_height(p, nbrs, &(t1, t2), &nn, degree) {
            Some(d2) => {
                frame = (t1, t2);
                n = nn;
                d = d2;
            }
            None => break,
        }
    }
    let mut pc = curvature_of_graph(&d, &frame, &n);
    if pc.normal.dot(hint) < 0.0 {
        // Flip the orientation: curvatures change sign, k1/k2 swap.
        pc = PointCurvature {
            normal: -pc.normal,
            k1: -pc.k2,
            k2: -pc.k1,
            d1: pc.d2,
            d2: Vec3::zeros(),
            gauss: pc.gauss,
            mean: -pc.mean,
        };
        pc.d2 = pc.normal.cross(&pc.d1);
    }
    pc
}

/// Least-squares height function of the highest degree ≤ `degree` whose
/// normal equations are well conditioned; `None` if not even a quadratic is.
fn fit_height(
    p: &Vec3,
    nbrs: &[Vec3],
    (t1, t2): &(Vec3, Vec3),
    n: &Vec3,
    degree: usize,
) -> Option<Derivs> {
    // Local coordinates on the stack for the common sizes.
    let mut local_small = [[0.0f64; 3]; 48];
    let mut local_big = Vec::new();
    let local: &mut [[f64; 3]] = if nbrs.len() <= local_small.len() {
        &mut local_small[..nbrs.len()]
    } else {
        local_big.resize(nbrs.len(), [0.0; 3]);
        &mut local_big[..]
    };
    let mut s = 0.0f64;
    for (l, q) in local.iter_mut().zip(nbrs) {
        let d = q - p;
        *l = [d.dot(t1), d.dot(t2), d.dot(n)];
        s = s.max(l[0].abs()).max(l[1].abs());
    }
    if !(s > 0.0 && s.is_finite()) {
        return None;
    }
    for l in local.iter_mut() {
        l[0] /= s;
        l[1] /= s;
        l[2] /= s;
    }
    let mut d = degree.min(4);
    while d >= 2 {
        let coef = match d {
            2 => solve_jet::<{ unknowns(2) }>(local),
            3 => solve_jet::<{ unknowns(3) }>(local),
            _ => solve_jet::<{ unknowns(4) }>(local),
        };
        if let Some(c) = coef {
            // Coefficients order: x, y, x², xy, y², ...; undo the scaling
            // z/s = f̃(x/s, y/s): first derivatives unchanged, second ÷ s.
            return Some(Derivs {
                fx: c[0],
                fy: c[1],
                fxx: 2.0 * c[2] / s,
                fxy: c[3] / s,
                fyy: 2.0 * c[4] / s,
            });
        }
        d -= 1;
    }
    None
}

/// Exponents `(i, j)` of the monomials `x^i y^j`, `1 ≤ i+j ≤ 4`, ordered by
/// total degree then by decreasing power of `x`; a jet of degree `d` uses the
/// first `unknowns(d)` of them.
const EXPONENTS: [(usize, usize); 14] = [
    (1, 0),
    (0, 1),
    (2, 0),
    (1, 1),
    (0, 2),
    (3, 0),
    (2, 1),
    (1, 2),
    (0, 3),
    (4, 0),
    (3, 1),
    (2, 2),
    (1, 3),
    (0, 4),
];

/// The degree whose jet has `n` coefficients.
const fn degree_of(n: usize) -> usize {
    let mut d = 1;
    while unknowns(d) < n {
        d += 1;
    }
    d
}

/// Least squares for the jet with `N = unknowns(d)` coefficients by its
/// normal equations `AᵀA a = Aᵀz`, solved by Cholesky. Returns the first- and
/// second-order coefficients `[x, y, x², xy, y²]`, or `None` if there are too
/// few points or the system is numerically rank deficient (pivot ratio below
/// 1e-7, i.e. cond(AᵀA) > 1e14).
///
/// `(AᵀA)_ab = Σ x^(ia+ib) y^(ja+jb)` depends only on the summed exponents, so
/// per point we accumulate the 2-D moments `Σ x^p y^q`, `p+q ≤ 2d` (42 for
/// d = 4) instead of all `N²` products — the fit's dominant cost.
fn solve_jet<const N: usize>(local: &[[f64; 3]]) -> Option<[f64; 5]> {
    let d = degree_of(N);
    if local.len() < N {
        return None;
    }
    // Powers x^p, y^p of a chunk of points, stored by power so that each
    // moment is a dot product over contiguous lanes (LANES independent
    // accumulators keep the loop pipelined; zero padding adds nothing).
    const M: usize = 9; // powers up to 8 = 2·4
    const CHUNK: usize = 32;
    const LANES: usize = 4;
    let mut mom = [[0.0f64; M]; M];
    let mut zmom = [0.0f64; N];
    for chunk in local.chunks(CHUNK) {
        let n = chunk.len().div_ceil(LANES) * LANES;
        let mut xp = [[0.0f64; CHUNK]; M];
        let mut yp = [[0.0f64; CHUNK]; M];
        let mut z = [0.0f64; CHUNK];
        let (mut x1, mut y1) = ([0.0f64; CHUNK], [0.0f64; CHUNK]);
        for (k, l) in chunk.iter().enumerate() {
            x1[k] = l[0];
            y1[k] = l[1];
            z[k] = l[2];
            xp[0][k] = 1.0;
            yp[0][k] = 1.0;
        }
        for e in 1..=2 * d {
            let (lo, hi) = xp.split_at_mut(e);
            for k in 0..CHUNK {
                hi[0][k] = lo[e - 1][k] * x1[k];
            }
            let (lo, hi) = yp.split_at_mut(e);
            for k in 0..CHUNK {
                hi[0][k] = lo[e - 1][k] * y1[k];
            }
        }
        for p in 0..=2 * d {
            for q in 0..=2 * d - p {
                if p + q >= 2 {
                    mom[p][q] += dot(&xp[p], &yp[q], n);
                }
            }
        }
        // z·x^i for i ≤ d, then Σ z x^i y^j as dot products with y^j.
        let mut zx = [[0.0f64; CHUNK]; 5];
        for i in 0..=d {
            for k in 0..CHUNK {
                zx[i][k] = z[k] * xp[i][k];
            }
        }
        for (a, &(i, j)) in EXPONENTS[..N].iter().enumerate() {
            zmom[a] += dot(&zx[i], &yp[j], n);
        }
    }
    let mut ata = [[0.0f64; N]; N];
    for (a, &(ia, ja)) in EXPONENTS[..N].iter().enumerate() {
        for (b, &(ib, jb)) in EXPONENTS[..N].iter().enumerate() {
            ata[a][b] = mom[ia + ib][ja + jb];
        }
    }
    let c = cholesky_solve(ata, zmom)?;
    let first = [c[0], c[1], c[2], c[3], c[4]];
    first.iter().all(|v| v.is_finite()).then_some(first)
}

/// `Σ_{k<n} a_k b_k` with `LANES` independent partial sums (`n` a multiple of
/// `LANES`): breaks the add latency chain and lets the compiler use SIMD.
#[inline(always)]
fn dot<const C: usize>(a: &[f64; C], b: &[f64; C], n: usize) -> f64 {
    const LANES: usize = 4;
    let mut acc = [0.0f64; LANES];
    for (ca, cb) in a[..n].chunks_exact(LANES).zip(b[..n].chunks_exact(LANES)) {
        for t in 0..LANES {
            acc[t] += ca[t] * cb[t];
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3])
}

/// Solves the symmetric positive definite `a x = b` in place by Cholesky
/// (`a = L Lᵀ`, lower triangle used); `None` if a pivot is not positive or
/// the pivots' ratio shows rank deficiency (`min/max < 1e-7`).
// Index loops mirror the textbook recurrence; `!(x > 0)` also rejects NaN.
#[allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]
fn cholesky_solve<const N: usize>(mut a: [[f64; N]; N], mut b: [f64; N]) -> Option<[f64; N]> {
    let mut hi = 0.0f64;
    let mut lo = f64::INFINITY;
    for j in 0..N {
        let mut djj = a[j][j];
        for k in 0..j {
            djj -= a[j][k] * a[j][k];
        }
        if !(djj > 0.0) {
            return None;
        }
        let ljj = djj.sqrt();
        hi = hi.max(ljj);
        lo = lo.min(ljj);
        a[j][j] = ljj;
        for i in j + 1..N {
            let mut s = a[i][j];
            for k in 0..j {
                s -= a[i][k] * a[j][k];
            }
            a[i][j] = s / ljj;
        }
    }
    if !(lo > 1e-7 * hi) {
        return None;
    }
    // L y = b, then Lᵀ x = y.
    for i in 0..N {
        let mut s = b[i];
        for k in 0..i {
            s -= a[i][k] * b[k];
        }
        b[i] = s / a[i][i];
    }
    for i in (0..N).rev() {
        let mut s = b[i];
        for k in i + 1..N {
            s -= a[k][i] * b[k];
        }
        b[i] = s / a[i][i];
    }
    Some(b)
}

/// Curvature of the graph `(x, y, f(x, y))` at the origin of the frame
/// `(t1, t2, n)`, from its first and second fundamental forms.
fn curvature_of_graph(d: &Derivs, (t1, t2): &(Vec3, Vec3), n: &Vec3) -> PointCurvature {
    let (fx, fy) = (d.fx, d.fy);
    let w2 = 1.0 + fx * fx + fy * fy;
    let w = w2.sqrt();
    // First form I = [[e, f], [f, g]], second form II = [[l, m], [m, nn]]
    // for the normal (−f_x, −f_y, 1)/W.
    let (e, f, g) = (1.0 + fx * fx, fx * fy, 1.0 + fy * fy);
    let (l, m, nn) = (d.fxx / w, d.fxy / w, d.fyy / w);
    let gauss = (d.fxx * d.fyy - d.fxy * d.fxy) / (w2 * w2);
    // I = RᵀR, R = [[r11, r12], [0, r22]]; B = R⁻ᵀ II R⁻¹ is symmetric with
    // the principal curvatures as eigenvalues.
    let r11 = e.sqrt();
    let r12 = f / r11;
    let r22 = (g - r12 * r12).sqrt();
    // R⁻¹ = [[1/r11, −r12/(r11 r22)], [0, 1/r22]]
    let ri = [[1.0 / r11, -r12 / (r11 * r22)], [0.0, 1.0 / r22]];
    // B = R⁻ᵀ II R⁻¹
    let ii = [[l, m], [m, nn]];
    let mut t = [[0.0; 2]; 2]; // II R⁻¹
    for a in 0..2 {
        for b in 0..2 {
            t[a][b] = ii[a][0] * ri[0][b] + ii[a][1] * ri[1][b];
        }
    }
    let mut bm = [[0.0; 2]; 2]; // R⁻ᵀ (II R⁻¹)
    for a in 0..2 {
        for b in 0..2 {
            bm[a][b] = ri[0][a] * t[0][b] + ri[1][a] * t[1][b];
        }
    }
    let (ba, bb, bc) = (bm[0][0], 0.5 * (bm[0][1] + bm[1][0]), bm[1][1]);
    let mid = 0.5 * (ba + bc);
    let rad = (0.25 * (ba - bc) * (ba - bc) + bb * bb).sqrt();
    let (k1, k2) = (mid + rad, mid - rad);
    let theta = 0.5 * (2.0 * bb).atan2(ba - bc);
    let u = [theta.cos(), theta.sin()];
    // Parameter-space direction v = R⁻¹u (unit in the metric I), then
    // the tangent v0·r_x + v1·r_y with r_x = (1,0,f_x), r_y = (0,1,f_y).
    let v = [ri[0][0] * u[0] + ri[0][1] * u[1], ri[1][1] * u[1]];
    let d1 = (t1 * v[0] + t2 * v[1] + n * (fx * v[0] + fy * v[1])).normalize();
    let normal = ((n - t1 * fx - t2 * fy) / w).normalize();
    let d2 = normal.cross(&d1);
    PointCurvature {
        normal,
        k1,
        k2,
        d1,
        d2,
        gauss,
        mean: 0.5 * (k1 + k2),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn graph_curvature_of_tilted_paraboloid() {
        // z = x² + 3y² + x (so f_x = 1 at the origin): K = 2·6/(1+1)² = 3.
        let d = Derivs {
            fx: 1.0,
            fy: 0.0,
            fxx: 2.0,
            fxy: 0.0,
            fyy: 6.0,
        };
        let pc = curvature_of_graph(&d, &(Vec3::x(), Vec3::y()), &Vec3::z());
        assert!((pc.gauss - 3.0).abs() < 1e-12);
        assert!((pc.k1 * pc.k2 - pc.gauss).abs() < 1e-12);
        // Along y: normal curvature II(y,y)/I(y,y) = (6/√2)/1.
        assert!((pc.k1 - 6.0 / 2f64.sqrt()).abs() < 1e-12, "{}", pc.k1);
        assert!((pc.d1.dot(&Vec3::y()).abs() - 1.0).abs() < 1e-12);
        assert!(pc.d1.dot(&pc.normal).abs() < 1e-12);
        assert!((pc.d1.cross(&pc.d2) - pc.normal).norm() < 1e-12);
    }

    #[test]
    fn unknown_counts() {
        assert_eq!(unknowns(2), 5);
        assert_eq!(unknowns(3), 9);
        assert_eq!(unknowns(4), 14);
    }
}
