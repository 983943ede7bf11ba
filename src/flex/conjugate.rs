//! Conjugate directions common to Φ and Φ′, and the extremal ratios of
//! normal curvatures (paper §5.2.1 and Remark 6; `docs/flex.md`, step 2).
//!
//! In: the fundamental forms of Φ and Φ′ at the same parameters
//! ([`crate::curvature::forms`]). Out, per vertex, a [`Conjugate`]: the roots
//! λ₁ ≤ λ₂ of `det(II′ − λ II) = 0`, i.e. `aλ² − bλ + c = 0` with
//! `a = det II`, `b = II₁₁II′₂₂ + II₂₂II′₁₁ − 2II₁₂II′₁₂`, `c = det II′`;
//! the directions `ξ_k ∈ ker(II′ − λ_k II)`, unit in the first form; the
//! confidence `|λ₂ − λ₁|`; and a [`Flag`] saying whether the pair can be
//! trusted.
//!
//! λ₁, λ₂ are the stationary values of `II′(ξ,ξ)/II(ξ,ξ)` (Remark 6) and the
//! two directions are conjugate for both II and II′. An isometry keeps K, so
//! `λ₁λ₂ = c/a = K′/K = 1` is a check.
//!
//! Numerics: where II (or II′) is definite, which is every K > 0 vertex, the
//! pencil is reduced by the Cholesky factor of that form to a symmetric 2 × 2
//! eigenproblem — real roots and orthogonal eigenvectors by construction,
//! stable at a double root (the rigid-motion case) where `b² − 4ac`
//! cancels. Only where both forms are indefinite (K < 0) the quadratic is
//! solved, by the cancellation-free pair `q = (b + sign(b)√(b²−4ac))/2`,
//! `λ = q/a, c/q`, and each direction is the kernel of the singular 2 × 2
//! `II′ − λ II` read off its larger row.

// `!(x > t)` throughout: a NaN fails every such test, as it should.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use crate::curvature::forms::{grid_forms, Forms};
use crate::mesh::Grid;
use crate::{Error, Result, Vec3};
use std::path::Path;

/// Why a vertex's ratio is or is not to be trusted.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Flag {
    Reliable,
    /// K < 0 on Φ or Φ′: near the asymptotic directions `II(ξ,ξ) → 0` the
    /// ratio is unbounded, so the extremal values are not extremes of a
    /// bounded quantity (λ and the directions are still reported).
    NegativeCurvature,
    /// `II′ ∝ II`: `|λ₂ − λ₁|` is too small for the directions to mean
    /// anything (a rigid motion, or no bending at that vertex).
    Uninformative,
    /// `b² < 4ac`: no real conjugate directions common to both (K < 0 only).
    Complex,
    /// Non-finite or degenerate forms: a flat or parabolic point (one
    /// principal curvature ~ 0, the ratio along it is 0/0), or a first form
    /// that is not positive definite.
    Degenerate,
}

impl Flag {
    /// The name used in `ratio.json`'s `reason`.
    pub fn name(self) -> &'static str {
        match self {
            Flag::Reliable => "reliable",
            Flag::NegativeCurvature => "negative-curvature",
            Flag::Uninformative => "uninformative",
            Flag::Complex => "complex",
            Flag::Degenerate => "degenerate",
        }
    }
}

/// The conjugate pair at one vertex.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Conjugate {
    /// λ₁ ≤ λ₂ (NaN where Complex or Degenerate).
    pub lambda: [f64; 2],
    /// `(du, dv)` of the family of λ₁ and of λ₂, unit in Φ's first form
    /// (NaN where Complex or Degenerate).
    pub dirs: [[f64; 2]; 2],
    /// `|λ₂ − λ₁|` (0 where undefined).
    pub confidence: f64,
    pub flag: Flag,
}

impl Conjugate {
    pub fn unreliable(&self) -> bool {
        self.flag != Flag::Reliable
    }

