//! Step 1 of paneling with molds of rotational symmetry (paper §5.1.2, with
//! §3.2.2–3.2.3, equation (7), and Remark 4): the near-Killing field of the
//! design and the dimension gate.
//!
//! In: the design as a quad [`Grid`] (and its file name, for messages).
//! Out: a [`RotationalField`] — one vector per grid vertex, the smallest
//! eigenvector of `K` (7) with face tangency (Remark 4) — but only when the
//! dimension estimate `dim 𝒦` is 1:
//!
//! - `dim 𝒦 = 3`: constant Gaussian curvature; the surface has three
//!   Killing fields and belongs to the constant-curvature molds (§5.1.1).
//! - `dim 𝒦 = 0` (or 2): no near-Killing field, so the surface is not close
//!   to isometric to a surface of revolution; the message reports `ω₁/ω₂`.
//!
//! Both refusals are [`Error::Input`] (exit 2): the user picks the other
//! mold family.
//!
//! The gate refines [`killing_fields`]' estimate when it says 3 (a gap of
//! at least `gap_ratio` after `ω₃`) on a grid of at least
//! [`MIN_CHECK_SIDE`]² vertices: the gap after `ω₃` must also *grow* with
//! the resolution. Why: on a constant-curvature piece `ω₁..ω₃` are Killing
//! fields whose energy is discretization error, so the gap grows like
//! `h⁻⁴` (measured: ×7–9 from 12² to 20² and from 20² to 32² on spheres and
//! cylinders); on a piece whose curvature varies but little at its own
//! scale, `ω₂, ω₃` are smooth strain modes that scale like `ω₄`, and the
//! gap stays put (the associate-family piece of the tests, K from −0.92 to
//! −0.16: `ω = 9.8e-14, 1.4e-9, 1.7e-8, 6.3e-6`, gap 365 after `ω₃` at 16²,
//! 32² and 64² alike, 1.4e4 after `ω₁`). So the gap after `ω₃` is also
//! taken on every other row and column; if it grew less
//! than [`MIN_GAP_GROWTH`]-fold from there, the piece is not of constant
//! curvature, and the dimension is 1 if the gap after `ω₁` reaches
//! `gap_ratio`, else 0. Comparing the gaps after `ω₁` and `ω₃` alone would
//! not do: an exact rigid motion (a translation along a cylinder) puts `ω₁`
//! at the rounding floor and its gap above the cylinder's gap after `ω₃` on
//! coarse grids.
//!
//! Normalization of the field (a Killing field is defined up to a factor):
//! - scale: RMS `|w|` over the vertices is 1, `|w|` read as a length in the
//!   grid's units. The design metric is then `|w|²(dφ² + dτ²)` in the
//!   Killing coordinates (`crate::param::killing_coords`), so φ and τ are
//!   lengths in the grid's units along a parallel of unit `|w|`, and do not
//!   change when the field's arbitrary eigenvector scale does.
//! - sign: `w` points, on the whole, along increasing grid index — the
//!   index direction (`j` along a row, or `i` down a column) along which
//!   `Σ_edges (w_a + w_b)·(p_b − p_a)` has the larger magnitude gets a
//!   positive sum. Deterministic, and stable under small perturbations
//!   unless the field runs at 45° to both index directions.

use std::path::Path;

use crate::isometry::killing::{killing_fields, KillingOptions};
use crate::mesh::Grid;
use crate::{Error, Result, Vec3};

/// The near-Killing field that passed the dimension gate.
#[derive(Clone, Debug)]
pub struct RotationalField {
    /// One vector per grid vertex (row-major, as the grid), RMS `|w|` = 1,
    /// sign as in the module docs.
    pub w: Vec<Vec3>,
    /// The smallest eigenvalues of `K` on the normalized grid, ascending.
    pub eigenvalues: Vec<f64>,
    /// `ω₁/ω₂`, both raised to the rounding floor of the eigenvalues.
    pub ratio: f64,
    /// The dimension estimate (always 1 in a returned value).
    pub dimension: usize,
}

