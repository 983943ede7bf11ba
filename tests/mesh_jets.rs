//! Resampled panels carry the design's curvature: jets (curvature::jets) on
//! panels cut from the committed sample grids by the spline interpolation,
//! against the analytic Gaussian curvature.

use isopanel::curvature::jets::{jets_on_grid, JetOptions};
use isopanel::curvature::panel::{panel_curvature, vertex_areas};
use isopanel::mesh::io::read_obj_grid;
use isopanel::mesh::layout::split_design_grid;
use isopanel::mesh::samples::{self, ParamSurface};
use std::path::Path;

fn sample_path(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("samples")
        .join(format!("{name}.obj"))
}

/// Max relative K error of jets over all vertices of all panels of a
/// constant-curvature sample split `rows × cols` at 32 × 32.
fn worst_constant_k(name: &str, rows: usize, cols: usize, k_true: f64) -> f64 {
    let path = sample_path(name);
    let grid = read_obj_grid(&path).unwrap();
    let panels = split_design_grid(&grid, rows, cols, 32, &path).unwrap();
    let mut worst: f64 = 0.0;
    for p in &panels {
        for c in jets_on_grid(&p.grid, &JetOptions::default()) {
            worst = worst.max((c.gauss / k_true - 1.0).abs());
        }
    }
    worst
}

#[test]
fn jets_on_resampled_sphere_panels() {
    let s = samples::SpherePiece::default();
    let worst = worst_constant_k("sphere-piece", 6, 6, 1.0 / (s.radius * s.radius));
    eprintln!(
        "sphere-piece 6x6 panels of 32x32, jets K: max error {:.4}% (all vertices)",
        100.0 * worst
    );
    assert!(worst < 5e-3, "{worst:e}");
}

#[test]
fn jets_on_resampled_pseudosphere_panels() {
    let p = samples::PseudospherePiece::default();
    let worst = worst_constant_k("pseudosphere-piece", 4, 3, -1.0 / (p.a * p.a));
    eprintln!(
        "pseudosphere-piece 4x3 panels of 32x32, jets K: max error {:.4}% (all vertices)",
        100.0 * worst
    );
    assert!(worst < 1e-2, "{worst:e}");
}

#[test]
fn wave_roof_panel_means_match_the_analytic_surface() {
    // 400 panels of 2 × 2 m: jets' area-weighted mean K against the analytic K
    // averaged over the same panel (area-weighted on the same 32 × 32 samples).
    let w = samples::WaveRoof::default();
    let path = sample_path("wave-roof");
    let grid = read_obj_grid(&path).unwrap();
    let panels = split_design_grid(&grid, 20, 20, 32, &path).unwrap();
    let mut worst_abs: f64 = 0.0;
    let mut scale: f64 = 0.0;
    for p in &panels {
        let pc = jets_on_grid(&p.grid, &JetOptions::default());
        let k = panel_curvature(&p.grid, &pc).k_mean;
        let va = vertex_areas(&p.grid);
        let (r, c) = (p.row.unwrap(), p.col.unwrap());
        let mut num = 0.0;
        for (idx, a) in va.iter().enumerate() {
            let (i, j) = (idx / 32, idx % 32);
            let u = (r as f64 + i as f64 / 31.0) / 20.0;
            let v = (c as f64 + j as f64 / 31.0) / 20.0;
            num += a * w.gaussian_curvature(u, v).unwrap();
        }
        let k_true = num / va.iter().sum::<f64>();
        worst_abs = worst_abs.max((k - k_true).abs());
        scale = scale.max(k_true.abs());
    }
    eprintln!(
        "wave-roof 20x20 panels: max |K_mean(jets) - K_mean(exact)| = {worst_abs:.2e} m^-2 (largest |K_mean| {scale:.2e}, flat threshold 1e-3/4 m^2 = 2.5e-4)"
    );
    // far below the flat/curved decision scale: 0.1% of the largest |K|
    assert!(worst_abs < 1e-3 * scale, "{worst_abs:e} vs {scale:e}");
}
