//! A grid at square steps of two coordinates on a triangulated design grid
//! (docs/flex.md, step 3; docs/rotational.md): how the rotational net (paper §5.1.2, Killing
//! coordinates) and the conjugate net (§5.2.1, coordinates whose level sets
//! follow the families) are cut from the design.
//!
//! In: the design grid, its triangles, two coordinates `[a, b]` per vertex
//! (a map of the design into the plane, one orientation throughout), and the
//! number of quads asked for. Out: a [`CoordGrid`] whose node `(i, j)` is the
//! point with `a = origin[0] + j·step`, `b = origin[1] + i·step`: columns
//! are level sets of `a`, rows level sets of `b`.
//!
//! 1. Crop: the largest (by `(a, b)` area) axis-aligned rectangle inside
//!    the image. The image's bounding box is covered by a lattice of square
//!    cells (about 8 per design edge); a lattice point is inside if a
//!    triangle holds it ([`Locator`]), a cell is inside if its four corners
//!    are. The largest rectangle of inside cells is found row by row with
//!    the histogram/stack method (`O(cells)`, first maximum in scan order
//!    kept: deterministic). It is shrunk by half a cell on each side,
//!    against boundary notches narrower than a cell (by 1, 2, 4 cells
//!    should a node still fall outside).
//! 2. `step` = the largest that gives at least `quads[0]` quads along `b`
//!    (between rows) and `quads[1]` along `a` (between columns), a zero
//!    asking for nothing; as many nodes as fit each way, centred.
//! 3. Each node is located in the image and interpolated barycentrically:
//!    its point (on the triangulated design) and its position in the design
//!    grid's fractional index space `(row, col)`, where a caller with a
//!    smooth design surface re-evaluates it.
//!
//! Orientation: the grid's face normals `(v2−v0)×(v3−v1) ∥ ∂_i × ∂_j =
//! ∂_b × ∂_a`, so they point to the side about which `(a, b)` turns
//! clockwise; a caller that wants them on the design's side hands over
//! coordinates negatively oriented about its normal (or the triangles wound
//! the other way, as the rotational net does).

use std::path::Path;

use crate::mesh::Grid;
use crate::param::locate::Locator;
use crate::{Error, Result, Vec3};

/// The design resampled at square steps of two coordinates (module docs).
#[derive(Clone, Debug)]
pub struct CoordGrid {
    pub rows: usize,
    pub cols: usize,
    /// The square step in the coordinates.
    pub step: f64,
    /// `[a, b]` of node `(0, 0)`.
    pub origin: [f64; 2],
    /// Per node, row-major: its position in the design grid's fractional
    /// index space `(row, col)`.
    pub params: Vec<[f64; 2]>,
    /// Per node, row-major: its point on the triangulated design.
    pub points: Vec<Vec3>,
}

impl CoordGrid {
    /// The nodes' points as a grid.
    pub fn grid(&self) -> Grid {
        Grid {
            rows: self.rows,
            cols: self.cols,
            pts: self.points.clone(),
        }
    }
}

/// Lattice cells per design edge (in the coordinates) for the crop.
const CELLS_PER_EDGE: f64 = 8.0;
/// Lattice resolution bounds (cells along the longer side of the image).
const MIN_CELLS: usize = 64;
const MAX_CELLS: usize = 1024;
/// Crop margins tried: ½ cell, doubled each time.
const SHRINK_ATTEMPTS: u32 = 4;
/// Largest grid built (nodes; about 80 MB with its parameters).
pub const MAX_NODES: usize = 2_000_000;
/// A node counts as inside the image if its smallest barycentric
/// coordinate is at least this.
const INSIDE: f64 = -1e-9;

/// The design at square steps of `coords` with at least `quads[0]` quads
/// between rows and `quads[1]` between columns (module docs); messages name
/// `file`.
pub fn coord_grid(
    design: &Grid,
    tris: &[[usize; 3]],
    coords: &[[f64; 2]],
    quads: [usize; 2],
    file: &Path,
) -> Result<CoordGrid> {
    CoordImage::new(design, tris, coords, file)?.grid(quads)
}

/// The coordinate image of a design and its largest inscribed rectangle:
/// step 1 of the module docs, for callers that choose the quads from the
/// rectangle's shape ([`CoordImage::extent`]) before step 2.
pub struct CoordImage<'a> {
    design: &'a Grid,
    tris: &'a [[usize; 3]],
    file: &'a Path,
    loc: Locator,
    lo: [f64; 2],
    size: f64,
    cell: f64,
    /// The largest rectangle of inside cells, `[a0, a1, b0, b1]`.
    rect: [usize; 4],
}

