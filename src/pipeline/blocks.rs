//! Every curved mold as blocks the machine can hold, its bill of materials
//! and assembly drawing (`docs/design.md`, "Molds" and "Fabrication
//! outputs").
//!
//! In: the built mold solids (or why a mold could not be built), the trim
//! outline of every curved panel seen from above on its mold (STL mm), the
//! `[machine]` envelope and the `[fabrication]` dowel size. Out: per mold a
//! [`MoldState`] — flat (no solid), failed (a named reason; its panels fail
//! check `mold` and the run goes on), or split into blocks with dowels, each
//! block with the panels it carries — then the report's `molds[].blocks` and
//! the files `molds/<mold>/<mold>-B<k>.stl`, `molds/<mold>/assembly.dxf` and
//! `molds.csv`. Molds run in parallel; each split depends only on its mold,
//! so the files are the same whatever the thread count.

use rayon::prelude::*;

use crate::config::Config;
use crate::fabricate::assembly::assembly_dxf_bytes;
use crate::fabricate::blocks::{split, Block, DowelSpec, PinHole, Split};
use crate::molds::MoldKind;
use crate::pipeline::analyze::Analysis;
use crate::pipeline::mold_solids::BuiltMold;
use crate::pipeline::output::OutputDir;
use crate::report::cause::{Cause, MoldFailure};
use crate::report::{bom, BlockRow, Report};
use crate::{Error, Result};

/// `molds.csv`.
pub const MOLDS_CSV: &str = "molds.csv";

/// What became of one mold.
pub enum MoldState {
    Flat,
    /// It cannot be made: why (naming the mold) and the cause its panels get.
    Failed(MoldFailure),
    Split(MoldBlocks),
}

/// A mold's blocks and, per block, the ids of the panels it carries.
pub struct MoldBlocks {
    pub split: Split,
    pub carries: Vec<Vec<String>>,
}

/// `molds/<mold>/<mold>-B<k>.stl` (`k` from 1).
pub fn block_path(mold: &str, k: usize) -> String {
    format!("molds/{mold}/{mold}-B{k}.stl")
}

/// `molds/<mold>/assembly.dxf`.
pub fn assembly_path(mold: &str) -> String {
    format!("molds/{mold}/assembly.dxf")
}

/// The dowels of `[fabrication]`.
pub fn dowel_spec(cfg: &Config) -> DowelSpec {
    DowelSpec {
        diameter_mm: cfg.fabrication.dowel_diameter_mm,
        depth_mm: cfg.fabrication.dowel_depth_mm,
    }
}

/// Split every built mold (`built[m]`, or `failed[m]` why it was not
/// built); `outlines[i]` is panel `i`'s trim outline on its mold (mm);
/// `pins[m]` the holes drilled in mold `m`'s top (kept clear of the cuts).
pub fn split_all(
    cfg: &Config,
    a: &Analysis,
    built: &[Option<BuiltMold>],
    failed: &[Option<MoldFailure>],
    outlines: &[Option<Vec<[f64; 2]>>],
    pins: &[Vec<PinHole>],
) -> Result<Vec<MoldState>> {
    let dowel = dowel_spec(cfg);
    let envelope = cfg.machine.envelope_mm;
    a.clustering
        .molds
        .par_iter()
        .enumerate()
        .map(|(m, cluster)| {
            if cluster.kind == MoldKind::Plane {
                return Ok(MoldState::Flat);
            }
            if let Some(why) = &failed[m] {
                return Ok(MoldState::Failed(why.clone()));
            }
            let Some(b) = &built[m] else {
                return Err(Error::Numerical(format!(
                    "mold {} has no solid",
                    cluster.id
                )));
            };
            let holes = pins.get(m).map(Vec::as_slice).unwrap_or(&[]);
            match split(&b.solid, envelope, &dowel, holes) {
                Ok(split) => {
                    let carries = split
                        .blocks
                        .iter()
                        .map(|bl| {
                            cluster
                                .panels
                                .iter()
                                .filter(|&&i| outlines[i].as_ref().is_some_and(|o| overlaps(o, bl)))
                                .map(|&i| a.panels[i].id.clone())
                                .collect()
                        })
                        .collect();
                    Ok(MoldState::Split(MoldBlocks { split, carries }))
                }
                // Whatever the reason, only this mold fails.
                Err(e) => Ok(MoldState::Failed(MoldFailure {
                    cause: Cause::MoldUnmillable,
                    why: format!(
                        "mold {} ({}, {} panels) cannot be milled: {}",
                        cluster.id,
                        cluster.kind.as_str(),
                        cluster.panels.len(),
                        match e {
                            Error::Input { msg, .. } => msg,
                            other => other.to_string(),
                        }
                    ),
                    split: Some(2),
                })),
            }
        })
        .collect()
}

