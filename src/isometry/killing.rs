//! Near-Killing vector fields of a quad grid and the dimension of the
//! Killing space (paper §3.2.2–3.2.3, equation (7)).
//!
//! In: a grid `M` and [`KillingOptions`]. Out: the smallest eigenvalues
//! `ω_1 ≤ ω_2 ≤ …` of
//!
//! ```text
//! K = E_tang + λ_orth CᵀC + λ_fair M        (sparse, symmetric PSD, 3|V|×3|V|)
//! ```
//!
//! with their unit eigenvectors (the near-Killing fields, `E_Killing(w) = ω`
//! for `‖w‖ = 1`), and an estimate of `dim 𝒦` from the gap between small and
//! large eigenvalues.
//!
//! - `E_tang` is the face form of Remark 4 by default,
//!   `Σ_f ⟨w_p+w_q+w_r+w_s, n_f⟩²`, `n_f ∥ (v2−v0)×(v3−v1)`; the vertex form
//!   `Σ_i ⟨w_i, n_i⟩²` (the paper's `nnᵀ`) is an option ([`Tangency`]).
//! - `CᵀC` is the orthogonality form (6) ([`OrthTerm`]), `M` the fairness
//!   form (3) ([`FairTerm`]); `K` is assembled by [`normal_matrix`] from the
//!   three linear terms.
//! - Eigenpairs by shift-invert: sparse Cholesky of `K + σI` (sequential)
//!   wrapped as a faer `LinOp`, whose largest eigenvalues `μ` faer's
//!   Krylov–Schur (`partial_self_adjoint_eigen`) finds; `ω = 1/μ − σ`,
//!   reported as the Rayleigh quotient `wᵀKw` of the converged vector.
//!   Dense `self_adjoint_eigen` ([`dense_smallest_eigenpairs`]) is a test
//!   oracle and the fallback for matrices too small for Krylov–Schur.
//!
//! The grid is normalized (centred, bounding-box diagonal 1) first, so the
//! weights and eigenvalues do not depend on model units.
//!
//! Dimension rule ([`estimate_dimension`]): with `ω_1..ω_m` ascending and
//! raised to the rounding floor `1e-14 · max diag K` (exact zeros — a
//! translation along a cylinder — must not fake a gap), `dim 𝒦 = 3` if
//! `ω_4/ω_3 ≥ gap_ratio` (default 100, "far below"), else 1 if
//! `ω_2/ω_1 ≥ gap_ratio`, else 2 if `ω_3/ω_2 ≥ gap_ratio`, else 0. The gap
//! after the third eigenvalue is checked first because a simply connected
//! surface has `dim 𝒦 ∈ {0, 1, 3}` and the three Killing fields of a
//! constant-curvature piece are resolved with very different accuracy (an
//! exact rigid motion can be exactly 0, intrinsic ones carry discretization
//! error), so large gaps *inside* that cluster are expected.
//!
//! Default weights (unit-sized grid): `λ_orth = 100`, `λ_fair = 1e-6` at
//! 32×32 resolution, scaled by `(h/h₃₂)⁴` ([`effective_lambda_fair`]) so
//! that the gaps do not depend on the resolution. On 32×32 grids tangent
//! non-Killing fields then cost `≳ 1e-7` (their strain, weighted by
//! `λ_orth`), checkerboard modes — invisible to the face tangency and to
//! (4) — cost `≈ 10 λ_fair`, and the Killing fields of spheres,
//! pseudospheres and surfaces of revolution `~1e-12` (mostly their discrete
//! fairness `λ_fair wᵀMw`): gaps of 10⁴–10⁷. Surfaces close to constant
//! curvature at the scale of the piece (e.g. a gently curved roof
//! normalized to unit size) show near-Killing fields with smaller gaps.

use crate::isometry::terms::fair::FairTerm;
use crate::isometry::terms::orth::OrthTerm;
use crate::lsq::ordering::grid_nested_dissection;
use crate::lsq::sparse::{add_to_diagonal, diagonal, dot, normal_matrix, sp_mul, SpdFactor};
use crate::lsq::{Rows, Term, Weighted};
use crate::mesh::Grid;
use crate::{Error, Result, Vec3};
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::matrix_free::eigen::{
    partial_self_adjoint_eigen, partial_self_adjoint_eigen_scratch, PartialEigenParams,
};
use faer::matrix_free::LinOp;
use faer::sparse::SparseColMat;
use faer::{Col, Mat, MatMut, MatRef, Par, Side};

