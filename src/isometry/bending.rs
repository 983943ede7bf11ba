//! Isometric bending guided by trajectories (paper §5.2.2, Fig. 6).
//!
//! In: a quad grid `M`, handle vertices with prescribed polyline
//! trajectories, and [`BendOptions`]. Out: one [`Frame`] per step — the bent
//! grid, its isometry errors to `M` (L-err and the largest relative
//! face-diagonal error) and how far the handles are from their trajectory
//! points.
//!
//! Each step `k = 1..steps` moves every handle's target to arc-length
//! fraction `k/steps` of its trajectory and then
//! 1. computes an i-velocity field `w` whose handle vectors point along the
//!    trajectories (to the new targets): the engine minimizes
//!    `λ_orth E_orth(w) + λ_fair E_fair(w) + λ_handle Σ_h |w_h − (p_h − v_h)|²`
//!    over `w` ([`OrthTerm`] at the current mesh, so `E_orth` is (6);
//!    [`FairTerm`] on the field, which keeps out the checkerboard i-fields
//!    `(−1)^{i+j} t` that (4) cannot see), and sets `v ← v + w`;
//! 2. restores isometry to the ORIGINAL mesh `M` with the engine (§2):
//!    [`IsoTerm`] to `M`, fairness (3) of the correction `x − (v+w)` with a
//!    decaying weight, tangential fairness (§2.2.2) between `M` and the
//!    current mesh with a small constant weight, and [`PointTerm`]
//!    closeness of the handles to their trajectory points.
//!
//! Why the two regularizers: E_iso only sees face diagonals, and the
//! discrete isometries near `v+w` include zig-zags (the two diagonal
//! sublattices sliding against each other) that keep the diagonals and
//! change the edges. Unregularized restoration falls into them (measured:
//! L-err 1e-3–1e-2 at diagonal errors of 1e-7); the correction's fairness
//! keeps each correction smooth, tangential fairness to `M` stops zig-zags
//! accumulating over the frames.
//!
//! Measured limits: handle *sets* that drive a smooth bending (an edge held,
//! an edge moved) keep L-err ~1e-7; single point handles concentrate the
//! bending around the handle vertex, where the edge error is largest —
//! L-err ≈ 7e-5 with 16 steps on a 17×17 grid, growing with step size.
//!
//! The i-field step is the linear predictor, the restoration the corrector;
//! their composition follows the curve of isometric configurations of `M`.
//! Work is done on `M`'s normalization (unit bounding-box diagonal) so the
//! weights mean the same for every model size. The [`spec`] module reads
//! the `isopanel bend` TOML job and writes its outputs.

use crate::isometry::metrics::{diag_err, l_err};
use crate::isometry::terms::close::PointTerm;
use crate::isometry::terms::fair::FairTerm;
use crate::isometry::terms::iso::IsoTerm;
use crate::isometry::terms::orth::OrthTerm;
use crate::isometry::terms::tangential_fair::TangentialFairTerm;
use crate::lsq::{Options, Rows, Solver, Term, Weighted};
use crate::mesh::Grid;
use crate::{Error, Result, Vec3};

/// A handle vertex and the polyline it runs along. The path starts at the
/// handle's position in `M`; a first point at that position is not repeated.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    pub handle: usize,
    pub points: Vec<Vec3>,
}

/// An arc-length parametrized polyline.
#[derive(Clone, Debug)]
struct Polyline {
    pts: Vec<Vec3>,
    /// Cumulative lengths, `cum[0] = 0`.
    cum: Vec<f64>,
}

impl Polyline {
    fn new(start: Vec3, points: &[Vec3], tol: f64) -> Polyline {
        let mut pts = vec![start];
        for p in points {
            if (p - pts[pts.len() - 1]).norm() > tol {
                pts.push(*p);
            }
        }
        let mut cum = vec![0.0];
        for w in pts.windows(2) {
            cum.push(cum[cum.len() - 1] + (w[1] - w[0]).norm());
        }
        Polyline { pts, cum }
    }

