//! `isopanel register`: register one panel to a mold (paper §4, Algorithm 1).
//!
//! In: a panel OBJ (one structured quad grid), `--mold plane|sphere:R|
//! pseudosphere:A` (model units), optionally the design surface the panel
//! must stay near (OBJ or STL) and `--up-to-scale` (the mold's size becomes
//! a variable, §4). Out, in `-o DIR`: `on-mold.obj` (the panel bent onto the
//! mold), `placed.obj` (the design-side panel), both with the input's
//! vertex order and faces, and `metrics.json`.

use std::path::{Path, PathBuf};

use crate::curvature::jets::{jets_on_grid, JetOptions};
use crate::curvature::panel::panel_curvature;
use crate::mesh::fmt::write_sig17;
use crate::mesh::io::{read_mesh, read_obj, write_atomic};
use crate::mesh::layout::detect_grid;
use crate::mesh::poly::PolyMesh;
use crate::mesh::trimesh::SurfaceIndex;
use crate::mesh::Grid;
use crate::molds::{Mold, MoldKind};
use crate::registration::global::fit_sphere;
use crate::registration::{place, PanelFit, Registrar, RegistrationParams};
use crate::{Error, Result};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The panel: an OBJ that is one structured quad grid.
    #[arg(long, value_name = "PANEL.obj")]
    pub panel: PathBuf,
    /// The mold: `plane`, `sphere:R` or `pseudosphere:A` (radius or scale
    /// in model units). With --up-to-scale the size is optional and only
    /// the starting guess.
    #[arg(long, value_name = "plane|sphere:R|pseudosphere:A")]
    pub mold: String,
    /// The design surface the panel must stay near (OBJ or STL); default:
    /// the panel's own shape.
    #[arg(long, value_name = "SURFACE.obj")]
    pub design: Option<PathBuf>,
    /// Register to the unit mold with the scale as a variable and report
    /// the best-fitting Gaussian curvature (paper §4).
    #[arg(long)]
    pub up_to_scale: bool,
    /// Outer iterations of Algorithm 1.
    #[arg(long, default_value_t = RegistrationParams::default().iterations)]
    pub iterations: usize,
    /// Keep the design-side panel fixed (by default its interior may move).
    #[arg(long)]
    pub fixed_panel: bool,
    /// Output folder (created if missing).
    #[arg(
        short = 'o',
        long = "out",
        visible_alias = "output",
        value_name = "DIR"
    )]
    pub out: PathBuf,
}

/// A parsed `--mold` value: the kind and the size if given.
fn parse_mold(s: &str) -> Result<(MoldKind, Option<f64>)> {
    let bad = |why: &str| {
        Error::Usage(format!(
            "--mold `{s}`: {why}; expected `plane`, `sphere:R` or `pseudosphere:A` with R, A > 0 in model units"
        ))
    };
    let (name, size) = match s.split_once(':') {
        Some((n, v)) => (n, Some(v)),
        None => (s, None),
    };
    let kind = match name {
        "plane" => MoldKind::Plane,
        "sphere" => MoldKind::Sphere,
        "pseudosphere" => MoldKind::Pseudosphere,
        _ => return Err(bad("unknown mold kind")),
    };
    let size = match (kind, size) {
        (MoldKind::Plane, Some(_)) => return Err(bad("the plane has no size")),
        (_, None) => None,
        (_, Some(v)) => match v.trim().parse::<f64>() {
            Ok(x) if x.is_finite() && x > 0.0 => Some(x),
            _ => return Err(bad("the size must be a positive number")),
        },
    };
    Ok((kind, size))
}

/// For each grid vertex, the index of the input vertex it came from.
fn input_order(mesh: &PolyMesh, g: &Grid, file: &Path) -> Result<Vec<usize>> {
    let key = |p: &crate::Vec3| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()];
    let mut index = std::collections::BTreeMap::new();
    for f in &mesh.faces {
        for &v in f {
            index.entry(key(&mesh.vertices[v])).or_insert(v);
        }
    }
    g.pts
        .iter()
        .map(|p| {
            index.get(&key(p)).copied().ok_or_else(|| {
                Error::input(file, "grid vertex not found among the file's vertices")
            })
        })
        .collect()
}

/// Write `g` with the input's vertex order and faces (vertices not on the
/// grid keep their place and position).
fn write_like_input(path: &Path, mesh: &PolyMesh, order: &[usize], g: &Grid) -> Result<()> {
    let mut vertices = mesh.vertices.clone();
    for (k, &v) in order.iter().enumerate() {
        vertices[v] = g.pts[k];
    }
    write_atomic(path, |w| {
        writeln!(w, "# isopanel register")?;
        // Straight into the buffered writer, no `String` per number: the
        // bytes of `fmt_sig(x, 17)` and of the joined indices.
        for p in &vertices {
            w.write_all(b"v")?;
            for x in [p.x, p.y, p.z] {
                write_sig17(w, x)?;
            }
            w.write_all(b"\n")?;
        }
        for f in &mesh.faces {
            w.write_all(b"f")?;
            for v in f {
                write!(w, " {}", v + 1)?;
            }
            w.write_all(b"\n")?;
        }
        Ok(())
    })
}

