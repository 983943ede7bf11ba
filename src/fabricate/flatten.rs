//! Least-distortion flattening of an on-mold panel into a sheet blank, and
//! the blank's margin offset (`docs/design.md`, "Fabrication outputs").
//!
//! In: a panel grid `M` in 3-D (the on-mold panel `M'` of the registration,
//! any units). Out: a grid of the same size in the plane `z = 0` whose edge
//! lengths and face diagonals match `M` as well as possible in the least
//! squares sense — exactly, to working precision, when `M` is developable.
//!
//! Energy (minimized by the shared engine, `lsq`): the paper's
//! checkerboard isometry (1),(2) between `M` and the planar unknowns
//! (`IsoTerm`, the `z` variables held at 0), plus [`EdgeLengthTerm`]
//! `|l_e|² − |l_e'|²` over every grid edge. Checkerboard isometry alone only
//! fixes each face's inscribed parallelogram and leaves the even and odd
//! vertex lattices free to slide against each other; the edge residuals tie
//! them, so a flat pattern with correct diagonals also has correct edges.
//! Start: the PCA projection of `M` seen from its normal side. A small
//! fairness (3) (`FairTerm`) steadies the first iterations and is then
//! switched off, so the final iterate is unbiased (`docs/design.md`, "Deviations
//! from the paper"). Work is done on the panel normalized to unit bounding-box
//! diagonal and scaled back.
//!
//! [`offset_outline`] grows a closed polygon outwards by a margin with mitre
//! joins (the `i_overlay` crate's outline offset, exact integer arithmetic).

use crate::mesh::pca::principal_axes;

use crate::error::{Error, Result};
use crate::isometry::metrics::{diag_err, l_err};
pub use crate::isometry::terms::edge::EdgeLengthTerm;
use crate::isometry::terms::fair::FairTerm;
use crate::isometry::terms::iso::IsoTerm;
use crate::lsq::{Coupling, GridVars, Options, Report, Solver, Weighted};
use crate::mesh::Grid;
use crate::Vec3;

/// Weights and iteration counts of [`flatten`].
#[derive(Clone, Debug)]
pub struct FlattenOptions {
    /// Fairness weight of the first stage (on the unit-size panel).
    pub lambda_fair: f64,
    /// LM steps of the first stage (with fairness).
    pub fair_iterations: usize,
    /// Cap on LM steps of the second stage (isometry only).
    pub max_iterations: usize,
    /// Stop when an LM step is below this, relative to the unit-size panel's
    /// coordinates (1e-12 leaves edge errors near 1e-11 on 32×32 panels).
    pub step_tolerance: f64,
}

impl Default for FlattenOptions {
    fn default() -> Self {
        FlattenOptions {
            lambda_fair: 1e-3,
            fair_iterations: 2,
            max_iterations: 100,
            step_tolerance: 1e-12,
        }
    }
}

/// A flattened panel.
#[derive(Clone, Debug)]
pub struct Flattening {
    /// The planar grid (`z = 0`), in the input's units. Frame: centroid at the
    /// origin, `x` along the chord from vertex (0,0) to (0,cols−1), faces wound
    /// counter-clockwise (the panel seen from its normal side).
    pub flat: Grid,
    /// `‖L' − L‖/‖L‖` over grid edge lengths against the 3-D panel.
    pub l_err: f64,
    /// Largest relative face-diagonal length error.
    pub diag_err: f64,
    /// Largest relative edge length error.
    pub edge_err_max: f64,
    pub report: Report,
}

impl Flattening {
    /// The closed outline of the flat panel (`Grid::boundary_loop` order).
    pub fn outline(&self) -> Vec<[f64; 2]> {
        grid_outline_2d(&self.flat)
    }
}

/// The boundary loop of a grid as 2-D points (`x`, `y`), no repeated point.
pub fn grid_outline_2d(g: &Grid) -> Vec<[f64; 2]> {
    g.boundary_loop()
        .into_iter()
        .map(|k| [g.pts[k].x, g.pts[k].y])
        .collect()
}

/// Flatten a 3-D panel with the least distortion of edge lengths and face
/// diagonals (a one-off [`Flattener`]).
pub fn flatten(panel: &Grid, opts: &FlattenOptions) -> Result<Flattening> {
    Flattener::new().flatten(panel, opts)
}

/// Flattens panels one after the other, keeping the engine's pattern and
/// symbolic factorization for panels of the same grid size (keep one per
/// worker thread).
#[derive(Default)]
pub struct Flattener {
    solver: Option<((usize, usize), Solver)>,
}

impl Flattener {
    pub fn new() -> Self {
        Flattener::default()
    }

    /// Flatten a 3-D panel with the least distortion of edge lengths and face
    /// diagonals.
    pub fn flatten(&mut self, panel: &Grid, opts: &FlattenOptions) -> Result<Flattening> {
        flatten_with(&mut self.solver, panel, opts)
    }
}

