//! The `isopanel bend` job file and its outputs (paper §5.2.2; the
//! algorithm is [`crate::isometry::bending`], which takes plain data).
//!
//! In: a TOML spec naming the mesh, the handles with their trajectories
//! and the steps. Out: a checked [`BendSpec`] (paths resolved against the
//! spec's folder, every refusal naming the key), and [`run`]'s outputs:
//! one OBJ per frame and `frames.json` ([`FramesJson`]).
//!
//! ```toml
//! mesh = "sheet.obj"        # quad-grid OBJ, relative to this file
//! output = "bend-out"       # output folder, relative to this file
//! steps = 10
//!
//! [[handles]]
//! vertex = 1                # OBJ vertex number (1-based, as on `f` lines)
//! trajectory = [[0.2, 0.0, 0.1], [0.3, 0.0, 0.2]]
//!
//! [[handles]]
//! ij = [0, 15]              # or grid indices (row i, column j), 0-based
//! trajectory = [[1.0, 0.0, 0.0]]
//!
//! [options]                 # all optional
//! lambda_orth = 100.0
//! lambda_fair_field = 1e-4
//! lambda_handle = 1.0
//! restore_iterations = 60
//! restore_lambda_fair = 1e-6
//! restore_decay = 0.7
//! restore_lambda_fair_min = 1e-9
//! restore_lambda_close = 1.0
//! ```

use crate::isometry::bending::{bend, trajectory_ends, BendOptions, Frame, Trajectory};
use crate::mesh::io::{read_obj, read_obj_grid, write_obj_grid};
use crate::mesh::Grid;
use crate::{Error, Result, Vec3};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawSpec {
    mesh: PathBuf,
    #[serde(default = "default_output")]
    output: PathBuf,
    #[serde(default = "default_steps")]
    steps: usize,
    handles: Vec<RawHandle>,
    #[serde(default)]
    options: RawOptions,
}

fn default_output() -> PathBuf {
    PathBuf::from("bend-out")
}
fn default_steps() -> usize {
    BendOptions::default().steps
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawHandle {
    vertex: Option<usize>,
    ij: Option<[usize; 2]>,
    trajectory: Vec<[f64; 3]>,
}

#[derive(Deserialize, Debug, Default)]
#[serde(deny_unknown_fields)]
struct RawOptions {
    lambda_orth: Option<f64>,
    lambda_fair_field: Option<f64>,
    lambda_handle: Option<f64>,
    restore_iterations: Option<usize>,
    restore_lambda_fair: Option<f64>,
    restore_decay: Option<f64>,
    restore_lambda_fair_min: Option<f64>,
    restore_lambda_close: Option<f64>,
}

/// How the spec names a handle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HandleRef {
    /// OBJ vertex number, 1-based.
    ObjVertex(usize),
    /// Grid row and column, 0-based.
    Ij(usize, usize),
}

/// A parsed and checked spec; paths resolved against the spec's folder.
#[derive(Clone, Debug)]
pub struct BendSpec {
    pub file: PathBuf,
    pub mesh: PathBuf,
    pub output: PathBuf,
    pub handles: Vec<(HandleRef, Vec<Vec3>)>,
    pub options: BendOptions,
}

fn config_error(file: &Path, key: &str, msg: impl Into<String>) -> Error {
    Error::Config {
        file: file.to_path_buf(),
        key: Some(key.to_string()),
        location: None,
        msg: msg.into(),
    }
}

fn line_col(text: &str, offset: usize) -> String {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
    format!("line {line}, column {col}")
}

