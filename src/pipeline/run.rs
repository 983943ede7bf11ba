//! `isopanel run`: the whole paneling job (`docs/design.md`, "The
//! pipeline"; paper §5.1.1 and Fig. 17).
//!
//! In: a validated [`Config`]. Out: the output directory — mold solids
//! (`molds/*.stl`), cut files (`cut/*.dxf`), the
//! design-side and on-mold panels (`panels/*.obj`), the paneled surface by
//! mold kind and by deviation (`*.ply`), the tolerance report
//! (`report.{json,csv,html}`), the analysis files and `manifest.json` — and
//! the [`Report`], whose `summary.pass` gives the exit status (0 / 1).
//!
//! Stages: analysis (layout → jets → k-means clustering, [`analyze`]) →
//! molds (one per cluster, of the cluster's curvature) and registration of
//! every panel — or, with `clustering.method = "fewest"` (the default), the
//! fewest molds found by registering ([`fewest`]), whose registrations are
//! the run's — registration being global placement and Algorithm 1 with
//! the design side free ([`register`]) → fabrication: mold solids
//! ([`mold_solids`]), blanks (flat panels: the on-plane panel itself, made
//! the exact unrolling by [`crate::pipeline::unroll`]; curved panels: the least-distortion flattening of the
//! on-mold panel grown by the blank margin) and trim lines → seams (kink,
//! gap) → report → files. Panels run in parallel (rayon), results are
//! collected in panel order and no step depends on which thread did what,
//! so every output but the manifest is the same byte for byte whatever the
//! thread count. A panel whose registration fails is reported as not
//! converged (its unbent design panel stands in for `M'`); the run goes on.
//! Files are written into a temporary directory and moved into place at the
//! end ([`OutputDir`]).

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use rayon::prelude::*;

use crate::cluster::ClusterMethod;
use crate::config::{Config, MoldFamily};
use crate::fabricate::blocks::PinHole;
use crate::fabricate::dxf::part_dxf_bytes;
use crate::fabricate::flatten::{grid_outline_2d, offset_outline, FlattenOptions};
use crate::fabricate::part::{Part, Placement};
use crate::fabricate::pins::tabbed_outline;
use crate::mesh::io::write_obj_grid;
use crate::mesh::ply::{colormap_diverging, grids_to_polygons, write_ply_colored};
use crate::mesh::Grid;
use crate::molds::{Mold, MoldKind, PlacedMold};
use crate::pipeline::analyze::{self, kind_color, Analysis};
use crate::pipeline::blocks;
use crate::pipeline::cut_parts::{self, Blank};
use crate::pipeline::design_surface::DesignQuery;
use crate::pipeline::fewest;
use crate::pipeline::manifest::{write_manifest, RunRecord};
use crate::pipeline::mold_solids::{self, BuiltMold, ModelToSolid};
use crate::pipeline::nesting::{self, Nested};
use crate::pipeline::output::{OutputDir, MARKER};
use crate::pipeline::pieces;
use crate::pipeline::pins::{self, MoldPins, PinPanel};
use crate::pipeline::progress::Progress;
use crate::pipeline::register::{self, register_panels, Registered};
use crate::pipeline::rotational;
use crate::registration::global::fit_plane;
use crate::registration::PanelFit;
use crate::report::cause::{CurvatureSpan, MoldFailure};
use crate::report::seams::{seams, SeamOptions};
use crate::report::{self, html, json, EdgeSums, MoldMeasure, PanelMeasure, Report};
use crate::{Error, Result, Vec3};

/// File names in the output directory.
pub const REPORT_JSON: &str = "report.json";
pub const REPORT_CSV: &str = "report.csv";
pub const REPORT_HTML: &str = "report.html";
pub const PANELED_PLY: &str = "paneled.ply";
pub const DEVIATION_PLY: &str = "deviation.ply";

/// How to run.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Output directory instead of `project.output`.
    pub out: Option<PathBuf>,
    pub progress: Progress,
}

/// What a finished run produced.
pub struct RunOutcome {
    /// Where the outputs are.
    pub dir: PathBuf,
    pub report: Report,
    /// Wall time per stage.
    pub timings: Vec<(String, Duration)>,
    /// Problems that did not stop the run (failed registrations, ...).
    pub warnings: Vec<String>,
}

impl RunOutcome {
    /// 0 when every panel passes its tolerances, 1 otherwise.
    pub fn exit_code(&self) -> i32 {
        if self.report.summary.pass {
            0
        } else {
            1
        }
    }
}

/// Flattening of a curved panel's blank: on the wave roof, 2 Levenberg–
/// Marquardt steps after the fairness stage give the same L-err (to four
/// digits) as running to convergence; 3 leave a margin. A blank is cut with
/// a margin anyway; more steps only cost time.
fn blank_flattening() -> FlattenOptions {
    FlattenOptions {
        max_iterations: 3,
        ..FlattenOptions::default()
    }
}