fn flatten_with(
    cache: &mut Option<((usize, usize), Solver)>,
    panel: &Grid,
    opts: &FlattenOptions,
) -> Result<Flattening> {
    if panel.pts.iter().any(|p| !p.iter().all(|c| c.is_finite())) {
        return Err(Error::Numerical(
            "flattening: panel has non-finite vertices".into(),
        ));
    }
    let norm = panel.normalization();
    let m = panel.normalized(&norm);
    let n = m.vertex_count();
    let start = pca_projection(&m);
    let mut x = start.to_flat();

    // Gauge: vertex (0,0) fixed in the plane, and vertex (0,cols−1) keeps its
    // y (= that of (0,0) after the start's rotation): no rigid motion left.
    let size = (m.rows, m.cols);
    if cache.as_ref().map(|(s, _)| *s) != Some(size) {
        let far = m.idx(0, m.cols - 1);
        let mut fixed: Vec<usize> = (0..n).map(|k| 3 * k + 2).collect();
        fixed.extend([0, 1, 3 * far + 1]);
        fixed.sort_unstable();
        let mut solver = Solver::new(3 * n, &fixed);
        // As in registration: only vertices sharing a face couple (the
        // first stage's fairness is majorized), ordered by one-line nested
        // dissection.
        solver.set_grid(Some(GridVars::coords(m.rows, m.cols, 0)));
        solver.set_grid_nested_dissection(1);
        solver.set_coupling(Coupling::Faces);
        *cache = Some((size, solver));
    }
    let solver = &mut cache.as_mut().expect("solver just set").1;

    let iso = IsoTerm::to_reference(&m, 0);
    let edge = EdgeLengthTerm::planar(&m, 0);
    let fair = FairTerm::new(m.rows, m.cols, 0);
    let mut report = Report::default();
    if opts.fair_iterations > 0 && opts.lambda_fair > 0.0 {
        let terms = [
            Weighted::new(1.0, &iso),
            Weighted::new(1.0, &edge),
            Weighted::new(opts.lambda_fair, &fair),
        ];
        let o = Options {
            max_iterations: opts.fair_iterations,
            step_tolerance: opts.step_tolerance,
            ..Options::default()
        };
        report.append(&solver.minimize(&terms, &mut x, &o)?);
    }
    // Same pattern without fairness would rebuild the symbolic factorization;
    // a zero weight keeps it (and contributes nothing).
    let terms = [
        Weighted::new(1.0, &iso),
        Weighted::new(1.0, &edge),
        Weighted::new(0.0, &fair),
    ];
    // Accepted LM steps until the energy stops decreasing by more than a
    // relative 1e-10 (a non-developable panel's minimum is not zero, and the
    // last digits are not worth factorizations).
    solver.set_options(Options {
        step_tolerance: opts.step_tolerance,
        ..Options::default()
    });
    for _ in 0..opts.max_iterations {
        let before = report.energy.last().copied().unwrap_or(f64::INFINITY);
        let r = solver.step(&terms, &mut x)?;
        let moved = r.iterations > 0;
        report.append(&r);
        let after = report.energy.last().copied().unwrap_or(0.0);
        if !moved || after <= 0.0 || before - after <= 1e-10 * after {
            report.converged = true;
            break;
        }
    }

    let flat_unit = m.with_flat(&x);
    check_unfolded(&flat_unit)?;
    let flat = canonical_frame(&flat_unit).map(|p| p * norm.scale);
    let mut edge_err_max = 0.0f64;
    for (a, b) in panel.edges() {
        let l = (panel.pts[a] - panel.pts[b]).norm();
        let lp = (flat.pts[a] - flat.pts[b]).norm();
        if l > 0.0 {
            edge_err_max = edge_err_max.max((lp - l).abs() / l);
        }
    }
    Ok(Flattening {
        l_err: l_err(panel, &flat),
        diag_err: diag_err(panel, &flat),
        edge_err_max,
        flat,
        report,
    })
}

/// Project onto the best-fit plane, seen from the side the face normals
/// point to, rotated so that row 0's chord lies along +x from vertex (0,0)
/// at the origin.
fn pca_projection(m: &Grid) -> Grid {
    let pa = principal_axes(&m.pts);
    let mut nrm = pa.axes[2];
    let face_sum: Vec3 = m
        .faces()
        .iter()
        .map(|f| (m.pts[f[2]] - m.pts[f[0]]).cross(&(m.pts[f[3]] - m.pts[f[1]])))
        .sum();
    if nrm.dot(&face_sum) < 0.0 {
        nrm = -nrm;
    }
    let chord = m.at(0, m.cols - 1) - m.at(0, 0);
    let mut e1 = chord - nrm * nrm.dot(&chord);
    if e1.norm() < 1e-12 {
        e1 = pa.axes[0];
    }
    let e1 = e1.normalize();
    let e2 = nrm.cross(&e1);
    let o = m.at(0, 0);
    m.map(|p| {
        let d = p - o;
        Vec3::new(d.dot(&e1), d.dot(&e2), 0.0)
    })
}

