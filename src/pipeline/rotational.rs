//! The run's paneling with molds of rotational symmetry (paper §5.1.2,
//! Fig. 10), `molds.family = "revolution"`; the steps are
//! [`crate::rotational`], this file joins them to the run.
//!
//! In: the config, the design surface (over its parameter square) and the
//! design query. Out: the panels — `layout.rows × layout.cols` blocks of
//! the field-aligned grid made strip-congruent — with their curvature, one
//! mold per band (a [`Mold::Revolution`] piece of Ψ) and every panel
//! registered onto its band's piece (Algorithm 1, design side free), in the
//! shapes the rest of the run takes them (`Analysis`, `Registered`).
//!
//! 1. The design sampled on a `FIELD_SAMPLES²` grid of its parameters; its
//!    near-Killing field; refused unless `dim 𝒦 = 1`.
//! 2. The aligned grid with `rows·(resolution−1)` quads along the field's
//!    orthogonal curves and `cols·(resolution−1)` along its parallels,
//!    square steps, re-evaluated on the smooth design surface.
//! 3. The strips made congruent.
//! 4. Ψ from the strip targets, its meridians `α` apart with
//!    `2 sin(α/2) = ω · 2 sin(θ/2)`, `θ` the middle parallel's turning and
//!    `ω` = `molds.omega` (default 1: Ψ's parallels turn like the design's).
//! 5. Bands by greedy cover, a band as tall as still mills as one height
//!    field.
//!
//! Each panel starts on its band's piece at the rigid motion that best
//! maps Ψ's block of nodes onto the panel (the nodes correspond one to
//! one), so Algorithm 1 begins next to its answer.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use rayon::prelude::*;

use crate::cluster::{Clustering, MoldCluster};
use crate::config::Config;
use crate::mesh::layout::{panel_id, Panel};
use crate::mesh::samples::ParamSurface;
use crate::mesh::Grid;
use crate::molds::revolution::Revolution;
use crate::molds::{Mold, MoldKind, PlacedMold};
use crate::pipeline::analyze::{analyze_panels, Design, PanelAnalysis};
use crate::pipeline::design_surface::DesignQuery;
use crate::pipeline::progress::Progress;
use crate::pipeline::register::{register_placed, Registered};
use crate::registration::global::rigid_fit;
use crate::rotational::aligned::aligned_grid_at_least;
use crate::rotational::bands::{canonical_block, greedy_bands, Band};
use crate::rotational::field::rotational_field;
use crate::rotational::profile::{alpha_for_omega_chord, construct, default_alpha, Psi};
use crate::rotational::strips::{congruent_strips, StripOptions};
use crate::{Error, Result, Vec3};

/// Samples per side of the design grid the field is computed on.
const FIELD_SAMPLES: usize = 48;

/// Steepest normal a band's piece may reach from its mean normal to count
/// as one millable height field (the solid builder allows 80°; the margin
/// and the faceting need some room).
const BAND_TILT_DEG: f64 = 70.0;

/// The most a panel may turn around Ψ's axis (one height field).
const MAX_PANEL_TURN_DEG: f64 = 120.0;

/// What the stage found, for the report and the progress line.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    /// `ω₁/ω₂` of the design's Killing matrix.
    pub eigenvalue_ratio: f64,
    /// Ψ's family parameter relative to the design's turning, and the
    /// angle between neighbouring meridians of Ψ (radians).
    pub omega: f64,
    pub alpha: f64,
    /// Largest spread of the strips' face invariants before and after the
    /// congruence step (relative, see `rotational::strips`), and how far
    /// it moved the grid (model units).
    pub strip_spread_before: f64,
    pub strip_spread_after: f64,
    pub moved_max: f64,
    /// Panel rows per band.
    pub bands: Vec<Vec<usize>>,
}

/// The panels, their curvature, molds and fits.
pub struct Rotational {
    pub panels: Vec<Panel>,
    pub per_panel: Vec<PanelAnalysis>,
    pub clustering: Clustering,
    pub molds: Vec<Mold>,
    pub registered: Vec<Registered>,
    /// Ψ itself (model units) and the height a band may have (the
    /// machine's Z travel in model units), as the bands were chosen.
    pub psi: Psi,
    pub band_height: f64,
    pub summary: Summary,
    /// The whole stage, and its part before the registrations (field,
    /// aligned grid, strips, Ψ, bands).
    pub time: Duration,
    pub psi_time: Duration,
}

/// The file a refusal names: the design mesh, or the config of a sample.
fn design_file(cfg: &Config, design: &Design) -> PathBuf {
    match design {
        Design::Obj { path, .. } => path.clone(),
        Design::Sample { .. } => cfg.source.clone(),
    }
}

