//! Step 6 of §5.2.1: how planar, how rigid, how flexible and how far moved
//! a path `M_0 … M_T` of planar-quad meshes is (paper §5.2.1, Fig. 11;
//! Remark 5; `docs/flex.md`).
//!
//! In: grids of one size. Out: [`FlexMetrics`] and the single figures:
//! - planarity: per face the distance between the diagonal *lines*
//!   `v0v2`, `v1v3`, over the grid's mean edge (Fig. 11's measure);
//! - rigidity: the largest relative change `|d^k − d^0|/d^0` of the 6
//!   vertex distances of a face, over faces and `k ≥ 1`;
//! - flexibility: `σ₇/σ₁` of the Jacobian of (per face: the 6 distances and
//!   the volume `det/ē²`, both in length units). The 6 rigid motions are
//!   exact zeros, so a seventh (near) zero is an infinitesimal flex.
//!   Computed sparsely: `σ₁` by power iteration on `JᵀJ`, the smallest by
//!   block inverse iteration on `JᵀJ + μI` (`μ = 1e-10 σ₁²`, sparse
//!   Cholesky), then Rayleigh–Ritz by a dense SVD of the thin `J V` — the
//!   last step never squares `J`, so values near `ε σ₁` stay resolved;
//! - non-triviality: the Procrustes distance and the largest change of a
//!   dihedral angle between two positions;
//! - Voss residuals (Remark 5): at interior vertices `|ω₁−ω₃|`, `|ω₂−ω₄|`
//!   of the four face angles in cyclic order.

use faer::sparse::{SparseColMat, Triplet};
use nalgebra::{DMatrix, Point3};

use crate::flex::terms::{face_volume, grid_faces, FACE_PAIRS};
use crate::lsq::sparse::SpdFactor;
use crate::mesh::Grid;
use crate::registration::global::rigid_fit;
use crate::{Error, Result, Vec3};

/// The figures of a path (`metrics.json`).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct FlexMetrics {
    /// Mean over all faces of all positions of [`planarity`]'s measure.
    pub planarity_avg: f64,
    /// Largest over all faces of all positions.
    pub planarity_max: f64,
    /// [`rigidity_max`].
    pub rigidity_max: f64,
    /// [`sigma7_over_sigma1`] of `M_0`.
    pub sigma7_over_sigma1: f64,
    /// `T + 1`.
    pub positions: usize,
    /// [`procrustes_rel`] of `M_T` against `M_0`.
    pub procrustes_rel: f64,
    /// [`procrustes_rel`] of every `M_k` to `M_0`: a flexion moves step by
    /// step (about `k/T` of the last), a jump shows two rigid states.
    pub procrustes_path: Vec<f64>,
    /// The shortest edge of `M_0` over its mean edge: a net squeezed where
    /// the families nearly meet shows it.
    pub edge_min_rel: f64,
    /// [`dihedral_change_deg`] from `M_0` to `M_T`.
    pub dihedral_change_deg: f64,
    /// [`voss`] over the interior vertices of all positions.
    pub voss_avg_deg: f64,
    pub voss_max_deg: f64,
}

/// The smallest singular values of the flexibility Jacobian (ascending),
/// their right singular vectors (`3n` each) and the largest value `σ₁`.
#[derive(Clone, Debug)]
pub struct Singular {
    pub values: Vec<f64>,
    pub vectors: Vec<Vec<f64>>,
    pub sigma1: f64,
}

fn well_formed(g: &Grid) -> bool {
    g.rows >= 2 && g.cols >= 2 && g.pts.len() == g.rows * g.cols
}

fn finite(g: &Grid) -> bool {
    g.pts.iter().all(|p| p.iter().all(|c| c.is_finite()))
}

/// Mean edge length of a grid (0 for a malformed one).
pub fn mean_edge(g: &Grid) -> f64 {
    if !well_formed(g) {
        return 0.0;
    }
    let e = g.edges();
    e.iter()
        .map(|&(a, b)| (g.pts[a] - g.pts[b]).norm())
        .sum::<f64>()
        / e.len() as f64
}