/// Which discretization of "w is tangent" enters `K`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tangency {
    /// Remark 4: `Σ_f ⟨w_p+w_q+w_r+w_s, n_f⟩²` with the inscribed
    /// parallelogram's normal — no normal estimation, far more accurate.
    Face,
    /// `Σ_i ⟨w_i, n_i⟩²` with the grid's vertex normals — the paper's `nnᵀ`.
    Vertex,
}

/// Tangency energy as a linear term (one residual per face or per vertex).
#[derive(Clone, Debug)]
pub struct TangencyTerm {
    kind: Tangency,
    faces: Vec<[usize; 4]>,
    /// One unit normal per face (`Face`) or per vertex (`Vertex`).
    normals: Vec<Vec3>,
    offset: usize,
}

impl TangencyTerm {
    pub fn new(g: &Grid, kind: Tangency, offset: usize) -> Self {
        let faces = g.faces();
        let normals = match kind {
            Tangency::Face => faces.iter().map(|&f| g.face_normal(f)).collect(),
            Tangency::Vertex => g.vertex_normals(),
        };
        TangencyTerm {
            kind,
            faces,
            normals,
            offset,
        }
    }
}

impl Term for TangencyTerm {
    fn name(&self) -> &str {
        "tang"
    }

    fn eval(&self, x: &[f64], out: &mut Rows) {
        let var = |k: usize, c: usize| self.offset + 3 * k + c;
        match self.kind {
            Tangency::Face => {
                let mut e = [(0usize, 0.0f64); 12];
                for (f, n) in self.faces.iter().zip(&self.normals) {
                    let mut r = 0.0;
                    for (a, &v) in f.iter().enumerate() {
                        for c in 0..3 {
                            e[3 * a + c] = (var(v, c), n[c]);
                            r += n[c] * x[var(v, c)];
                        }
                    }
                    out.push(r, &e);
                }
            }
            Tangency::Vertex => {
                for (v, n) in self.normals.iter().enumerate() {
                    let e = [(var(v, 0), n.x), (var(v, 1), n.y), (var(v, 2), n.z)];
                    let r = e.iter().map(|&(i, a)| a * x[i]).sum();
                    out.push(r, &e);
                }
            }
        }
    }
}

/// Weights and eigen-solver settings for (7).
#[derive(Clone, Debug)]
pub struct KillingOptions {
    pub tangency: Tangency,
    /// Weight of the orthogonality form `CᵀC` (tangency has weight 1).
    pub lambda_orth: f64,
    /// Weight of the fairness form `M` at the resolution of a 32×32 unit
    /// grid (small; suppresses the checkerboard modes that the face form of
    /// the tangency does not see); scaled by [`effective_lambda_fair`].
    pub lambda_fair: f64,
    /// Number of smallest eigenpairs to compute (≥ 4 to see `dim 𝒦 = 3`).
    /// The default 4 is what the dimension rule reads; beyond it the
    /// eigenvalues sit in a dense cluster (checkerboard and strain modes)
    /// that costs many Krylov restarts on large grids.
    pub count: usize,
    /// Smallest gap `ω_{k+1}/ω_k` that counts as "far below".
    pub gap_ratio: f64,
}

impl Default for KillingOptions {
    fn default() -> Self {
        KillingOptions {
            tangency: Tangency::Face,
            lambda_orth: 100.0,
            lambda_fair: 1e-6,
            count: 4,
            gap_ratio: 100.0,
        }
    }
}

/// Mean edge length of a unit-diagonal square 32×32 grid: the resolution at
/// which `lambda_fair` is given.
const H_REF: f64 = std::f64::consts::FRAC_1_SQRT_2 / 31.0;

