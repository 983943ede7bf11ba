//! Step 2 of paneling with molds of rotational symmetry (paper §5.1.2,
//! Fig. 10b): the quad grid aligned with the near-Killing field — the net the
//! paper gets by mixed-integer quadrangulation, here by resampling the
//! design at square steps of its Killing coordinates (plan B2).
//!
//! In: the design grid, its [`RotationalField`] (step 1) and the number of
//! quads along τ. Out: an [`AlignedGrid`] whose row `i` is the parallel
//! `τ = tau0 + i·step` (a flow line of the field) and whose column `j` is the
//! orthogonal curve `φ = phi0 + j·step`, square steps; the metric there is
//! `|w|²(dφ² + dτ²)`, so each quad is close to a square.
//!
//! 1. Triangulate the design grid (each quad split along `v0–v2`) and
//!    compute `(φ, τ)` by [`killing_coords`].
//! 2. Crop: the largest (by `(φ, τ)` area) axis-aligned rectangle inside
//!    the image. The image's bounding box is covered by a lattice of square
//!    cells (about 8 per design edge); a lattice point
//!    is inside if a triangle holds it ([`Locator`]), a cell is inside if
//!    its four corners are. The largest rectangle of inside cells is found
//!    row by row with the histogram/stack method (`O(cells)`, first maximum
//!    in scan order kept: deterministic). It is shrunk by half a cell on
//!    each side, against boundary notches narrower than a cell (by 1, 2, 4
//!    cells should a node still fall outside).
//! 3. `step` = τ-extent / `quads_along_tau` (or smaller, when at least so
//!    many quads are asked for along φ too); as many nodes as fit the
//!    other way, centred.
//! 4. Each node is located in the image and interpolated barycentrically:
//!    its point (on the triangulated design) and its position in the design
//!    grid's fractional index space `(row, col)`, where a caller with a
//!    smooth design surface re-evaluates it.
//!
//! Orientation: `i` increases with τ and `j` with φ, and the aligned grid's
//! face normals `(v2−v0)×(v3−v1) ∥ ∂_i × ∂_j` point to the design's side.
//! [`killing_coords`] makes `(φ, τ)` positively oriented about the normal of
//! the triangles' winding, and `∂_τ × ∂_φ` is then *against* that normal; so
//! the design's triangles are handed over wound the other way (normal
//! against the design's), which makes `∂_τ × ∂_φ` — the aligned grid's face
//! normal — agree with the design's. (Equivalently: τ here is minus the τ of
//! the design's own winding.)

use std::path::Path;

use crate::mesh::Grid;
use crate::param::killing_coords::killing_coords;
use crate::param::locate::Locator;
use crate::rotational::field::RotationalField;
use crate::{Error, Result, Vec3};

/// The design resampled along its near-Killing field (module docs).
#[derive(Clone, Debug)]
pub struct AlignedGrid {
    /// Row `i` is the parallel `τ = tau0 + i·step`, column `j` the curve
    /// `φ = phi0 + j·step`; points on the triangulated design.
    pub grid: Grid,
    /// The square step in Killing coordinates.
    pub step: f64,
    /// φ of column 0.
    pub phi0: f64,
    /// τ of row 0.
    pub tau0: f64,
    /// Per node (row-major as `grid`), its position in the design grid's
    /// fractional index space `(row, col)`.
    pub params: Vec<[f64; 2]>,
}

/// Lattice cells per design edge (in Killing coordinates) for the crop.
const CELLS_PER_EDGE: f64 = 8.0;
/// Lattice resolution bounds (cells along the longer side of the image).
const MIN_CELLS: usize = 64;
const MAX_CELLS: usize = 1024;
/// Crop margins tried: ½ cell, doubled each time.
const SHRINK_ATTEMPTS: u32 = 4;
/// Largest aligned grid built (nodes; about 80 MB with its parameters). The
/// run needs at most 100 000 of them (`config::MAX_ROTATIONAL_VERTICES`);
/// the rest is the image being longer than the layout.
const MAX_NODES: usize = 2_000_000;
/// A node counts as inside the image if its smallest barycentric
/// coordinate is at least this.
const INSIDE: f64 = -1e-9;

/// The grid aligned with `field` on `design` (module docs), exactly
/// `quads_along_tau` quads along τ; messages name `file`.
pub fn aligned_grid(
    design: &Grid,
    field: &RotationalField,
    quads_along_tau: usize,
    file: &Path,
) -> Result<AlignedGrid> {
    aligned_grid_at_least(design, field, [quads_along_tau, 0], file)
}