impl BendSpec {
    /// Read and check a spec file.
    pub fn load(path: &Path) -> Result<BendSpec> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| Error::input(path, format!("cannot read the bend spec: {e}")))?;
        BendSpec::parse(&text, path)
    }

    /// Parse and check spec text; `file` names it in errors and anchors
    /// relative paths.
    pub fn parse(text: &str, file: &Path) -> Result<BendSpec> {
        let raw: RawSpec = toml::from_str(text).map_err(|e| {
            let hint = if e.message().contains("expected one of") {
                ""
            } else {
                " (a bend spec has `mesh`, `output`, `steps`, [[handles]] tables with `vertex` or `ij` and `trajectory`, and an optional [options] table)"
            };
            Error::Config {
                file: file.to_path_buf(),
                key: None,
                location: e.span().map(|s| line_col(text, s.start)),
                msg: format!("{}{hint}", e.message()),
            }
        })?;
        let dir = file.parent().map(Path::to_path_buf).unwrap_or_default();
        if raw.steps == 0 {
            return Err(config_error(file, "steps", "must be at least 1"));
        }
        if raw.handles.is_empty() {
            return Err(config_error(
                file,
                "handles",
                "give at least one [[handles]] table with `vertex` or `ij` and a `trajectory`",
            ));
        }
        let mut handles = Vec::with_capacity(raw.handles.len());
        for (k, h) in raw.handles.iter().enumerate() {
            let key = |f: &str| format!("handles[{k}].{f}");
            let r =
                match (h.vertex, h.ij) {
                    (Some(v), None) => {
                        if v == 0 {
                            return Err(config_error(
                                file,
                                &key("vertex"),
                                "OBJ vertex numbers start at 1",
                            ));
                        }
                        HandleRef::ObjVertex(v)
                    }
                    (None, Some([i, j])) => HandleRef::Ij(i, j),
                    _ => return Err(config_error(
                        file,
                        &format!("handles[{k}]"),
                        "give exactly one of `vertex` (OBJ vertex number) or `ij` ([row, column])",
                    )),
                };
            if h.trajectory.is_empty() {
                return Err(config_error(
                    file,
                    &key("trajectory"),
                    "needs at least one point [x, y, z]",
                ));
            }
            if h.trajectory.iter().flatten().any(|c| !c.is_finite()) {
                return Err(config_error(
                    file,
                    &key("trajectory"),
                    "points must be finite",
                ));
            }
            let pts = h
                .trajectory
                .iter()
                .map(|p| Vec3::new(p[0], p[1], p[2]))
                .collect();
            handles.push((r, pts));
        }
        let mut options = BendOptions {
            steps: raw.steps,
            ..BendOptions::default()
        };
        let o = &raw.options;
        let positive = |v: Option<f64>, name: &str, into: &mut f64| -> Result<()> {
            if let Some(x) = v {
                if !(x.is_finite() && x >= 0.0) {
                    return Err(config_error(
                        file,
                        &format!("options.{name}"),
                        format!("must be a finite number ≥ 0, got {x}"),
                    ));
                }
                *into = x;
            }
            Ok(())
        };
        positive(o.lambda_orth, "lambda_orth", &mut options.lambda_orth)?;
        positive(
            o.lambda_fair_field,
            "lambda_fair_field",
            &mut options.lambda_fair_field,
        )?;
        positive(o.lambda_handle, "lambda_handle", &mut options.lambda_handle)?;
        positive(
            o.restore_lambda_fair,
            "restore_lambda_fair",
            &mut options.restore_lambda_fair,
        )?;
        positive(o.restore_decay, "restore_decay", &mut options.restore_decay)?;
        positive(
            o.restore_lambda_fair_min,
            "restore_lambda_fair_min",
            &mut options.restore_lambda_fair_min,
        )?;
        positive(
            o.restore_lambda_close,
            "restore_lambda_close",
            &mut options.restore_lambda_close,
        )?;
        if let Some(it) = o.restore_iterations {
            if it == 0 {
                return Err(config_error(
                    file,
                    "options.restore_iterations",
                    "must be at least 1",
                ));
            }
            options.restore_iterations = it;
        }
        Ok(BendSpec {
            file: file.to_path_buf(),
            mesh: dir.join(&raw.mesh),
            output: dir.join(&raw.output),
            handles,
            options,
        })
    }

    /// The handles as grid vertices of `g` (read from `self.mesh`):
    /// `ij` directly, OBJ vertex numbers through their positions.
    pub fn trajectories(&self, g: &Grid) -> Result<Vec<Trajectory>> {
        let mut obj_vertices: Option<Vec<Vec3>> = None;
        let mut out = Vec::with_capacity(self.handles.len());
        for (k, (r, pts)) in self.handles.iter().enumerate() {
            let handle = match *r {
                HandleRef::Ij(i, j) => {
                    if i >= g.rows || j >= g.cols {
                        return Err(config_error(
                            &self.file,
                            &format!("handles[{k}].ij"),
                            format!(
                                "[{i}, {j}] is outside the {}×{} grid of {} (rows 0..{}, columns 0..{})",
                                g.rows,
                                g.cols,
                                self.mesh.display(),
                                g.rows - 1,
                                g.cols - 1
                            ),
                        ));
                    }
                    g.idx(i, j)
                }
                HandleRef::ObjVertex(v) => {
                    if obj_vertices.is_none() {
                        obj_vertices = Some(read_obj(&self.mesh)?.vertices);
                    }
                    let verts = obj_vertices.as_ref().expect("just read");
                    let key = format!("handles[{k}].vertex");
                    let p = verts.get(v - 1).ok_or_else(|| {
                        config_error(
                            &self.file,
                            &key,
                            format!("{} has only {} vertices", self.mesh.display(), verts.len()),
                        )
                    })?;
                    g.pts.iter().position(|q| q == p).ok_or_else(|| {
                        config_error(
                            &self.file,
                            &key,
                            format!("OBJ vertex {v} is not a vertex of the quad grid"),
                        )
                    })?
                }
            };
            if out.iter().any(|t: &Trajectory| t.handle == handle) {
                return Err(config_error(
                    &self.file,
                    &format!("handles[{k}]"),
                    "this vertex already has a trajectory",
                ));
            }
            out.push(Trajectory {
                handle,
                points: pts.clone(),
            });
        }
        Ok(out)
    }
}

