//! Panel layout: the structured grid behind a quad mesh, a smooth
//! interpolation of it, and the split into panels resampled on the design
//! surface (`docs/design.md`, "The pipeline" and "Data model").
//!
//! In: a [`PolyMesh`] (from an OBJ) and the layout (`rows × cols`, or one panel
//! per OBJ group) and a `resolution`. Out: [`Panel`]s, each a
//! `resolution × resolution` vertex [`Grid`] lying on the design surface.
//!
//! - [`detect_grid`] recovers the `rows × cols` vertex grid from connectivity
//!   alone (vertex order in the file and the grid's orientation are
//!   arbitrary): start at a corner (a vertex on one face), walk the faces
//!   across edges down the first column and along every row, then check that
//!   every vertex and face landed exactly once.
//! - [`GridSurface`] is the tensor-product cubic spline through the grid
//!   points (uniform knots in index space, not-a-knot ends): C², and O(h⁴)
//!   accurate, so panels cut anywhere — not only on grid lines — carry the
//!   design's curvature, which is measured on them.
//! - [`split_grid`] cuts `[0,1]²` evenly into `rows × cols` panels; ids
//!   `R{row}C{col}`, 1-based, two digits (`R01C03`).
//! - [`split_groups`]: each OBJ group is one panel, itself a quad grid.

use crate::mesh::fmt::fmt_sig;
use crate::mesh::poly::PolyMesh;
use crate::mesh::samples::ParamSurface;
use crate::mesh::Grid;
use crate::{Error, Result, Vec3};
use nalgebra::DMatrix;
use rayon::prelude::*;
use std::collections::HashMap;
use std::path::Path;

/// One panel of the layout.
#[derive(Clone, Debug, PartialEq)]
pub struct Panel {
    /// `R01C01`-style in grid mode, the group name in groups mode.
    pub id: String,
    /// Panel row and column, 0-based (grid mode only).
    pub row: Option<usize>,
    pub col: Option<usize>,
    /// `resolution × resolution` vertices on the design surface.
    pub grid: Grid,
}

/// The panel id of 0-based `(row, col)`: `R01C01` for `(0, 0)`.
pub fn panel_id(row: usize, col: usize) -> String {
    format!("R{:02}C{:02}", row + 1, col + 1)
}

fn fmt_point(p: &Vec3) -> String {
    format!(
        "({}, {}, {})",
        fmt_sig(p.x, 6),
        fmt_sig(p.y, 6),
        fmt_sig(p.z, 6)
    )
}

/// The structured grid of a mesh of quads, from connectivity. Refuses, naming
/// `file` and the offending face or vertex (1-based, as in the file), anything
/// that is not a single structured quad grid: other polygons, non-manifold
/// edges, holes or irregular vertices, several pieces, closed strips.
///
/// The grid starts at the corner that comes first in the file; its first
/// direction (rows) follows the winding of that corner's face, so the grid's
/// face normals agree with the file's face winding (by majority, if mixed).
pub fn detect_grid(mesh: &PolyMesh, file: &Path) -> Result<Grid> {
    Ok(detect_grid_order(mesh, file)?.0)
}

/// [`detect_grid`], and for each grid point (grid order) the index of its
/// vertex in `mesh`, to map per-vertex results back to the file's order.
pub fn detect_grid_order(mesh: &PolyMesh, file: &Path) -> Result<(Grid, Vec<usize>)> {
    let faces: Vec<usize> = (0..mesh.faces.len()).collect();
    detect_grid_of_faces_order(mesh, &faces, file, "")
}

/// [`detect_grid`] restricted to some faces of `mesh`; `context` prefixes messages.
fn detect_grid_of_faces(
    mesh: &PolyMesh,
    faces: &[usize],
    file: &Path,
    context: &str,
) -> Result<Grid> {
    Ok(detect_grid_of_faces_order(mesh, faces, file, context)?.0)
}