/// The fairness weight actually used on `g`: `λ_fair (h/h₃₂)⁴` with `h` the
/// mean edge length. Smooth fields have `E_orth, E_fair ∝ h⁴` (unit norm),
/// checkerboard modes `E_fair = O(1)`; scaling keeps their ratio, and so the
/// eigenvalue gaps, independent of the resolution.
pub fn effective_lambda_fair(g: &Grid, lambda_fair: f64) -> f64 {
    let e = g.edges();
    let h = e
        .iter()
        .map(|&(a, b)| (g.pts[a] - g.pts[b]).norm())
        .sum::<f64>()
        / e.len() as f64;
    lambda_fair * (h / H_REF).powi(4)
}

/// The matrix `K` of (7) on grid `g` as given (not normalized here).
pub fn killing_matrix(g: &Grid, o: &KillingOptions) -> SparseColMat<usize, f64> {
    let n = 3 * g.vertex_count();
    let tang = TangencyTerm::new(g, o.tangency, 0);
    let orth = OrthTerm::new(g, 0, None);
    let fair = FairTerm::new(g.rows, g.cols, 0);
    normal_matrix(
        &[
            Weighted::new(1.0, &tang),
            Weighted::new(o.lambda_orth, &orth),
            Weighted::new(effective_lambda_fair(g, o.lambda_fair), &fair),
        ],
        n,
    )
}

/// Eigenpairs in ascending order of eigenvalue; vectors have unit norm.
#[derive(Clone, Debug)]
pub struct Eigenpairs {
    pub values: Vec<f64>,
    pub vectors: Vec<Vec<f64>>,
}

/// `σ (A + σI)⁻¹` as a linear operator: eigenvalues `σ/(ω+σ) ∈ (0, 1]`, so
/// the Krylov–Schur tolerance is relative.
#[derive(Debug)]
struct ShiftInvert {
    factor: SpdFactor,
    sigma: f64,
}

impl LinOp<f64> for ShiftInvert {
    fn apply_scratch(&self, _rhs_ncols: usize, _par: Par) -> StackReq {
        StackReq::EMPTY
    }
    fn nrows(&self) -> usize {
        self.factor.dim()
    }
    fn ncols(&self) -> usize {
        self.factor.dim()
    }
    fn apply(&self, out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, _par: Par, _stack: &mut MemStack) {
        let mut out = out;
        out.copy_from(rhs);
        self.factor.solve_mat_in_place(out.as_mut());
        for j in 0..out.ncols() {
            for i in 0..out.nrows() {
                out[(i, j)] *= self.sigma;
            }
        }
    }
    fn conj_apply(
        &self,
        out: MatMut<'_, f64>,
        rhs: MatRef<'_, f64>,
        par: Par,
        stack: &mut MemStack,
    ) {
        self.apply(out, rhs, par, stack)
    }
}

/// Krylov–Schur subspace bounds: faer needs `max_dim < n`.
const KRYLOV_MIN: usize = 32;
const KRYLOV_MAX: usize = 64;
/// Smallest residual tolerance of the scaled operator (eigenvalues in
/// `(0, 1]`).
const KRYLOV_TOL: f64 = 1e-10;
/// Default shift relative to the mean diagonal of `a`.
const SHIFT: f64 = 1e-8;
/// The residual a sequential Cholesky solve can reach on the scaled
/// operator is about `eps·‖a‖/σ` (backward error `eps·‖a‖`, amplified by
/// `1/σ` along the wanted eigenvectors); the tolerance stays this factor
/// above it, or Krylov–Schur restarts forever on rounding noise.
const ROUNDING_MARGIN: f64 = 100.0;

/// The `count` smallest eigenpairs of a sparse symmetric positive
/// semidefinite matrix `a` (both triangles stored) by shift-invert
/// Krylov–Schur. `shift` is `σ > 0` (default `1e-8 ·` mean diagonal; it is
/// raised ×100 until `a + σI` factorizes); the residual tolerance is
/// `max(1e-10, 100·eps·‖a‖₁/σ)`. Eigenvalues are the Rayleigh quotients of
/// the returned vectors, clamped at 0.
pub fn smallest_eigenpairs(
    a: &SparseColMat<usize, f64>,
    count: usize,
    shift: Option<f64>,
) -> Result<Eigenpairs> {
    smallest_eigenpairs_ordered(a, count, shift, None)
}