/// The whole stage (module docs).
pub fn run(
    cfg: &Config,
    design: &Design,
    surface: &dyn ParamSurface,
    query: &DesignQuery,
    progress: Progress,
) -> Result<Rotational> {
    let t = Instant::now();
    let file = design_file(cfg, design);
    let rows = cfg.layout.rows.unwrap_or(1);
    let cols = cfg.layout.cols.unwrap_or(1);
    let q = cfg.layout.resolution - 1;
    let n = FIELD_SAMPLES;
    let sampled = Grid::from_fn(n, n, (0.0, 1.0), (0.0, 1.0), |u, v| surface.eval(u, v));
    let field = rotational_field(&sampled, &file)?;

    // Square steps, at least as many quads each way as the layout needs.
    let (want_r, want_c) = (rows * q, cols * q);
    let aligned = aligned_grid_at_least(&sampled, &field, [want_r, want_c], &file)?;
    if aligned.grid.cols < want_c + 1 || aligned.grid.rows < want_r + 1 {
        return Err(Error::input(
            &file,
            format!(
                "the field-aligned part of the surface holds {} × {} quads at square steps, fewer than \
                 layout.rows × (layout.resolution − 1) = {want_r} by layout.cols × (layout.resolution − 1) = {want_c}; \
                 lower layout.cols or raise layout.rows",
                aligned.grid.rows - 1,
                aligned.grid.cols - 1
            ),
        ));
    }
    // The centred block the layout needs, on the smooth surface.
    let (r0, c0) = (
        (aligned.grid.rows - 1 - want_r) / 2,
        (aligned.grid.cols - 1 - want_c) / 2,
    );
    let scale = (n - 1) as f64;
    let mut pts = Vec::with_capacity((want_r + 1) * (want_c + 1));
    let mut uv = Vec::with_capacity(pts.capacity());
    for i in 0..=want_r {
        for j in 0..=want_c {
            let [a, b] = aligned.params[aligned.grid.idx(r0 + i, c0 + j)];
            let (u, v) = ((a / scale).clamp(0.0, 1.0), (b / scale).clamp(0.0, 1.0));
            pts.push(surface.eval(u, v));
            uv.push([u, v]);
        }
    }
    let m0 = Grid::new(want_r + 1, want_c + 1, pts);

    let strips = congruent_strips(&m0, &StripOptions::default())?;
    let m = &strips.grid;
    let start = want_r / 2;
    let turning = default_alpha(m, start);
    let omega = cfg.molds.omega.unwrap_or(1.0);
    // Chords scaled by exactly 1/ω, so r = ρ/ω holds on the discrete Ψ.
    let alpha = alpha_for_omega_chord(omega, turning);
    let edge = mean_edge(m, start);
    let psi = construct(&strips.targets, start, edge, alpha).map_err(|b| {
        Error::input(
            &file,
            format!(
                "with molds.omega = {omega} no surface of revolution continues Ψ past strip {}: {} \
                 (the key is molds.omega)",
                b.strip, b.what
            ),
        )
    })?;

    // A panel wrapping far around Ψ's axis is no piece a mold can carry as
    // one height field (nor a blank that flattens): ω too large.
    let wrap = (q as f64 * psi.alpha).to_degrees();
    if !(wrap < MAX_PANEL_TURN_DEG) {
        return Err(Error::input(
            &file,
            format!(
                "with molds.omega = {omega} each panel wraps {wrap:.0}° around the axis of the surface of revolution \
                 (at most {MAX_PANEL_TURN_DEG:.0}°); lower molds.omega, below {:.2}",
                omega * MAX_PANEL_TURN_DEG / wrap
            ),
        ));
    }

    // Bands over the panel rows.
    let panel_rows = panel_rows(rows, q);
    let mm = cfg.mm_per_unit();
    let bands = greedy_bands(&panel_rows, |a, b| {
        band_fits(&psi, (a, b), q, cfg.machine.envelope_mm[2] / mm)
    });

    let mut panels = Vec::with_capacity(rows * cols);
    let mut params = Vec::with_capacity(rows * cols);
    for r in 0..rows {
        for c in 0..cols {
            let (block, ps): (Vec<Vec3>, Vec<[f64; 2]>) = (0..=q)
                .flat_map(|i| (0..=q).map(move |j| m.idx(r * q + i, c * q + j)))
                .map(|k| (m.pts[k], uv[k]))
                .unzip();
            panels.push(Panel {
                id: panel_id(r, c),
                row: Some(r),
                col: Some(c),
                grid: Grid::new(q + 1, q + 1, block),
            });
            params.push(ps);
        }
    }
    let per_panel = analyze_panels(&panels);
    let (clustering, molds) = band_molds(&psi, &bands, cols, q, &file)?;
    let band_height = cfg.machine.envelope_mm[2] / mm;

    let psi_time = t.elapsed();
    let reg = cfg.registration_params();
    let stage = progress.stage("registration", panels.len());
    let registered: Vec<Registered> = panels
        .par_iter()
        .zip(&params)
        .enumerate()
        .map(|(k, (p, uv))| {
            let (r, c) = (k / cols, k % cols);
            let mold = &molds[clustering.panel_mold[k]];
            let canonical = canonical_block(&psi, (r * q, (r + 1) * q), (c * q, (c + 1) * q));
            let t_place = Instant::now();
            let placed = PlacedMold::new(mold.clone(), rigid_fit(&canonical.pts, &p.grid.pts));
            let placing = t_place.elapsed();
            let design = query.for_panel_at(p, uv);
            let r = register_placed(&p.grid, placed, placing, design.as_ref(), &reg);
            stage.inc();
            r
        })
        .collect();
    stage.finish();
    let summary = Summary {
        eigenvalue_ratio: field.ratio,
        omega,
        alpha,
        strip_spread_before: strips.spread_before,
        strip_spread_after: strips.spread_after,
        moved_max: strips.moved_max,
        bands: bands.iter().map(|b| b.panel_rows.clone()).collect(),
    };
    Ok(Rotational {
        panels,
        per_panel,
        clustering,
        molds,
        registered,
        psi,
        band_height,
        summary,
        time: t.elapsed(),
        psi_time,
    })
}