/// One panel's fabrication data.
struct Fabricated {
    /// The blank in its own frame (what the cut file draws).
    part: Part,
    /// Flattening frame → part frame (the flat pattern is written moved by it).
    placement: Placement,
    /// Trim outline seen from above on its mold (mm), curved panels only.
    layout: Option<Vec<[f64; 2]>>,
    /// The same trim line on the mold in 3-D (STL mm), for the setup sheet.
    trim_3d: Option<Vec<[f64; 3]>>,
    /// How far the blank's pin tabs reach past its outline (mm).
    tab_mm: f64,
    error: Option<String>,
}

/// Run the whole job of `cfg` and write its outputs.
pub fn run(cfg: &Config, opts: &RunOptions) -> Result<RunOutcome> {
    let progress = opts.progress;
    let mut timings: Vec<(String, Duration)> = Vec::new();
    let mut details: Vec<(String, f64)> = Vec::new();
    let mut warnings: Vec<String> = Vec::new();
    let mm = cfg.mm_per_unit();

    // Refuse an unusable output directory before any work.
    let target = opts.out.as_deref().unwrap_or(&cfg.project.output);
    let dir = OutputDir::create(target)?;

    let t = Instant::now();
    let mut a = match cfg.molds.family {
        MoldFamily::ConstantCurvature => analyze::analyze(cfg)?,
        // The rotational stage below cuts and clusters its own panels.
        MoldFamily::Revolution => analyze::read(cfg)?,
    };
    timings.push(("analyze".into(), t.elapsed()));
    let query = DesignQuery::of(cfg, &a.design, a.reference.as_ref());

    // The molds and every panel's registration on its mold: k-means first
    // then registration, or the fewest molds, which registers as it chooses.
    let t = Instant::now();
    let mut rotational_summary = None;
    let mut psi_time = Duration::ZERO;
    let (registered, chosen, molds) = match (cfg.molds.family, cfg.clustering.method) {
        (MoldFamily::Revolution, _) => {
            let r = analyze::with_param_surface(cfg, &a.design, |s| {
                rotational::run(cfg, &a.design, s, &query, progress)
            })?;
            a.panels = r.panels;
            a.per_panel = r.per_panel;
            a.clustering = r.clustering;
            progress.line(&format!(
                "{}: Ψ with ω = {} (eigenvalue ratio {:.1e}), strips congruent to {:.1e} (from {:.1e}), {} band(s)",
                cfg.project.name,
                r.summary.omega,
                r.summary.eigenvalue_ratio,
                r.summary.strip_spread_after,
                r.summary.strip_spread_before,
                r.summary.bands.len()
            ));
            psi_time = r.psi_time;
            timings.push(("field, aligned grid, strips, Ψ".into(), psi_time));
            rotational_summary = Some(r.summary);
            (r.registered, None, r.molds)
        }
        (_, ClusterMethod::Kmeans) => {
            let all: Vec<usize> = (0..a.panels.len()).collect();
            let molds = molds_of(&a);
            let r = register_panels(
                cfg,
                &a,
                &a.clustering.panel_mold,
                &molds,
                &query,
                &all,
                progress,
            );
            (r, None, molds)
        }
        (_, ClusterMethod::Fewest) => {
            let f = fewest::choose(cfg, &a, &query, progress)?;
            timings.push(("mold curvatures".into(), f.search_time));
            a.clustering = f.clustering;
            a.intervals = f.intervals;
            details.push((
                "mold_curvature_registrations".into(),
                a.intervals.iter().flatten().map(|i| i.probes as f64).sum(),
            ));
            let chosen = Chosen {
                search_time: f.search_time,
                rounds: f.rounds,
                baseline: f.baseline,
            };
            (f.registered, Some(chosen), molds_of(&a))
        }
    };
    // (The search's and Ψ's own times are their stages above.)
    let search = chosen.as_ref().map_or(psi_time, |c| c.search_time);
    timings.push(("registration".into(), t.elapsed().saturating_sub(search)));
    if rotational_summary.is_none() {
        progress.line(&format!(
            "{}: {} panels, {} molds ({} flat, {} sphere, {} pseudosphere panels)",
            cfg.project.name,
            a.panels.len(),
            a.clustering.molds.len(),
            count_kind(&a, MoldKind::Plane),
            count_kind(&a, MoldKind::Sphere),
            count_kind(&a, MoldKind::Pseudosphere),
        ));
    }
    let reg_cpu: f64 = registered
        .iter()
        .map(|r| r.fit.timing.total.as_secs_f64())
        .sum();
    details.push(("registration_cpu_sum".into(), reg_cpu));
    let sum = |f: &dyn Fn(&PanelFit) -> f64| registered.iter().map(|r| f(&r.fit)).sum::<f64>();
    details.push((
        "placement_sum".into(),
        registered.iter().map(|r| r.placing.as_secs_f64()).sum(),
    ));
    details.push((
        "registration_closest_point_sum".into(),
        sum(&|f| f.timing.closest.as_secs_f64()),
    ));
    details.push((
        "registration_assembly_sum".into(),
        sum(&|f| f.timing.engine.assembly.as_secs_f64()),
    ));
    details.push((
        "registration_factorization_sum".into(),
        sum(&|f| f.timing.engine.factorization.as_secs_f64()),
    ));
    details.push((
        "registration_solve_sum".into(),
        sum(&|f| f.timing.engine.solve.as_secs_f64()),
    ));
    details.push((
        "registration_symbolic_sum".into(),
        sum(&|f| f.timing.engine.symbolic.as_secs_f64()),
    ));
    details.push((
        "registration_factorizations".into(),
        sum(&|f| f.timing.engine.factorizations as f64),
    ));
    for (p, r) in a.panels.iter().zip(&registered) {
        if let Some(e) = &r.error {
            warnings.push(format!("panel {}: registration failed: {e}", p.id));
        }
    }

    let t = Instant::now();
    let mut registered = registered;
    {
        let fits: Vec<&PanelFit> = registered.iter().map(|r| &r.fit).collect();
        let ok: Vec<bool> = registered.iter().map(|r| r.error.is_none()).collect();
        let moved = pieces::onto_common_pieces(
            &a,
            &fits,
            &ok,
            &cfg.fabrication,
            mm,
            &cfg.registration_params(),
        );
        details.push((
            "common_pieces_sum".into(),
            moved.iter().map(|m| m.time.as_secs_f64()).sum(),
        ));
        for ((r, m), p) in registered.iter_mut().zip(moved).zip(&a.panels) {
            r.fit = m.fit;
            if let Some(e) = m.error {
                warnings.push(format!("panel {}: {e}", p.id));
            }
        }
    }
    timings.push(("common pieces".into(), t.elapsed()));
    // The joint seam step: after the molds are final, before anything is
    // cut from the panels.
    let joint = crate::pipeline::joint::optimize_seams(
        cfg,
        &a,
        &mut registered,
        &query,
        progress,
        &mut warnings,
    )?;
    if let Some(j) = &joint {
        timings.push(("joint seams".into(), j.time));
        details.push(("joint_seam_windows".into(), j.windows as f64));
        details.push(("joint_seam_windows_kept".into(), j.kept as f64));
        details.push(("joint_seam_sweeps".into(), j.sweeps as f64));
    }
    let t = Instant::now();
    flatten_blanks(&a, &mut registered, mm);
    timings.push(("blanks".into(), t.elapsed()));
    details.push((
        "flattening_sum".into(),
        registered.iter().map(|r| r.flattening.as_secs_f64()).sum(),
    ));

    let t = Instant::now();
    let (solids, unbuilt) = build_molds(cfg, &a, &molds, &registered, mm);
    timings.push(("molds".into(), t.elapsed()));

    let t = Instant::now();
    let pins = pins_all(cfg, &a, &registered, &solids);
    timings.push(("pins".into(), t.elapsed()));
    pin_figures(&a, &pins, &mut details, &mut warnings);

    let t = Instant::now();
    let designs: Vec<Grid> = registered.iter().map(|r| r.fit.design.clone()).collect();
    let seam = seams(&designs, &SeamOptions::default());
    timings.push(("seams".into(), t.elapsed()));

    let t = Instant::now();
    let across = cut_parts::across_edges(&designs, &seam);
    let fabricated = fabricate_all(cfg, &a, &registered, &solids, &pins, &across, mm)?;
    timings.push(("cut files".into(), t.elapsed()));
    details.push((
        "pin_tab_max_mm".into(),
        fabricated.iter().map(|f| f.tab_mm).fold(0.0, f64::max),
    ));
    for (p, f) in a.panels.iter().zip(&fabricated) {
        if let Some(e) = &f.error {
            warnings.push(format!("panel {}: {e}", p.id));
        }
    }

    // Only with `[stock]`: every blank onto stock sheets.
    let ids: Vec<String> = a.panels.iter().map(|p| p.id.clone()).collect();
    let nested: Option<Nested> = match &cfg.stock {
        Some(stock) => {
            let t = Instant::now();
            let parts: Vec<&Part> = fabricated.iter().map(|f| &f.part).collect();
            let n = nesting::nest_job(stock, &ids, &parts, progress)?;
            timings.push(("nesting".into(), t.elapsed()));
            Some(n)
        }
        None => None,
    };

    let t = Instant::now();
    let layouts: Vec<Option<Vec<[f64; 2]>>> = fabricated.iter().map(|f| f.layout.clone()).collect();
    let holes: Vec<Vec<PinHole>> = pins
        .iter()
        .map(|p| p.as_ref().map(pins::drill_list).unwrap_or_default())
        .collect();
    let states = blocks::split_all(cfg, &a, &solids, &unbuilt, &layouts, &holes)?;
    timings.push(("blocks".into(), t.elapsed()));

    let mut report = build_report(cfg, &a, &molds, &registered, &fabricated, &seam);
    chosen_into_report(cfg, &a, chosen, &mut report);
    let inputs = crate::pipeline::manifest::input_hashes(cfg)?;
    report.run = crate::pipeline::manifest::run_id(cfg, &inputs);
    report.seams = report::seam_rows(
        &seam,
        joint.as_ref().map(|j| &j.before),
        &ids,
        cfg.mm_per_unit(),
    );
    report.set_jet_kinks(&seam);
    report.rotational = rotational_summary.map(|s| report::RotationalRow {
        eigenvalue_ratio: s.eigenvalue_ratio,
        omega: s.omega,
        alpha_deg: s.alpha.to_degrees(),
        strip_spread_before: s.strip_spread_before,
        strip_spread_after: s.strip_spread_after,
        moved_max_mm: s.moved_max * mm,
        bands: s
            .bands
            .iter()
            .enumerate()
            .map(|(k, rows)| report::BandRow {
                mold: a.clustering.molds[k].id.clone(),
                panel_rows: rows.iter().map(|r| r + 1).collect(),
            })
            .collect(),
    });
    report.joint_seams = joint.as_ref().map(|j| report::JointRow {
        sweeps: j.sweeps,
        windows_solved: j.windows,
        windows_kept: j.kept,
        windows_left_alone: j.skipped,
        skip_below_deg: j.skip_below_deg,
        before: report::seam_kinks(&j.before),
    });
    warnings.extend(blocks::report(&mut report, &a, &states));
    if let Some(n) = &nested {
        nesting::report(&mut report, n, &mut warnings);
    }
    report.diagnose(&curvature_spans(&a), grid_layout(cfg));
    no_mold_serves(&a, &mut report);

    // A mold that cannot be made gets no holes or setup sheets either.
    let pins: Vec<Option<MoldPins>> = pins
        .into_iter()
        .zip(&states)
        .map(|(p, s)| p.filter(|_| !matches!(s, blocks::MoldState::Failed(_))))
        .collect();
    let t = Instant::now();
    write_all(
        &dir,
        &a,
        &registered,
        &fabricated,
        &pins,
        &report,
        &designs,
        nested.as_ref(),
    )?;
    blocks::write(&dir, cfg, &a, &states, &report)?;
    timings.push(("write".into(), t.elapsed()));

    for w in &warnings {
        progress.line(&format!("warning: {w}"));
    }
    write_manifest(
        dir.path(),
        &RunRecord {
            config: cfg,
            inputs: &inputs,
            output_dir: dir.target(),
            design_distance: query.method(),
            timings: &timings,
            details: &details,
            warnings: &warnings,
        },
        &[MARKER],
    )?;
    let path = dir.commit()?;
    Ok(RunOutcome {
        dir: path,
        report,
        timings,
        warnings,
    })
}

