//! `isopanel analyze`: design surface → panels → curvature → molds.
//!
//! In: a validated [`Config`]. Out: an [`Analysis`] — the resampled panels,
//! their Gaussian curvature by osculating jets (Cazals & Pouget 2003) and
//! the mold clustering of paper §5.1.1 — which `run` continues from, and the
//! files `analysis.json`, `analysis-curvature.ply` (coloured by K) and
//! `analysis-molds.ply` (red sphere, blue pseudosphere, white flat, as the
//! paper's Fig. 1).
//!
//! Steps: read the surface (OBJ, STL, PLY or built-in sample) and the optional finer
//! reference mesh → layout (grid: detect the quad grid and split it into
//! `rows × cols` panels on its bicubic interpolation; groups: one panel per
//! OBJ group) → jets per panel (rayon, results in panel order) → area-weighted
//! panel curvature → clustering. Everything is computed before any file is
//! written, and files go through [`OutputDir`], so bad input leaves nothing.

use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde::Serialize;

use crate::cluster::{self, ClusterMethod, Clustering};
use crate::config::{Config, LayoutMode, ParamMode, SurfaceSource};
use crate::curvature::jets::{jets_on_grid, JetOptions, PointCurvature};
use crate::curvature::panel::{panel_curvature, PanelCurvature};
use crate::mesh::io::{read_mesh, read_surface};
use crate::mesh::layout::{detect_grid, split_grid, split_groups, GridSurface, Panel};
use crate::mesh::ply::{colormap_diverging, grids_to_polygons, write_ply_colored};
use crate::mesh::poly::PolyMesh;
use crate::mesh::samples::ParamSurface;
use crate::mesh::trimesh::TriMesh;
use crate::mesh::{samples, Grid};
use crate::molds::MoldKind;
use crate::param;
use crate::pipeline::design_surface::DesignQuery;
use crate::pipeline::fewest::{self, PanelInterval};
use crate::pipeline::output::OutputDir;
use crate::pipeline::progress::Progress;
use crate::{Error, Result, Vec3};

/// File names inside the output directory.
pub const ANALYSIS_JSON: &str = "analysis.json";
pub const CURVATURE_PLY: &str = "analysis-curvature.ply";
pub const MOLDS_PLY: &str = "analysis-molds.ply";

/// The design surface as read from the config.
pub enum Design {
    /// A mesh file (OBJ, STL or PLY): its polygons (and, in grid mode, the
    /// detected grid when it is a structured quad grid).
    Obj {
        path: PathBuf,
        mesh: PolyMesh,
        grid: Option<Grid>,
    },
    /// A built-in sample: its analytic parametrization and committed grid.
    Sample {
        name: String,
        surface: Box<dyn samples::ParamSurface>,
        grid: Grid,
    },
}

impl Design {
    /// The design surface as triangles (for distance queries when no finer
    /// reference mesh is given).
    pub fn trimesh(&self) -> TriMesh {
        match self {
            Design::Obj { grid: Some(g), .. } | Design::Sample { grid: g, .. } => {
                TriMesh::from_grid(g)
            }
            // the triangles the parametrization was computed on
            Design::Obj { mesh, .. } => TriMesh {
                vertices: mesh.vertices.clone(),
                triangles: param::triangulate::triangulate(&mesh.vertices, &mesh.faces),
            },
        }
    }
}

impl Design {
    /// The design surface's vertices.
    pub fn vertices(&self) -> &[Vec3] {
        match self {
            Design::Obj { mesh, .. } => &mesh.vertices,
            Design::Sample { grid, .. } => &grid.pts,
        }
    }
}

/// One panel's curvature summary plus its per-vertex Gaussian curvature.
pub struct PanelAnalysis {
    pub curvature: PanelCurvature,
    /// K at every vertex of the panel grid (row-major).
    pub vertex_k: Vec<f64>,
}

/// Everything `analyze` found; `run` continues from here.
pub struct Analysis {
    pub design: Design,
    /// The finer reference mesh (`surface.reference`), if any.
    pub reference: Option<TriMesh>,
    pub panels: Vec<Panel>,
    pub per_panel: Vec<PanelAnalysis>,
    pub clustering: Clustering,
    /// `clustering.method = "fewest"`: per panel its interval of workable
    /// mold curvatures (`None` for flat panels); empty until chosen.
    pub intervals: Vec<Option<PanelInterval>>,
}