fn detect_grid_of_faces_order(
    mesh: &PolyMesh,
    faces: &[usize],
    file: &Path,
    context: &str,
) -> Result<(Grid, Vec<usize>)> {
    let err = |msg: String| Error::input(file, format!("{context}{msg}"));
    if faces.is_empty() {
        return Err(err("no faces, so no quad grid".into()));
    }
    for &f in faces {
        let face = &mesh.faces[f];
        if face.len() != 4 {
            return Err(err(format!(
                "face {} has {} corners; the surface must be a structured grid of quads only (remesh it as quads, e.g. from the NURBS surface's control grid or a UV quad remesh)",
                f + 1,
                face.len()
            )));
        }
        if let Some(&v) = face.iter().find(|&&v| v >= mesh.vertices.len()) {
            return Err(err(format!(
                "face {} refers to vertex {} of {}",
                f + 1,
                v + 1,
                mesh.vertices.len()
            )));
        }
        for a in 0..4 {
            for b in a + 1..4 {
                if face[a] == face[b] {
                    return Err(err(format!(
                        "face {} uses vertex {} twice",
                        f + 1,
                        face[a] + 1
                    )));
                }
            }
        }
    }
    // Edge → faces, and faces per vertex.
    let mut edge_faces: HashMap<(usize, usize), Vec<usize>> = HashMap::new();
    let mut valence = vec![0usize; mesh.vertices.len()];
    for &f in faces {
        let q = &mesh.faces[f];
        for k in 0..4 {
            valence[q[k]] += 1;
            let (a, b) = (q[k], q[(k + 1) % 4]);
            edge_faces.entry((a.min(b), a.max(b))).or_default().push(f);
        }
    }
    for &f in faces {
        let q = &mesh.faces[f];
        for k in 0..4 {
            let (a, b) = (q[k], q[(k + 1) % 4]);
            let n = edge_faces[&(a.min(b), a.max(b))].len();
            if n > 2 {
                return Err(err(format!(
                    "the edge between vertices {} and {} is shared by {n} faces (non-manifold); a quad grid has at most 2 faces per edge",
                    a + 1,
                    b + 1
                )));
            }
        }
    }
    let used: Vec<usize> = (0..valence.len()).filter(|&v| valence[v] > 0).collect();
    if let Some(&v) = used.iter().find(|&&v| !matches!(valence[v], 1 | 2 | 4)) {
        return Err(err(format!(
            "vertex {} at {} is on {} faces, but in a structured quad grid every vertex is on 4 faces (interior), 2 (boundary) or 1 (corner): there is a hole, an irregular vertex or a T-junction here",
            v + 1,
            fmt_point(&mesh.vertices[v]),
            valence[v]
        )));
    }
    let corners: Vec<usize> = used.iter().copied().filter(|&v| valence[v] == 1).collect();
    if corners.is_empty() {
        return Err(err(
            "no corner vertex (a vertex on exactly one face): the mesh is closed or periodic (e.g. a full cylinder); cut it open into one four-sided grid".into(),
        ));
    }
    if corners.len() != 4 {
        return Err(err(format!(
            "{} corner vertices (vertices on exactly one face) where one structured grid has 4: the mesh has several pieces or an irregular outline (in grid mode the surface must be a single four-sided quad grid; use layout mode \"groups\" for one grid per OBJ group)",
            corners.len()
        )));
    }

    let neighbour = |f: usize, a: usize, b: usize| -> Option<usize> {
        edge_faces[&(a.min(b), a.max(b))]
            .iter()
            .copied()
            .find(|&g| g != f)
    };
    // In face g (a quad), the corner adjacent to `a` other than `b`.
    let across = |g: usize, a: usize, b: usize| -> usize {
        let q = &mesh.faces[g];
        let k = q.iter().position(|&x| x == a).expect("shared edge");
        let (prev, next) = (q[(k + 3) % 4], q[(k + 1) % 4]);
        if prev == b {
            next
        } else {
            prev
        }
    };

    // Start face, rotated to begin at the corner: [c, a, d, b] = v(0,0), v(1,0), v(1,1), v(0,1).
    let c = corners[0];
    let f0 = *faces
        .iter()
        .find(|&&f| mesh.faces[f].contains(&c))
        .expect("corner lies on a face");
    let q = &mesh.faces[f0];
    let k = q.iter().position(|&x| x == c).expect("corner in its face");
    let start = [q[k], q[(k + 1) % 4], q[(k + 2) % 4], q[(k + 3) % 4]];

    // First column of faces, walking across the edge v(i+1,0)–v(i+1,1).
    let mut column = vec![(f0, start)];
    loop {
        let &(f, [_, p10, p11, _]) = column.last().expect("non-empty");
        let Some(g) = neighbour(f, p10, p11) else {
            break;
        };
        if column.len() > faces.len() {
            return Err(err("the faces form a closed strip, not a grid".into()));
        }
        let p20 = across(g, p10, p11);
        let p21 = across(g, p11, p10);
        column.push((g, [p10, p20, p21, p11]));
    }
    let rows = column.len() + 1;
    let mut table: Vec<Vec<usize>> = Vec::with_capacity(rows);
    let mut visited = vec![false; mesh.faces.len()];
    let mut cols = 0usize;
    for (i, &(f, quad)) in column.iter().enumerate() {
        let mut top = vec![quad[0], quad[3]];
        let mut bottom = vec![quad[1], quad[2]];
        let mut cur = (f, quad);
        loop {
            let (f, [_, _, p11, p01]) = cur;
            if visited[f] {
                return Err(err(format!(
                    "face {} is reached twice while walking the grid: the faces do not form one structured grid (closed or twisted strip)",
                    f + 1
                )));
            }
            visited[f] = true;
            let Some(g) = neighbour(f, p01, p11) else {
                break;
            };
            let p02 = across(g, p01, p11);
            let p12 = across(g, p11, p01);
            top.push(p02);
            bottom.push(p12);
            cur = (g, [p01, p11, p12, p02]);
        }
        if i == 0 {
            cols = top.len();
            table.push(top);
        } else if top.len() != cols || table[i] != top {
            return Err(err(format!(
                "row {} of quads does not line up with row {} (it has {} quads where the first row has {}): the mesh is not a structured grid (a hole, a T-junction or an irregular outline)",
                i + 1,
                i,
                top.len() - 1,
                cols - 1
            )));
        }
        table.push(bottom);
    }
    if let Some(&f) = faces.iter().find(|&&f| !visited[f]) {
        return Err(err(format!(
            "face {} is not part of the grid that starts at vertex {}: the mesh has several pieces (in grid mode the surface must be one quad grid)",
            f + 1,
            c + 1
        )));
    }
    let mut seen = vec![false; mesh.vertices.len()];
    for &v in table.iter().flatten() {
        if seen[v] {
            return Err(err(format!(
                "vertex {} at {} appears twice in the grid: the grid closes on itself; cut it open",
                v + 1,
                fmt_point(&mesh.vertices[v])
            )));
        }
        seen[v] = true;
    }

    // Orientation: the (i, j) frame follows the start face; if most faces
    // wind the other way, follow them.
    let mut at = vec![(0i64, 0i64); mesh.vertices.len()];
    for (i, row) in table.iter().enumerate() {
        for (j, &v) in row.iter().enumerate() {
            at[v] = (i as i64, j as i64);
        }
    }
    let votes: i64 = faces
        .iter()
        .map(|&f| {
            let q = &mesh.faces[f];
            // twice the signed area of the face in (i, j) index space
            let a: i64 = (0..4)
                .map(|k| {
                    let (x0, y0) = at[q[k]];
                    let (x1, y1) = at[q[(k + 1) % 4]];
                    x0 * y1 - x1 * y0
                })
                .sum();
            a.signum()
        })
        .sum();
    let (r, cc, order): (usize, usize, Vec<usize>) = if votes < 0 {
        // transposing swaps the parameter directions, reversing the orientation
        let order = (0..cols)
            .flat_map(|j| (0..rows).map(move |i| (i, j)))
            .map(|(i, j)| table[i][j])
            .collect();
        (cols, rows, order)
    } else {
        (rows, cols, table.iter().flatten().copied().collect())
    };
    let pts = order.iter().map(|&v| mesh.vertices[v]).collect();
    Ok((Grid::new(r, cc, pts), order))
}