/// The mold of every cluster, in canonical position.
fn molds_of(a: &Analysis) -> Vec<Mold> {
    a.clustering
        .molds
        .iter()
        .map(|m| Mold::with_curvature(m.kind, m.curvature))
        .collect()
}

/// What the fewest-molds stage found, for the report.
struct Chosen {
    search_time: Duration,
    rounds: usize,
    baseline: Option<fewest::KmeansBaseline>,
}

fn count_kind(a: &Analysis, kind: MoldKind) -> usize {
    a.clustering
        .panel_mold
        .iter()
        .filter(|&&m| a.clustering.molds[m].kind == kind)
        .count()
}

/// The blank of every curved panel: the least-distortion flattening of its
/// final on-mold panel (on the common piece), in parallel.
fn flatten_blanks(a: &Analysis, registered: &mut [Registered], mm: f64) {
    registered.par_iter_mut().enumerate().for_each(|(i, r)| {
        if a.clustering.molds[a.clustering.panel_mold[i]].kind == MoldKind::Plane {
            return;
        }
        let t = Instant::now();
        r.flat = Some(
            register::with_flattener(|f| f.flatten(&r.fit.on_mold, &blank_flattening()))
                .map(|f| f.flat.map(|p| p * mm))
                .map_err(|e| e.to_string()),
        );
        r.flattening += t.elapsed();
    });
}

