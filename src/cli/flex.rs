//! `isopanel flex PHI.obj PHI2.obj [--steps T] [--quads N] -o DIR` and
//! `isopanel flex --net NET.obj [--steps T] [--amount A] -o DIR`: a
//! flexible quad mesh with planar faces (paper §5.2.1; the algorithm is
//! [`crate::flex`], which takes and returns plain data).
//!
//! Writes `net-NNN.obj` (`M_0 … M_T`), `directions.vtk` (the two conjugate
//! families on Φ; with `--net`, the net's two edge families) and
//! `metrics.json` ([`MetricsJson`]), all at once: a refusal or a failure
//! leaves the previous folder as it was.

use std::path::{Path, PathBuf};

use crate::flex::conjugate::direction_3d;
use crate::flex::metrics::FlexMetrics;
use crate::flex::own::own_flexion;
use crate::flex::pipeline::{flex_pair, FlexJob};
use crate::flex::solve::{FlexPath, StageReport};
use crate::mesh::io::{read_obj_grid, write_obj_grid};
use crate::mesh::vtk::write_vtk_grid;
use crate::mesh::Grid;
use crate::pipeline::output::OutputDir;
use crate::{Error, Result, Vec3};

/// Largest `--steps` (each step is a copy of the net in the solve).
const MAX_STEPS: usize = 64;
/// Largest `--quads`: the joint stage grows about as quads^2.8 (2.9 s at
/// 12, 33 s at 24, 104 s at 36 on the shipped pair).
const MAX_QUADS: usize = 24;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Φ and Φ′: one quad-grid OBJ in two isometric states (same rows ×
    /// columns), e.g. the first and last frames of `isopanel bend`.
    #[arg(num_args = 0..=2, value_name = "PHI.obj PHI2.obj")]
    pub pair: Vec<PathBuf>,
    /// Flex this planar-quad net along its own flexion instead.
    #[arg(long, value_name = "NET.obj", conflicts_with = "quads")]
    pub net: Option<PathBuf>,
    /// T: the net is written in positions M_0 … M_T.
    #[arg(long, default_value_t = 4)]
    pub steps: usize,
    /// Quads of the net along its longer side (Φ/Φ′ mode).
    #[arg(long)]
    pub quads: Option<usize>,
    /// With --net: how far M_T moves, its largest vertex displacement over
    /// the net's bounding-box diagonal.
    #[arg(
        long,
        default_value_t = 0.1,
        allow_negative_numbers = true,
        requires = "net"
    )]
    pub amount: f64,
    #[command(flatten)]
    pub out: super::OutDir,
}

/// `metrics.json`: the figures of [`FlexMetrics`] (their keys are fixed by
/// the issue that asked for them: scripts read them) and how they were
/// made. All figures are relative (dimensionless) or in degrees.
#[derive(serde::Serialize, Debug)]
pub struct MetricsJson {
    #[serde(flatten)]
    pub metrics: FlexMetrics,
    /// Largest distance of M_T to Φ′ over Φ′'s bounding-box diagonal (null
    /// with `--net`: there is no Φ′).
    pub end_distance: Option<f64>,
    /// max(rigidity_max, planarity_max).
    pub residual: f64,
    pub mode: &'static str,
    pub inputs: Vec<String>,
    pub net_rows: usize,
    pub net_cols: usize,
    /// The net is the input grid itself (it follows the directions already).
    pub net_from_input: Option<bool>,
    /// `max ‖I − I′‖/‖I‖` over Φ's vertices.
    pub isometry_rel: Option<f64>,
    /// Vertices of Φ whose conjugate directions are unreliable (K < 0,
    /// II′ ∝ II, complex): they count less in the smoothing.
    pub unreliable_vertices: Option<usize>,
    pub stages: Vec<StageReport>,
}

fn metrics_json(
    metrics: FlexMetrics,
    path: &FlexPath,
    mode: &'static str,
    inputs: Vec<String>,
) -> MetricsJson {
    let g = &path.positions[0];
    MetricsJson {
        metrics,
        end_distance: None,
        residual: path.residual,
        mode,
        inputs,
        net_rows: g.rows,
        net_cols: g.cols,
        net_from_input: None,
        isometry_rel: None,
        unreliable_vertices: None,
        stages: path.stages.clone(),
    }
}

fn read_grid(path: &Path) -> Result<Grid> {
    super::require_obj(path, "flex")?;
    read_obj_grid(path)
}

