//! What `isopanel check` says about the design surface, once the config is
//! valid: it reads the surface as `run` would and reports what the layout
//! will meet (`docs/design.md`, "The pipeline").
//!
//! In: a validated [`Config`]. Out: a [`Survey`] — report lines (format,
//! vertex and face counts, irregular vertices, topology, structured grid or
//! not, texture coordinates, the parametrization `layout.param` selects, the
//! corners, the size in model units and metres, the panels the layout will
//! make) and warnings (a size implausible for `project.units`, with the unit
//! the model was likely drawn in). Refuses, as `run` would, what the layout
//! cannot use: an unreadable file, a non-manifold mesh or a surface that is
//! not a disk in grid mode, a `layout.param` the surface cannot give, a
//! corner not on the boundary.

use std::collections::HashSet;
use std::path::Path;

use crate::config::{Config, LayoutMode, ParamMode, SurfaceSource, PLAUSIBLE_EXTENT_M};
use crate::mesh::fmt::fmt_sig;
use crate::mesh::io::{read_surface, UvStatus};
use crate::mesh::layout::detect_grid;
use crate::mesh::topology::{topology, Topology};
use crate::mesh::{samples, Grid, PolyMesh};
use crate::{Error, Result};

/// `check`'s findings about the design surface.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Survey {
    /// One finding per line, `key: value`.
    pub lines: Vec<String>,
    /// What may be wrong without being an error.
    pub warnings: Vec<String>,
}