/// The shortest edge of `g` over its mean edge (0 for a malformed grid).
pub fn edge_min_rel(g: &Grid) -> f64 {
    let mean = mean_edge(g);
    if !(mean > 0.0) {
        return 0.0;
    }
    let e = g.edges();
    e.iter()
        .map(|&(a, b)| (g.pts[a] - g.pts[b]).norm())
        .fold(f64::INFINITY, f64::min)
        / mean
}

/// Distance between the diagonal lines of face `f` (parallel lines: their
/// distance; both diagonals degenerate: the distance of `v0` to `v1`).
fn diagonal_distance(g: &Grid, f: [usize; 4]) -> f64 {
    let p = |q: usize| g.pts[f[q]];
    let (d1, d2, w) = (p(2) - p(0), p(3) - p(1), p(1) - p(0));
    let c = d1.cross(&d2);
    let cn = c.norm();
    if cn > 1e-14 * d1.norm() * d2.norm() && cn > 0.0 {
        return w.dot(&c).abs() / cn;
    }
    let d = if d1.norm() >= d2.norm() { d1 } else { d2 };
    if d.norm() > 0.0 {
        w.cross(&d).norm() / d.norm()
    } else {
        w.norm()
    }
}

/// Per face the distance between the diagonal lines over `g`'s mean edge;
/// `(avg, max)`. `(0, 0)` for a malformed grid; NaN if `g` is not finite.
pub fn planarity(g: &Grid) -> (f64, f64) {
    let (s, m, c) = planarity_sums(g);
    if c == 0 {
        return (0.0, 0.0);
    }
    (s / c as f64, m)
}

/// `(sum, max, count)` of the per-face planarity measure.
fn planarity_sums(g: &Grid) -> (f64, f64, usize) {
    if !well_formed(g) {
        return (0.0, 0.0, 0);
    }
    let e = mean_edge(g);
    let mut s = 0.0;
    let mut m = 0.0f64;
    let faces = g.faces();
    for f in &faces {
        let d = diagonal_distance(g, *f) / e;
        s += d;
        // NaN counts as the worst.
        m = if d.is_nan() { f64::NAN } else { m.max(d) };
        if m.is_nan() {
            return (f64::NAN, f64::NAN, faces.len());
        }
    }
    (s, m, faces.len())
}

fn same_shape(path: &[Grid]) -> bool {
    path.iter()
        .all(|g| well_formed(g) && g.rows == path[0].rows && g.cols == path[0].cols)
}

/// Largest over `k ≥ 1`, faces and their 6 vertex pairs of `|d^k − d^0|/d^0`.
/// 0 for fewer than two positions; infinite for grids of different sizes or
/// a zero distance in `M_0`; NaN for non-finite input.
pub fn rigidity_max(path: &[Grid]) -> f64 {
    if path.len() < 2 {
        return 0.0;
    }
    if !same_shape(path) {
        return f64::INFINITY;
    }
    let m0 = &path[0];
    let mut worst = 0.0f64;
    for f in m0.faces() {
        for &(a, b) in &FACE_PAIRS {
            let d0 = (m0.pts[f[a]] - m0.pts[f[b]]).norm();
            for g in &path[1..] {
                let dk = (g.pts[f[a]] - g.pts[f[b]]).norm();
                let r = (dk - d0).abs() / d0;
                if r.is_nan() {
                    return f64::NAN;
                }
                worst = worst.max(r);
            }
        }
    }
    worst
}

/// One Jacobian entry `(row, column, value)`.
pub type Entry = (usize, usize, f64);