/// Per mold cluster: the built solid of a curved mold (`None` for the flat one).
type Solids = Vec<Option<BuiltMold>>;

/// The solid of every curved mold, in parallel, in mold order, and why
/// each mold that cannot be built was not (its panels fail with the
/// refusal's cause; the run goes on, whatever the refusal).
fn build_molds(
    cfg: &Config,
    a: &Analysis,
    molds: &[Mold],
    registered: &[Registered],
    mm: f64,
) -> (Solids, Vec<Option<MoldFailure>>) {
    a.clustering
        .molds
        .par_iter()
        .zip(molds)
        .map(|(cluster, mold)| {
            if cluster.kind == MoldKind::Plane {
                return (None, None);
            }
            let panels: Vec<(&Grid, &PlacedMold)> = cluster
                .panels
                .iter()
                .map(|&i| (&registered[i].fit.on_mold, &registered[i].fit.mold))
                .collect();
            match mold_solids::build(mold, &panels, &cfg.fabrication, mm) {
                Ok(b) => (Some(b), None),
                Err(r) => (
                    None,
                    Some(MoldFailure {
                        cause: r.cause,
                        why: format!(
                            "mold {} ({}, {} panels) cannot be milled: {}",
                            cluster.id,
                            cluster.kind.as_str(),
                            cluster.panels.len(),
                            r.msg
                        ),
                        split: r.split,
                    }),
                ),
            }
        })
        .unzip()
}