/// Read the surface `cfg` names and say what the layout will make of it.
pub fn survey(cfg: &Config) -> Result<Survey> {
    let mut s = Survey::default();
    let (file, mesh, format, uv) = match cfg.surface.source() {
        SurfaceSource::Obj(path) => {
            let f = read_surface(path)?;
            cfg.check_surface_extent(path, &f.mesh.vertices)?;
            (path.to_path_buf(), f.mesh, f.format, f.uv)
        }
        SurfaceSource::Sample(name) => {
            let unknown = || {
                cfg.value_error(
                    "surface.sample",
                    format!("unknown sample `{name}`; see `isopanel sample --list`"),
                )
            };
            samples::surface(name).ok_or_else(unknown)?;
            let g = samples::sample_grid(name).ok_or_else(unknown)?;
            let mesh = PolyMesh {
                faces: g.faces().iter().map(|f| f.to_vec()).collect(),
                groups: vec![("default".into(), (0..g.faces().len()).collect())],
                vertices: g.pts,
                uv: None,
            };
            (
                format!("sample:{name}").into(),
                mesh,
                format!("built-in sample `{name}`"),
                UvStatus::Absent,
            )
        }
    };
    let sample = matches!(cfg.surface.source(), SurfaceSource::Sample(_));
    if sample {
        s.lines
            .push(format!("surface: {format} (its committed grid)"));
    } else {
        s.lines
            .push(format!("surface: {} ({format})", file.display()));
    }

    let arity = |n: usize| mesh.faces.iter().filter(|f| f.len() == n).count();
    let (tri, quad) = (arity(3), arity(4));
    let ngon = mesh.faces.len() - tri - quad;
    s.lines.push(format!(
        "mesh: {} vertices, {} faces ({tri} triangles, {quad} quads, {ngon} larger polygons)",
        mesh.vertices.len(),
        mesh.faces.len()
    ));

    let grid_mode = cfg.layout.mode == LayoutMode::Grid;
    let topo = match topology(mesh.vertices.len(), &mesh.faces) {
        Ok(t) => Some(t),
        // grid mode maps the whole surface: it must be a manifold (as `run`
        // refuses it); groups are mapped one by one
        Err(d) if grid_mode => return Err(Error::input(&file, d.message())),
        Err(d) => {
            s.lines.push(format!(
                "topology: not an oriented 2-manifold as a whole: {}",
                d.message()
            ));
            None
        }
    };
    if let Some(t) = &topo {
        s.lines.push(format!(
            "irregular vertices: {} (interior vertices not on 4 quads or 6 triangles)",
            irregular_vertices(&mesh, t)
        ));
        s.lines.push(format!("topology: {}", t.describe()));
    }

    let grid = if grid_mode {
        match detect_grid(&mesh, &file) {
            Ok(g) => {
                s.lines.push(format!(
                    "structured quad grid: yes, {} × {} vertices",
                    g.rows, g.cols
                ));
                Some(g)
            }
            Err(e) => {
                // what breaks the structure, without the advice to remesh:
                // the other parametrizations take any disk
                let why = match &e {
                    Error::Input { msg, .. } => {
                        let cut = ["; ", " (in grid mode"]
                            .iter()
                            .filter_map(|c| msg.find(c))
                            .min()
                            .unwrap_or(msg.len());
                        msg[..cut].to_string()
                    }
                    e => e.to_string(),
                };
                s.lines.push(format!("structured quad grid: no ({why})"));
                if let Some(t) = &topo {
                    t.require_disk(&file)?;
                }
                None
            }
        }
    } else {
        None
    };
    s.lines
        .push(format!("texture coordinates: {}", uv.describe()));

    // the four boundary arcs between given corners, when they are in order
    let mut corner_sides: Option<(f64, f64)> = None;
    if sample {
        // split on its analytic parametrization (`layout`)
        s.lines
            .push("parametrization: the sample's analytic (u, v) parameters".into());
    } else if grid_mode {
        let param = param_line(cfg, grid.is_some(), &uv, &file)?;
        s.lines.push(format!("parametrization: {param}"));
        let chosen =
            crate::pipeline::analyze::choose_param(cfg, grid.is_some(), uv == UvStatus::Complete);
        let corners = match (chosen, cfg.layout.corners) {
            (ParamMode::Grid, _) => "the grid's four corners".to_string(),
            (ParamMode::Uv, _) => "from the texture coordinates".to_string(),
            (ParamMode::Harmonic, Some(c)) => {
                check_corners(cfg, &mesh, topo.as_ref(), c, &file)?;
                corner_sides = topo.as_ref().and_then(|t| boundary_sides(&mesh, t, c));
                format!(
                    "vertices {}, {}, {}, {} (layout.corners)",
                    c[0], c[1], c[2], c[3]
                )
            }
            (ParamMode::Harmonic, None) => match topo.as_ref().filter(|t| t.is_disk()) {
                Some(t) if t.boundary_loops[0].len() >= 4 => {
                    let lp = &t.boundary_loops[0];
                    let tris = crate::param::triangulate::triangulate(&mesh.vertices, &mesh.faces);
                    let pos = crate::param::auto_corners(&mesh.vertices, &tris, lp);
                    let c = pos.map(|k| lp[k] + 1);
                    corner_sides = boundary_sides(&mesh, t, c);
                    format!(
                        "vertices {}, {}, {}, {}, found automatically (the four sharpest turns \
                         of the boundary; set layout.corners to choose others)",
                        c[0], c[1], c[2], c[3]
                    )
                }
                _ => "found automatically (the four sharpest turns of the boundary)".to_string(),
            },
        };
        s.lines.push(format!("corners: {corners}"));
    }

    // size, in model units and metres
    let units = cfg.project.units;
    let (lo, hi) = crate::mesh::grid::points_bbox(&mesh.vertices);
    let d = hi - lo;
    let diag = d.norm();
    let m = units.to_mm() / 1000.0;
    let g3 = |x: f64| fmt_sig(x, 3);
    let dims = |k: f64| format!("{} × {} × {}", g3(d.x * k), g3(d.y * k), g3(d.z * k));
    let mut size = format!(
        "size: {} {} (bounding box; diagonal {} {})",
        dims(1.0),
        units.name(),
        g3(diag),
        units.name()
    );
    if units.name() != "m" {
        size.push_str(&format!(" = {} m", dims(m)));
    }
    s.lines.push(size);
    let diag_m = diag * m;
    if !(PLAUSIBLE_EXTENT_M.0..=PLAUSIBLE_EXTENT_M.1).contains(&diag_m) {
        let guess = match units.likely_intended(diag) {
            Some(u) => format!(": is it in {0}? set project.units = \"{0}\"", u.name()),
            None => format!(
                ": check project.units (\"{}\") and the export",
                units.name()
            ),
        };
        let in_m = if units.name() == "m" {
            String::new()
        } else {
            format!(" ({} m)", g3(diag_m))
        };
        s.warnings.push(format!(
            "{}: the surface is {} {} across{in_m}, implausible for a building's skin (between {} m and {} m){guess}",
            file.display(),
            g3(diag),
            units.name(),
            PLAUSIBLE_EXTENT_M.0,
            PLAUSIBLE_EXTENT_M.1
        ));
    }

    // what the layout will make
    let res = cfg.layout.resolution;
    let layout = match cfg.layout.mode {
        LayoutMode::Grid => {
            let (rows, cols) = (cfg.layout.rows.unwrap_or(1), cfg.layout.cols.unwrap_or(1));
            let about = match grid.as_ref().map(grid_sides).or(corner_sides) {
                Some((w, h)) => format!(
                    "about {} × {} m",
                    g3(w * m / cols as f64),
                    g3(h * m / rows as f64)
                ),
                None => {
                    let a = area(&mesh) * m * m / (rows * cols) as f64;
                    format!("about {} m² each", g3(a))
                }
            };
            format!(
                "{rows} × {cols} = {} panels of {about}, {res} × {res} vertices each",
                rows * cols
            )
        }
        LayoutMode::Groups => {
            let n = mesh.groups.len();
            format!(
                "{n} panel{} (one per OBJ group), {res} × {res} vertices each",
                if n == 1 { "" } else { "s" }
            )
        }
    };
    s.lines.push(format!("layout: {layout}"));
    if sample {
        // samples carry their analytic parametrization
        s.lines.retain(|l| !l.starts_with("texture coordinates"));
    }
    Ok(s)
}