    fn undefined(flag: Flag) -> Self {
        Conjugate {
            lambda: [f64::NAN; 2],
            dirs: [[f64::NAN; 2]; 2],
            confidence: 0.0,
            flag,
        }
    }
}

/// Relative gap `|λ₂ − λ₁| / √|λ₁λ₂|` at or below which the directions are
/// uninformative. Why 1e-2: a direction of a near-double root moves by about
/// ε/gap radians for a relative error ε of II′ against II, and ε is 1e-4 (the
/// forms' O(h²) error on 30–60 vertices a side) to 1e-3 (a bending solved to
/// engineering accuracy); a gap of 1e-2 bounds the direction error to
/// 0.6°–6°, beyond which the families are noise. A rigid motion gives ~1e-12.
pub const UNINFORMATIVE_GAP: f64 = 1e-2;

/// `|det II| ≤ PARABOLIC·‖II‖²` is a parabolic point: the smaller principal
/// curvature is below 1e-4 of the larger, the size of the forms'
/// discretization error, so the ratio along it is 0/0 in practice.
pub const PARABOLIC: f64 = 1e-4;

/// A vertex whose largest normal curvature times the grid's diagonal is
/// below this is flat: its second form is rounding noise.
pub const FLAT: f64 = 1e-6;

type M2 = [[f64; 2]; 2];

fn det(m: &M2) -> f64 {
    m[0][0] * m[1][1] - m[0][1] * m[1][0]
}

fn fro2(m: &M2) -> f64 {
    m.iter().flatten().map(|x| x * x).sum()
}

fn quad_form(m: &M2, x: [f64; 2]) -> f64 {
    m[0][0] * x[0] * x[0] + (m[0][1] + m[1][0]) * x[0] * x[1] + m[1][1] * x[1] * x[1]
}

/// Symmetric part, so a slightly asymmetric input cannot bias the roots.
fn sym(m: &M2) -> M2 {
    let o = 0.5 * (m[0][1] + m[1][0]);
    [[m[0][0], o], [o, m[1][1]]]
}

/// The pencil `q ξ = μ p ξ` with `p` definite (`det p > 0`): the two `μ`
/// and their `ξ`, via the Cholesky factor of `±p`.
fn definite_pencil(p: &M2, q: &M2) -> ([f64; 2], [[f64; 2]; 2]) {
    let s = p[0][0].signum();
    let (p00, p01) = (s * p[0][0], s * p[0][1]);
    // ±p = L Lᵀ; l11² = det p / p00 avoids the cancellation of p11 − p01²/p00.
    let l00 = p00.sqrt();
    let l10 = p01 / l00;
    let l11 = (det(p) / p00).sqrt();
    // L⁻¹ = [[1/l00, 0], [−l10/(l00 l11), 1/l11]]
    let (i00, i10, i11) = (1.0 / l00, -l10 / (l00 * l11), 1.0 / l11);
    // M = L⁻¹ (s q) L⁻ᵀ, symmetric
    let (q00, q01, q11) = (s * q[0][0], s * q[0][1], s * q[1][1]);
    let m00 = i00 * i00 * q00;
    let m01 = i00 * (i10 * q00 + i11 * q01);
    let m11 = i10 * i10 * q00 + 2.0 * i10 * i11 * q01 + i11 * i11 * q11;
    let mean = 0.5 * (m00 + m11);
    let r = (0.5 * (m00 - m11)).hypot(m01);
    // eigenvector of the larger eigenvalue at angle θ (never a 0/0)
    let th = 0.5 * (2.0 * m01).atan2(m00 - m11);
    let (c, sn) = (th.cos(), th.sin());
    let eta = [[-sn, c], [c, sn]]; // for mean − r, mean + r
                                   // ξ = L⁻ᵀ η
    let xi = eta.map(|e| [i00 * e[0] + i10 * e[1], i11 * e[1]]);
    // M η = μ η ⇔ s q ξ = μ s p ξ: the signs cancel, μ is the pencil's own
    ([mean - r, mean + r], xi)
}