/// Mean edge length of row `i` of `g`.
fn mean_edge(g: &Grid, i: usize) -> f64 {
    (0..g.cols - 1)
        .map(|j| (g.at(i, j + 1) - g.at(i, j)).norm())
        .sum::<f64>()
        / (g.cols - 1) as f64
}

/// The vertex-row intervals of `rows` panel rows of `q` quads each.
pub fn panel_rows(rows: usize, q: usize) -> Vec<(usize, usize)> {
    (0..rows).map(|r| (r * q, (r + 1) * q)).collect()
}

/// Whether Ψ's band over vertex rows `a..=b`, one panel wide (`q` quads),
/// mills as one height field no taller than `height` (model units): its
/// normals within [`BAND_TILT_DEG`] of their mean.
pub fn band_fits(psi: &Psi, (a, b): (usize, usize), q: usize, height: f64) -> bool {
    let piece = canonical_block(psi, (a, b), (0, q));
    let normals = piece.vertex_normals();
    let Some(up) = normals.iter().sum::<Vec3>().try_normalize(1e-12) else {
        return false;
    };
    let tilt_ok = normals
        .iter()
        .all(|n| n.dot(&up) >= BAND_TILT_DEG.to_radians().cos());
    let heights = piece.pts.iter().map(|p| p.dot(&up));
    let (lo, hi) = heights.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), z| {
        (l.min(z), h.max(z))
    });
    tilt_ok && hi - lo <= height
}

/// One mold per band: Ψ's meridian over the band's rows and two beyond
/// each end (so the margin past the last parallel is still Ψ), and the
/// angles about the axis its panels cover.
fn band_molds(
    psi: &Psi,
    bands: &[Band],
    cols: usize,
    q: usize,
    file: &Path,
) -> Result<(Clustering, Vec<Mold>)> {
    let profile = psi.profile();
    let mut molds = Vec::with_capacity(bands.len());
    let mut clusters = Vec::with_capacity(bands.len());
    let mut panel_mold = Vec::new();
    let rows: usize = bands.iter().map(|b| b.panel_rows.len()).sum();
    panel_mold.resize(rows * cols, 0);
    for (k, b) in bands.iter().enumerate() {
        let lo = b.rows.0.saturating_sub(2);
        let hi = (b.rows.1 + 2).min(profile.len() - 1);
        let knots = profile[lo..=hi].to_vec();
        // Where its panels lie about the axis: one block per panel row
        // (the columns of a row coincide there).
        let (mut a0, mut a1) = (f64::INFINITY, f64::NEG_INFINITY);
        for &r in &b.panel_rows {
            for p in canonical_block(psi, (r * q, (r + 1) * q), (0, q)).pts {
                let a = p.y.atan2(p.x);
                a0 = a0.min(a);
                a1 = a1.max(a);
            }
        }
        let range = (a0 <= a1).then_some([a0, a1]);
        let rev = Revolution::new(knots).map(|r| r.with_angle_range(range)).map_err(|e| {
            Error::input(
                file,
                format!("Ψ's meridian over band {} is no surface of revolution ({e}); set a larger molds.omega", k + 1),
            )
        })?;
        let mold = Mold::Revolution(Arc::new(rev));
        let panels: Vec<usize> = b
            .panel_rows
            .iter()
            .flat_map(|&r| (0..cols).map(move |c| r * cols + c))
            .collect();
        for &p in &panels {
            panel_mold[p] = k;
        }
        clusters.push(MoldCluster {
            // `V`: not `R`, which starts every panel id (`R01C01`).
            id: format!("V{}", k + 1),
            kind: MoldKind::Revolution,
            curvature: mold.gaussian_curvature(),
            panels,
        });
        molds.push(mold);
    }
    Ok((
        Clustering {
            molds: clusters,
            panel_mold,
        },
        molds,
    ))
}