/// Uniform cubic B-spline basis on one knot span, `t ∈ [0, 1]`: values and
/// first and second derivatives of the four weights.
fn bspline_basis(t: f64) -> [[f64; 4]; 3] {
    let (t2, t3) = (t * t, t * t * t);
    let s = 1.0 - t;
    [
        [
            s * s * s / 6.0,
            (3.0 * t3 - 6.0 * t2 + 4.0) / 6.0,
            (-3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0) / 6.0,
            t3 / 6.0,
        ],
        [
            -s * s / 2.0,
            (3.0 * t2 - 4.0 * t) / 2.0,
            (-3.0 * t2 + 2.0 * t + 1.0) / 2.0,
            t2 / 2.0,
        ],
        [s, 3.0 * t - 2.0, -3.0 * t + 1.0, t],
    ]
}

/// The `(n+2) × n` matrix taking `n` samples at knots `0..n-1` to the control
/// points of the interpolating uniform cubic B-spline. End conditions:
/// not-a-knot (no third-derivative jump at knots 1 and n−2) for n ≥ 4, the
/// interpolating parabola for n = 3 and the line for n = 2.
fn interpolation_matrix(n: usize) -> DMatrix<f64> {
    assert!(n >= 2);
    let m = n + 2;
    let mut a = DMatrix::<f64>::zeros(m, m);
    for k in 0..n {
        a[(k + 1, k)] = 1.0 / 6.0;
        a[(k + 1, k + 1)] = 4.0 / 6.0;
        a[(k + 1, k + 2)] = 1.0 / 6.0;
    }
    let (first, last): (&[f64], &[f64]) = match n {
        2 => (&[1.0, -2.0, 1.0], &[1.0, -2.0, 1.0]),
        3 => (&[-1.0, 3.0, -3.0, 1.0], &[-1.0, 3.0, -3.0, 1.0]),
        _ => (&[1.0, -4.0, 6.0, -4.0, 1.0], &[1.0, -4.0, 6.0, -4.0, 1.0]),
    };
    for (k, &w) in first.iter().enumerate() {
        a[(0, k)] = w;
    }
    for (k, &w) in last.iter().enumerate() {
        a[(m - 1, m - last.len() + k)] = w;
    }
    let inv = a
        .lu()
        .try_inverse()
        .expect("B-spline interpolation matrix is invertible");
    inv.columns(1, n).into_owned()
}