impl<'a> CoordImage<'a> {
    /// Locate the image and crop it (module docs, step 1).
    pub fn new(
        design: &'a Grid,
        tris: &'a [[usize; 3]],
        coords: &[[f64; 2]],
        file: &'a Path,
    ) -> Result<CoordImage<'a>> {
        let n = design.pts.len();
        if design.rows < 2 || design.cols < 2 || n != design.rows * design.cols {
            return Err(Error::input(
                file,
                format!(
                    "the design grid of {} × {} vertices holds {n} points; give a grid of at least \
                     2 × 2 vertices",
                    design.rows, design.cols
                ),
            ));
        }
        if coords.len() != n {
            return Err(Error::input(
                file,
                format!(
                    "{} coordinate pairs for a grid of {n} vertices; give one per vertex",
                    coords.len()
                ),
            ));
        }
        if tris.is_empty() || tris.iter().flatten().any(|&v| v >= n) {
            return Err(Error::input(
                file,
                "the triangles are empty or refer to vertices the grid does not have; \
                 triangulate this grid",
            ));
        }
        if coords
            .iter()
            .any(|c| !(c[0].is_finite() && c[1].is_finite()))
        {
            return Err(Error::input(
                file,
                "non-finite coordinates; remove degenerate faces from the surface",
            ));
        }
        // the image in the unit square, for the Locator (barycentric
        // coordinates are invariant under the similarity)
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for c in coords {
            for d in 0..2 {
                lo[d] = lo[d].min(c[d]);
                hi[d] = hi[d].max(c[d]);
            }
        }
        let size = (hi[0] - lo[0]).max(hi[1] - lo[1]);
        if !(size > 0.0 && size.is_finite()) {
            return Err(Error::input(
                file,
                "the coordinates of the surface span no area; remesh the surface",
            ));
        }
        let unit: Vec<[f64; 2]> = coords
            .iter()
            .map(|c| [(c[0] - lo[0]) / size, (c[1] - lo[1]) / size])
            .collect();
        let loc = Locator::new(unit, tris.to_vec());
        let cells = cells_per_side(coords, tris, size);
        let cell = size / cells as f64;
        let mut image = CoordImage {
            design,
            tris,
            file,
            loc,
            lo,
            size,
            cell,
            rect: [0; 4],
        };
        let na = (((hi[0] - lo[0]) / cell).ceil() as usize).clamp(1, cells);
        let nb = (((hi[1] - lo[1]) / cell).ceil() as usize).clamp(1, cells);
        // lattice points, na+1 along a by nb+1 along b, a fastest
        let good: Vec<bool> = (0..=nb)
            .flat_map(|b| (0..=na).map(move |a| (a, b)))
            .map(|(a, b)| {
                image
                    .inside(lo[0] + a as f64 * cell, lo[1] + b as f64 * cell)
                    .is_some()
            })
            .collect();
        let cell_in = |a: usize, b: usize| {
            let p = |a: usize, b: usize| good[b * (na + 1) + a];
            p(a, b) && p(a + 1, b) && p(a, b + 1) && p(a + 1, b + 1)
        };
        let Some(rect) = largest_rectangle(na, nb, cell_in) else {
            return Err(Error::input(
                file,
                "the coordinates of the surface hold no rectangle: the surface is too narrow or \
                 too folded to grid along these directions; use a larger piece",
            ));
        };
        image.rect = rect;
        Ok(image)
    }

    /// The triangle holding `(a, b)` and its barycentric coordinates, if
    /// inside the image.
    fn inside(&self, a: f64, b: f64) -> Option<(usize, [f64; 3])> {
        self.loc
            .locate((a - self.lo[0]) / self.size, (b - self.lo[1]) / self.size)
            .filter(|(_, l)| l[0].min(l[1]).min(l[2]) >= INSIDE)
    }

    /// The largest inscribed rectangle's extent `[along a, along b]` before
    /// the margins.
    pub fn extent(&self) -> [f64; 2] {
        let [a0, a1, b0, b1] = self.rect;
        [(a1 - a0) as f64 * self.cell, (b1 - b0) as f64 * self.cell]
    }

    /// Steps 2–3 of the module docs: at least `quads[0]` quads between rows
    /// and `quads[1]` between columns (not both zero).
    pub fn grid(&self, quads: [usize; 2]) -> Result<CoordGrid> {
        let file = self.file;
        if quads == [0, 0] {
            return Err(Error::input(
                file,
                "a grid at square steps needs at least one quad one way; ask for one or more",
            ));
        }
        let (lo, cell) = (self.lo, self.cell);
        let [a0, a1, b0, b1] = self.rect;
        // a node outside the image (a notch narrower than the margin) shrinks
        // the rectangle further: margins of ½, 1, 2, 4 cells
        let mut last_miss = None;
        for attempt in 0..SHRINK_ATTEMPTS {
            let margin = 0.5 * cell * f64::from(1u32 << attempt);
            let a_lo = lo[0] + a0 as f64 * cell + margin;
            let a_hi = lo[0] + a1 as f64 * cell - margin;
            let b_lo = lo[1] + b0 as f64 * cell + margin;
            let b_hi = lo[1] + b1 as f64 * cell - margin;
            let (a_ext, b_ext) = (a_hi - a_lo, b_hi - b_lo);
            if !(a_ext > 0.0 && b_ext > 0.0) {
                return Err(Error::input(
                    file,
                    "the largest rectangle of coordinates inside the surface is too small to \
                     grid; refine the surface or use a larger piece",
                ));
            }
            let mut step = f64::INFINITY;
            if quads[0] > 0 {
                step = b_ext / quads[0] as f64;
            }
            if quads[1] > 0 {
                step = step.min(a_ext / quads[1] as f64);
            }
            // as many nodes as fit (rounding slack so an exact fit is not lost)
            let fit = |ext: f64| ((ext / step) * (1.0 + 1e-12)).floor() as usize + 1;
            let cols = fit(a_ext).max(quads[1] + 1);
            let rows = fit(b_ext).max(quads[0] + 1);
            if cols < 2 || rows < 2 {
                let (q, other) = if cols < 2 {
                    (quads[0], "between rows")
                } else {
                    (quads[1], "between columns")
                };
                return Err(Error::input(
                    file,
                    format!(
                        "the largest rectangle of coordinates inside the surface is {a_ext:.3} × \
                         {b_ext:.3} (first × second coordinate): narrower one way than one square \
                         step of the {q} quads {other}; ask for more quads (smaller steps) or use \
                         a wider piece"
                    ),
                ));
            }
            if rows.saturating_mul(cols) > MAX_NODES {
                return Err(Error::input(
                    file,
                    format!(
                        "a grid of {} × {} quads at square steps would have {rows} × {cols} \
                         nodes, more than {MAX_NODES}; ask for fewer quads",
                        rows - 1,
                        cols - 1
                    ),
                ));
            }
            let origin = [
                a_lo + 0.5 * (a_ext - (cols - 1) as f64 * step).max(0.0),
                b_lo + 0.5 * (b_ext - (rows - 1) as f64 * step).max(0.0),
            ];
            match self.resample(origin, step, rows, cols) {
                Ok((points, params)) => {
                    return Ok(CoordGrid {
                        rows,
                        cols,
                        step,
                        origin,
                        params,
                        points,
                    })
                }
                Err(miss) => last_miss = Some(miss),
            }
        }
        let (i, j, a, b) = last_miss.unwrap_or_default();
        Err(Error::input(
            file,
            format!(
                "node ({i}, {j}) of the grid, coordinates ({a:.4}, {b:.4}), falls outside the \
                 surface's coordinate image even with the crop shrunk by {} cells; the image is \
                 too ragged at this resolution: refine the surface",
                0.5 * f64::from(1u32 << (SHRINK_ATTEMPTS - 1))
            ),
        ))
    }

    /// Nodes `(a0 + j·step, b0 + i·step)` located and interpolated: points
    /// and fractional indices of the design grid; the first node outside the
    /// image as `(i, j, a, b)` otherwise.
    #[allow(clippy::type_complexity)]
    fn resample(
        &self,
        [a0, b0]: [f64; 2],
        step: f64,
        rows: usize,
        cols: usize,
    ) -> std::result::Result<(Vec<Vec3>, Vec<[f64; 2]>), (usize, usize, f64, f64)> {
        let design = self.design;
        let dcols = design.cols;
        let mut pts = Vec::with_capacity(rows * cols);
        let mut params = Vec::with_capacity(rows * cols);
        for i in 0..rows {
            for j in 0..cols {
                let (a, b) = (a0 + j as f64 * step, b0 + i as f64 * step);
                let Some((t, l)) = self.inside(a, b) else {
                    return Err((i, j, a, b));
                };
                let tri = self.tris[t];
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
}

/// Cells along the longer side of the image: [`CELLS_PER_EDGE`] per mean
/// triangle edge in the coordinates, within `[MIN_CELLS, MAX_CELLS]`.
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

    #[test]
    fn a_sheet_in_its_own_coordinates() {
        // coordinates (a, b) = (y, x) on a 2 × 1 sheet: columns follow y
        let g = Grid::from_fn(11, 11, (0.0, 2.0), (0.0, 1.0), |x, y| Vec3::new(x, y, 0.0));
        let tris = g.triangles();
        let coords: Vec<[f64; 2]> = g.pts.iter().map(|p| [p.y, p.x]).collect();
        let cg = coord_grid(&g, &tris, &coords, [0, 4], Path::new("s.obj")).expect("a grid");
        assert_eq!(cg.cols, 5);
        assert!(cg.rows >= 9, "{}", cg.rows);
        for i in 0..cg.rows {
            for j in 0..cg.cols {
                let p = cg.points[i * cg.cols + j];
                let want = [
                    cg.origin[1] + i as f64 * cg.step,
                    cg.origin[0] + j as f64 * cg.step,
                ];
                assert!((p.x - want[0]).abs() < 1e-12 && (p.y - want[1]).abs() < 1e-12);
                let rc = cg.params[i * cg.cols + j];
                assert!((rc[0] - 5.0 * p.x).abs() < 1e-9 && (rc[1] - 10.0 * p.y).abs() < 1e-9);
            }
        }
        for q in [[0, 0], [0, 2000]] {
            let e = coord_grid(&g, &tris, &coords, q, Path::new("s.obj")).unwrap_err();
            assert_eq!(e.exit_code(), 2, "{e}");
        }
        let e = coord_grid(&g, &tris, &coords[1..], [2, 2], Path::new("s.obj")).unwrap_err();
        assert_eq!(e.exit_code(), 2, "{e}");
    }
}