impl Analysis {
    /// The mesh every distance-to-design query should use: the reference
    /// if given, else the design surface itself.
    pub fn design_mesh(&self) -> TriMesh {
        match &self.reference {
            Some(r) => r.clone(),
            None => self.design.trimesh(),
        }
    }

    /// Panel curvatures in panel order.
    pub fn curvatures(&self) -> Vec<&PanelCurvature> {
        self.per_panel.iter().map(|p| &p.curvature).collect()
    }
}

/// Read, split and analyse the surface a config names. No files written.
pub fn analyze(cfg: &Config) -> Result<Analysis> {
    let design = read_design(cfg)?;
    let reference = read_reference(cfg, &design)?;
    let panels = layout(cfg, &design)?;
    let per_panel = analyze_panels(&panels);
    let k_mean: Vec<f64> = per_panel.iter().map(|p| p.curvature.k_mean).collect();
    let area: Vec<f64> = per_panel.iter().map(|p| p.curvature.area).collect();
    let clustering = cluster::assign(&k_mean, &area, &cfg.clustering);
    Ok(Analysis {
        design,
        reference,
        panels,
        per_panel,
        clustering,
        intervals: Vec::new(),
    })
}

/// The design surface and reference mesh a config names, no panels yet:
/// where a stage cuts its own (the rotational paneling's field-aligned
/// grid). No files written.
pub fn read(cfg: &Config) -> Result<Analysis> {
    let design = read_design(cfg)?;
    let reference = read_reference(cfg, &design)?;
    Ok(Analysis {
        design,
        reference,
        panels: Vec::new(),
        per_panel: Vec::new(),
        clustering: Clustering {
            molds: Vec::new(),
            panel_mold: Vec::new(),
        },
        intervals: Vec::new(),
    })
}

/// `isopanel analyze`: analyse and write the outputs into `out` (default
/// `project.output`), replacing that directory only once all are written.
pub fn analyze_to_dir(
    cfg: &Config,
    out: Option<&Path>,
    progress: Progress,
) -> Result<(Analysis, PathBuf)> {
    let mut analysis = analyze(cfg)?;
    if cfg.clustering.method == ClusterMethod::Fewest {
        // The fewest molds are found by registering: the same stage as `run`.
        let query = DesignQuery::of(cfg, &analysis.design, analysis.reference.as_ref());
        let f = fewest::choose(cfg, &analysis, &query, progress)?;
        analysis.clustering = f.clustering;
        analysis.intervals = f.intervals;
    }
    let target = out.unwrap_or(&cfg.project.output);
    let dir = OutputDir::create(target)?;
    write_outputs(&analysis, &dir)?;
    let path = dir.commit()?;
    Ok((analysis, path))
}

/// Write `analysis.json` and the two PLYs into a staged output directory.
pub fn write_outputs(a: &Analysis, dir: &OutputDir) -> Result<()> {
    let json = dir.file(ANALYSIS_JSON)?;
    let text = analysis_json(a);
    std::fs::write(&json, text).map_err(|e| Error::Output {
        path: json.clone(),
        source: e,
    })?;
    write_curvature_ply(a, &dir.file(CURVATURE_PLY)?)?;
    write_molds_ply(a, &dir.file(MOLDS_PLY)?)?;
    Ok(())
}