/// A structured grid as a smooth surface over `[0,1]²`: the tensor-product
/// cubic spline through its points (`u` along rows, `v` along columns, as
/// [`Grid::from_fn`]). Passes through every grid point; C².
#[derive(Clone, Debug)]
pub struct GridSurface {
    grid: Grid,
    /// `(rows+2) × (cols+2)` control points, row-major.
    ctrl: Vec<Vec3>,
}

impl GridSurface {
    pub fn new(g: Grid) -> Self {
        let (r, c) = (g.rows, g.cols);
        let mu = interpolation_matrix(r);
        let mv = interpolation_matrix(c);
        let mut ctrl = vec![Vec3::zeros(); (r + 2) * (c + 2)];
        for d in 0..3 {
            let x = DMatrix::from_fn(r, c, |i, j| g.pts[i * c + j][d]);
            let y = &mu * x * mv.transpose();
            for a in 0..r + 2 {
                for b in 0..c + 2 {
                    ctrl[a * (c + 2) + b][d] = y[(a, b)];
                }
            }
        }
        GridSurface { grid: g, ctrl }
    }

    /// The interpolated grid.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    fn span(n: usize, u: f64) -> (usize, f64) {
        let s = u.clamp(0.0, 1.0) * (n - 1) as f64;
        let k = (s.floor() as usize).min(n - 2);
        (k, s - k as f64)
    }

    /// Position and derivatives with respect to `(u, v)`:
    /// `[p, p_u, p_v, p_uu, p_uv, p_vv]`.
    pub fn eval_derivatives(&self, u: f64, v: f64) -> [Vec3; 6] {
        let (r, c) = (self.grid.rows, self.grid.cols);
        let (ku, tu) = Self::span(r, u);
        let (kv, tv) = Self::span(c, v);
        let bu = bspline_basis(tu);
        let bv = bspline_basis(tv);
        let (su, sv) = ((r - 1) as f64, (c - 1) as f64);
        let mut out = [Vec3::zeros(); 6];
        // (derivative order in u, in v) for each output
        const ORDERS: [(usize, usize); 6] = [(0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2)];
        for a in 0..4 {
            for b in 0..4 {
                let p = self.ctrl[(ku + a) * (c + 2) + kv + b];
                for (o, &(du, dv)) in ORDERS.iter().enumerate() {
                    out[o] += p * (bu[du][a] * bv[dv][b]);
                }
            }
        }
        for (o, &(du, dv)) in ORDERS.iter().enumerate() {
            out[o] *= su.powi(du as i32) * sv.powi(dv as i32);
        }
        out
    }

    /// The foot of `p` on the spline near the parameters `uv0` (e.g. from
    /// the closest point on the grid's triangles): Gauss–Newton on
    /// `|S(u, v) − p|²`, kept inside `[0,1]²`. Why not the triangles alone:
    /// their chords sit `O(h²)` off the surface, more than the figures the
    /// callers measure.
    pub fn closest_from(&self, p: &Vec3, uv0: [f64; 2]) -> ([f64; 2], Vec3) {
        let mut uv = [uv0[0].clamp(0.0, 1.0), uv0[1].clamp(0.0, 1.0)];
        for _ in 0..8 {
            let [s, su, sv, ..] = self.eval_derivatives(uv[0], uv[1]);
            let r = s - p;
            let (a, b, c) = (su.dot(&su), su.dot(&sv), sv.dot(&sv));
            let det = a * c - b * b;
            if !(det > 0.0) {
                break;
            }
            let (gu, gv) = (su.dot(&r), sv.dot(&r));
            let du = (c * gu - b * gv) / det;
            let dv = (a * gv - b * gu) / det;
            uv = [(uv[0] - du).clamp(0.0, 1.0), (uv[1] - dv).clamp(0.0, 1.0)];
            if du.abs().max(dv.abs()) < 1e-15 {
                break;
            }
        }
        (uv, self.eval(uv[0], uv[1]))
    }
}