/// The flexibility Jacobian at `g`: `(rows, entries)`,
/// 7 rows per face — the 6 distances `|v_a − v_b|`, then `det/ē²`.
pub fn flex_jacobian(g: &Grid) -> Result<(usize, Vec<Entry>)> {
    let bad = |m: &str| Error::input("flex mesh", m.to_string());
    if !well_formed(g) {
        return Err(bad("needs a grid of at least 2×2 vertices"));
    }
    if !finite(g) {
        return Err(bad("has non-finite vertices"));
    }
    let e = mean_edge(g);
    if e.is_nan() || e <= 0.0 {
        return Err(bad("has zero-size faces"));
    }
    let faces = grid_faces(g.rows, g.cols);
    let mut t = Vec::with_capacity(faces.len() * 60);
    let mut row = 0;
    for f in &faces {
        for &(a, b) in &FACE_PAIRS {
            let d = g.pts[f[a]] - g.pts[f[b]];
            let l = d.norm();
            if l.is_nan() || l <= 0.0 {
                return Err(bad(
                    "has a face with two coinciding vertices; remove degenerate faces",
                ));
            }
            for c in 0..3 {
                t.push((row, 3 * f[a] + c, d[c] / l));
                t.push((row, 3 * f[b] + c, -d[c] / l));
            }
            row += 1;
        }
        let (_, grad) = face_volume([0, 1, 2, 3].map(|q| g.pts[f[q]]));
        for (q, gq) in grad.iter().enumerate() {
            for c in 0..3 {
                t.push((row, 3 * f[q] + c, gq[c] / (e * e)));
            }
        }
        row += 1;
    }
    Ok((row, t))
}

/// A deterministic pseudo-random sequence in `[-1, 1)` (splitmix64).
fn noise(seed: u64, len: usize) -> Vec<f64> {
    let mut s = seed;
    (0..len)
        .map(|_| {
            s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = s;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        })
        .collect()
}

/// The `count` smallest singular values of [`flex_jacobian`] at `g`, with
/// right singular vectors, and `σ₁` (see the module docs for the method).
pub fn smallest_singular(g: &Grid, count: usize) -> Result<Singular> {
    let (m, entries) = flex_jacobian(g)?;
    let nv = 3 * g.vertex_count();
    if count == 0 || count > nv {
        return Err(Error::input(
            "flex mesh",
            format!("asked for {count} singular values of a Jacobian with {nv} columns"),
        ));
    }
    let trip: Vec<Triplet<usize, usize, f64>> = entries
        .iter()
        .map(|&(r, c, v)| Triplet::new(r, c, v))
        .collect();
    let j = SparseColMat::try_new_from_triplets(m, nv, &trip)
        .map_err(|e| Error::Numerical(format!("flex Jacobian: {e:?}")))?;
    let jv = |v: &[f64]| crate::lsq::sparse::sp_mul(&j, v);
    let jtv = |v: &[f64]| crate::lsq::sparse::sp_mul_t(&j, v);

    // σ₁: power iteration on JᵀJ (the Rayleigh quotient converges fast).
    let mut v = noise(1, nv);
    let mut sigma1_sq = 0.0;
    for _ in 0..300 {
        let nrm = v.iter().map(|a| a * a).sum::<f64>().sqrt();
        v.iter_mut().for_each(|a| *a /= nrm);
        let w = jtv(&jv(&v));
        let rq: f64 = w.iter().zip(&v).map(|(a, b)| a * b).sum();
        let done = (rq - sigma1_sq).abs() <= 1e-13 * rq;
        sigma1_sq = rq;
        v = w;
        if done {
            break;
        }
    }
    let sigma1 = sigma1_sq.sqrt();
    if !(sigma1 > 0.0 && sigma1.is_finite()) {
        return Err(Error::Numerical("flex Jacobian has no positive σ₁".into()));
    }

    // A = JᵀJ + μI as the normal matrix of [J; √μ I].
    let mu = 1e-10 * sigma1_sq;
    let mut trip2 = trip;
    trip2.extend((0..nv).map(|c| Triplet::new(m + c, c, mu.sqrt())));
    let ja = SparseColMat::try_new_from_triplets(m + nv, nv, &trip2)
        .map_err(|e| Error::Numerical(format!("flex Jacobian: {e:?}")))?;
    let jat = ja
        .as_ref()
        .transpose()
        .to_col_major()
        .map_err(|e| Error::Numerical(format!("flex Jacobian: {e:?}")))?;
    let a = faer::sparse::linalg::matmul::sparse_sparse_matmul(
        jat.as_ref(),
        ja.as_ref(),
        1.0,
        faer::Par::Seq,
    )
    .map_err(|e| Error::Numerical(format!("flex normal matrix: {e:?}")))?;
    let factor = SpdFactor::new(&a)?;

    // Block inverse iteration with Rayleigh–Ritz on J·V.
    let b = (count + 4).min(nv);
    let mut basis = DMatrix::from_column_slice(nv, b, &noise(7, nv * b));
    let mut last: Vec<f64> = Vec::new();
    let mut ritz = (Vec::new(), DMatrix::zeros(nv, b));
    for it in 0..200 {
        let mut buf: Vec<f64> = basis.as_slice().to_vec();
        factor.solve_mat_in_place(faer::MatMut::from_column_major_slice_mut(&mut buf, nv, b));
        basis = DMatrix::from_column_slice(nv, b, &buf).qr().q();
        if it % 3 != 2 {
            continue;
        }
        // At least b rows, so that the SVD has all b right vectors (a grid
        // with fewer rows than b has exact zeros there).
        let mut w = DMatrix::zeros(m.max(b), b);
        for c in 0..b {
            let col: Vec<f64> = basis.column(c).iter().copied().collect();
            w.column_mut(c).rows_mut(0, m).copy_from_slice(&jv(&col));
        }
        let svd = w.svd(false, true);
        let vt = svd
            .v_t
            .ok_or_else(|| Error::Numerical("flex Ritz SVD failed".into()))?;
        let mut idx: Vec<usize> = (0..b).collect();
        idx.sort_by(|&p, &q| svd.singular_values[p].total_cmp(&svd.singular_values[q]));
        let vals: Vec<f64> = idx.iter().map(|&p| svd.singular_values[p]).collect();
        let mut vecs = DMatrix::zeros(nv, b);
        for (c, &p) in idx.iter().enumerate() {
            vecs.column_mut(c)
                .copy_from(&(&basis * vt.row(p).transpose()));
        }
        let settled = last.len() == b
            && (0..count).all(|k| (vals[k] - last[k]).abs() <= 1e-9 * vals[k] + 1e-15 * sigma1);
        last = vals.clone();
        ritz = (vals, vecs);
        if settled {
            break;
        }
    }
    let (vals, vecs) = ritz;
    Ok(Singular {
        values: vals[..count].to_vec(),
        vectors: (0..count)
            .map(|c| vecs.column(c).iter().copied().collect())
            .collect(),
        sigma1,
    })
}

