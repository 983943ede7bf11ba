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
//! Dimension rule ([`estimate_dimension`]): with `ω_1..ω_m` ascending,
//! `dim 𝒦` is the smallest `k ∈ {1,2,3}` whose gap `ω_{k+1}/ω_k` is at least
//! `gap_ratio` (default 100 — "far below"); 0 when there is no such gap.
//! The *first* large gap is taken because true Killing fields sit at the
//! discretization-error level, while a surface close to constant curvature
//! also shows a second, milder step after three near-Killing fields. A
//! simply connected surface has `dim 𝒦 ∈ {0, 1, 3}`.
//!
//! Default weights (unit-sized grid): `λ_orth = 100`, `λ_fair = 1e-6`.
//! Tangent non-Killing fields then cost `≳ 1e-7` on 32×32 grids (their
//! strain, weighted by `λ_orth`), checkerboard modes — invisible to the face
//! tangency and to (4) — cost `≈ 15 λ_fair`, and the Killing fields of
//! spheres, pseudospheres and surfaces of revolution `~1e-12` (mostly their
//! discrete fairness `λ_fair wᵀMw`), a gap of 10⁴–10⁷.

use crate::isometry::ifield::{diagonal, dot, normal_matrix, sp_mul, SpdFactor};
use crate::isometry::terms::fair::FairTerm;
use crate::isometry::terms::orth::OrthTerm;
use crate::isometry::{Rows, Term, Weighted};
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
    /// Weight of the fairness form `M` (small; suppresses checkerboard modes
    /// that the face form of the tangency does not see).
    pub lambda_fair: f64,
    /// Number of smallest eigenpairs to compute (≥ 4 to see `dim 𝒦 = 3`).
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
            count: 6,
            gap_ratio: 100.0,
        }
    }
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
            Weighted::new(o.lambda_fair, &fair),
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
/// Residual tolerance of the scaled operator (eigenvalues in `(0, 1]`).
const KRYLOV_TOL: f64 = 1e-12;