/// [`aligned_grid`] with at least `quads[0]` quads along τ and `quads[1]`
/// along φ: the step is the larger one that gives both, and the other
/// direction holds as many as fit, centred.
pub fn aligned_grid_at_least(
    design: &Grid,
    field: &RotationalField,
    quads: [usize; 2],
    file: &Path,
) -> Result<AlignedGrid> {
    let quads_along_tau = quads[0];
    if quads_along_tau == 0 {
        return Err(Error::input(
            file,
            "the aligned grid needs at least one quad along τ (between two parallels); \
             ask for one or more panel rows",
        ));
    }
    if field.w.len() != design.vertex_count() {
        return Err(Error::input(
            file,
            format!(
                "the field has {} vectors for a grid of {} vertices; compute it on this grid",
                field.w.len(),
                design.vertex_count()
            ),
        ));
    }
    // wound against the design's normal: see "Orientation" in the module docs
    let tris: Vec<[usize; 3]> = design
        .triangles()
        .into_iter()
        .map(|t| [t[0], t[2], t[1]])
        .collect();
    let coords = killing_coords(&design.pts, &tris, &field.w, file)?;

    // the image in the unit square, for the Locator (barycentric coordinates
    // are invariant under the similarity)
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for c in &coords {
        for d in 0..2 {
            lo[d] = lo[d].min(c[d]);
            hi[d] = hi[d].max(c[d]);
        }
    }
    let size = (hi[0] - lo[0]).max(hi[1] - lo[1]);
    if !(size > 0.0 && size.is_finite()) {
        return Err(Error::input(
            file,
            "the Killing coordinates of the surface span no area; remesh the surface",
        ));
    }
    let unit: Vec<[f64; 2]> = coords
        .iter()
        .map(|c| [(c[0] - lo[0]) / size, (c[1] - lo[1]) / size])
        .collect();
    let loc = Locator::new(unit, tris.clone());
    let inside = |phi: f64, tau: f64| -> Option<(usize, [f64; 3])> {
        loc.locate((phi - lo[0]) / size, (tau - lo[1]) / size)
            .filter(|(_, l)| l[0].min(l[1]).min(l[2]) >= INSIDE)
    };

    let cells = cells_per_side(&coords, &tris, size);
    let cell = size / cells as f64;
    let na = (((hi[0] - lo[0]) / cell).ceil() as usize).clamp(1, cells);
    let nb = (((hi[1] - lo[1]) / cell).ceil() as usize).clamp(1, cells);
    // lattice points, na+1 along φ by nb+1 along τ, φ fastest
    let good: Vec<bool> = (0..=nb)
        .flat_map(|b| (0..=na).map(move |a| (a, b)))
        .map(|(a, b)| inside(lo[0] + a as f64 * cell, lo[1] + b as f64 * cell).is_some())
        .collect();
    let cell_in = |a: usize, b: usize| {
        let p = |a: usize, b: usize| good[b * (na + 1) + a];
        p(a, b) && p(a + 1, b) && p(a, b + 1) && p(a + 1, b + 1)
    };
    let Some([a0, a1, b0, b1]) = largest_rectangle(na, nb, cell_in) else {
        return Err(Error::input(
            file,
            "the Killing coordinates of the surface hold no rectangle: the surface is too \
             narrow or too folded to grid along its near-Killing field; use a larger piece, or \
             molds.family = \"constant-curvature\"",
        ));
    };
    // a node outside the image (a notch narrower than the margin) shrinks
    // the rectangle further: margins of ½, 1, 2, 4 cells
    let mut last_miss = None;
    for attempt in 0..SHRINK_ATTEMPTS {
        let margin = 0.5 * cell * f64::from(1u32 << attempt);
        let phi_lo = lo[0] + a0 as f64 * cell + margin;
        let phi_hi = lo[0] + a1 as f64 * cell - margin;
        let tau_lo = lo[1] + b0 as f64 * cell + margin;
        let tau_hi = lo[1] + b1 as f64 * cell - margin;
        let (phi_ext, tau_ext) = (phi_hi - phi_lo, tau_hi - tau_lo);
        if !(phi_ext > 0.0 && tau_ext > 0.0) {
            return Err(Error::input(
                file,
                "the largest rectangle of Killing coordinates inside the surface is too small to \
                 grid; refine the surface or use a larger piece",
            ));
        }
        let mut step = tau_ext / quads_along_tau as f64;
        if quads[1] > 0 {
            step = step.min(phi_ext / quads[1] as f64);
        }
        // as many nodes as fit (rounding slack so an exact fit is not lost)
        let fit = |ext: f64| ((ext / step) * (1.0 + 1e-12)).floor() as usize + 1;
        let cols = fit(phi_ext);
        if cols < 2 {
            return Err(Error::input(
                file,
                format!(
                    "the largest rectangle of Killing coordinates inside the surface is {:.3} × {:.3} \
                     (φ × τ): narrower along the parallels than one square step of the \
                     {quads_along_tau} quads along τ; ask for more panel rows (smaller steps) or use \
                     a wider piece",
                    phi_ext, tau_ext
                ),
            ));
        }
        let rows = fit(tau_ext).max(quads_along_tau + 1);
        if rows.saturating_mul(cols) > MAX_NODES {
            return Err(Error::input(
                file,
                format!(
                    "an aligned grid of {} quads along τ would have {rows} × {cols} \
                     nodes, more than {MAX_NODES}; ask for fewer panel rows",
                    rows - 1
                ),
            ));
        }
        let phi0 = phi_lo + 0.5 * (phi_ext - (cols - 1) as f64 * step).max(0.0);
        let tau0 = tau_lo + 0.5 * (tau_ext - (rows - 1) as f64 * step).max(0.0);
        match resample(design, &tris, &inside, [phi0, tau0], step, rows, cols) {
            Ok((pts, params)) => {
                return Ok(AlignedGrid {
                    grid: Grid { rows, cols, pts },
                    step,
                    phi0,
                    tau0,
                    params,
                })
            }
            Err(miss) => last_miss = Some(miss),
        }
    }
    let (i, j, phi, tau) = last_miss.unwrap_or_default();
    Err(Error::input(
        file,
        format!(
            "node ({i}, {j}) of the aligned grid, (φ, τ) = ({phi:.4}, {tau:.4}), falls outside the \
             surface's Killing coordinates even with the crop shrunk by {} cells; the image is too \
             ragged at this resolution: refine the surface",
            0.5 * f64::from(1u32 << (SHRINK_ATTEMPTS - 1))
        ),
    ))
}