/// Whether a trim outline seen from above overlaps a block's footprint
/// box by more than 1 mm² (the outline clipped to the box, Sutherland–Hodgman).
fn overlaps(outline: &[[f64; 2]], b: &Block) -> bool {
    let mut poly: Vec<[f64; 2]> = outline.to_vec();
    for (d, bound, keep_below) in [
        (0, b.lo.x, false),
        (0, b.hi.x, true),
        (1, b.lo.y, false),
        (1, b.hi.y, true),
    ] {
        let inside = |p: &[f64; 2]| {
            if keep_below {
                p[d] <= bound
            } else {
                p[d] >= bound
            }
        };
        let mut out = Vec::with_capacity(poly.len() + 4);
        for k in 0..poly.len() {
            let (p, q) = (poly[k], poly[(k + 1) % poly.len()]);
            let (ip, iq) = (inside(&p), inside(&q));
            if ip {
                out.push(p);
            }
            if ip != iq {
                let t = (bound - p[d]) / (q[d] - p[d]);
                out.push([p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])]);
            }
        }
        poly = out;
        if poly.len() < 3 {
            return false;
        }
    }
    let area: f64 = (0..poly.len())
        .map(|k| {
            let (p, q) = (poly[k], poly[(k + 1) % poly.len()]);
            p[0] * q[1] - q[0] * p[1]
        })
        .sum::<f64>()
        .abs()
        * 0.5;
    area > 1.0
}

/// Put the blocks into the report (`molds[].blocks`, stock) and fail the
/// panels of molds that cannot be milled; returns the failures' reasons.
pub fn report(report: &mut Report, a: &Analysis, states: &[MoldState]) -> Vec<String> {
    let mut reasons = Vec::new();
    for (cluster, state) in a.clustering.molds.iter().zip(states) {
        match state {
            MoldState::Flat => {}
            MoldState::Failed(f) => {
                report.fail_mold(&cluster.id, f);
                reasons.push(f.why.clone());
            }
            MoldState::Split(mb) => {
                let Some(row) = report.molds.iter_mut().find(|m| m.id == cluster.id) else {
                    continue;
                };
                row.blocks = mb
                    .split
                    .blocks
                    .iter()
                    .zip(&mb.carries)
                    .enumerate()
                    .map(|(k, (b, panels))| {
                        let s = b.size();
                        BlockRow {
                            id: format!("B{}", k + 1),
                            stl: block_path(&cluster.id, k + 1),
                            size_mm: s,
                            stock_m3: s[0] * s[1] * s[2] * 1e-9,
                            panels: panels.clone(),
                        }
                    })
                    .collect();
                row.stock_m3 = row.blocks.iter().map(|b| b.stock_m3).sum();
                row.stl = Some(format!("molds/{}/", cluster.id));
            }
        }
    }
    reasons
}

/// Write every block's STL, each mold's assembly drawing and `molds.csv`.
pub fn write(
    dir: &OutputDir,
    cfg: &Config,
    a: &Analysis,
    states: &[MoldState],
    report: &Report,
) -> Result<()> {
    let dowel = dowel_spec(cfg);
    let write = |rel: &str, bytes: &[u8]| -> Result<()> {
        let path = dir.file(rel)?;
        std::fs::write(&path, bytes).map_err(|source| Error::Output { path, source })
    };
    a.clustering
        .molds
        .par_iter()
        .zip(states)
        .try_for_each(|(cluster, state)| -> Result<()> {
            let MoldState::Split(mb) = state else {
                return Ok(());
            };
            mb.split
                .blocks
                .par_iter()
                .enumerate()
                .try_for_each(|(k, b)| {
                    write(&block_path(&cluster.id, k + 1), &b.solid.stl_bytes())
                })?;
            write(
                &assembly_path(&cluster.id),
                &assembly_dxf_bytes(&cluster.id, &mb.split.blocks, &mb.split.dowels, &dowel)?,
            )
        })?;
    write(MOLDS_CSV, bom::to_csv(report).as_bytes())
}