impl ParamSurface for GridSurface {
    fn eval(&self, u: f64, v: f64) -> Vec3 {
        let (r, c) = (self.grid.rows, self.grid.cols);
        let (ku, tu) = Self::span(r, u);
        let (kv, tv) = Self::span(c, v);
        let bu = bspline_basis(tu)[0];
        let bv = bspline_basis(tv)[0];
        let mut p = Vec3::zeros();
        for a in 0..4 {
            let mut row = Vec3::zeros();
            for b in 0..4 {
                row += self.ctrl[(ku + a) * (c + 2) + kv + b] * bv[b];
            }
            p += row * bu[a];
        }
        p
    }
}

/// Refuse a `rows × cols` split that the grid cannot carry: at least one
/// panel each way, and no more panels than the grid has quads each way.
pub fn check_split(grid: &Grid, rows: usize, cols: usize, file: &Path) -> Result<()> {
    let (qr, qc) = (grid.rows - 1, grid.cols - 1);
    if rows == 0 || cols == 0 {
        return Err(Error::input(
            file,
            format!("cannot split into {rows} x {cols} panels; `layout.rows` and `layout.cols` must be at least 1"),
        ));
    }
    if rows > qr || cols > qc {
        return Err(Error::input(
            file,
            format!(
                "cannot split a grid of {qr} x {qc} quads ({} x {} vertices) into {rows} x {cols} panels: at most {qr} rows and {qc} columns; lower `layout.rows`/`layout.cols` or give a finer grid",
                grid.rows, grid.cols
            ),
        ));
    }
    Ok(())
}