/// `σ₇/σ₁` of [`flex_jacobian`] at `g` (near 0: infinitesimally flexible).
pub fn sigma7_over_sigma1(g: &Grid) -> Result<f64> {
    let s = smallest_singular(g, 7)?;
    Ok(s.values[6] / s.sigma1)
}

/// RMS distance of `a` to `b` after the best rigid fit of `a` onto `b`, over
/// `a`'s bounding-box diagonal. Infinite for grids of different sizes.
pub fn procrustes_rel(a: &Grid, b: &Grid) -> f64 {
    if a.pts.len() != b.pts.len() || a.pts.is_empty() {
        return f64::INFINITY;
    }
    let iso = rigid_fit(&a.pts, &b.pts);
    let s: f64 = a
        .pts
        .iter()
        .zip(&b.pts)
        .map(|(p, q)| (iso.transform_point(&Point3::from(*p)).coords - q).norm_squared())
        .sum();
    (s / a.pts.len() as f64).sqrt() / a.bbox_diagonal()
}

/// Signed dihedral angles at the interior edges of `g`, in a fixed order.
fn dihedrals(g: &Grid) -> Vec<f64> {
    let mut out = Vec::new();
    let nf = |i: usize, j: usize| g.face_normal(g.face(i, j));
    let mut push = |n1: Vec3, n2: Vec3, e: Vec3| {
        let e = e.normalize();
        out.push(e.dot(&n1.cross(&n2)).atan2(n1.dot(&n2)));
    };
    // Edges along rows, between faces (i−1, j) and (i, j).
    for i in 1..g.rows - 1 {
        for j in 0..g.cols - 1 {
            push(nf(i - 1, j), nf(i, j), g.at(i, j + 1) - g.at(i, j));
        }
    }
    // Edges along columns, between faces (i, j−1) and (i, j).
    for i in 0..g.rows - 1 {
        for j in 1..g.cols - 1 {
            push(nf(i, j - 1), nf(i, j), g.at(i + 1, j) - g.at(i, j));
        }
    }
    out
}

