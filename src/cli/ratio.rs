//! `isopanel ratio PHI.obj PHI2.obj -o/--out DIR`: the extremal ratios of
//! normal curvatures under the isometric bending Φ → Φ′ (paper Remark 6;
//! the algorithm is [`crate::flex::conjugate`]).
//!
//! In: two quad-grid OBJ files of one grid (same faces, same vertex
//! numbering) in two isometric states. Out: `DIR/ratio.json` (per vertex, in
//! PHI.obj's vertex order: λ₁ ≤ λ₂, the two conjugate 3-D directions on Φ,
//! whether the vertex is unreliable and why) and `DIR/ratio.vtk` (the grid
//! with the same arrays as point data), written together into a
//! temporary folder moved into place when complete (a refusal or failure
//! leaves the previous folder, and a folder isopanel did not make is never
//! replaced); a short summary on stdout.

use crate::flex::conjugate::{conjugate_field_files, direction_3d, Flag, UNINFORMATIVE_GAP};
use crate::mesh::io::read_obj;
use crate::mesh::layout::detect_grid_order;
use crate::mesh::Grid;
use crate::pipeline::output::OutputDir;
use crate::{Error, Result, Vec3};
use std::path::{Path, PathBuf};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Quad-grid OBJ of Φ (one structured grid of quads).
    pub mesh: PathBuf,
    /// Quad-grid OBJ of Φ′: the same grid (same faces and vertex numbering), bent isometrically.
    pub mesh2: PathBuf,
    #[command(flatten)]
    pub out: super::OutDir,
}

/// Above this `isometry_rel` the summary warns that Φ′ is not an isometric
/// image of Φ (then λ₁λ₂ ≠ 1 and the ratios mix bending with stretching).
/// A discrete bending keeps chords, not arcs, so a coarse grid shows ~h²κ²/12
/// here: 1.8% on `isopanel bend`'s 9 × 9 curled sheet.
const ISOMETRY_WARN: f64 = 1e-2;

/// `ratio.json`. Arrays have one entry per vertex of PHI.obj, in its order;
/// a vertex on no face has `null`s, `flag` true and reason `not-on-grid`.
#[derive(serde::Serialize, Debug)]
pub struct RatioJson {
    pub mesh: String,
    pub mesh2: String,
    pub rows: usize,
    pub cols: usize,
    /// `max_v ‖I − I′‖/‖I‖` (Frobenius).
    pub isometry_rel: f64,
    /// Relative `|λ₂ − λ₁|` at or below which a vertex is `uninformative`.
    pub uninformative_gap: f64,
    /// Number of grid vertices flagged.
    pub flagged: usize,
    pub lambda1: Vec<Option<f64>>,
    pub lambda2: Vec<Option<f64>>,
    pub flag: Vec<bool>,
    pub reason: Vec<&'static str>,
    /// `|λ₂ − λ₁|` (0 where undefined).
    pub confidence: Vec<f64>,
    /// Unit 3-D directions on Φ of the families of λ₁ and λ₂ (conjugate, not orthogonal).
    pub dir1: Vec<Option<[f64; 3]>>,
    pub dir2: Vec<Option<[f64; 3]>>,
}

fn read_grid(path: &Path) -> Result<(Grid, Vec<usize>, usize)> {
    super::require_obj(path, "ratio")?;
    let mesh = read_obj(path)?;
    let (g, order) = detect_grid_order(&mesh, path)?;
    Ok((g, order, mesh.vertices.len()))
}

fn unit(v: Vec3) -> Option<[f64; 3]> {
    let n = v.norm();
    (n > 0.0 && n.is_finite()).then(|| [v.x / n, v.y / n, v.z / n])
}