/// Split `[0,1]²` of `surface` evenly into `rows × cols` panels, each sampled
/// as a `resolution × resolution` grid; panel `(r, c)` covers
/// `u ∈ [r/rows, (r+1)/rows]`, `v ∈ [c/cols, (c+1)/cols]`. Row-major order,
/// ids `R01C01`, ... Panics if `resolution < 2` (see [`split_design_grid`] for
/// the checked form).
pub fn split_grid(
    surface: &dyn ParamSurface,
    rows: usize,
    cols: usize,
    resolution: usize,
) -> Vec<Panel> {
    assert!(resolution >= 2, "panel resolution must be at least 2");
    (0..rows * cols)
        .into_par_iter()
        .map(|k| {
            let (r, c) = (k / cols, k % cols);
            // Parameters as exact ratios of integers, so the points two panels
            // share on a seam are computed from identical (u, v): seams close exactly.
            let n = resolution - 1;
            let mut pts = Vec::with_capacity(resolution * resolution);
            for i in 0..resolution {
                let u = (r * n + i) as f64 / (rows * n) as f64;
                for j in 0..resolution {
                    let v = (c * n + j) as f64 / (cols * n) as f64;
                    pts.push(surface.eval(u, v));
                }
            }
            Panel {
                id: panel_id(r, c),
                row: Some(r),
                col: Some(c),
                grid: Grid::new(resolution, resolution, pts),
            }
        })
        .collect()
}

fn check_resolution(resolution: usize) -> Result<()> {
    if resolution < 2 {
        return Err(Error::Usage(format!(
            "panel resolution {resolution} is too small: a panel grid needs at least 2 x 2 vertices (`layout.resolution`, default 32)"
        )));
    }
    Ok(())
}

/// Grid mode in one call: check the split ([`check_split`]), interpolate the
/// design grid ([`GridSurface`]) and split it ([`split_grid`]).
pub fn split_design_grid(
    grid: &Grid,
    rows: usize,
    cols: usize,
    resolution: usize,
    file: &Path,
) -> Result<Vec<Panel>> {
    check_split(grid, rows, cols, file)?;
    check_resolution(resolution)?;
    let s = GridSurface::new(grid.clone());
    Ok(split_grid(&s, rows, cols, resolution))
}