/// Read the design surface a config names: a mesh file (OBJ, STL or PLY, by
/// extension) or a built-in sample. In grid mode a mesh that is not a
/// structured quad grid is parametrized by [`layout`], which refuses one
/// that is not a topological disk (once, in `param::disk_surface`).
pub fn read_design(cfg: &Config) -> Result<Design> {
    match cfg.surface.source() {
        SurfaceSource::Obj(path) => {
            let mesh = read_surface(path)?.mesh;
            cfg.check_surface_extent(path, &mesh.vertices)?;
            let grid = match cfg.layout.mode {
                // a structured quad grid keeps its own indices; any other
                // mesh is mapped onto the square by `layout`
                LayoutMode::Grid => detect_grid(&mesh, path).ok(),
                LayoutMode::Groups => None,
            };
            Ok(Design::Obj {
                path: path.to_path_buf(),
                mesh,
                grid,
            })
        }
        SurfaceSource::Sample(name) => {
            let unknown = || {
                cfg.value_error(
                    "surface.sample",
                    format!("unknown sample `{name}`; see `isopanel sample --list`"),
                )
            };
            let surface = samples::surface(name).ok_or_else(unknown)?;
            let grid = samples::sample_grid(name).ok_or_else(unknown)?;
            Ok(Design::Sample {
                name: name.to_string(),
                surface,
                grid,
            })
        }
    }
}

/// Read `surface.reference` and check it is the same surface as the design
/// (same units and placement): its bounding box must match within 10% of
/// the design's diagonal.
pub fn read_reference(cfg: &Config, design: &Design) -> Result<Option<TriMesh>> {
    let Some(path) = &cfg.surface.reference else {
        return Ok(None);
    };
    let reference = read_mesh(path)?;
    let (dlo, dhi) = crate::mesh::grid::points_bbox(design.vertices());
    let (rlo, rhi) = crate::mesh::grid::points_bbox(&reference.vertices);
    let diag = (dhi - dlo).norm();
    let off = (rlo - dlo).norm().max((rhi - dhi).norm());
    if off.is_nan() || off > 0.1 * diag {
        return Err(Error::input(
            path,
            format!(
                "the reference mesh does not cover the design surface: its bounding box \
                 [{:.4}, {:.4}, {:.4}]–[{:.4}, {:.4}, {:.4}] differs from the design's \
                 [{:.4}, {:.4}, {:.4}]–[{:.4}, {:.4}, {:.4}] by {off:.4} (model units); \
                 export it in the same units and position as the design surface",
                rlo.x, rlo.y, rlo.z, rhi.x, rhi.y, rhi.z, dlo.x, dlo.y, dlo.z, dhi.x, dhi.y, dhi.z
            ),
        ));
    }
    Ok(Some(reference))
}

/// The parametrization grid mode uses for `design`: `layout.param`, or when
/// absent `harmonic` if `layout.corners` are given, else `grid` for a
/// structured quad grid, else `uv` when every vertex has texture
/// coordinates, else `harmonic`. Samples carry their own (`grid`).
pub fn resolve_param(cfg: &Config, design: &Design) -> ParamMode {
    match design {
        Design::Sample { .. } => ParamMode::Grid,
        Design::Obj { grid, mesh, .. } => choose_param(cfg, grid.is_some(), mesh.uv.is_some()),
    }
}

/// [`resolve_param`]'s rule for a mesh (`check` reports the same choice).
pub fn choose_param(cfg: &Config, is_grid: bool, has_uv: bool) -> ParamMode {
    match cfg.layout.param {
        Some(p) => p,
        // corners are the harmonic map's
        None if cfg.layout.corners.is_some() => ParamMode::Harmonic,
        None if is_grid => ParamMode::Grid,
        None if has_uv => ParamMode::Uv,
        None => ParamMode::Harmonic,
    }
}

/// Panels of the design surface, each resampled to resolution².
///
/// Grid mode cuts the parameter square of [`resolve_param`]'s choice into
/// `rows × cols` cells: the bicubic spline through a structured grid
/// (`grid`), or the smooth surface over the texture coordinates (`uv`) or
/// the harmonic map (`harmonic`) of any disk-like mesh ([`crate::param`]).
/// Groups mode: one panel per group ([`split_groups`]).
pub fn layout(cfg: &Config, design: &Design) -> Result<Vec<Panel>> {
    let res = cfg.layout.resolution;
    match (cfg.layout.mode, design) {
        (LayoutMode::Grid, _) => {
            // Validation guarantees rows and cols in grid mode.
            let rows = cfg.layout.rows.unwrap_or(1);
            let cols = cfg.layout.cols.unwrap_or(1);
            if let (
                Design::Obj {
                    path,
                    grid: Some(g),
                    ..
                },
                ParamMode::Grid,
            ) = (design, resolve_param(cfg, design))
            {
                check_split(cfg, path, g, rows, cols)?;
            }
            with_param_surface(cfg, design, |s| Ok(split_grid(s, rows, cols, res)))
        }
        (LayoutMode::Groups, Design::Obj { path, mesh, .. }) => {
            cfg.check_panel_count(mesh.groups.len())?;
            split_groups(mesh, path, res)
        }
        (LayoutMode::Groups, Design::Sample { .. }) => Err(cfg.value_error(
            "layout.mode",
            "samples are single grids; use mode = \"grid\" with a sample".into(),
        )),
    }
}