/// The near-Killing field of `g` (module docs); refusals name `file`.
pub fn rotational_field(g: &Grid, file: &Path) -> Result<RotationalField> {
    if g.pts.iter().any(|p| !p.iter().all(|c| c.is_finite())) {
        return Err(Error::input(
            file,
            "the surface has non-finite vertex coordinates; fix the export",
        ));
    }
    if g.faces().iter().any(|&f| {
        let p = &g.pts;
        let n = (p[f[2]] - p[f[0]]).cross(&(p[f[3]] - p[f[1]])).norm();
        n.is_nan() || n <= 0.0
    }) {
        return Err(Error::input(
            file,
            "the surface has degenerate (zero-area) faces, so the near-Killing field is undefined; \
             remove them or remesh",
        ));
    }
    // an eigen-solver failure on a grid that passed the checks above:
    // blamed on the input (near-degenerate faces), as the harmonic map does
    let fields = |g: &Grid| {
        killing_fields(g, &KillingOptions::default()).map_err(|e| {
            Error::input(
                file,
                format!(
                    "cannot compute the near-Killing field ({e}); check the surface for \
                     degenerate faces"
                ),
            )
        })
    };
    let k = fields(g)?;
    let ratio = match k.gaps.first() {
        Some(&gap) if gap > 0.0 => 1.0 / gap,
        _ => f64::NAN,
    };
    let gap = |i: usize| k.gaps.get(i).copied().unwrap_or(0.0);
    let gap_ratio = KillingOptions::default().gap_ratio;
    let mut growth = None;
    let dimension = match k.dimension {
        3 if g.rows >= MIN_CHECK_SIDE && g.cols >= MIN_CHECK_SIDE => {
            let coarse = fields(&every_other(g))?;
            let grown = gap(2) / coarse.gaps.get(2).copied().unwrap_or(0.0);
            growth = Some(grown);
            match grown {
                x if x.is_nan() || x >= MIN_GAP_GROWTH => 3,
                _ if gap(0) >= gap_ratio => 1,
                _ => 0,
            }
        }
        d => d,
    };
    match dimension {
        1 => {}
        3 => {
            return Err(Error::input(
                file,
                format!(
                    "the surface has constant Gaussian curvature (three near-Killing fields, \
                     eigenvalues {}, gap {:.1e} after the third{}), so it has no single axis of \
                     rotation; use molds.family = \"constant-curvature\"",
                    list(&k.eigenvalues),
                    gap(2),
                    growth.map_or(String::new(), |x| format!(
                        ", {x:.1} times the gap at half the resolution"
                    ))
                ),
            ))
        }
        d => {
            return Err(Error::input(
                file,
                format!(
                    "the surface has no near-Killing field (dimension estimate {d}, \
                     ω₁/ω₂ = {ratio:.3e}, a gap needs ω₁/ω₂ ≤ {:.0e}), so it is not close to isometric \
                     to a surface of revolution; use molds.family = \"constant-curvature\"",
                    1.0 / gap_ratio
                ),
            ))
        }
    }
    let Some(mut w) = k.fields.into_iter().next() else {
        return Err(Error::Numerical(
            "Killing fields without eigenvectors".into(),
        ));
    };
    let rms = (w.iter().map(|v| v.norm_squared()).sum::<f64>() / w.len().max(1) as f64).sqrt();
    if !(rms > 0.0 && rms.is_finite()) {
        return Err(Error::Numerical("near-Killing field of zero length".into()));
    }
    let s = orientation(g, &w) / rms;
    w.iter_mut().for_each(|v| *v *= s);
    Ok(RotationalField {
        w,
        eigenvalues: k.eigenvalues,
        ratio,
        dimension: 1,
    })
}

/// Smallest grid side on which the gap growth is checked (the coarse grid
/// then has at least 8 vertices a side).
pub const MIN_CHECK_SIDE: usize = 16;
/// Smallest growth of the gap after `ω₃` from every other row and column
/// to the full grid that counts as discretization error (expected about
/// 2⁴ = 16 on a constant-curvature piece, about 1 otherwise).
pub const MIN_GAP_GROWTH: f64 = 4.0;

/// Rows and columns `0, 2, 4, …` of `g`: the same piece at twice the
/// spacing (the last row or column dropped when the count is even, so the
/// spacing stays uniform).
fn every_other(g: &Grid) -> Grid {
    let (rows, cols) = (g.rows.div_ceil(2), g.cols.div_ceil(2));
    let pts = (0..rows)
        .flat_map(|i| (0..cols).map(move |j| g.at(2 * i, 2 * j)))
        .collect();
    Grid { rows, cols, pts }
}