    fn length(&self) -> f64 {
        self.cum[self.cum.len() - 1]
    }

    /// The point at arc-length fraction `s ∈ [0, 1]`.
    fn at(&self, s: f64) -> Vec3 {
        let len = self.length();
        if len == 0.0 {
            return self.pts[0];
        }
        let t = (s.clamp(0.0, 1.0)) * len;
        let k = self
            .cum
            .partition_point(|&c| c <= t)
            .clamp(1, self.pts.len() - 1);
        let (a, b) = (self.cum[k - 1], self.cum[k]);
        let f = if b > a { (t - a) / (b - a) } else { 1.0 };
        self.pts[k - 1] + f * (self.pts[k] - self.pts[k - 1])
    }

    fn end(&self) -> Vec3 {
        self.pts[self.pts.len() - 1]
    }
}

/// Weights and schedule of [`bend`] (normalized units: `M` has unit
/// bounding-box diagonal).
#[derive(Clone, Debug)]
pub struct BendOptions {
    /// Number of steps (frames after the start).
    pub steps: usize,
    /// i-field step: weight of the orthogonality energy (6).
    pub lambda_orth: f64,
    /// i-field step: weight of the fairness (3) of the field `w`.
    pub lambda_fair_field: f64,
    /// i-field step: weight of the handle velocity targets.
    pub lambda_handle: f64,
    /// Restoration: LM iterations per step.
    pub restore_iterations: usize,
    /// Restoration: initial weight of the fairness of the correction.
    pub restore_lambda_fair: f64,
    /// Restoration: factor applied to that weight after each LM iteration.
    pub restore_decay: f64,
    /// Restoration: floor of the decayed weight.
    pub restore_lambda_fair_min: f64,
    /// Restoration: weight of the handles' closeness to their points.
    pub restore_lambda_close: f64,
    /// Restoration: weight of tangential fairness between `M` and the
    /// current mesh (refreshed every iteration; vanishes on smooth isometric
    /// pairs, penalizes the sliding of the two diagonal sublattices).
    pub restore_lambda_tang: f64,
}

impl Default for BendOptions {
    fn default() -> Self {
        BendOptions {
            steps: 10,
            lambda_orth: 100.0,
            lambda_fair_field: 1e-4,
            lambda_handle: 1.0,
            restore_iterations: 60,
            restore_lambda_fair: 1e-6,
            restore_decay: 0.7,
            restore_lambda_fair_min: 1e-9,
            restore_lambda_close: 1.0,
            restore_lambda_tang: 1e-4,
        }
    }
}

/// One frame of the bending.
#[derive(Clone, Debug)]
pub struct Frame {
    /// The bent grid (model units).
    pub grid: Grid,
    /// `‖L' − L‖/‖L‖` of the edge lengths against `M`.
    pub l_err: f64,
    /// Largest relative face-diagonal length error against `M`.
    pub diag_err: f64,
    /// Largest distance of a handle from its trajectory point (model units).
    pub handle_error: f64,
    /// Largest distance of a handle from its trajectory point after the
    /// i-field step, before restoration (model units).
    pub predictor_handle_error: f64,
    /// L-err of the mesh after the i-field step, before restoration.
    pub predictor_l_err: f64,
    /// Outer iterations of the restoration.
    pub iterations: usize,
}