pub fn run(args: Args) -> Result<i32> {
    let Some(out_dir) = args.out.dir.clone() else {
        return Err(Error::Usage(
            "`isopanel ratio` needs an output folder: -o DIR".into(),
        ));
    };
    let (g1, order1, n1) = read_grid(&args.mesh)?;
    let (g2, order2, n2) = read_grid(&args.mesh2)?;
    let (name1, name2) = (args.mesh.display(), args.mesh2.display());
    if (g1.rows, g1.cols) != (g2.rows, g2.cols) {
        return Err(Error::input(
            &args.mesh2,
            format!(
                "is a {}×{} quad grid but {name1} is {}×{}; `isopanel ratio` compares one grid in two isometric states: give two OBJ files of the same grid (same rows × columns, faces and vertex numbering)",
                g2.rows, g2.cols, g1.rows, g1.cols
            ),
        ));
    }
    if order1 != order2 || n1 != n2 {
        return Err(Error::input(
            &args.mesh2,
            format!(
                "has the same {}×{} size as {name1} but not the same connectivity (faces and vertex numbering differ); write both states with the same faces and vertex order",
                g1.rows, g1.cols
            ),
        ));
    }
    // the folder is checked (a foreign one refused) before any work
    let out = OutputDir::create(&out_dir)?;
    let field = conjugate_field_files(&g1, &g2, &args.mesh, &args.mesh2)?;

    // per grid vertex
    let n = g1.vertex_count();
    let dirs3: Vec<[Option<[f64; 3]>; 2]> = field
        .at
        .iter()
        .zip(&field.forms)
        .map(|(c, f)| match c.flag {
            Flag::Complex | Flag::Degenerate => [None, None],
            _ => [
                unit(direction_3d(f, c.dirs[0])),
                unit(direction_3d(f, c.dirs[1])),
            ],
        })
        .collect();
    let defined = |x: f64| x.is_finite().then_some(x);
    let flagged = field.at.iter().filter(|c| c.unreliable()).count();

    // back to the file's vertex order
    let mut of_obj: Vec<Option<usize>> = vec![None; n1];
    for (k, &v) in order1.iter().enumerate() {
        of_obj[v] = Some(k);
    }
    let pick = |f: &dyn Fn(usize) -> Option<f64>| -> Vec<Option<f64>> {
        of_obj.iter().map(|k| k.and_then(f)).collect()
    };
    let json = RatioJson {
        mesh: name1.to_string(),
        mesh2: name2.to_string(),
        rows: g1.rows,
        cols: g1.cols,
        isometry_rel: field.isometry_rel,
        uninformative_gap: UNINFORMATIVE_GAP,
        flagged,
        lambda1: pick(&|k| defined(field.at[k].lambda[0])),
        lambda2: pick(&|k| defined(field.at[k].lambda[1])),
        flag: of_obj
            .iter()
            .map(|k| k.is_none_or(|k| field.at[k].unreliable()))
            .collect(),
        reason: of_obj
            .iter()
            .map(|k| k.map_or("not-on-grid", |k| field.at[k].flag.name()))
            .collect(),
        confidence: of_obj
            .iter()
            .map(|k| k.map_or(0.0, |k| field.at[k].confidence))
            .collect(),
        dir1: of_obj.iter().map(|k| k.and_then(|k| dirs3[k][0])).collect(),
        dir2: of_obj.iter().map(|k| k.and_then(|k| dirs3[k][1])).collect(),
    };
    let text = serde_json::to_string_pretty(&json).expect("plain data serializes");

    // VTK, grid order; legacy readers choke on NaN, so undefined values are 0
    // there and `flag` (1 = unreliable) says which to ignore.
    let zero_nan = |x: f64| if x.is_finite() { x } else { 0.0 };
    let l1: Vec<f64> = field.at.iter().map(|c| zero_nan(c.lambda[0])).collect();
    let l2: Vec<f64> = field.at.iter().map(|c| zero_nan(c.lambda[1])).collect();
    let fl: Vec<f64> = field
        .at
        .iter()
        .map(|c| f64::from(u8::from(c.unreliable())))
        .collect();
    let to_vec = |d: Option<[f64; 3]>| d.map_or(Vec3::zeros(), |d| Vec3::new(d[0], d[1], d[2]));
    let d1: Vec<Vec3> = dirs3.iter().map(|d| to_vec(d[0])).collect();
    let d2: Vec<Vec3> = dirs3.iter().map(|d| to_vec(d[1])).collect();
    let vtk = crate::mesh::vtk::vtk_polydata_with_scalars(
        &g1,
        &format!("isopanel normal-curvature ratios {name1} -> {name2}"),
        &[("dir1", &d1), ("dir2", &d2)],
        &[("lambda1", &l1), ("lambda2", &l2), ("flag", &fl)],
    );

    let (json_path, vtk_path) = (out.file("ratio.json")?, out.file("ratio.vtk")?);
    for (path, bytes) in [(&json_path, text.as_bytes()), (&vtk_path, vtk.as_bytes())] {
        std::fs::write(path, bytes).map_err(|source| Error::Output {
            path: path.clone(),
            source,
        })?;
    }
    let target = out.commit()?;
    let (json_path, vtk_path) = (target.join("ratio.json"), target.join("ratio.vtk"));

    println!(
        "{name1} -> {name2}: {}×{} grid, {n} vertices, isometry_rel {:.3e}",
        g1.rows, g1.cols, field.isometry_rel
    );
    if field.isometry_rel > ISOMETRY_WARN {
        println!(
            "warning: the first forms differ by up to {:.1}%: {name2} is not an isometric image of {name1} at this resolution (a coarse grid or a stretched bending), so λ1λ2 ≠ 1 and the ratios include stretching",
            100.0 * field.isometry_rel
        );
    }
    let count = |fl: Flag| field.at.iter().filter(|c| c.flag == fl).count();
    println!(
        "flagged {flagged} of {n}: negative-curvature {}, uninformative {}, complex {}, degenerate {}",
        count(Flag::NegativeCurvature),
        count(Flag::Uninformative),
        count(Flag::Complex),
        count(Flag::Degenerate)
    );
    let reliable: Vec<[f64; 2]> = field
        .at
        .iter()
        .filter(|c| !c.unreliable())
        .map(|c| c.lambda)
        .collect();
    if reliable.is_empty() {
        println!("no reliable vertex");
    } else {
        let range = |k: usize| {
            reliable
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), l| {
                    (lo.min(l[k]), hi.max(l[k]))
                })
        };
        let ((a, b), (c, d)) = (range(0), range(1));
        println!("reliable vertices: λ1 in [{a:.6}, {b:.6}], λ2 in [{c:.6}, {d:.6}]");
    }
    println!("wrote {} and {}", json_path.display(), vtk_path.display());
    Ok(0)
}