/// Where panel `i` sits on its mold's solid.
fn to_solid<'s>(a: &Analysis, solids: &'s Solids, i: usize) -> Option<&'s ModelToSolid> {
    let m = a.clustering.panel_mold[i];
    let built = solids[m].as_ref()?;
    let pos = a.clustering.molds[m]
        .panels
        .iter()
        .position(|&p| p == i)
        .expect("a panel is listed by its mold");
    Some(&built.to_solid[pos])
}

/// Per mold cluster: its locating pins (`None` for the flat mold).
fn pins_all(
    cfg: &Config,
    a: &Analysis,
    registered: &[Registered],
    solids: &Solids,
) -> Vec<Option<MoldPins>> {
    a.clustering
        .molds
        .par_iter()
        .zip(solids)
        .map(|(cluster, built)| {
            let built = built.as_ref()?;
            let panels: Vec<PinPanel> = cluster
                .panels
                .iter()
                .zip(&built.to_solid)
                .map(|(&i, to_solid)| PinPanel {
                    id: &a.panels[i].id,
                    on_mold: &registered[i].fit.on_mold,
                    flat: match &registered[i].flat {
                        Some(Ok(g)) => Some(g),
                        _ => None,
                    },
                    mold: &registered[i].fit.mold,
                    to_solid,
                    group: match cluster.kind {
                        MoldKind::Revolution => a.panels[i].row.unwrap_or(0),
                        _ => 0,
                    },
                })
                .collect();
            Some(pins::mold_pins(&panels, &built.solid, &cfg.fabrication))
        })
        .collect()
}

/// The pins' figures for the manifest, and a warning per panel without pins.
fn pin_figures(
    a: &Analysis,
    pins: &[Option<MoldPins>],
    details: &mut Vec<(String, f64)>,
    warnings: &mut Vec<String>,
) {
    let (mut holes, mut sag, mut spread) = (0usize, 0.0f64, 0.0f64);
    for (cluster, p) in a.clustering.molds.iter().zip(pins) {
        let Some(p) = p else { continue };
        holes += p.holes.len();
        for (&i, r) in cluster.panels.iter().zip(&p.panels) {
            match r {
                Ok(pp) => {
                    sag = sag.max(pp.sag_mm);
                    spread = spread.max(pp.spread_mm);
                }
                Err(e) => warnings.push(format!("panel {}: no locating pins: {e}", a.panels[i].id)),
            }
        }
    }
    details.push(("pin_holes".into(), holes as f64));
    details.push(("pin_extension_sag_max_mm".into(), sag));
    details.push(("pin_extension_spread_max_mm".into(), spread));
}

/// Panel `i`'s pins: its mold's pins and its position on that mold.
fn pins_of<'p>(
    a: &Analysis,
    pins: &'p [Option<MoldPins>],
    i: usize,
) -> Option<(&'p MoldPins, usize)> {
    let m = a.clustering.panel_mold[i];
    let p = pins[m].as_ref()?;
    let k = a.clustering.molds[m].panels.iter().position(|&q| q == i)?;
    Some((p, k))
}