/// The two edge families of a net at its vertices (forward differences,
/// backward on the last row / column): what `directions.vtk` shows in
/// `--net` mode.
fn edge_families(g: &Grid) -> [Vec<Vec3>; 2] {
    let dir = |a: Vec3, b: Vec3| (b - a).try_normalize(0.0).unwrap_or_else(Vec3::zeros);
    let mut rows = Vec::with_capacity(g.vertex_count());
    let mut cols = Vec::with_capacity(g.vertex_count());
    for i in 0..g.rows {
        for j in 0..g.cols {
            let (i0, i1) = if i + 1 < g.rows {
                (i, i + 1)
            } else {
                (i - 1, i)
            };
            let (j0, j1) = if j + 1 < g.cols {
                (j, j + 1)
            } else {
                (j - 1, j)
            };
            rows.push(dir(g.at(i0, j), g.at(i1, j)));
            cols.push(dir(g.at(i, j0), g.at(i, j1)));
        }
    }
    [rows, cols]
}

pub fn run(args: Args) -> Result<i32> {
    if args.steps == 0 || args.steps > MAX_STEPS {
        return Err(Error::Usage(format!(
            "--steps {} is out of range; use 1 to {MAX_STEPS}",
            args.steps
        )));
    }
    let Some(out_dir) = args.out.dir.clone() else {
        return Err(Error::Usage(
            "`isopanel flex` needs an output folder: -o DIR".into(),
        ));
    };
    match (&args.net, args.pair.as_slice()) {
        (Some(net), []) => run_net(net, &args, &out_dir),
        (None, [phi, phi2]) => run_pair(phi, phi2, &args, &out_dir),
        (Some(_), _) => Err(Error::Usage(
            "give either two grids PHI.obj PHI2.obj or --net NET.obj, not both".into(),
        )),
        (None, _) => Err(Error::Usage(
            "`isopanel flex` needs two grids PHI.obj PHI2.obj (one surface in two isometric states), \
             or --net NET.obj"
                .into(),
        )),
    }
}

fn run_pair(phi_path: &Path, phi2_path: &Path, args: &Args, out: &Path) -> Result<i32> {
    let quads = args.quads.unwrap_or(FlexJob::default().quads);
    if !(2..=MAX_QUADS).contains(&quads) {
        return Err(Error::Usage(format!(
            "--quads {quads} is out of range; use 2 to {MAX_QUADS}"
        )));
    }
    let phi = read_grid(phi_path)?;
    let phi2 = read_grid(phi2_path)?;
    if (phi.rows, phi.cols) != (phi2.rows, phi2.cols) {
        return Err(Error::input(
            phi2_path,
            format!(
                "is a {}×{} grid and {} is {}×{}; give one grid in two states (same rows and columns)",
                phi2.rows,
                phi2.cols,
                phi_path.display(),
                phi.rows,
                phi.cols
            ),
        ));
    }
    let job = FlexJob {
        quads,
        steps: args.steps,
        ..FlexJob::default()
    };
    let dir = OutputDir::create(out)?;
    let run = flex_pair(&phi, &phi2, &job, phi2_path)?;
    let mut json = metrics_json(
        run.metrics.clone(),
        &run.path,
        "pair",
        vec![
            phi_path.display().to_string(),
            phi2_path.display().to_string(),
        ],
    );
    json.end_distance = Some(run.end_distance);
    json.net_from_input = Some(run.net.from_input);
    json.isometry_rel = Some(run.field.isometry_rel);
    json.unreliable_vertices = Some(run.field.at.iter().filter(|c| c.unreliable()).count());
    let dirs: [Vec<Vec3>; 2] = [0, 1].map(|k| {
        run.field
            .forms
            .iter()
            .zip(&run.families[k])
            .map(|(f, d)| {
                direction_3d(f, *d)
                    .try_normalize(0.0)
                    .unwrap_or_else(Vec3::zeros)
            })
            .collect()
    });
    write_all(&dir, &run.path, &phi, &dirs, &json)?;
    let target = dir.commit()?;
    print_summary(&json, &target);
    Ok(verdict(&json))
}

fn run_net(net_path: &Path, args: &Args, out: &Path) -> Result<i32> {
    if !(args.amount > 0.0 && args.amount <= 1.0) {
        return Err(Error::Usage(format!(
            "--amount {} is out of range; use a number above 0 and at most 1 (a fraction of the net's diagonal)",
            args.amount
        )));
    }
    let net = read_grid(net_path)?;
    let dir = OutputDir::create(out)?;
    let path = own_flexion(&net, args.steps, args.amount, &FlexJob::default().options).map_err(
        |e| match e {
            Error::Input { msg, .. } => Error::input(net_path, msg),
            e => e,
        },
    )?;
    let metrics = crate::flex::metrics::flex_metrics(&path.positions)?;
    let json = metrics_json(metrics, &path, "net", vec![net_path.display().to_string()]);
    let dirs = edge_families(&path.positions[0]);
    write_all(&dir, &path, &path.positions[0], &dirs, &json)?;
    let target = dir.commit()?;
    print_summary(&json, &target);
    Ok(verdict(&json))
}