/// `metrics.json` of a fit.
fn metrics_json(fit: &PanelFit, curvature: Option<f64>) -> serde_json::Value {
    let m = &fit.metrics;
    let mut j = serde_json::json!({
        "delta_panel_max": m.delta_panel_max,
        "delta_panel_avg": m.delta_panel_avg,
        "delta_mold_max": m.delta_mold_max,
        "delta_mold_avg": m.delta_mold_avg,
        "delta_panel_max_rel": m.delta_panel_max_rel,
        "delta_panel_avg_rel": m.delta_panel_avg_rel,
        "delta_mold_max_rel": m.delta_mold_max_rel,
        "delta_mold_avg_rel": m.delta_mold_avg_rel,
        "l_err": m.l_err,
        "diag_err": m.diag_err,
        "iterations": m.iterations,
        "converged": m.converged,
        "energy": fit.energy,
        "merit": fit.merit,
        "merit_history": fit.merit_history,
        "merit_first_settled": fit.merit_first_settled,
        "restarted": fit.restarted,
        "mold": {
            "kind": fit.mold.mold.kind().as_str(),
            "size": fit.mold.mold.size(),
            "curvature": fit.mold.mold.gaussian_curvature(),
            "translation": fit.mold.placement.translation.vector.as_slice(),
            "rotation_quaternion_ijkw": fit.mold.placement.rotation.coords.as_slice(),
        },
    });
    if let Some(k) = curvature {
        j["curvature"] = serde_json::json!(k);
    }
    j
}

pub fn run(args: Args) -> Result<i32> {
    // One registration is sequential but for the panel's jets: the calling
    // thread does them, with no pool of worker threads to start (measured
    // on a 32×32 panel: ~2 ms of a cold call's CPU; same results, which do
    // not depend on the thread count). `RAYON_NUM_THREADS` still rules.
    if std::env::var_os("RAYON_NUM_THREADS").is_none() {
        let _ = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .use_current_thread()
            .build_global();
    }
    let (kind, size) = parse_mold(&args.mold)?;
    if !(1..=1000).contains(&args.iterations) {
        return Err(Error::Usage(format!(
            "--iterations {} is out of range; use 1 to 1000 (30, the default, is typical)",
            args.iterations
        )));
    }
    if args.up_to_scale && kind == MoldKind::Plane {
        return Err(Error::Usage(
            "--up-to-scale needs `--mold sphere` or `--mold pseudosphere` (the plane has no scale)"
                .into(),
        ));
    }
    if !args.up_to_scale && kind != MoldKind::Plane && size.is_none() {
        return Err(Error::Usage(format!(
            "--mold `{}` needs a size, e.g. `{}:2.5` (or pass --up-to-scale)",
            args.mold,
            kind.as_str()
        )));
    }
    let mesh = read_obj(&args.panel)?;
    let panel = detect_grid(&mesh, &args.panel)?;
    if let Some(size) = size {
        // Far outside this the mold's distances overflow or the panel
        // cannot touch it: a mistyped size or unit, not a registration.
        let d = panel.bbox_diagonal();
        if !(size >= 1e-3 * d && size <= 1e6 * d) {
            return Err(Error::Usage(format!(
                "--mold {}: the size {size:e} is out of range for this panel (diagonal {d:.4e} in its units); \
                 use {:.3e} to {:.3e}, in the panel's units",
                args.mold,
                1e-3 * d,
                1e6 * d
            )));
        }
    }
    let order = input_order(&mesh, &panel, &args.panel)?;
    let design = match &args.design {
        Some(p) => Some(SurfaceIndex::new(read_mesh(p)?)),
        None => None,
    };
    let params = RegistrationParams {
        iterations: args.iterations,
        move_panel: !args.fixed_panel,
        ..Default::default()
    };
    let mut registrar = Registrar::new();
    let (fit, curvature) = if args.up_to_scale {
        let (fit, k) = match size {
            Some(s) => registrar.register_up_to_scale_from(&panel, kind, 1.0 / (s * s), &params)?,
            None => registrar.register_up_to_scale(&panel, kind, &params)?,
        };
        (fit, Some(k))
    } else {
        let mold = match (kind, size) {
            (MoldKind::Plane, _) => Mold::Plane,
            (MoldKind::Sphere, Some(r)) => Mold::Sphere { radius: r },
            (MoldKind::Pseudosphere, Some(a)) => Mold::Pseudosphere { scale: a },
            _ => unreachable!("size checked above"),
        };
        // The sphere's placement is a least-squares fit of the points alone:
        // only the plane (its normal) and the pseudosphere (its curvature
        // frame) need the panel's jets (~1.7 ms of a cold call).
        let placed = match mold {
            Mold::Sphere { radius } => fit_sphere(&panel, radius),
            _ => {
                let pc = panel_curvature(&panel, &jets_on_grid(&panel, &JetOptions::default()));
                place(&panel, &pc, &mold)
            }
        };
        (
            registrar.register(&panel, &placed, design.as_ref(), &params)?,
            None,
        )
    };

    std::fs::create_dir_all(&args.out).map_err(|source| Error::Output {
        path: args.out.clone(),
        source,
    })?;
    write_like_input(&args.out.join("on-mold.obj"), &mesh, &order, &fit.on_mold)?;
    write_like_input(&args.out.join("placed.obj"), &mesh, &order, &fit.design)?;
    let json =
        serde_json::to_string_pretty(&metrics_json(&fit, curvature)).expect("metrics serialize");
    let path = args.out.join("metrics.json");
    write_atomic(&path, |w| writeln!(w, "{json}"))?;
    let m = &fit.metrics;
    eprintln!(
        "isopanel register: {} iterations, converged {}, L-err {:.2e}, δ_mold max {:.2e} (rel {:.2e}), δ_panel max {:.2e} (rel {:.2e}){}",
        m.iterations,
        m.converged,
        m.l_err,
        m.delta_mold_max,
        m.delta_mold_max_rel,
        m.delta_panel_max,
        m.delta_panel_max_rel,
        curvature.map(|k| format!(", K = {k:.6e}")).unwrap_or_default()
    );
    Ok(0)
}
