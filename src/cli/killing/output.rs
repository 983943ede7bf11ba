//! The outputs of `isopanel killing` (paper §3.2; the algorithm is
//! [`crate::isometry::killing`], which takes and returns plain data).
//!
//! In: the mesh's name, its grid, the [`KillingOptions`] and the computed
//! [`KillingFields`]. Out: `killing.json` ([`KillingJson`]: eigenvalues,
//! gaps, dimension estimate, one `[x, y, z]` per vertex and field) and
//! `killing.vtk` (the grid with one point-vector array per field).

use crate::isometry::killing::{KillingFields, KillingOptions, Tangency};
use crate::mesh::Grid;
use crate::{Error, Result, Vec3};

/// `killing.json`: the eigenvalues, the dimension estimate and the fields
/// (one `[x, y, z]` per vertex, in grid order).
#[derive(serde::Serialize, Debug)]
pub struct KillingJson {
    pub mesh: String,
    pub rows: usize,
    pub cols: usize,
    pub tangency: &'static str,
    pub lambda_orth: f64,
    pub lambda_fair: f64,
    pub gap_ratio: f64,
    pub eigenvalues: Vec<f64>,
    /// `ω_{k+1}/ω_k`, both raised to `noise_floor`.
    pub gaps: Vec<f64>,
    pub noise_floor: f64,
    pub dimension: usize,
    pub fields: Vec<Vec<[f64; 3]>>,
}

impl KillingJson {
    pub fn new(mesh: &str, g: &Grid, o: &KillingOptions, k: &KillingFields) -> Self {
        KillingJson {
            mesh: mesh.to_string(),
            rows: g.rows,
            cols: g.cols,
            tangency: match o.tangency {
                Tangency::Face => "face",
                Tangency::Vertex => "vertex",
            },
            lambda_orth: o.lambda_orth,
            lambda_fair: o.lambda_fair,
            gap_ratio: o.gap_ratio,
            eigenvalues: k.eigenvalues.clone(),
            gaps: k.gaps.clone(),
            noise_floor: k.noise_floor,
            dimension: k.dimension,
            fields: k
                .fields
                .iter()
                .map(|f| f.iter().map(|w| [w.x, w.y, w.z]).collect())
                .collect(),
        }
    }
}

/// Write `dir/killing.json` ([`KillingJson`]) and `dir/killing.vtk` (the
/// grid with one point-vector array `killing_k` per field); returns both
/// paths. `dir` is created if missing.
pub fn write_outputs(
    dir: &std::path::Path,
    mesh: &str,
    g: &Grid,
    o: &KillingOptions,
    k: &KillingFields,
) -> Result<(std::path::PathBuf, std::path::PathBuf)> {
    let out_err = |path: &std::path::Path| {
        let path = path.to_path_buf();
        move |source| Error::Output { path, source }
    };
    std::fs::create_dir_all(dir).map_err(out_err(dir))?;
    let json_path = dir.join("killing.json");
    let text = serde_json::to_string_pretty(&KillingJson::new(mesh, g, o, k))
        .expect("plain data serializes");
    std::fs::write(&json_path, text).map_err(out_err(&json_path))?;
    let names: Vec<String> = (1..=k.fields.len())
        .map(|i| format!("killing_{i}"))
        .collect();
    let fields: Vec<(&str, &[Vec3])> = names
        .iter()
        .zip(&k.fields)
        .map(|(n, f)| (n.as_str(), f.as_slice()))
        .collect();
    let vtk_path = dir.join("killing.vtk");
    let title = format!(
        "isopanel near-Killing fields of {mesh}: dim estimate {}",
        k.dimension
    );
    crate::mesh::vtk::write_vtk_grid(&vtk_path, g, &title, &fields)?;
    Ok((json_path, vtk_path))
}