/// Which parametrization grid mode uses, and why; refuses a `layout.param`
/// the surface cannot give.
fn param_line(cfg: &Config, is_grid: bool, uv: &UvStatus, file: &Path) -> Result<String> {
    let f = file.display();
    Ok(match cfg.layout.param {
        Some(ParamMode::Grid) if !is_grid => {
            return Err(cfg.value_error(
                "layout.param",
                format!(
                    "\"grid\" needs a structured quad grid, and {f} is not one; \
                     remove layout.param (the surface is then mapped harmonically onto the square) or set it to \"harmonic\""
                ),
            ))
        }
        Some(ParamMode::Uv) if *uv != UvStatus::Complete => {
            return Err(cfg.value_error(
                "layout.param",
                format!(
                    "\"uv\" needs one texture coordinate per vertex, and {f} has {}; \
                     export the surface with its (u, v) parameters, or set layout.param = \"harmonic\"",
                    uv.describe()
                ),
            ))
        }
        Some(ParamMode::Grid) => "grid (layout.param): the grid's own indices".into(),
        Some(ParamMode::Uv) => "uv (layout.param): the texture coordinates".into(),
        Some(ParamMode::Harmonic) => {
            "harmonic (layout.param): a harmonic map onto the unit square".into()
        }
        None if cfg.layout.corners.is_some() => {
            "harmonic (layout.param unset: layout.corners are given)".into()
        }
        None if is_grid => {
            "grid (layout.param unset: a structured quad grid keeps its own indices)".into()
        }
        None if *uv == UvStatus::Complete => {
            "uv (layout.param unset: every vertex has texture coordinates)".into()
        }
        None => "harmonic (layout.param unset: not a structured grid, no complete texture coordinates): a harmonic map onto the unit square".into(),
    })
}