/// Nodes `(φ0 + j·step, τ0 + i·step)` located and interpolated: points and
/// fractional indices of the design grid; the first node outside the image
/// as `(i, j, φ, τ)` otherwise.
#[allow(clippy::type_complexity)]
fn resample(
    design: &Grid,
    tris: &[[usize; 3]],
    inside: &impl Fn(f64, f64) -> Option<(usize, [f64; 3])>,
    [phi0, tau0]: [f64; 2],
    step: f64,
    rows: usize,
    cols: usize,
) -> std::result::Result<(Vec<Vec3>, Vec<[f64; 2]>), (usize, usize, f64, f64)> {
    let dcols = design.cols;
    let mut pts = Vec::with_capacity(rows * cols);
    let mut params = Vec::with_capacity(rows * cols);
    for i in 0..rows {
        for j in 0..cols {
            let (phi, tau) = (phi0 + j as f64 * step, tau0 + i as f64 * step);
            let Some((t, l)) = inside(phi, tau) else {
                return Err((i, j, phi, tau));
            };
            let tri = tris[t];
            let mut p = Vec3::zeros();
            let mut rc = [0.0; 2];
            for k in 0..3 {
                p += l[k] * design.pts[tri[k]];
                rc[0] += l[k] * (tri[k] / dcols) as f64;
                rc[1] += l[k] * (tri[k] % dcols) as f64;
            }
            pts.push(p);
            params.push(rc);
        }
    }
    Ok((pts, params))
}

/// Cells along the longer side of the image: [`CELLS_PER_EDGE`] per mean
/// triangle edge in `(φ, τ)`, within `[MIN_CELLS, MAX_CELLS]`.
fn cells_per_side(coords: &[[f64; 2]], tris: &[[usize; 3]], size: f64) -> usize {
    let mut sum = 0.0;
    let mut count = 0usize;
    for t in tris {
        for k in 0..3 {
            let (a, b) = (coords[t[k]], coords[t[(k + 1) % 3]]);
            sum += (a[0] - b[0]).hypot(a[1] - b[1]);
            count += 1;
        }
    }
    let edge = sum / count.max(1) as f64;
    let n = CELLS_PER_EDGE * size / edge;
    if n.is_finite() {
        (n.ceil() as usize).clamp(MIN_CELLS, MAX_CELLS)
    } else {
        MIN_CELLS
    }
}