/// Centroid at the origin, row 0's chord along +x.
fn canonical_frame(g: &Grid) -> Grid {
    let c = g.pts.iter().sum::<Vec3>() / g.vertex_count() as f64;
    let chord = g.at(0, g.cols - 1) - g.at(0, 0);
    let (cs, sn) = if chord.xy().norm() > 0.0 {
        let u = chord.xy().normalize();
        (u.x, u.y)
    } else {
        (1.0, 0.0)
    };
    g.map(|p| {
        let d = p - c;
        Vec3::new(cs * d.x + sn * d.y, -sn * d.x + cs * d.y, 0.0)
    })
}

/// Refuse a flat pattern in which some face turned over (a blank that cannot
/// be cut).
fn check_unfolded(g: &Grid) -> Result<()> {
    for i in 0..g.rows - 1 {
        for j in 0..g.cols - 1 {
            let f = g.face(i, j);
            let (a, b) = (g.pts[f[2]] - g.pts[f[0]], g.pts[f[3]] - g.pts[f[1]]);
            if a.x * b.y - a.y * b.x <= 0.0 {
                return Err(Error::Numerical(format!(
                    "flattening folds at face ({i}, {j}): the panel is too far from developable to unroll into one blank"
                )));
            }
        }
    }
    Ok(())
}

/// Grow a closed polygon outwards by `margin` (same units) with mitre joins;
/// corners sharper than the mitre limit (interior angle below 30°) are
/// bevelled. Either orientation is accepted; the result is counter-clockwise
/// with no repeated point. `margin = 0` returns the polygon unchanged.
pub fn offset_outline(polygon: &[[f64; 2]], margin: f64) -> Result<Vec<[f64; 2]>> {
    use i_overlay::mesh::float::outline::offset::OutlineOffset;
    use i_overlay::mesh::float::style::{LineJoin, OutlineStyle};

    let mut poly = polygon.to_vec();
    if poly.len() > 1 && poly.first() == poly.last() {
        poly.pop();
    }
    if poly.len() < 3 || poly.iter().any(|p| !(p[0].is_finite() && p[1].is_finite())) {
        return Err(Error::Numerical(format!(
            "offset_outline: need a closed polygon of at least 3 finite points, got {}",
            poly.len()
        )));
    }
    if !(margin.is_finite() && margin >= 0.0) {
        return Err(Error::Numerical(format!(
            "offset_outline: the margin must be ≥ 0, got {margin}"
        )));
    }
    // i_overlay reads a clockwise contour as a hole (its offset shrinks it).
    if signed_area(&poly) < 0.0 {
        poly.reverse();
    }
    if margin == 0.0 {
        return Ok(poly);
    }
    let style = OutlineStyle::new(margin).line_join(LineJoin::Miter(30f64.to_radians()));
    let shapes = poly.outline_as::<i64>(&style);
    // The outer contour of the largest shape (an outward offset of a simple
    // polygon is one shape without holes).
    let outer = shapes
        .iter()
        .filter_map(|s| s.first())
        .max_by(|a, b| signed_area(a).abs().total_cmp(&signed_area(b).abs()))
        .ok_or_else(|| Error::Numerical("offset_outline: the offset is empty".into()))?;
    let mut out = outer.clone();
    if signed_area(&out) < 0.0 {
        out.reverse();
    }
    Ok(out)
}

/// Shoelace area, positive for counter-clockwise polygons.
pub fn signed_area(p: &[[f64; 2]]) -> f64 {
    let n = p.len();
    (0..n)
        .map(|k| {
            let (a, b) = (p[k], p[(k + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
        / 2.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lsq::jacobian_fd_error;

    #[test]
    fn edge_term_jacobian_matches_finite_differences() {
        let g = Grid::from_fn(4, 5, (0.0, 1.0), (0.0, 1.5), |u, v| {
            Vec3::new(u, v, 0.3 * u * v)
        });
        let t = EdgeLengthTerm::planar(&g, 0);
        let x: Vec<f64> = g
            .to_flat()
            .iter()
            .enumerate()
            .map(|(k, v)| {
                if k % 3 == 2 {
                    0.0
                } else {
                    v * 1.1 + 0.01 * k as f64
                }
            })
            .collect();
        // z entries are omitted on purpose; evaluate at z = 0 where ∂/∂z = 0.
        assert!(jacobian_fd_error(&t, &x, 1e-6) < 1e-6);
    }

    #[test]
    fn flat_panel_comes_back_unchanged() {
        let g = Grid::from_fn(6, 7, (0.0, 2.0), (0.0, 3.0), |u, v| {
            Vec3::new(u + 0.1 * v * v, v, 0.0)
        });
        let f = flatten(&g, &FlattenOptions::default()).unwrap();
        assert!(f.l_err < 1e-12, "l_err {}", f.l_err);
        assert!(f.edge_err_max < 1e-12);
    }
}