/// Given corners must be vertices of the file on its boundary.
fn check_corners(
    cfg: &Config,
    mesh: &PolyMesh,
    topo: Option<&Topology>,
    c: [usize; 4],
    file: &Path,
) -> Result<()> {
    let n = mesh.vertices.len();
    if let Some(&v) = c.iter().find(|&&v| v > n) {
        return Err(cfg.value_error(
            "layout.corners",
            format!(
                "vertex {v} does not exist: {} has vertices 1..{n}",
                file.display()
            ),
        ));
    }
    // the layout's own test: on the boundary, counter-clockwise
    if let Some(t) = topo.filter(|t| t.is_disk()) {
        crate::param::corners::given_corners(&t.boundary_loops[0], c.map(|v| v - 1), file)
            .map_err(|e| match e {
                Error::Input { msg, .. } => cfg.value_error(
                    "layout.corners",
                    format!(
                        "{} ({}); or remove layout.corners to find them automatically",
                        msg.trim_start_matches("layout.corners: "),
                        file.display()
                    ),
                ),
                other => other,
            })?;
    }
    Ok(())
}

/// Interior vertices whose faces' angles, as regular polygons, do not sum
/// to 360° (not on 4 quads, 6 triangles, 3 hexagons, …).
fn irregular_vertices(mesh: &PolyMesh, t: &Topology) -> usize {
    let boundary: HashSet<usize> = t.boundary_loops.iter().flatten().copied().collect();
    let mut turn = vec![0.0f64; mesh.vertices.len()];
    let mut used = vec![false; mesh.vertices.len()];
    for f in &mesh.faces {
        let n = f.len() as f64;
        for &v in f {
            turn[v] += 180.0 * (n - 2.0) / n;
            used[v] = true;
        }
    }
    (0..mesh.vertices.len())
        .filter(|&v| used[v] && !boundary.contains(&v) && (turn[v] - 360.0).abs() > 1e-6)
        .count()
}

/// Surface area (model units²) of the polygons, fanned into triangles.
fn area(mesh: &PolyMesh) -> f64 {
    mesh.faces
        .iter()
        .map(|f| {
            let p0 = mesh.vertices[f[0]];
            (1..f.len() - 1)
                .map(|k| {
                    0.5 * (mesh.vertices[f[k]] - p0)
                        .cross(&(mesh.vertices[f[k + 1]] - p0))
                        .norm()
                })
                .sum::<f64>()
        })
        .sum()
}

/// Mean lengths of a grid's first and last row, and of its first and last
/// column (model units): the sides the panel columns and rows divide.
fn grid_sides(g: &Grid) -> (f64, f64) {
    let at = |i: usize, j: usize| g.pts[i * g.cols + j];
    let row = |i: usize| {
        (1..g.cols)
            .map(|j| (at(i, j) - at(i, j - 1)).norm())
            .sum::<f64>()
    };
    let col = |j: usize| {
        (1..g.rows)
            .map(|i| (at(i, j) - at(i - 1, j)).norm())
            .sum::<f64>()
    };
    (
        0.5 * (row(0) + row(g.rows - 1)),
        0.5 * (col(0) + col(g.cols - 1)),
    )
}

/// Mean lengths of the boundary arcs c1→c2 and c3→c4 (the sides the panel
/// columns divide), and of c2→c3 and c4→c1 (the rows'), along the outer
/// boundary loop; `None` unless the 1-based corners lie on it in that order.
fn boundary_sides(mesh: &PolyMesh, t: &Topology, c: [usize; 4]) -> Option<(f64, f64)> {
    let lp = t.boundary_loops.first()?;
    let pos: Vec<usize> = c
        .iter()
        .map(|&v| lp.iter().position(|&x| x + 1 == v))
        .collect::<Option<_>>()?;
    let n = lp.len();
    let ahead = |a: usize, b: usize| (b + n - a) % n;
    // in loop order: each corner comes before the next one, going round once
    let steps: Vec<usize> = (0..4).map(|k| ahead(pos[k], pos[(k + 1) % 4])).collect();
    if steps.contains(&0) || steps.iter().sum::<usize>() != n {
        return None;
    }
    let arc = |k: usize| {
        (0..steps[k])
            .map(|i| {
                let a = lp[(pos[k] + i) % n];
                let b = lp[(pos[k] + i + 1) % n];
                (mesh.vertices[b] - mesh.vertices[a]).norm()
            })
            .sum::<f64>()
    };
    Some((0.5 * (arc(0) + arc(2)), 0.5 * (arc(1) + arc(3))))
}