/// The largest rectangle of cells for which `cell_in(a, b)` holds, on an
/// `na × nb` lattice, as `[a0, a1, b0, b1]` (cells `a0..a1` × `b0..b1`);
/// `None` if no cell is in. Histogram/stack method: for each lattice row
/// `b`, `h[a]` is the run of inside cells ending at `(a, b)`, and the
/// largest rectangle under that histogram is found with a stack of
/// increasing heights. The first maximum in scan order is kept.
fn largest_rectangle(
    na: usize,
    nb: usize,
    cell_in: impl Fn(usize, usize) -> bool,
) -> Option<[usize; 4]> {
    let mut h = vec![0usize; na];
    let mut best: Option<(usize, [usize; 4])> = None;
    let mut stack: Vec<usize> = Vec::with_capacity(na);
    for b in 0..nb {
        for (a, ha) in h.iter_mut().enumerate() {
            *ha = if cell_in(a, b) { *ha + 1 } else { 0 };
        }
        stack.clear();
        for a in 0..=na {
            let cur = if a < na { h[a] } else { 0 };
            while let Some(&top) = stack.last() {
                if h[top] < cur {
                    break;
                }
                stack.pop();
                let height = h[top];
                let left = stack.last().map_or(0, |&l| l + 1);
                let area = height * (a - left);
                if area > 0 && best.is_none_or(|(s, _)| area > s) {
                    best = Some((area, [left, a, b + 1 - height, b + 1]));
                }
            }
            stack.push(a);
        }
    }
    best.map(|(_, r)| r)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A flat sheet with the constant field e_x: φ = x, τ = −y (up to
    /// constants), the image is the sheet itself, and the crop nearly all
    /// of it.
    #[test]
    fn flat_sheet_with_a_translation_field() {
        let design = Grid::from_fn(11, 11, (0.0, 1.0), (0.0, 2.0), |x, y| Vec3::new(x, y, 0.0));
        let field = RotationalField {
            w: vec![Vec3::x(); design.vertex_count()],
            eigenvalues: vec![],
            ratio: 0.0,
            dimension: 1,
        };
        let a = aligned_grid(&design, &field, 10, Path::new("sheet.obj")).expect("a grid");
        let m = &a.grid;
        // τ runs along −y over nearly the whole height (the crop loses about
        // a cell, 1/8 of an edge, on each side); φ along x, square steps
        assert_eq!(m.rows, 11);
        assert!(a.step * 10.0 > 2.0 * (1.0 - 0.02), "step {}", a.step);
        // the crop is a little less than half as wide as high: 4 steps, 5 columns
        assert_eq!(m.cols, 5);
        for i in 0..m.rows {
            for j in 0..m.cols {
                let p = m.at(i, j);
                let d = m.at(0, 0) + Vec3::new(j as f64 * a.step, -(i as f64) * a.step, 0.0);
                assert!((p - d).norm() < 1e-12, "{p:?} vs {d:?}");
                // fractional indices: row index follows x (design i), col y
                let rc = a.params[m.idx(i, j)];
                assert!((rc[0] - 10.0 * p.x).abs() < 1e-9 && (rc[1] - 5.0 * p.y).abs() < 1e-9);
            }
        }
        // normals on the design's side
        let n = m.face_normal(m.face(0, 0));
        assert!((n - Vec3::z()).norm() < 1e-12, "{n:?}");
    }

    #[test]
    fn largest_rectangle_by_brute_force() {
        // deterministic pseudo-random masks against an exhaustive search
        let mut seed = 12345u64;
        for _ in 0..40 {
            let (na, nb) = (7, 6);
            let mask: Vec<bool> = (0..na * nb)
                .map(|_| {
                    seed = seed
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    (seed >> 33) % 10 < 7
                })
                .collect();
            let f = |a: usize, b: usize| mask[b * na + a];
            let mut brute = 0;
            for a0 in 0..na {
                for a1 in a0 + 1..=na {
                    for b0 in 0..nb {
                        for b1 in b0 + 1..=nb {
                            if (a0..a1).all(|a| (b0..b1).all(|b| f(a, b))) {
                                brute = brute.max((a1 - a0) * (b1 - b0));
                            }
                        }
                    }
                }
            }
            let got = largest_rectangle(na, nb, f);
            let area = got.map_or(0, |[a0, a1, b0, b1]| (a1 - a0) * (b1 - b0));
            assert_eq!(area, brute);
            if let Some([a0, a1, b0, b1]) = got {
                assert!((a0..a1).all(|a| (b0..b1).all(|b| f(a, b))));
            }
        }
        assert_eq!(largest_rectangle(3, 3, |_, _| false), None);
    }
}