/// Run `f` on the design's smooth surface over its parameter square, the
/// one grid mode splits (a sample's own, the spline through a structured
/// grid, or the mesh's `uv` / harmonic parametrization).
pub fn with_param_surface<R>(
    cfg: &Config,
    design: &Design,
    f: impl FnOnce(&dyn ParamSurface) -> Result<R>,
) -> Result<R> {
    match (design, resolve_param(cfg, design)) {
        (Design::Sample { surface, .. }, _) => f(surface.as_ref()),
        (Design::Obj { grid: Some(g), .. }, ParamMode::Grid) => f(&GridSurface::new(g.clone())),
        (
            Design::Obj {
                path,
                mesh,
                grid: None,
            },
            ParamMode::Grid,
        ) => {
            detect_grid(mesh, path)?;
            Err(Error::input(path, "not a structured quad grid"))
        }
        (Design::Obj { path, mesh, .. }, p) => f(&param_surface(cfg, path, mesh, p)?),
    }
}

/// The smooth surface of a mesh over the `uv` or `harmonic` parameter square.
pub fn param_surface(
    cfg: &Config,
    path: &Path,
    mesh: &PolyMesh,
    p: ParamMode,
) -> Result<param::MeshSurface> {
    let method = match p {
        ParamMode::Uv => param::Method::Uv,
        _ => param::Method::Harmonic(cfg.layout.corners.map(|c| c.map(|v| v - 1))),
    };
    if let Some(c) = cfg.layout.corners {
        if let Some(&v) = c.iter().find(|&&v| v > mesh.vertices.len()) {
            return Err(Error::input(
                path,
                format!(
                    "layout.corners: vertex {v}, but the file has {} vertices",
                    mesh.vertices.len()
                ),
            ));
        }
    }
    param::disk_surface(mesh, method, path)
}

/// A split needs at least one grid quad per panel in each direction.
fn check_split(cfg: &Config, path: &Path, g: &Grid, rows: usize, cols: usize) -> Result<()> {
    let (qr, qc) = (g.rows - 1, g.cols - 1);
    if rows > qr {
        return Err(cfg.value_error(
            "layout.rows",
            format!(
                "{rows} panel rows, but {} has only {qr} quads along its rows (a {}×{} vertex grid); \
                 use at most {qr}",
                path.display(),
                g.rows,
                g.cols
            ),
        ));
    }
    if cols > qc {
        return Err(cfg.value_error(
            "layout.cols",
            format!(
                "{cols} panel columns, but {} has only {qc} quads along its columns (a {}×{} vertex grid); \
                 use at most {qc}",
                path.display(),
                g.rows,
                g.cols
            ),
        ));
    }
    Ok(())
}

/// Jets and panel curvature of every panel, in parallel, in panel order.
pub fn analyze_panels(panels: &[Panel]) -> Vec<PanelAnalysis> {
    let opts = JetOptions::default();
    panels
        .par_iter()
        .map(|p| {
            let pc: Vec<PointCurvature> = jets_on_grid(&p.grid, &opts);
            PanelAnalysis {
                curvature: panel_curvature(&p.grid, &pc),
                vertex_k: pc.iter().map(|c| c.gauss).collect(),
            }
        })
        .collect()
}

#[derive(Serialize)]
struct MoldJson<'a> {
    id: &'a str,
    kind: &'static str,
    curvature: f64,
    panels: Vec<&'a str>,
}