/// Bend `m` so the handles follow their trajectories (module docs). Returns
/// `steps + 1` frames; frame 0 is `m` itself.
pub fn bend(m: &Grid, trajectories: &[Trajectory], o: &BendOptions) -> Result<Vec<Frame>> {
    let n = m.vertex_count();
    if o.steps == 0 {
        return Err(Error::Usage("bend: `steps` must be at least 1".into()));
    }
    if trajectories.is_empty() {
        return Err(Error::Usage(
            "bend: give at least one handle with a trajectory".into(),
        ));
    }
    let mut seen = vec![false; n];
    for t in trajectories {
        if t.handle >= n {
            return Err(Error::Usage(format!(
                "bend: handle vertex {} out of range (grid has {n} vertices)",
                t.handle
            )));
        }
        if std::mem::replace(&mut seen[t.handle], true) {
            return Err(Error::Usage(format!(
                "bend: vertex {} has two trajectories",
                t.handle
            )));
        }
        if t.points.is_empty() {
            return Err(Error::Usage(format!(
                "bend: the trajectory of vertex {} has no points",
                t.handle
            )));
        }
    }

    let norm = m.normalization();
    let mn = m.normalized(&norm);
    let paths: Vec<Polyline> = trajectories
        .iter()
        .map(|t| {
            let pts: Vec<Vec3> = t.points.iter().map(|p| norm.forward(p)).collect();
            Polyline::new(mn.pts[t.handle], &pts, 1e-12)
        })
        .collect();
    let targets_at = |s: f64| -> Vec<(usize, Vec3)> {
        trajectories
            .iter()
            .zip(&paths)
            .map(|(t, p)| (t.handle, p.at(s)))
            .collect()
    };
    let handle_error = |g: &Grid, targets: &[(usize, Vec3)]| {
        targets
            .iter()
            .map(|(v, p)| (g.pts[*v] - p).norm())
            .fold(0.0f64, f64::max)
    };

    let mut frames = vec![Frame {
        grid: m.clone(),
        l_err: 0.0,
        diag_err: 0.0,
        handle_error: 0.0,
        predictor_handle_error: 0.0,
        predictor_l_err: 0.0,
        iterations: 0,
    }];
    let fair = FairTerm::new(m.rows, m.cols, 0);
    // handle velocity targets p_h − v_h (pattern fixed, values per step)
    let mut handles = PointTerm::new(targets_at(0.0), 0);
    let mut field_solver = Solver::new(3 * n, &[]);
    let mut restore_solver = Solver::new(3 * n, &[]);
    let iso = IsoTerm::to_reference(&mn, 0);
    // the i-field step is linear least squares: a few LM steps solve it
    let field_opts = Options {
        max_iterations: 3,
        ..Options::default()
    };
    let mut v = mn.clone();
    for k in 1..=o.steps {
        let targets = targets_at(k as f64 / o.steps as f64);
        // 1. i-field step tangent to the trajectories: x = w, starting at 0
        let mut w = vec![0.0; 3 * n];
        let orth = OrthTerm::new(&v, 0, None);
        handles.set_targets(targets.iter().map(|(h, p)| (*h, p - v.pts[*h])).collect());
        let terms = [
            Weighted::new(o.lambda_orth, &orth),
            Weighted::new(o.lambda_fair_field, &fair),
            Weighted::new(o.lambda_handle, &handles),
        ];
        field_solver.minimize(&terms, &mut w, &field_opts)?;
        let x: Vec<f64> = v.to_flat().iter().zip(&w).map(|(a, b)| a + b).collect();
        let predicted = v.with_flat(&x);
        let predictor_err = handle_error(&predicted, &targets);
        // 2. restore isometry to the original mesh
        let (restored, iterations) = restore(
            &mut restore_solver,
            &iso,
            &mn,
            &fair,
            &predicted,
            &targets,
            o,
        )?;
        let out = restored.map(|p| norm.inverse(p));
        frames.push(Frame {
            l_err: l_err(m, &out),
            diag_err: diag_err(m, &out),
            handle_error: handle_error(&restored, &targets) * norm.scale,
            predictor_handle_error: predictor_err * norm.scale,
            predictor_l_err: l_err(&mn, &predicted),
            iterations,
            grid: out,
        });
        v = restored;
    }
    Ok(frames)
}