/// Groups mode: every OBJ group is one panel, resampled to `resolution ×
/// resolution` over its whole parameter square; id = group name. A group
/// that is a structured quad grid is resampled on the spline through it
/// ([`GridSurface`]), as ever; any other group (triangles, n-gons, irregular
/// vertices) must be a disk and is mapped harmonically onto the square with
/// four corners where its seams meet ([`crate::param::groups`]). Refuses a
/// group that is not a disk (naming the group and what it is) and group
/// names unfit for file names.
pub fn split_groups(mesh: &PolyMesh, file: &Path, resolution: usize) -> Result<Vec<Panel>> {
    check_resolution(resolution)?;
    let groups: Vec<usize> = (0..mesh.groups.len())
        .filter(|&g| !mesh.groups[g].1.is_empty())
        .collect();
    if groups.is_empty() {
        return Err(Error::input(file, "no faces, so no panels"));
    }
    for &g in &groups {
        let name = &mesh.groups[g].0;
        if name.is_empty()
            || name == "."
            || name == ".."
            || name
                .chars()
                .any(|ch| ch == '/' || ch == '\\' || ch.is_control() || ":*?\"<>|".contains(ch))
        {
            return Err(Error::input(
                file,
                format!("group `{name}` cannot be a panel id: panel ids name output files; rename the group using letters, digits, `-`, `_` or `.`"),
            ));
        }
    }
    let ctx = crate::param::groups::GroupContext::new(mesh);
    let sample = |s: &dyn ParamSurface| {
        Grid::from_fn(resolution, resolution, (0.0, 1.0), (0.0, 1.0), |u, v| {
            s.eval(u, v)
        })
    };
    // Results in group order; the first failing group (in order) is reported.
    let out: Vec<Result<Panel>> = groups
        .par_iter()
        .map(|&g| {
            let (name, faces) = &mesh.groups[g];
            let grid = match group_grid(mesh, faces, file, name) {
                Some(grid) => sample(&GridSurface::new(grid)),
                None => sample(&crate::param::groups::group_surface(mesh, g, &ctx, file)?),
            };
            Ok(Panel {
                id: name.clone(),
                row: None,
                col: None,
                grid,
            })
        })
        .collect();
    out.into_iter().collect()
}

/// A group's structured quad grid, if it is one.
fn group_grid(mesh: &PolyMesh, faces: &[usize], file: &Path, name: &str) -> Option<Grid> {
    detect_grid_of_faces(mesh, faces, file, &format!("group `{name}`: ")).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spline_reproduces_cubics_exactly() {
        // not-a-knot interpolation is exact on cubic polynomials (in index space)
        for n in [4usize, 5, 9, 17] {
            let m = interpolation_matrix(n);
            let f = |s: f64| 0.3 * s * s * s - s * s + 2.0 * s - 1.0;
            let data = nalgebra::DVector::from_fn(n, |k, _| f(k as f64));
            let ctrl = &m * data;
            for q in 0..(10 * (n - 1)) {
                let s = q as f64 / 10.0;
                let k = (s.floor() as usize).min(n - 2);
                let b = bspline_basis(s - k as f64)[0];
                let val: f64 = (0..4).map(|a| ctrl[k + a] * b[a]).sum();
                assert!((val - f(s)).abs() < 1e-10, "n={n} s={s}: {val} vs {}", f(s));
            }
        }
        for n in [2usize, 3] {
            let m = interpolation_matrix(n);
            let f = |s: f64| {
                if n == 2 {
                    1.0 + 2.0 * s
                } else {
                    s * s - 3.0 * s
                }
            };
            let data = nalgebra::DVector::from_fn(n, |k, _| f(k as f64));
            let ctrl = &m * data;
            for q in 0..=(10 * (n - 1)) {
                let s = q as f64 / 10.0;
                let k = (s.floor() as usize).min(n - 2);
                let b = bspline_basis(s - k as f64)[0];
                let val: f64 = (0..4).map(|a| ctrl[k + a] * b[a]).sum();
                assert!((val - f(s)).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn basis_derivatives_match_finite_differences() {
        let h = 1e-6;
        for &t in &[0.1, 0.5, 0.9] {
            let b = bspline_basis(t);
            let bp = bspline_basis(t + h);
            let bm = bspline_basis(t - h);
            for a in 0..4 {
                assert!(((bp[0][a] - bm[0][a]) / (2.0 * h) - b[1][a]).abs() < 1e-8);
                assert!(((bp[1][a] - bm[1][a]) / (2.0 * h) - b[2][a]).abs() < 1e-8);
            }
            assert!((b[0].iter().sum::<f64>() - 1.0).abs() < 1e-15);
        }
    }
}