/// A kernel vector of the (near-)singular symmetric `m`, from its larger row.
fn kernel(m: &M2) -> [f64; 2] {
    let r0 = m[0][0].hypot(m[0][1]);
    let r1 = m[1][0].hypot(m[1][1]);
    if r0 >= r1 {
        [-m[0][1], m[0][0]]
    } else {
        [m[1][1], -m[1][0]]
    }
}

/// Both forms indefinite: the roots by the cancellation-free quadratic
/// formula, `None` if complex.
fn indefinite_pencil(ii: &M2, jj: &M2) -> Option<([f64; 2], [[f64; 2]; 2])> {
    let (a, c) = (det(ii), det(jj));
    let b = ii[0][0] * jj[1][1] + ii[1][1] * jj[0][0] - 2.0 * ii[0][1] * jj[0][1];
    let mut disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        // a double root whose discriminant rounded below zero
        if disc >= -1e-12 * (b * b + 4.0 * (a * c).abs()) {
            disc = 0.0;
        } else {
            return None;
        }
    }
    if b == 0.0 {
        // disc = −4ac ≥ 0 needs ac ≤ 0, which both-indefinite (a, c < 0) rules out
        return None;
    }
    let q = 0.5 * (b + b.signum() * disc.sqrt());
    let lam = [q / a, c / q];
    let xi = lam.map(|l| {
        kernel(&[
            [jj[0][0] - l * ii[0][0], jj[0][1] - l * ii[0][1]],
            [jj[1][0] - l * ii[1][0], jj[1][1] - l * ii[1][1]],
        ])
    });
    Some((lam, xi))
}

/// The conjugate pair at one vertex, `f` on Φ and `f2` on Φ′ (see the module
/// docs). Never panics; non-finite input gives [`Flag::Degenerate`].
pub fn conjugate_at(f: &Forms, f2: &Forms) -> Conjugate {
    let (ii, jj, first) = (sym(&f.second), sym(&f2.second), sym(&f.first));
    let finite = ii
        .iter()
        .chain(jj.iter())
        .chain(first.iter())
        .flatten()
        .all(|x| x.is_finite());
    let (a, c) = (det(&ii), det(&jj));
    if !finite
        || !(first[0][0] > 0.0)
        || !(det(&first) > 0.0)
        || !(a.abs() > PARABOLIC * fro2(&ii))
        || !(c.abs() > PARABOLIC * fro2(&jj))
    {
        return Conjugate::undefined(Flag::Degenerate);
    }
    let solved = if a > 0.0 {
        Some(definite_pencil(&ii, &jj))
    } else if c > 0.0 {
        // II ξ = μ II′ ξ, λ = 1/μ (μ ≠ 0 since det II ≠ 0)
        let (mu, xi) = definite_pencil(&jj, &ii);
        Some((mu.map(|m| 1.0 / m), xi))
    } else {
        indefinite_pencil(&ii, &jj)
    };
    let Some((mut lam, mut xi)) = solved else {
        return Conjugate::undefined(Flag::Complex);
    };
    if !(lam[0] <= lam[1]) {
        lam.swap(0, 1);
        xi.swap(0, 1);
    }
    // A double root: the second kernel may repeat the first; any II-conjugate
    // partner is as good, and keeps the pair a basis.
    let ii_xi0 = [
        ii[0][0] * xi[0][0] + ii[0][1] * xi[0][1],
        ii[1][0] * xi[0][0] + ii[1][1] * xi[0][1],
    ];
    let cross = xi[0][0] * xi[1][1] - xi[0][1] * xi[1][0];
    let n0 = xi[0][0].hypot(xi[0][1]);
    let n1 = xi[1][0].hypot(xi[1][1]);
    if !(cross.abs() > 1e-8 * n0 * n1) {
        xi[1] = [-ii_xi0[1], ii_xi0[0]];
    }
    let scale = [f.xu.norm(), f.xv.norm()];
    let dirs = xi.map(|x| {
        let n = quad_form(&first, x).sqrt();
        let mut d = [x[0] / n, x[1] / n];
        // a line field has no sign; this one makes the larger 3-D component positive
        let k = if (d[0] * scale[0]).abs() >= (d[1] * scale[1]).abs() {
            0
        } else {
            1
        };
        if d[k] < 0.0 {
            d = [-d[0], -d[1]];
        }
        d
    });
    if !lam
        .iter()
        .chain(dirs.iter().flatten())
        .all(|x| x.is_finite())
    {
        return Conjugate::undefined(Flag::Degenerate);
    }
    let confidence = lam[1] - lam[0];
    let rel = confidence / (lam[0] * lam[1]).abs().sqrt();
    let flag = if !(rel > UNINFORMATIVE_GAP) {
        Flag::Uninformative
    } else if a < 0.0 || c < 0.0 {
        Flag::NegativeCurvature
    } else {
        Flag::Reliable
    };
    Conjugate {
        lambda: lam,
        dirs,
        confidence,
        flag,
    }
}