#[derive(Serialize)]
struct PanelJson<'a> {
    id: &'a str,
    mold: &'a str,
    kind: &'static str,
    k_mean: f64,
    k1: f64,
    k2: f64,
    area: f64,
    /// The mold's curvature.
    mold_k: f64,
    /// `fewest`: the interval of workable mold curvatures and the best one.
    #[serde(skip_serializing_if = "Option::is_none")]
    k_interval: Option<[f64; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    k_star: Option<f64>,
}

#[derive(Serialize)]
struct AnalysisJson<'a> {
    molds: Vec<MoldJson<'a>>,
    panels: Vec<PanelJson<'a>>,
}

/// `analysis.json`: curvatures in 1/model-unit², areas in model-unit².
pub fn analysis_json(a: &Analysis) -> String {
    let c = &a.clustering;
    let molds = c
        .molds
        .iter()
        .map(|m| MoldJson {
            id: &m.id,
            kind: m.kind.as_str(),
            curvature: m.curvature,
            panels: m.panels.iter().map(|&p| a.panels[p].id.as_str()).collect(),
        })
        .collect();
    let panels = a
        .panels
        .iter()
        .zip(&a.per_panel)
        .zip(&c.panel_mold)
        .enumerate()
        .map(|(i, ((p, pa), &m))| PanelJson {
            id: &p.id,
            mold: &c.molds[m].id,
            kind: c.molds[m].kind.as_str(),
            k_mean: pa.curvature.k_mean,
            k1: pa.curvature.k1,
            k2: pa.curvature.k2,
            area: pa.curvature.area,
            mold_k: c.molds[m].curvature,
            k_interval: a
                .intervals
                .get(i)
                .and_then(|v| v.as_ref())
                .map(|v| v.k_interval),
            k_star: a
                .intervals
                .get(i)
                .and_then(|v| v.as_ref())
                .map(|v| v.k_star),
        })
        .collect();
    let mut s =
        serde_json::to_string_pretty(&AnalysisJson { molds, panels }).expect("analysis serializes");
    s.push('\n');
    s
}

/// Vertex colours by Gaussian curvature: blue K<0, white 0, red K>0, the
/// scale saturating at the 98th percentile of |K| (outliers at panel
/// corners must not wash out the picture).
fn write_curvature_ply(a: &Analysis, path: &Path) -> Result<()> {
    let (vertices, faces) = grids_to_polygons(a.panels.iter().map(|p| &p.grid));
    let ks: Vec<f64> = a
        .per_panel
        .iter()
        .flat_map(|p| p.vertex_k.iter().copied())
        .collect();
    let mut mags: Vec<f64> = ks
        .iter()
        .map(|k| k.abs())
        .filter(|k| k.is_finite())
        .collect();
    mags.sort_by(f64::total_cmp);
    let max_abs = mags
        .get(((mags.len() as f64 * 0.98) as usize).min(mags.len().saturating_sub(1)))
        .copied()
        .filter(|m| *m > 0.0)
        .unwrap_or(1.0);
    let colors: Vec<[u8; 3]> = ks.iter().map(|&k| colormap_diverging(k, max_abs)).collect();
    write_ply_colored(path, &vertices, &faces, &colors)
}

/// Colour of a mold kind as in the paper's Fig. 1.
pub fn kind_color(kind: MoldKind) -> [u8; 3] {
    match kind {
        MoldKind::Sphere => [220, 40, 40],
        MoldKind::Pseudosphere => [40, 90, 220],
        MoldKind::Plane => [255, 255, 255],
        MoldKind::Revolution => [40, 160, 90],
    }
}

fn write_molds_ply(a: &Analysis, path: &Path) -> Result<()> {
    let (vertices, faces) = grids_to_polygons(a.panels.iter().map(|p| &p.grid));
    let c = &a.clustering;
    let colors: Vec<[u8; 3]> = a
        .panels
        .iter()
        .zip(&c.panel_mold)
        .flat_map(|(p, &m)| std::iter::repeat_n(kind_color(c.molds[m].kind), p.grid.pts.len()))
        .collect();
    write_ply_colored(path, &vertices, &faces, &colors)
}