/// ±1: the sign that makes `w` run along increasing grid index (module docs).
fn orientation(g: &Grid, w: &[Vec3]) -> f64 {
    let mut along = [0.0f64; 2]; // [along j (rows), along i (columns)]
    for (a, b) in g.edges() {
        // a row edge is (a, a + 1), a column edge (a, a + cols), cols ≥ 2
        let s = (w[a] + w[b]).dot(&(g.pts[b] - g.pts[a]));
        let k = usize::from(b != a + 1);
        along[k] += s;
    }
    let d = if along[0].abs() >= along[1].abs() {
        along[0]
    } else {
        along[1]
    };
    if d < 0.0 {
        -1.0
    } else {
        1.0
    }
}

fn list(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x:.2e}"))
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A surface of revolution about the y axis, radius 1 + 0.3 cos 2.5y
    /// (K changes sign), parameter lines skewed against the parallels.
    fn revolution() -> Grid {
        Grid::from_fn(32, 32, (0.0, 1.0), (0.0, 1.0), |u, v| {
            let (a, b) = (u + 0.3 * v, v - 0.25 * u);
            let (y, ph) = (-0.6 + 1.2 * a, 1.2 * b);
            let r = 1.0 + 0.3 * (2.5 * y).cos();
            Vec3::new(r * ph.cos(), y, r * ph.sin())
        })
    }

    #[test]
    fn field_is_normalized_and_signed_deterministically() {
        let g = revolution();
        let f = rotational_field(&g, Path::new("rev.obj")).expect("dimension 1");
        let rms = (f.w.iter().map(|v| v.norm_squared()).sum::<f64>() / f.w.len() as f64).sqrt();
        assert!((rms - 1.0).abs() < 1e-12);
        assert_eq!(orientation(&g, &f.w), 1.0);
        // the field is the rotation about y: w ∥ e_y × p
        for (p, v) in g.pts.iter().zip(&f.w) {
            let t = Vec3::y().cross(p).normalize();
            assert!(t.cross(&v.normalize()).norm() < 1e-3);
        }
        // flipping the grid's index order flips the field's sign with it
        let flipped = Grid::new(
            g.rows,
            g.cols,
            (0..g.rows)
                .flat_map(|i| (0..g.cols).map(move |j| (i, g.cols - 1 - j)))
                .map(|(i, j)| g.at(i, j))
                .collect(),
        );
        let f2 = rotational_field(&flipped, Path::new("rev.obj")).expect("dimension 1");
        assert_eq!(orientation(&flipped, &f2.w), 1.0);
    }

    /// An exact translation puts `ω₁` at the rounding floor, so the gap
    /// after it beats the gap after `ω₃` on coarse grids; the gate still
    /// sees constant curvature (the gap after `ω₃` grows with resolution).
    #[test]
    fn coarse_cylinders_and_spheres_are_constant_curvature() {
        for n in [16, 20, 24] {
            let cyl = Grid::from_fn(n, n, (0.0, 1.0), (0.0, 1.0), |u, v| {
                Vec3::new((3.0 * u).cos(), (3.0 * u).sin(), v)
            });
            let sph = Grid::from_fn(n, n, (0.0, 1.0), (0.0, 1.0), |a, b| {
                let (th, ph) = (0.7 + 0.8 * (a + 0.3 * b), 0.9 * (b - 0.25 * a));
                Vec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos())
            });
            for g in [cyl, sph] {
                let e = rotational_field(&g, Path::new("cc.obj")).unwrap_err();
                eprintln!("{n}: {e}");
                assert!(e.to_string().contains("constant Gaussian curvature"), "{e}");
            }
        }
    }

    #[test]
    fn degenerate_grid_is_refused_as_input() {
        let g = Grid::new(2, 2, vec![Vec3::zeros(); 4]);
        let e = rotational_field(&g, Path::new("flat.obj")).unwrap_err();
        assert_eq!(e.exit_code(), 2);
        assert!(e.to_string().contains("degenerate"), "{e}");
    }
}