/// Cut files (and the trim outlines seen from above on the mold, for the setup sheets) of every panel, in parallel, in panel order.
fn fabricate_all(
    cfg: &Config,
    a: &Analysis,
    registered: &[Registered],
    solids: &Solids,
    pins: &[Option<MoldPins>],
    across: &[Vec<Option<usize>>],
    mm: f64,
) -> Result<Vec<Fabricated>> {
    let margin = cfg.fabrication.blank_margin_mm;
    (0..a.panels.len())
        .into_par_iter()
        .map(|i| {
            let panel = &a.panels[i];
            let cluster = &a.clustering.molds[a.clustering.panel_mold[i]];
            let fit = &registered[i].fit;
            let boundary = fit.on_mold.boundary_loop();
            let mut error = None;
            let mut tab_mm = 0.0;
            let (blank, layout, trim_3d) = match to_solid(a, solids, i) {
                // Flat: the on-plane panel is the exact unrolling.
                None if cluster.kind == MoldKind::Plane => {
                    let flat = fit.on_mold.map(|p| {
                        let q = fit.mold.to_canonical(p);
                        Vec3::new(q.x * mm, q.y * mm, 0.0)
                    });
                    let outline = grid_outline_2d(&flat);
                    let mirrored = cut_parts::shows_mold_side(&flat, &fit.on_mold, &fit.mold);
                    // The outline is the grid's boundary.
                    (
                        (outline.clone(), None, Vec::new(), outline, mirrored),
                        None,
                        None,
                    )
                }
                // Curved: the flattened blank grown by the margin, and the
                // trim line on the mold solid (none when the mold could
                // not be built: the panel fails check `mold`).
                place => {
                    let flat_mm = match &registered[i].flat {
                        Some(Ok(flat)) => flat.clone(),
                        Some(Err(e)) => {
                            error = Some(format!(
                                "the on-mold panel could not be flattened ({e}); its blank is \
                                 the projection onto its best-fit plane"
                            ));
                            let plane = fit_plane(&fit.on_mold, &a.per_panel[i].curvature.normal);
                            fit.on_mold.map(|p| {
                                let q = plane.to_canonical(p);
                                Vec3::new(q.x * mm, q.y * mm, 0.0)
                            })
                        }
                        None => unreachable!("curved panels are flattened when registered"),
                    };
                    let trim_2d = grid_outline_2d(&flat_mm);
                    let blank = offset_outline(&trim_2d, margin)?;
                    // Tabs of waste out to the locating pins' holes.
                    let drill = pins_of(a, pins, i)
                        .and_then(|(p, k)| pins::panel_holes(p, k))
                        .map(|(blank_holes, _)| blank_holes)
                        .unwrap_or_default();
                    let centres: Vec<[f64; 2]> = drill.iter().map(|h| h.at).collect();
                    let (blank, tab) =
                        tabbed_outline(&blank, &trim_2d, &centres, cfg.fabrication.pin_diameter_mm);
                    tab_mm = tab;
                    let trim: Option<Vec<[f64; 3]>> = place.map(|place| {
                        boundary
                            .iter()
                            .map(|&k| {
                                let q = place.apply(&fit.on_mold.pts[k]);
                                [q.x, q.y, q.z]
                            })
                            .collect()
                    });
                    let layout = trim
                        .as_ref()
                        .map(|t| t.iter().map(|q| [q[0], q[1]]).collect());
                    let mirrored = cut_parts::shows_mold_side(&flat_mm, &fit.on_mold, &fit.mold);
                    // The trim line is the grid's boundary.
                    (
                        (blank, Some(trim_2d.clone()), drill, trim_2d, mirrored),
                        layout,
                        trim,
                    )
                }
            };
            let (outline, trim, drill, boundary, mirrored) = blank;
            let (part, placement) = cut_parts::build_part(&Blank {
                panel_id: &panel.id,
                mold_id: &cluster.id,
                outline,
                trim,
                drill,
                boundary,
                rows: fit.on_mold.rows,
                cols: fit.on_mold.cols,
                across: across[i]
                    .iter()
                    .map(|b| b.map(|b| a.panels[b].id.clone()))
                    .collect(),
                mirrored,
                curved: cluster.kind != MoldKind::Plane,
                material: cfg.stock.as_ref().map(|s| s.material.as_str()),
                thickness_mm: cfg.fabrication.panel_thickness_mm,
            })?;
            Ok(Fabricated {
                part,
                placement,
                layout,
                trim_3d,
                tab_mm,
                error,
            })
        })
        .collect()
}