/// The `count` smallest eigenpairs of a sparse symmetric positive
/// semidefinite matrix `a` (both triangles stored) by shift-invert
/// Krylov–Schur. `shift` is `σ > 0` (default `1e-10 ·` mean diagonal; it is
/// raised ×100 until `a + σI` factorizes). Eigenvalues are the Rayleigh
/// quotients of the returned vectors, clamped at 0.
pub fn smallest_eigenpairs(
    a: &SparseColMat<usize, f64>,
    count: usize,
    shift: Option<f64>,
) -> Result<Eigenpairs> {
    let n = a.nrows();
    let count = count.min(n);
    let max_dim = KRYLOV_MAX.max(2 * count);
    if n <= max_dim {
        return dense_smallest_eigenpairs(a, count);
    }
    let diag = diagonal(a);
    let mean_diag = diag.iter().sum::<f64>() / n as f64;
    let mut sigma = shift.unwrap_or(1e-10 * mean_diag).max(f64::MIN_POSITIVE);
    let factor = loop {
        let mut shifted = a.clone();
        crate::isometry::ifield::add_to_diagonal(&mut shifted, sigma)?;
        match SpdFactor::new(&shifted) {
            Ok(f) => break f,
            Err(_) if sigma < mean_diag => sigma *= 100.0,
            Err(e) => return Err(e),
        }
    };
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
        KRYLOV_TOL,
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

/// Consecutive ratios `ω_{k+1}/ω_k` (a zero `ω_k` gives `+∞`).
pub fn gap_ratios(values: &[f64]) -> Vec<f64> {
    values
        .windows(2)
        .map(|w| {
            if w[0] > 0.0 {
                w[1] / w[0]
            } else {
                f64::INFINITY
            }
        })
        .collect()
}

/// `dim 𝒦` from ascending eigenvalues: the smallest `k ≤ 3` whose gap
/// `ω_{k+1}/ω_k` reaches `gap_ratio`, else 0 (module docs).
pub fn estimate_dimension(values: &[f64], gap_ratio: f64) -> usize {
    gap_ratios(values)
        .iter()
        .take(3)
        .position(|&g| g >= gap_ratio)
        .map_or(0, |k| k + 1)
}

/// The result of [`killing_fields`].
#[derive(Clone, Debug)]
pub struct KillingFields {
    /// Smallest eigenvalues of `K` on the normalized grid, ascending.
    pub eigenvalues: Vec<f64>,
    /// `ω_{k+1}/ω_k`.
    pub gaps: Vec<f64>,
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
    let eig = smallest_eigenpairs(&k, o.count, None)?;
    let fields = eig
        .vectors
        .iter()
        .map(|v| v.chunks(3).map(|c| Vec3::new(c[0], c[1], c[2])).collect())
        .collect();
    Ok(KillingFields {
        gaps: gap_ratios(&eig.values),
        dimension: estimate_dimension(&eig.values, o.gap_ratio),
        eigenvalues: eig.values,
        fields,
    })
}

/// `killing.json`: the eigenvalues, the dimension estimate and the fields
/// (one `[x, y, z]` per vertex, in grid order).
#[derive(serde::Serialize, Debug)]
pub struct KillingJson {
    pub mesh: String,
    pub rows: usize,
    pub cols: usize,
    pub tangency: &'static str,
    pub lambda_orth: f64,
    pub lambda_fair: f64,
    pub gap_ratio: f64,
    pub eigenvalues: Vec<f64>,
    /// `ω_{k+1}/ω_k` (`null` where `ω_k = 0`).
    pub gaps: Vec<f64>,
    pub dimension: usize,
    pub fields: Vec<Vec<[f64; 3]>>,
}

impl KillingJson {
    pub fn new(mesh: &str, g: &Grid, o: &KillingOptions, k: &KillingFields) -> Self {
        KillingJson {
            mesh: mesh.to_string(),
            rows: g.rows,
            cols: g.cols,
            tangency: match o.tangency {
                Tangency::Face => "face",
                Tangency::Vertex => "vertex",
            },
            lambda_orth: o.lambda_orth,
            lambda_fair: o.lambda_fair,
            gap_ratio: o.gap_ratio,
            eigenvalues: k.eigenvalues.clone(),
            gaps: k.gaps.clone(),
            dimension: k.dimension,
            fields: k
                .fields
                .iter()
                .map(|f| f.iter().map(|w| [w.x, w.y, w.z]).collect())
                .collect(),
        }
    }
}

/// Write `dir/killing.json` ([`KillingJson`]) and `dir/killing.vtk` (the
/// grid with one point-vector array `killing_k` per field); returns both
/// paths. `dir` is created if missing.
pub fn write_outputs(
    dir: &std::path::Path,
    mesh: &str,
    g: &Grid,
    o: &KillingOptions,
    k: &KillingFields,
) -> Result<(std::path::PathBuf, std::path::PathBuf)> {
    let out_err = |path: &std::path::Path| {
        let path = path.to_path_buf();
        move |source| Error::Output { path, source }
    };
    std::fs::create_dir_all(dir).map_err(out_err(dir))?;
    let json_path = dir.join("killing.json");
    let text = serde_json::to_string_pretty(&KillingJson::new(mesh, g, o, k))
        .expect("plain data serializes");
    std::fs::write(&json_path, text).map_err(out_err(&json_path))?;
    let names: Vec<String> = (1..=k.fields.len())
        .map(|i| format!("killing_{i}"))
        .collect();
    let fields: Vec<(&str, &[Vec3])> = names
        .iter()
        .zip(&k.fields)
        .map(|(n, f)| (n.as_str(), f.as_slice()))
        .collect();
    let vtk_path = dir.join("killing.vtk");
    let title = format!(
        "isopanel near-Killing fields of {mesh}: dim estimate {}",
        k.dimension
    );
    crate::mesh::vtk::write_vtk_grid(&vtk_path, g, &title, &fields)?;
    Ok((json_path, vtk_path))
}