/// [`smallest_eigenpairs`] with the Cholesky factorization eliminating the
/// variables in `order` (see [`SpdFactor::with_order`]; `None`: AMD).
pub fn smallest_eigenpairs_ordered(
    a: &SparseColMat<usize, f64>,
    count: usize,
    shift: Option<f64>,
    order: Option<&[usize]>,
) -> Result<Eigenpairs> {
    let n = a.nrows();
    let count = count.min(n);
    let max_dim = KRYLOV_MAX.max(2 * count);
    if n <= max_dim {
        return dense_smallest_eigenpairs(a, count);
    }
    let diag = diagonal(a);
    let mean_diag = diag.iter().sum::<f64>() / n as f64;
    let mut sigma = shift.unwrap_or(SHIFT * mean_diag).max(f64::MIN_POSITIVE);
    let factor = loop {
        let mut shifted = a.clone();
        add_to_diagonal(&mut shifted, sigma)?;
        match SpdFactor::with_order(&shifted, order) {
            Ok(f) => break f,
            Err(_) if sigma < mean_diag => sigma *= 100.0,
            Err(e) => return Err(e),
        }
    };
    let tol = KRYLOV_TOL.max(ROUNDING_MARGIN * f64::EPSILON * max_abs_col_sum(a) / sigma);
    let op = ShiftInvert { factor, sigma };
    let params = PartialEigenParams {
        min_dim: KRYLOV_MIN.max(count + 8).min(max_dim - 1),
        max_dim,
        max_restarts: 1000,
        ..Default::default()
    };
    // deterministic start vector with components in every direction
    let v0 = Col::<f64>::from_fn(n, |i| 1.0 + 0.5 * ((i as f64) * 0.7548776662).sin());
    let mut vecs = Mat::<f64>::zeros(n, count);
    let mut mus = vec![0.0; count];
    let mut mem = MemBuffer::new(partial_self_adjoint_eigen_scratch(
        &op,
        count,
        Par::Seq,
        params,
    ));
    let info = partial_self_adjoint_eigen(
        vecs.as_mut(),
        &mut mus,
        &op,
        v0.as_ref(),
        tol,
        Par::Seq,
        MemStack::new(&mut mem),
        params,
    );
    if info.n_converged_eigen < count {
        return Err(Error::Numerical(format!(
            "shift-invert Krylov–Schur converged {} of {count} eigenpairs",
            info.n_converged_eigen
        )));
    }
    let vectors: Vec<Vec<f64>> = (0..count)
        .map(|j| (0..n).map(|i| vecs[(i, j)]).collect())
        .collect();
    Ok(rayleigh_sorted(a, vectors))
}