/// The conjugate pair at every vertex of Φ → Φ′.
#[derive(Clone, Debug)]
pub struct ConjugateField {
    pub forms: Vec<Forms>,
    pub forms2: Vec<Forms>,
    pub at: Vec<Conjugate>,
    /// `max_v ‖I − I′‖ / ‖I‖` (Frobenius): how far Φ′ is from an isometric
    /// image of Φ, in the parameters they share.
    pub isometry_rel: f64,
}

/// [`conjugate_field_files`] with one name for both grids.
pub fn conjugate_field(phi: &Grid, phi2: &Grid, file: &Path) -> Result<ConjugateField> {
    conjugate_field_files(phi, phi2, file, file)
}

/// Forms of Φ (named `file` in messages) and Φ′ (`file2`), which must have
/// the same `rows × cols`, and the conjugate pair at every vertex, in grid
/// order. A vertex flat on either grid (curvature × diagonal < [`FLAT`]) is
/// [`Flag::Degenerate`].
pub fn conjugate_field_files(
    phi: &Grid,
    phi2: &Grid,
    file: &Path,
    file2: &Path,
) -> Result<ConjugateField> {
    if phi.rows != phi2.rows || phi.cols != phi2.cols {
        return Err(Error::input(
            file2,
            format!(
                "is a {}×{} grid but {} is {}×{}; give the same grid in two isometric states (same rows × columns, same connectivity)",
                phi2.rows,
                phi2.cols,
                file.display(),
                phi.rows,
                phi.cols
            ),
        ));
    }
    let forms = grid_forms(phi, file)?;
    let forms2 = grid_forms(phi2, file2)?;
    let diag = phi.bbox_diagonal().max(phi2.bbox_diagonal());
    // |κ| ~ ‖II‖/‖I‖ (exact for a conformal first form)
    let flat = |f: &Forms| fro2(&f.second).sqrt() / fro2(&f.first).sqrt() * diag < FLAT;
    let mut isometry_rel = 0.0f64;
    let at = forms
        .iter()
        .zip(&forms2)
        .map(|(f, f2)| {
            let d: M2 = [
                [
                    f.first[0][0] - f2.first[0][0],
                    f.first[0][1] - f2.first[0][1],
                ],
                [
                    f.first[1][0] - f2.first[1][0],
                    f.first[1][1] - f2.first[1][1],
                ],
            ];
            isometry_rel = isometry_rel.max((fro2(&d) / fro2(&f.first)).sqrt());
            if flat(f) || flat(f2) {
                Conjugate::undefined(Flag::Degenerate)
            } else {
                conjugate_at(f, f2)
            }
        })
        .collect();
    Ok(ConjugateField {
        forms,
        forms2,
        at,
        isometry_rel,
    })
}