/// One frame's entry in `frames.json`.
#[derive(Serialize, Debug)]
pub struct FrameRecord {
    pub frame: usize,
    pub file: String,
    pub l_err: f64,
    pub diag_err: f64,
    pub handle_error: f64,
    pub iterations: usize,
}

/// `frames.json`.
#[derive(Serialize, Debug)]
pub struct FramesJson {
    pub mesh: String,
    pub rows: usize,
    pub cols: usize,
    pub steps: usize,
    pub handles: Vec<usize>,
    pub max_l_err: f64,
    pub max_diag_err: f64,
    /// Distance of each handle from its trajectory end in the last frame.
    pub end_distance: Vec<f64>,
    pub frames: Vec<FrameRecord>,
}

/// Run a spec: read the grid, bend, write `frame_NNN.obj` (frame 0 is
/// the input) and `frames.json` into the output folder.
pub fn run(spec: &BendSpec) -> Result<(FramesJson, Vec<Frame>)> {
    let g = read_obj_grid(&spec.mesh)?;
    let traj = spec.trajectories(&g)?;
    let frames = bend(&g, &traj, &spec.options)?;
    std::fs::create_dir_all(&spec.output).map_err(|source| Error::Output {
        path: spec.output.clone(),
        source,
    })?;
    let width = frames.len().saturating_sub(1).to_string().len().max(3);
    let mut records = Vec::with_capacity(frames.len());
    for (k, f) in frames.iter().enumerate() {
        let name = format!("frame_{k:0width$}.obj");
        write_obj_grid(&spec.output.join(&name), &f.grid)?;
        records.push(FrameRecord {
            frame: k,
            file: name,
            l_err: f.l_err,
            diag_err: f.diag_err,
            handle_error: f.handle_error,
            iterations: f.iterations,
        });
    }
    let last = &frames[frames.len() - 1].grid;
    let ends = trajectory_ends(&g, &traj);
    let json = FramesJson {
        mesh: spec.mesh.display().to_string(),
        rows: g.rows,
        cols: g.cols,
        steps: spec.options.steps,
        handles: traj.iter().map(|t| t.handle).collect(),
        max_l_err: frames.iter().map(|f| f.l_err).fold(0.0, f64::max),
        max_diag_err: frames.iter().map(|f| f.diag_err).fold(0.0, f64::max),
        end_distance: traj
            .iter()
            .zip(&ends)
            .map(|(t, e)| (last.pts[t.handle] - e).norm())
            .collect(),
        frames: records,
    };
    let path = spec.output.join("frames.json");
    let text = serde_json::to_string_pretty(&json).expect("plain data serializes");
    std::fs::write(&path, text).map_err(|source| Error::Output { path, source })?;
    Ok((json, frames))
}