/// The report of the run (lengths converted to mm inside [`report::build`]).
fn build_report(
    cfg: &Config,
    a: &Analysis,
    molds: &[Mold],
    registered: &[Registered],
    fabricated: &[Fabricated],
    seam: &crate::report::seams::Seams,
) -> Report {
    let panels: Vec<PanelMeasure> = a
        .panels
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let cluster = &a.clustering.molds[a.clustering.panel_mold[i]];
            let r = &registered[i];
            let m = &r.fit.metrics;
            // A blank that could not be flattened is not a finished panel.
            let converged = m.converged && fabricated[i].error.is_none();
            PanelMeasure {
                id: p.id.clone(),
                mold: cluster.id.clone(),
                kind: cluster.kind,
                k_mean: a.per_panel[i].curvature.k_mean,
                delta_panel_max: m.delta_panel_max,
                delta_panel_avg: m.delta_panel_avg,
                delta_mold_max: m.delta_mold_max,
                delta_mold_avg: m.delta_mold_avg,
                bbox_diagonal: p.grid.bbox_diagonal(),
                vertices: p.grid.vertex_count(),
                edges: EdgeSums::from_grids(&r.fit.design, &r.fit.on_mold),
                diag_err: m.diag_err,
                kink_max_deg: seam.kink_max_deg[i],
                gap_max: seam.gap_max[i],
                iterations: m.iterations,
                converged,
                dxf: cut_path(&p.id),
            }
        })
        .collect();
    let mold_rows: Vec<MoldMeasure> = a
        .clustering
        .molds
        .iter()
        .zip(molds)
        .map(|(c, m)| MoldMeasure {
            id: c.id.clone(),
            kind: c.kind,
            curvature: c.curvature,
            radius: (c.kind != MoldKind::Plane).then(|| m.size()),
            stl: None,
            profile: match m {
                Mold::Revolution(r) => Some(r.knots().to_vec()),
                _ => None,
            },
            angle_range: match m {
                Mold::Revolution(r) => r.angle_range(),
                _ => None,
            },
        })
        .collect();
    let t = &cfg.tolerance;
    let tolerances = report::Tolerances {
        delta_panel_max_mm: t.delta_panel_max_mm,
        delta_mold_max_mm: t.delta_mold_max_mm,
        l_err_max: t.l_err_max,
        kink_max_deg: t.kink_max_deg,
        gap_max_mm: t.gap_max_mm,
    };
    let units = report::Units {
        model: units_name(cfg),
        mm_per_unit: cfg.mm_per_unit(),
    };
    let mut report = report::build(&panels, &mold_rows, &tolerances, &units);
    // The registration's merit, carried over as it was computed.
    for (row, r) in report.panels.iter_mut().zip(registered) {
        row.merit = r.fit.merit.is_finite().then_some(r.fit.merit);
        row.merit_history = r.fit.merit_history.clone();
        let first = r.fit.merit_first_settled;
        row.merit_first_settled = first.is_finite().then_some(first);
    }
    report
}

/// The molds' curvature per panel and, for the fewest molds, each panel's
/// interval and the k-means comparison.
fn chosen_into_report(cfg: &Config, a: &Analysis, chosen: Option<Chosen>, report: &mut Report) {
    let c = &a.clustering;
    for (i, row) in report.panels.iter_mut().enumerate() {
        row.mold_k = c.molds[c.panel_mold[i]].curvature;
    }
    let curved_molds = c.molds.iter().filter(|m| m.kind != MoldKind::Plane).count();
    let mut info = report::ClusteringRow {
        method: cfg.clustering.method.as_str().into(),
        curved_molds,
        rounds: None,
        kmeans_k: None,
        kmeans_molds: None,
    };
    if let Some(ch) = chosen {
        for (row, iv) in report.panels.iter_mut().zip(&a.intervals) {
            if let Some(iv) = iv {
                row.k_interval = Some(iv.k_interval);
                row.k_star = Some(iv.k_star);
            }
        }
        info.rounds = Some(ch.rounds);
        if let Some(b) = ch.baseline {
            info.kmeans_k = Some(b.k);
            info.kmeans_molds = b.molds;
        }
    }
    report.clustering = Some(info);
}

/// A failing panel that misses its tolerances even at its own best
/// curvature (fewest molds): no mold of its kind can serve it, whatever the
/// clustering, and its cause says so.
fn no_mold_serves(a: &Analysis, report: &mut Report) {
    for (row, iv) in report.panels.iter_mut().zip(&a.intervals) {
        let Some(iv) = iv.as_ref().filter(|iv| !(iv.merit_star <= 1.0)) else {
            continue;
        };
        if row.pass {
            continue;
        }
        let note = format!(
            "no {} mold serves it: even at its best curvature K* = {} (registration up to scale) \
             it misses its tolerances (worst ratio {})",
            row.kind.as_str(),
            crate::mesh::fmt::fmt_sig(iv.k_star, 3),
            crate::mesh::fmt::fmt_sig(iv.merit_star, 3),
        );
        row.cause_detail = Some(match row.cause_detail.take() {
            Some(d) => format!("{note}; {d}"),
            None => note,
        });
    }
}

/// Every panel's curvature against its mold's, for the failing panels' causes.
fn curvature_spans(a: &Analysis) -> Vec<CurvatureSpan> {
    a.panels
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let cluster = &a.clustering.molds[a.clustering.panel_mold[i]];
            let pa = &a.per_panel[i];
            CurvatureSpan::new(
                &pa.vertex_k,
                cluster.curvature,
                pa.curvature.k1,
                pa.curvature.k2,
                p.grid.bbox_diagonal(),
            )
        })
        .collect()
}

/// `(rows, cols)` of a grid layout (its suggestions name the whole layout).
fn grid_layout(cfg: &Config) -> Option<(usize, usize)> {
    match cfg.layout.mode {
        crate::config::LayoutMode::Grid => cfg.layout.rows.zip(cfg.layout.cols),
        _ => None,
    }
}

fn units_name(cfg: &Config) -> String {
    serde_json::to_value(cfg.project.units)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default()
}

/// `cut/<panel>.dxf`.
pub fn cut_path(panel: &str) -> String {
    format!("cut/{panel}.dxf")
}