/// `‖a‖₁`, the largest absolute column sum (a bound on `‖a‖₂` for symmetric `a`).
fn max_abs_col_sum(a: &SparseColMat<usize, f64>) -> f64 {
    let a = a.as_ref();
    let (cp, v) = (a.symbolic().col_ptr(), a.val());
    (0..a.ncols())
        .map(|j| v[cp[j]..cp[j + 1]].iter().map(|x| x.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// Dense oracle: the `count` smallest eigenpairs by faer's dense
/// self-adjoint eigendecomposition (`a` converted to dense; small `a` only).
pub fn dense_smallest_eigenpairs(a: &SparseColMat<usize, f64>, count: usize) -> Result<Eigenpairs> {
    let d = a.as_ref().to_dense();
    let evd = d
        .self_adjoint_eigen(Side::Lower)
        .map_err(|e| Error::Numerical(format!("dense eigendecomposition: {e:?}")))?;
    let u = evd.U();
    let n = a.nrows();
    let vectors = (0..count.min(n))
        .map(|j| (0..n).map(|i| u[(i, j)]).collect())
        .collect();
    Ok(rayleigh_sorted(a, vectors))
}

/// Normalize, sign-fix (largest component positive), take Rayleigh quotients
/// and sort ascending.
fn rayleigh_sorted(a: &SparseColMat<usize, f64>, vectors: Vec<Vec<f64>>) -> Eigenpairs {
    let mut pairs: Vec<(f64, Vec<f64>)> = vectors
        .into_iter()
        .map(|mut v| {
            let nrm = dot(&v, &v).sqrt();
            let big = v
                .iter()
                .fold(0.0f64, |m, &x| if x.abs() > m.abs() { x } else { m });
            let s = if big < 0.0 { -1.0 / nrm } else { 1.0 / nrm };
            v.iter_mut().for_each(|x| *x *= s);
            let w = dot(&v, &sp_mul(a, &v)).max(0.0);
            (w, v)
        })
        .collect();
    pairs.sort_by(|p, q| p.0.total_cmp(&q.0));
    let (values, vectors) = pairs.into_iter().unzip();
    Eigenpairs { values, vectors }
}

/// Eigenvalues below `NOISE · max diag K` are rounding noise of the
/// Rayleigh quotients (exact Killing fields, e.g. a translation along a
/// cylinder, give exactly 0); gaps are measured from that floor.
const NOISE: f64 = 1e-14;

/// Consecutive ratios `max(ω_{k+1}, floor) / max(ω_k, floor)`.
pub fn gap_ratios(values: &[f64], floor: f64) -> Vec<f64> {
    let f = floor.max(f64::MIN_POSITIVE);
    values
        .windows(2)
        .map(|w| w[1].max(f) / w[0].max(f))
        .collect()
}

/// `dim 𝒦` from ascending eigenvalues (module docs): 3 if the gap after
/// `ω_3` reaches `gap_ratio`, else 1 if the gap after `ω_1` does, else 2 if
/// the gap after `ω_2` does, else 0. Gaps as in [`gap_ratios`].
pub fn estimate_dimension(values: &[f64], gap_ratio: f64, floor: f64) -> usize {
    let r = gap_ratios(values, floor);
    let big = |k: usize| r.get(k - 1).is_some_and(|&g| g >= gap_ratio);
    [3, 1, 2].into_iter().find(|&k| big(k)).unwrap_or(0)
}

/// The result of [`killing_fields`].
#[derive(Clone, Debug)]
pub struct KillingFields {
    /// Smallest eigenvalues of `K` on the normalized grid, ascending.
    pub eigenvalues: Vec<f64>,
    /// `ω_{k+1}/ω_k`, both raised to `noise_floor`.
    pub gaps: Vec<f64>,
    /// Rounding level of the eigenvalues, `1e-14 · max diag K`.
    pub noise_floor: f64,
    /// Estimated `dim 𝒦` ([`estimate_dimension`]).
    pub dimension: usize,
    /// The eigenvectors as one vector per vertex, `Σ_i |w_i|² = 1`
    /// (dimensionless directions; a Killing field is defined up to scale).
    pub fields: Vec<Vec<Vec3>>,
}

/// Near-Killing fields of `g` (normalized internally) with the dimension
/// estimate.
pub fn killing_fields(g: &Grid, o: &KillingOptions) -> Result<KillingFields> {
    if o.count < 2 {
        return Err(Error::Usage(
            "killing: at least 2 eigenpairs are needed to see a gap".into(),
        ));
    }
    let gn = g.normalized(&g.normalization());
    let k = killing_matrix(&gn, o);
    // nested dissection of the grid (separators 2 lines wide: fairness
    // couples vertices two apart): far less fill than AMD on large grids
    let order: Vec<usize> = grid_nested_dissection(g.rows, g.cols, 2)
        .into_iter()
        .flat_map(|v| [3 * v, 3 * v + 1, 3 * v + 2])
        .collect();
    let eig = smallest_eigenpairs_ordered(&k, o.count, None, Some(&order))?;
    let noise_floor = NOISE * diagonal(&k).into_iter().fold(0.0, f64::max);
    let fields = eig
        .vectors
        .iter()
        .map(|v| v.chunks(3).map(|c| Vec3::new(c[0], c[1], c[2])).collect())
        .collect();
    Ok(KillingFields {
        gaps: gap_ratios(&eig.values, noise_floor),
        dimension: estimate_dimension(&eig.values, o.gap_ratio, noise_floor),
        noise_floor,
        eigenvalues: eig.values,
        fields,
    })
}