/// Largest change, in degrees, of a dihedral angle at an interior edge from
/// `a` to `b` (0 without interior edges; infinite for different sizes).
pub fn dihedral_change_deg(a: &Grid, b: &Grid) -> f64 {
    if !well_formed(a) || !well_formed(b) || a.rows != b.rows || a.cols != b.cols {
        return f64::INFINITY;
    }
    let (da, db) = (dihedrals(a), dihedrals(b));
    let mut worst = 0.0f64;
    for (x, y) in da.iter().zip(&db) {
        let mut d = (y - x).abs();
        if d > std::f64::consts::PI {
            d = 2.0 * std::f64::consts::PI - d;
        }
        if d.is_nan() {
            return f64::NAN;
        }
        worst = worst.max(d);
    }
    worst.to_degrees()
}

/// `(sum, max, count)` of the Voss residuals of `g`.
fn voss_sums(g: &Grid) -> (f64, f64, usize) {
    if !well_formed(g) {
        return (0.0, 0.0, 0);
    }
    let angle = |a: Vec3, b: Vec3| a.angle(&b).to_degrees();
    let (mut s, mut m, mut c) = (0.0, 0.0f64, 0);
    for i in 1..g.rows.saturating_sub(1) {
        for j in 1..g.cols.saturating_sub(1) {
            let v = g.at(i, j);
            // Edges in cyclic order around the vertex.
            let e = [
                g.at(i + 1, j) - v,
                g.at(i, j + 1) - v,
                g.at(i - 1, j) - v,
                g.at(i, j - 1) - v,
            ];
            let w: Vec<f64> = (0..4).map(|k| angle(e[k], e[(k + 1) % 4])).collect();
            for d in [(w[0] - w[2]).abs(), (w[1] - w[3]).abs()] {
                s += d;
                m = if d.is_nan() || m.is_nan() {
                    f64::NAN
                } else {
                    m.max(d)
                };
                c += 1;
            }
        }
    }
    (s, m, c)
}

/// Remark 5's Voss residuals `|ω₁−ω₃|`, `|ω₂−ω₄|` over the interior
/// vertices, in degrees: `(avg, max)`; `(0, 0)` without interior vertices.
pub fn voss(g: &Grid) -> (f64, f64) {
    let (s, m, c) = voss_sums(g);
    if c == 0 {
        return (0.0, 0.0);
    }
    (s / c as f64, m)
}

/// All figures of a path `M_0 … M_T` (see [`FlexMetrics`]).
pub fn flex_metrics(path: &[Grid]) -> Result<FlexMetrics> {
    let bad = |m: &str| Error::input("flex path", m.to_string());
    if path.is_empty() {
        return Err(bad("has no positions"));
    }
    if !same_shape(path) {
        return Err(bad(
            "positions must be grids of one size, at least 2×2 vertices",
        ));
    }
    if !path.iter().all(finite) {
        return Err(bad("has non-finite vertices"));
    }
    let (mut ps, mut pm, mut pc) = (0.0, 0.0f64, 0);
    let (mut vs, mut vm, mut vc) = (0.0, 0.0f64, 0);
    for g in path {
        let (s, m, c) = planarity_sums(g);
        ps += s;
        pm = pm.max(m);
        pc += c;
        let (s, m, c) = voss_sums(g);
        vs += s;
        vm = vm.max(m);
        vc += c;
    }
    let last = &path[path.len() - 1];
    Ok(FlexMetrics {
        planarity_avg: ps / pc.max(1) as f64,
        planarity_max: pm,
        rigidity_max: rigidity_max(path),
        sigma7_over_sigma1: sigma7_over_sigma1(&path[0])?,
        positions: path.len(),
        procrustes_rel: procrustes_rel(&path[0], last),
        procrustes_path: path.iter().map(|g| procrustes_rel(&path[0], g)).collect(),
        edge_min_rel: edge_min_rel(&path[0]),
        dihedral_change_deg: dihedral_change_deg(&path[0], last),
        voss_avg_deg: vs / vc.max(1) as f64,
        voss_max_deg: vm,
    })
}