fn write_file(dir: &OutputDir, rel: &str, bytes: &[u8]) -> Result<()> {
    let path = dir.file(rel)?;
    std::fs::write(&path, bytes).map_err(|source| Error::Output { path, source })
}

/// Every output file except the manifest.
#[allow(clippy::too_many_arguments)]
fn write_all(
    dir: &OutputDir,
    a: &Analysis,
    registered: &[Registered],
    fabricated: &[Fabricated],
    pins: &[Option<MoldPins>],
    report: &Report,
    designs: &[Grid],
    nested: Option<&Nested>,
) -> Result<()> {
    analyze::write_outputs(a, dir)?;
    // The stock sheets and their placements.
    if let Some(n) = nested {
        n.files
            .par_iter()
            .try_for_each(|(rel, bytes)| write_file(dir, rel, bytes))?;
    }
    // Per mold: its holes and one setup sheet per panel (the blocks are
    // written by `blocks::write`).
    a.clustering
        .molds
        .par_iter()
        .zip(pins)
        .try_for_each(|(cluster, p)| -> Result<()> {
            let Some(p) = p else { return Ok(()) };
            write_file(
                dir,
                &pins::holes_path(&cluster.id),
                pins::holes_csv(p).as_bytes(),
            )?;
            for (k, &i) in cluster.panels.iter().enumerate() {
                let Some(trim) = &fabricated[i].layout else {
                    continue;
                };
                let id = &a.panels[i].id;
                let trim_3d = fabricated[i].trim_3d.as_deref();
                let bytes = pins::setup_sheet(&cluster.id, id, trim, trim_3d, p, k)?;
                write_file(dir, &pins::setup_path(&cluster.id, id), &bytes)?;
            }
            Ok(())
        })?;
    // Per panel: cut file and the two OBJ panels.
    let panels_dir = dir.path().join("panels");
    std::fs::create_dir_all(&panels_dir).map_err(|source| Error::Output {
        path: panels_dir.clone(),
        source,
    })?;
    a.panels
        .par_iter()
        .zip(registered)
        .zip(fabricated)
        .try_for_each(|((p, r), f)| -> Result<()> {
            write_file(dir, &cut_path(&p.id), &part_dxf_bytes(&f.part)?)?;
            write_obj_grid(
                &dir.path().join(format!("panels/{}-placed.obj", p.id)),
                &r.fit.design,
            )?;
            write_obj_grid(
                &dir.path().join(format!("panels/{}-on-mold.obj", p.id)),
                &r.fit.on_mold,
            )?;
            // The blank's flat pattern (mm), same grid as the on-mold panel,
            // in the cut file's frame.
            if let Some(Ok(flat)) = &r.flat {
                let at = &f.placement;
                let moved = flat.map(|q| {
                    let m = at.apply([q.x, q.y]);
                    Vec3::new(m[0], m[1], 0.0)
                });
                write_obj_grid(
                    &dir.path().join(format!("panels/{}-flat.obj", p.id)),
                    &moved,
                )?;
            }
            Ok(())
        })?;
    // The paneled surface by mold kind and by signed deviation.
    let (vertices, faces) = grids_to_polygons(designs.iter());
    let kind_colors: Vec<[u8; 3]> = designs
        .iter()
        .enumerate()
        .flat_map(|(i, g)| {
            let kind = a.clustering.molds[a.clustering.panel_mold[i]].kind;
            std::iter::repeat_n(kind_color(kind), g.vertex_count())
        })
        .collect();
    write_ply_colored(&dir.file(PANELED_PLY)?, &vertices, &faces, &kind_colors)?;
    let dev: Vec<f64> = registered
        .iter()
        .flat_map(|r| r.deviation.iter().copied())
        .collect();
    let max_abs = dev.iter().fold(0.0f64, |m, d| m.max(d.abs()));
    let dev_colors: Vec<[u8; 3]> = dev
        .iter()
        .map(|&d| colormap_diverging(d, max_abs))
        .collect();
    write_ply_colored(&dir.file(DEVIATION_PLY)?, &vertices, &faces, &dev_colors)?;
    // The report.
    json::write_json(&dir.file(REPORT_JSON)?, report)?;
    json::write_csv(&dir.file(REPORT_CSV)?, report)?;
    let outlines: Vec<Vec<Vec3>> = designs
        .iter()
        .map(|g| g.boundary_loop().iter().map(|&k| g.pts[k]).collect())
        .collect();
    let thumbnails = nested.map(|n| n.thumbnails.as_slice()).unwrap_or_default();
    html::write_html_with_sheets(&dir.file(REPORT_HTML)?, report, &outlines, thumbnails)?;
    Ok(())
}

/// Read the report of an earlier run's output directory.
pub fn read_report(dir: &Path) -> Result<Report> {
    let path = dir.join(REPORT_JSON);
    let text = std::fs::read_to_string(&path).map_err(|e| Error::input(&path, e.to_string()))?;
    json::from_json(&text, &path)
}