/// The targets a flexible planar-quad mesh is held to (the issue's; the
/// paper's Fig. 11 reaches planarity 7e-4 on average).
const PLANARITY_AVG_MAX: f64 = 1e-3;
const RIGIDITY_MAX: f64 = 1e-5;
const END_DISTANCE_MAX: f64 = 1e-3;
/// `--net`: a given net flexes exactly or not at all.
const NET_RESIDUAL_MAX: f64 = 1e-6;
/// Below this shortest-edge ratio the net is squeezed: a warning.
const EDGE_MIN_REL: f64 = 0.2;

/// Exit status 0 when the result meets its targets, else 1 with one
/// warning line per missed target on stderr (everything is written).
fn verdict(j: &MetricsJson) -> i32 {
    let mut missed = Vec::new();
    if j.mode == "net" {
        if !(j.residual <= NET_RESIDUAL_MAX) {
            missed.push(format!(
                "no flexion found: the faces stay rigid and planar only to {:.1e} (a net that flexes \
                 reaches about 1e-15); this net does not flex, or not as far as --amount asks",
                j.residual
            ));
        }
    } else {
        if !(j.metrics.planarity_avg <= PLANARITY_AVG_MAX) {
            missed.push(format!(
                "planarity {:.1e} on average, above {PLANARITY_AVG_MAX:e}",
                j.metrics.planarity_avg
            ));
        }
        if !(j.metrics.rigidity_max <= RIGIDITY_MAX) {
            missed.push(format!(
                "faces rigid only to {:.1e}, above {RIGIDITY_MAX:e}",
                j.metrics.rigidity_max
            ));
        }
        if !j.end_distance.is_some_and(|d| d <= END_DISTANCE_MAX) {
            missed.push(format!(
                "M_T ends {:.1e} of the diagonal off Φ′, above {END_DISTANCE_MAX:e}",
                j.end_distance.unwrap_or(f64::NAN)
            ));
        }
    }
    if !(j.metrics.edge_min_rel >= EDGE_MIN_REL) {
        eprintln!(
            "isopanel: warning: the net's shortest edge is {:.2} of its mean (families nearly meet); \
             try a smaller --quads",
            j.metrics.edge_min_rel
        );
    }
    for m in &missed {
        eprintln!("isopanel: warning: {m}");
    }
    i32::from(!missed.is_empty())
}

fn write_all(
    dir: &OutputDir,
    path: &FlexPath,
    on: &Grid,
    dirs: &[Vec<Vec3>; 2],
    json: &MetricsJson,
) -> Result<()> {
    let width = 3.max(path.positions.len().saturating_sub(1).to_string().len());
    for (k, g) in path.positions.iter().enumerate() {
        write_obj_grid(&dir.file(format!("net-{k:0width$}.obj"))?, g)?;
    }
    write_vtk_grid(
        &dir.file("directions.vtk")?,
        on,
        "isopanel flex: the two conjugate families",
        &[("family1", &dirs[0]), ("family2", &dirs[1])],
    )?;
    let text = serde_json::to_string_pretty(json).expect("plain data serializes");
    let p = dir.file("metrics.json")?;
    std::fs::write(&p, text + "\n").map_err(|source| Error::Output { path: p, source })?;
    Ok(())
}

fn print_summary(j: &MetricsJson, target: &Path) {
    println!(
        "net {}×{} in {} positions; planarity avg {:.2e}, max {:.2e}; rigidity {:.2e}; σ7/σ1 {:.2e}",
        j.net_rows,
        j.net_cols,
        j.metrics.positions,
        j.metrics.planarity_avg,
        j.metrics.planarity_max,
        j.metrics.rigidity_max,
        j.metrics.sigma7_over_sigma1
    );
    match j.end_distance {
        Some(d) => println!(
            "moved {:.2e} (Procrustes, of the diagonal); M_T within {:.2e} of Φ′",
            j.metrics.procrustes_rel, d
        ),
        None => println!(
            "moved {:.2e} (Procrustes, of the diagonal)",
            j.metrics.procrustes_rel
        ),
    }
    println!("wrote {}", target.display());
}