/// A linear term evaluated at `x − origin`: for [`FairTerm`] the second
/// differences of the displacement from `origin`.
struct Displacement<'a> {
    term: &'a dyn Term,
    origin: Vec<f64>,
}

impl Term for Displacement<'_> {
    fn name(&self) -> &str {
        "fair_correction"
    }

    fn eval(&self, x: &[f64], out: &mut Rows) {
        let y: Vec<f64> = x.iter().zip(&self.origin).map(|(a, b)| a - b).collect();
        self.term.eval(&y, out);
    }
}

/// Restore isometry to the original mesh (`iso`) from `start`, keeping the
/// handles at `targets`, regularized by the fairness of the correction
/// `x − start` with a decaying weight: the correction of the i-field step's
/// second-order error is smooth, while the discrete isometries near `start`
/// include non-smooth ones (zig-zags that keep the face diagonals and
/// change the edges) that unregularized steps fall into.
fn restore(
    solver: &mut Solver,
    iso: &IsoTerm,
    reference: &Grid,
    fair: &FairTerm,
    start: &Grid,
    targets: &[(usize, Vec3)],
    o: &BendOptions,
) -> Result<(Grid, usize)> {
    let mut x = start.to_flat();
    let correction = Displacement {
        term: fair,
        origin: x.clone(),
    };
    let close = PointTerm::new(targets.to_vec(), 0);
    let mut tang = TangentialFairTerm::new(reference, start, 0);
    let one = Options {
        max_iterations: 1,
        ..Options::default()
    };
    let mut lambda = o.restore_lambda_fair;
    let mut iterations = 0;
    for _ in 0..o.restore_iterations {
        tang.refresh_from(&x);
        let terms = [
            Weighted::new(1.0, iso),
            Weighted::new(lambda, &correction),
            Weighted::new(o.restore_lambda_tang, &tang),
            Weighted::new(o.restore_lambda_close, &close),
        ];
        let r = solver.minimize(&terms, &mut x, &one)?;
        iterations += r.iterations;
        if r.converged {
            break; // stationary: no further progress at this weight
        }
        lambda = (lambda * o.restore_decay).max(o.restore_lambda_fair_min);
    }
    Ok((start.with_flat(&x), iterations))
}

/// The end points of the trajectories (model units), in handle order —
/// where the handles of the last frame should be.
pub fn trajectory_ends(m: &Grid, trajectories: &[Trajectory]) -> Vec<Vec3> {
    trajectories
        .iter()
        .map(|t| Polyline::new(m.pts[t.handle], &t.points, 0.0).end())
        .collect()
}

/// The `isopanel bend` job: a TOML spec naming the mesh, the handles with
/// their trajectories and the steps; outputs one OBJ per frame and
/// `frames.json`.
///
/// ```toml
/// mesh = "sheet.obj"        # quad-grid OBJ, relative to this file
/// output = "bend-out"       # output folder, relative to this file
/// steps = 10
///
/// [[handles]]
/// vertex = 1                # OBJ vertex number (1-based, as on `f` lines)
/// trajectory = [[0.2, 0.0, 0.1], [0.3, 0.0, 0.2]]
///
/// [[handles]]
/// ij = [0, 15]              # or grid indices (row i, column j), 0-based
/// trajectory = [[1.0, 0.0, 0.0]]
///
/// [options]                 # all optional
/// lambda_orth = 100.0
/// lambda_fair_field = 1e-4
/// lambda_handle = 1.0
/// restore_iterations = 60
/// restore_lambda_fair = 1e-6
/// restore_decay = 0.7
/// restore_lambda_fair_min = 1e-9
/// restore_lambda_close = 1.0
/// ```
pub mod spec {
    use super::{bend, BendOptions, Frame, Trajectory};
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
                let r = match (h.vertex, h.ij) {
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
                                format!(
                                    "{} has only {} vertices",
                                    self.mesh.display(),
                                    verts.len()
                                ),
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
        let ends = super::trajectory_ends(&g, &traj);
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
}