/// The 3-D direction `ξ¹x_u + ξ²x_v` of a parameter direction `d` (unit if
/// `d` is unit in the first form).
pub fn direction_3d(f: &Forms, d: [f64; 2]) -> Vec3 {
    f.xu * d[0] + f.xv * d[1]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn forms(first: M2, second: M2) -> Forms {
        Forms {
            xu: Vec3::new(first[0][0].sqrt(), 0.0, 0.0),
            xv: Vec3::new(0.0, first[1][1].sqrt(), 0.0),
            normal: Vec3::z(),
            first,
            second,
        }
    }

    /// Each branch (II definite, II′ definite, both indefinite) gives roots
    /// of the quadratic and II-conjugate kernel directions.
    #[test]
    fn pencil_branches() {
        let id = [[1.0, 0.0], [0.0, 1.0]];
        let cases: [(M2, M2); 4] = [
            ([[2.0, 0.3], [0.3, 1.0]], [[1.0, -0.2], [-0.2, 1.5]]),
            // the other normal: both forms negative definite
            ([[-2.0, -0.3], [-0.3, -1.0]], [[-1.0, 0.2], [0.2, -1.5]]),
            ([[1.0, 0.4], [0.4, -0.5]], [[-2.0, 0.1], [0.1, -1.0]]),
            ([[1.0, 0.4], [0.4, -0.5]], [[0.5, 0.9], [0.9, -1.0]]),
        ];
        for (ii, jj) in cases {
            let k = conjugate_at(&forms(id, ii), &forms(id, jj));
            let (a, c) = (det(&ii), det(&jj));
            let b = ii[0][0] * jj[1][1] + ii[1][1] * jj[0][0] - 2.0 * ii[0][1] * jj[0][1];
            for (l, d) in k.lambda.iter().zip(&k.dirs) {
                assert!((a * l * l - b * l + c).abs() < 1e-12, "{k:?}");
                let r = [
                    (jj[0][0] - l * ii[0][0]) * d[0] + (jj[0][1] - l * ii[0][1]) * d[1],
                    (jj[1][0] - l * ii[1][0]) * d[0] + (jj[1][1] - l * ii[1][1]) * d[1],
                ];
                assert!(r[0].hypot(r[1]) < 1e-12, "{k:?}");
                assert!((d[0].hypot(d[1]) - 1.0).abs() < 1e-12);
            }
            assert!(k.lambda[0] <= k.lambda[1]);
            if a > 0.0 {
                assert!(k.lambda[0] > 0.0, "{k:?}");
            }
            let (d1, d2) = (k.dirs[0], k.dirs[1]);
            let conj = ii[0][0] * d1[0] * d2[0]
                + ii[0][1] * (d1[0] * d2[1] + d1[1] * d2[0])
                + ii[1][1] * d1[1] * d2[1];
            assert!(conj.abs() < 1e-12, "{k:?}");
        }
    }

    #[test]
    fn undefined_cases() {
        let id = [[1.0, 0.0], [0.0, 1.0]];
        // both indefinite, complex roots: II = diag(1, −1), II′ = [[0, 1], [1, 0]]
        let k = conjugate_at(
            &forms(id, [[1.0, 0.0], [0.0, -1.0]]),
            &forms(id, [[0.0, 1.0], [1.0, 0.0]]),
        );
        assert_eq!(k.flag, Flag::Complex);
        assert!(k.lambda[0].is_nan() && k.confidence == 0.0);
        // parabolic and non-finite
        let p = conjugate_at(&forms(id, [[1.0, 0.0], [0.0, 0.0]]), &forms(id, id));
        assert_eq!(p.flag, Flag::Degenerate);
        let n = conjugate_at(&forms(id, [[f64::NAN, 0.0], [0.0, 1.0]]), &forms(id, id));
        assert_eq!(n.flag, Flag::Degenerate);
        // a double root
        let d = conjugate_at(
            &forms(id, [[2.0, 0.5], [0.5, 1.0]]),
            &forms(id, [[2.0, 0.5], [0.5, 1.0]]),
        );
        assert_eq!(d.flag, Flag::Uninformative);
        assert!((d.lambda[0] - 1.0).abs() < 1e-15 && (d.lambda[1] - 1.0).abs() < 1e-15);
    }
}
