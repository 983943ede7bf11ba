//! A mold solid split into blocks that fit the milling machine, with dowel
//! holes at every joint (`docs/design.md`, "Molds").
//!
//! In: a [`MoldSolid`] (mm; a height field over its flat base at `z = 0`),
//! the machine envelope `[X, Y, Z]` (mm), the dowel size, and the pin holes
//! of the top surface (the cuts keep clear of them). Out: the blocks —
//! closed, watertight, consistently wound solids, each standing on its own
//! piece of the base — and the dowels of every joint.
//!
//! Layout: vertical plane cuts in a guillotine pattern — strips of equal
//! width across one axis, each strip cut across into the fewest equal pieces
//! that fit the bed (a block may be turned 90°: it fits when its sorted
//! footprint sizes are within the sorted X, Y). Both axes and every strip
//! count are tried and the fewest blocks win. A block's height is the
//! mold's own (base included) and must be within Z.
//!
//! A cut splits every triangle it crosses at edge points computed once for
//! both sides, so both halves stay watertight; each side is closed by the
//! cross-section, triangulated by a constrained Delaunay triangulation
//! (`spade`, exact predicates: no degenerate triangle even where the base's
//! section points are collinear) with the dowel circles as holes. Each dowel
//! is a blind hole of [`DOWEL_SIDES`] sides and `depth` into both blocks,
//! its mouth the same points on both joint faces. No vertex may lie on a cut
//! plane, so planes are nudged off vertices by micrometres.

use std::collections::HashMap;

use rayon::prelude::*;
use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation};

use crate::error::{Error, Result};
use crate::fabricate::mold_stl::{MoldSolid, Solid};
use crate::fabricate::section::{odd_depth_triangles, push_facing};
use crate::fabricate::top_height::TopHeight;
use crate::Vec3;

/// Most blocks a mold may be split into; a larger mold is refused.
pub const MAX_BLOCKS: usize = 200;
/// Sides of a dowel hole's polygon.
pub const DOWEL_SIDES: usize = 32;
/// Largest spacing of dowels along a joint (mm); every joint has at least two.
pub const DOWEL_SPACING_MM: f64 = 500.0;
/// Sizes are checked against the envelope less this (mm), to absorb the
/// micrometre nudges of the cut planes.
const FIT_MARGIN_MM: f64 = 0.5 + HUB_CLEARANCE_MM + 2.0 * WINDOW_MM;
/// A cut plane may move this far (mm) from where it was planned, to the
/// widest gap between vertices.
const WINDOW_MM: f64 = 1.0;
/// A vertex of more triangles than this is a fan's hub; cut planes keep
/// [`HUB_CLEARANCE_MM`] away from it.
const HUB_VALENCE: u32 = 64;
const HUB_CLEARANCE_MM: f64 = 1.0;
/// No vertex closer to a cut plane than this (mm).
const PLANE_CLEARANCE_MM: f64 = 1e-4;
/// Step of a plane moved off a vertex (mm; not a round number, so that two
/// nudged planes do not meet each other's section points).
const NUDGE_MM: f64 = 1.37e-3;

/// Dowel holes at the joints (mm).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DowelSpec {
    pub diameter_mm: f64,
    /// Depth into each of the two blocks.
    pub depth_mm: f64,
}

/// A vertical hole drilled into the top surface (STL mm): centre, diameter,
/// depth below the surface at the centre.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PinHole {
    pub x: f64,
    pub y: f64,
    pub diameter: f64,
    pub depth: f64,
}

/// One block of a mold.
#[derive(Clone, Debug)]
pub struct Block {
    pub solid: Solid,
    /// Bounding box (mm); `lo.z = 0`, the base.
    pub lo: Vec3,
    pub hi: Vec3,
}

impl Block {
    /// Bounding-box sizes `[x, y, z]` (mm).
    pub fn size(&self) -> [f64; 3] {
        let d = self.hi - self.lo;
        [d.x, d.y, d.z]
    }
}

/// A dowel joining two blocks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dowel {
    /// Centre of the hole's mouth on the joint face (mm).
    pub centre: Vec3,
    /// The hole's horizontal axis: 0 along x, 1 along y.
    pub axis: usize,
    /// The two blocks it joins (indices into [`Split::blocks`], ascending).
    pub blocks: [usize; 2],
}

/// A mold split into blocks.
#[derive(Clone, Debug)]
pub struct Split {
    pub blocks: Vec<Block>,
    pub dowels: Vec<Dowel>,
    /// Joints that got fewer than two dowels (too short or too thin there).
    pub notes: Vec<String>,
}

/// Drill `pins` into `mold` and split it into the fewest blocks that fit
/// `envelope` (mm), with dowels.
/// A mold taller than `envelope[2]` or needing more than [`MAX_BLOCKS`]
/// blocks is refused (`Error::Input`, file "mold").
pub fn split(
    mold: &MoldSolid,
    envelope: [f64; 3],
    dowel: &DowelSpec,
    pins: &[PinHole],
) -> Result<Split> {
    // The pin holes first; the plan and the dowels read the undrilled top.
    let drilled;
    let solid = if pins.is_empty() {
        &mold.solid
    } else {
        drilled = crate::fabricate::drill::drill(mold, pins)?;
        &drilled
    };
    // A fan base (a cap's) is a sheaf of slivers from its centre to the
    // rim; cut, they would leave triangles thinner than an STL's single
    // precision. Such a base is re-triangulated with interior points first.
    let rebased;
    let solid = if has_base_hub(solid) {
        rebased = remesh_base(solid, BASE_SPACING_MM)?;
        &rebased
    } else {
        solid
    };
    let (lo, hi) = bounds(&solid.vertices);
    let height = hi.z - lo.z.min(0.0);
    if height > envelope[2] {
        return Err(refuse(format!(
            "it is {height:.1} mm tall, base included, more than the machine's Z clearance \
             machine.envelope_mm[2] = {} mm; raise machine.envelope_mm[2], or lower \
             fabrication.base_thickness_mm or the mold's sag (smaller panels: more layout.rows and layout.cols)",
            envelope[2]
        )));
    }
    let fp = Outline::new(mold);
    let pin_reach = pins
        .iter()
        .map(|p| 0.5 * p.diameter + wall(dowel))
        .fold(0.0, f64::max);
    let margin = FIT_MARGIN_MM + 2.0 * pin_reach;
    let plan = plan(&fp, [envelope[0] - margin, envelope[1] - margin]).ok_or_else(|| {
        refuse(format!(
            "its footprint of {:.0} × {:.0} mm would need more than {MAX_BLOCKS} blocks of at most \
             {} × {} mm (machine.envelope_mm); use a larger machine.envelope_mm or smaller molds",
            hi.x - lo.x,
            hi.y - lo.y,
            envelope[0],
            envelope[1]
        ))
    })?;
    let top = TopHeight::new(mold);
    let a = plan.axis;
    let b = 1 - a;
    // Cut planes off every vertex, clear of the pin holes and fan hubs.
    let avoid = keep_off(solid, pins, dowel);
    let mut sorted: Vec<f64> = solid.vertices.iter().map(|v| v[a]).collect();
    sorted.sort_by(f64::total_cmp);
    let strips: Vec<f64> = plan
        .strips
        .iter()
        .map(|&p| clear_plane(&sorted, p, &avoid[a]))
        .collect();
    let mut sorted_b: Vec<f64> = solid.vertices.iter().map(|v| v[b]).collect();
    sorted_b.sort_by(f64::total_cmp);
    let cross: Vec<Vec<f64>> = plan
        .cross
        .iter()
        .map(|c| {
            c.iter()
                .map(|&p| clear_plane(&sorted_b, p, &avoid[b]))
                .collect()
        })
        .collect();

    let mut notes = Vec::new();
    let ctx = DowelCtx {
        top: &top,
        spec: dowel,
        pins,
    };
    // Dowels of the strip planes: between the cross cuts of both strips.
    let strip_dowels: Vec<Vec<[f64; 2]>> = strips
        .iter()
        .enumerate()
        .map(|(i, &p)| {
            let mut cuts: Vec<f64> = cross[i].iter().chain(&cross[i + 1]).copied().collect();
            cuts.sort_by(f64::total_cmp);
            cuts.dedup();
            let parallel: Vec<f64> = strips.iter().copied().filter(|&q| q != p).collect();
            ctx.plane(a, p, &fp.crossing(a, p), &cuts, &parallel, &mut notes)
        })
        .collect();
    // Dowels of the cross planes: within their strip.
    let cross_dowels: Vec<Vec<Vec<[f64; 2]>>> = cross
        .iter()
        .enumerate()
        .map(|(i, cs)| {
            let s0 = if i == 0 {
                f64::NEG_INFINITY
            } else {
                strips[i - 1]
            };
            let s1 = strips.get(i).copied().unwrap_or(f64::INFINITY);
            cs.iter()
                .map(|&q| {
                    let within: Vec<(f64, f64)> = fp
                        .crossing(b, q)
                        .into_iter()
                        .filter_map(|(u0, u1)| {
                            let (u0, u1) = (u0.max(s0), u1.min(s1));
                            (u1 > u0).then_some((u0, u1))
                        })
                        .collect();
                    let parallel: Vec<f64> = cs.iter().copied().filter(|&o| o != q).collect();
                    ctx.plane(b, q, &within, &[], &parallel, &mut notes)
                })
                .collect()
        })
        .collect();

    // Cut: strips first, then each strip across. (A clip may move its
    // plane by micrometres off the piece's vertices.)
    let mut strips = strips;
    let mut cross = cross;
    let strip_solids = cut_through(
        solid.clone(),
        a,
        &mut strips,
        &strip_dowels,
        dowel,
        &avoid[a],
    )?;
    let pieces: Vec<Vec<Solid>> = strip_solids
        .into_par_iter()
        .zip(cross.par_iter_mut())
        .zip(cross_dowels.par_iter())
        .map(|((s, cs), ds)| cut_through(s, b, cs, ds, dowel, &avoid[b]))
        .collect::<Result<_>>()?;
    let blocks: Vec<Solid> = pieces.iter().flatten().flat_map(components).collect();
    let blocks: Vec<Block> = blocks
        .into_iter()
        .filter(|s| !s.triangles.is_empty())
        .map(|solid| {
            let (lo, hi) = bounds(&solid.vertices);
            Block { solid, lo, hi }
        })
        .collect();
    if blocks.len() > MAX_BLOCKS {
        return Err(refuse(format!(
            "it would need {} blocks (limit {MAX_BLOCKS}) to fit machine.envelope_mm = [{}, {}, {}]",
            blocks.len(),
            envelope[0],
            envelope[1],
            envelope[2]
        )));
    }
    let (e_lo, e_hi) = (envelope[0].min(envelope[1]), envelope[0].max(envelope[1]));
    for (k, bl) in blocks.iter().enumerate() {
        let s = bl.size();
        let (s_lo, s_hi) = (s[0].min(s[1]), s[0].max(s[1]));
        if s_lo > e_lo || s_hi > e_hi || s[2] > envelope[2] {
            return Err(Error::Numerical(format!(
                "block B{} of {:.1} × {:.1} × {:.1} mm does not fit the envelope it was planned for",
                k + 1,
                s[0],
                s[1],
                s[2]
            )));
        }
    }
    let dowels = locate_dowels(
        &blocks,
        a,
        &strips,
        &strip_dowels,
        &cross,
        &cross_dowels,
        0.5 * dowel.diameter_mm,
    );
    Ok(Split {
        blocks,
        dowels,
        notes,
    })
}

/// Spacing of the interior points of a re-triangulated base (mm).
const BASE_SPACING_MM: f64 = 100.0;

/// Whether a base vertex (`z = 0`) is a fan's hub.
fn has_base_hub(s: &Solid) -> bool {
    let mut valence = vec![0u32; s.vertices.len()];
    for t in &s.triangles {
        for &k in t {
            valence[k] += 1;
        }
    }
    valence
        .iter()
        .zip(&s.vertices)
        .any(|(&n, p)| n > HUB_VALENCE && p.z == 0.0)
}

/// `s` with its flat base (the faces at `z = 0`) re-triangulated: its
/// outline kept, points on a grid of `spacing` inside it (at least a third
/// of the spacing from the outline), constrained Delaunay.
fn remesh_base(s: &Solid, spacing: f64) -> Result<Solid> {
    let is_base = |t: &[usize; 3]| t.iter().all(|&k| s.vertices[k].z == 0.0);
    let mut directed: HashMap<(usize, usize), ()> = HashMap::new();
    for t in s.triangles.iter().filter(|t| is_base(t)) {
        for e in 0..3 {
            directed.insert((t[e], t[(e + 1) % 3]), ());
        }
    }
    let mut next: HashMap<usize, usize> = HashMap::new();
    let mut start = None;
    for t in s.triangles.iter().filter(|t| is_base(t)) {
        for e in 0..3 {
            let (a, b) = (t[e], t[(e + 1) % 3]);
            if !directed.contains_key(&(b, a)) {
                next.insert(a, b);
                start.get_or_insert(a);
            }
        }
    }
    let Some(start) = start else {
        return Ok(s.clone());
    };
    let mut lp = vec![start];
    let mut v = next[&start];
    while v != start && lp.len() <= next.len() {
        lp.push(v);
        v = next[&v];
    }
    if lp.len() != next.len() {
        // Not one simple outline: leave the base as it is.
        return Ok(s.clone());
    }
    let xy = |k: usize| [s.vertices[k].x, s.vertices[k].y];
    let m = lp.len();
    let mut pts: Vec<Point2<f64>> = lp
        .iter()
        .map(|&k| Point2::new(xy(k)[0], xy(k)[1]))
        .collect();
    let edges: Vec<[usize; 2]> = (0..m).map(|i| [i, (i + 1) % m]).collect();
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in &pts {
        lo = [lo[0].min(p.x), lo[1].min(p.y)];
        hi = [hi[0].max(p.x), hi[1].max(p.y)];
    }
    let (nx, ny) = (
        (((hi[0] - lo[0]) / spacing).ceil() as usize).max(1),
        (((hi[1] - lo[1]) / spacing).ceil() as usize).max(1),
    );
    // The outline's segments by grid cell (boxes grown by a third of the
    // spacing): a point whose cell holds none is far enough from it.
    let mut cells: Vec<Vec<u32>> = vec![Vec::new(); nx * ny];
    let cell =
        |x: f64, d: usize, n: usize| (((x - lo[d]) / spacing).floor().max(0.0) as usize).min(n - 1);
    let grow = spacing / 3.0;
    for i in 0..m {
        let (a, b) = (pts[i], pts[(i + 1) % m]);
        let (x0, x1) = (
            cell(a.x.min(b.x) - grow, 0, nx),
            cell(a.x.max(b.x) + grow, 0, nx),
        );
        let (y0, y1) = (
            cell(a.y.min(b.y) - grow, 1, ny),
            cell(a.y.max(b.y) + grow, 1, ny),
        );
        for y in y0..=y1 {
            for x in x0..=x1 {
                cells[y * nx + x].push(i as u32);
            }
        }
    }
    let seg_dist = |q: [f64; 2], segs: &[u32]| {
        segs.iter()
            .map(|&i| {
                let i = i as usize;
                let (a, b) = (pts[i], pts[(i + 1) % m]);
                let (dx, dy) = (b.x - a.x, b.y - a.y);
                let l2 = dx * dx + dy * dy;
                let t = if l2 > 0.0 {
                    (((q[0] - a.x) * dx + (q[1] - a.y) * dy) / l2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                (q[0] - a.x - t * dx).hypot(q[1] - a.y - t * dy)
            })
            .fold(f64::INFINITY, f64::min)
    };
    let inner: Vec<[f64; 2]> = (0..nx * ny)
        .filter_map(|c| {
            let (i, j) = (c % nx, c / nx);
            let q = [
                lo[0] + (i as f64 + 0.5) * spacing,
                lo[1] + (j as f64 + 0.5) * spacing,
            ];
            (seg_dist(q, &cells[c]) >= grow).then_some(q)
        })
        .collect();
    pts.extend(inner.iter().map(|q| Point2::new(q[0], q[1])));
    let faces = triangulate_section(pts.clone(), edges)?;
    let mut vertices = s.vertices.clone();
    let first = vertices.len();
    vertices.extend(inner.iter().map(|q| Vec3::new(q[0], q[1], 0.0)));
    let mut triangles: Vec<[usize; 3]> = s
        .triangles
        .iter()
        .filter(|t| !is_base(t))
        .copied()
        .collect();
    let down = -Vec3::z();
    for f in faces {
        let t = f.map(|i| if i < m { lp[i] } else { first + i - m });
        push_facing(&vertices, &mut triangles, t, &down);
    }
    Ok(compact(Solid {
        vertices,
        triangles,
    }))
}

/// Wall of material kept around a dowel hole (mm).
fn wall(d: &DowelSpec) -> f64 {
    (0.5 * d.diameter_mm).max(3.0)
}

fn refuse(msg: String) -> Error {
    Error::input("mold", msg)
}

fn bounds(v: &[Vec3]) -> (Vec3, Vec3) {
    v.iter().fold(
        (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY)),
        |(lo, hi), p| (lo.inf(p), hi.sup(p)),
    )
}

/// Move a planned cut plane (coordinate `at`) off every vertex (`sorted`:
/// the vertices' coordinates, ascending) and at least `reach` away from
/// each `(coordinate, reach)` of `keep_off` (pin holes, fan hubs).
fn clear_plane(sorted: &[f64], mut at: f64, keep_off: &[(f64, f64)]) -> f64 {
    for _ in 0..1000 {
        let mut moved = false;
        for &(c, reach) in keep_off {
            if (c - at).abs() < reach {
                at = c + reach + NUDGE_MM;
                moved = true;
            }
        }
        let k = sorted.partition_point(|&v| v < at - PLANE_CLEARANCE_MM);
        if k < sorted.len() && sorted[k] <= at + PLANE_CLEARANCE_MM {
            at = sorted[k] + NUDGE_MM;
            moved = true;
        }
        if !moved {
            break;
        }
    }
    at
}

/// Where the cut planes must keep off, per axis: the pin holes (with a
/// wall) and the hubs of triangle fans (a vertex of many triangles, like
/// a cap's pole or its base's centre), near which a plane would make
/// section points closer than an STL's single precision can tell apart.
fn keep_off(solid: &Solid, pins: &[PinHole], d: &DowelSpec) -> [Vec<(f64, f64)>; 2] {
    let mut valence = vec![0u32; solid.vertices.len()];
    for t in &solid.triangles {
        for &k in t {
            valence[k] += 1;
        }
    }
    let mut out: [Vec<(f64, f64)>; 2] = [Vec::new(), Vec::new()];
    for (k, &n) in valence.iter().enumerate() {
        if n > HUB_VALENCE {
            let p = solid.vertices[k];
            out[0].push((p.x, HUB_CLEARANCE_MM));
            out[1].push((p.y, HUB_CLEARANCE_MM));
        }
    }
    for p in pins {
        let reach = 0.5 * p.diameter + wall(d);
        out[0].push((p.x, reach));
        out[1].push((p.y, reach));
    }
    out
}

/// The mold's footprint outline: the boundary edges of its top surface
/// seen from above.
struct Outline {
    segs: Vec<([f64; 2], [f64; 2])>,
    lo: [f64; 2],
    hi: [f64; 2],
}

impl Outline {
    fn new(mold: &MoldSolid) -> Outline {
        // A side wall triangle with two top vertices stands on a boundary
        // edge of the top surface (see `mold_stl`'s extrusion): no edge map
        // over the millions of top triangles is needed.
        let n = mold.top_vertices;
        let v = &mold.solid.vertices;
        let mut segs = Vec::new();
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for t in &mold.solid.triangles {
            let top: Vec<usize> = t.iter().copied().filter(|&k| k < n).collect();
            if let [p, q] = top[..] {
                segs.push(([v[p].x, v[p].y], [v[q].x, v[q].y]));
                for d in 0..2 {
                    lo[d] = lo[d].min(v[p][d]);
                    hi[d] = hi[d].max(v[p][d]);
                }
            }
        }
        Outline { segs, lo, hi }
    }

    /// Range of the other coordinate over the slab `a ≤ p[axis] ≤ b`.
    fn slab_extent(&self, axis: usize, a: f64, b: f64) -> Option<(f64, f64)> {
        let o = 1 - axis;
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for (p, q) in &self.segs {
            let (pa, qa) = (p[axis], q[axis]);
            let (t0, t1) = if pa == qa {
                if pa < a || pa > b {
                    continue;
                }
                (0.0, 1.0)
            } else {
                let ta = (a - pa) / (qa - pa);
                let tb = (b - pa) / (qa - pa);
                (ta.min(tb).max(0.0), ta.max(tb).min(1.0))
            };
            if t0 > t1 {
                continue;
            }
            for t in [t0, t1] {
                let u = p[o] + t * (q[o] - p[o]);
                lo = lo.min(u);
                hi = hi.max(u);
            }
        }
        (lo <= hi).then_some((lo, hi))
    }

    /// Intervals of the other coordinate where the line `p[axis] = c` is
    /// inside the footprint.
    fn crossing(&self, axis: usize, c: f64) -> Vec<(f64, f64)> {
        let o = 1 - axis;
        let mut us: Vec<f64> = self
            .segs
            .iter()
            .filter(|(p, q)| (p[axis] - c) * (q[axis] - c) < 0.0)
            .map(|(p, q)| p[o] + (c - p[axis]) / (q[axis] - p[axis]) * (q[o] - p[o]))
            .collect();
        us.sort_by(f64::total_cmp);
        us.chunks_exact(2).map(|w| (w[0], w[1])).collect()
    }
}

/// The planned cuts: strip planes across `axis`, and per strip the cross
/// planes across the other axis.
struct Plan {
    axis: usize,
    strips: Vec<f64>,
    cross: Vec<Vec<f64>>,
}

/// The layout with the fewest blocks whose footprints fit `bed` (mm).
fn plan(fp: &Outline, bed: [f64; 2]) -> Option<Plan> {
    let (e1, e2) = (bed[0].max(bed[1]), bed[0].min(bed[1]));
    if e2 <= 0.0 {
        return None;
    }
    let mut best: Option<(usize, Plan)> = None;
    for axis in 0..2 {
        let width = fp.hi[axis] - fp.lo[axis];
        for ns in 1..=MAX_BLOCKS {
            let w = width / ns as f64;
            if w > e1 {
                continue;
            }
            if best.as_ref().is_some_and(|(n, _)| ns >= *n) {
                break;
            }
            let mut total = 0;
            let mut cross = Vec::with_capacity(ns);
            for i in 0..ns {
                let s0 = fp.lo[axis] + i as f64 * w;
                let s1 = if i + 1 == ns { fp.hi[axis] } else { s0 + w };
                let Some((l0, l1)) = fp.slab_extent(axis, s0, s1) else {
                    cross.push(Vec::new());
                    continue;
                };
                let allow = if w <= e2 { e1 } else { e2 };
                let k = ((l1 - l0) / allow).ceil().max(1.0) as usize;
                total += k;
                cross.push(
                    (1..k)
                        .map(|j| l0 + (l1 - l0) * j as f64 / k as f64)
                        .collect(),
                );
            }
            if total <= MAX_BLOCKS && best.as_ref().is_none_or(|(n, _)| total < *n) {
                let strips = (1..ns).map(|i| fp.lo[axis] + i as f64 * w).collect();
                best = Some((
                    total,
                    Plan {
                        axis,
                        strips,
                        cross,
                    },
                ));
            }
        }
    }
    best.map(|(_, p)| p)
}

/// What dowel placement needs.
struct DowelCtx<'a> {
    top: &'a TopHeight,
    spec: &'a DowelSpec,
    pins: &'a [PinHole],
}

impl DowelCtx<'_> {
    /// Dowel centres `(u, z)` on the plane `p[axis] = at`, whose material is
    /// `intervals` of the other coordinate; `cuts` are the positions of the
    /// perpendicular cuts that meet this plane (joints end there), `parallel`
    /// the other planes parallel to it.
    fn plane(
        &self,
        axis: usize,
        at: f64,
        intervals: &[(f64, f64)],
        cuts: &[f64],
        parallel: &[f64],
        notes: &mut Vec<String>,
    ) -> Vec<[f64; 2]> {
        let (r, d, c) = (
            0.5 * self.spec.diameter_mm,
            self.spec.depth_mm,
            wall(self.spec),
        );
        let name = if axis == 0 { "x" } else { "y" };
        let reach_blocked = parallel.iter().any(|&q| (q - at).abs() < 2.0 * (d + c));
        let mut out = Vec::new();
        for &(u0, u1) in intervals {
            // Joints: the interval between consecutive perpendicular cuts.
            let mut ends = vec![(u0, false)];
            ends.extend(
                cuts.iter()
                    .filter(|&&q| q > u0 && q < u1)
                    .map(|&q| (q, true)),
            );
            ends.push((u1, false));
            for w in ends.windows(2) {
                let ((a0, cut0), (a1, cut1)) = (w[0], w[1]);
                // Clear of the cross joints' own dowels, which reach `d`.
                let m0 = r + c + if cut0 { d } else { 0.0 };
                let m1 = r + c + if cut1 { d } else { 0.0 };
                let (lo, hi) = (a0 + m0, a1 - m1);
                let len = a1 - a0;
                let want = ((len / DOWEL_SPACING_MM).ceil() as usize).max(2);
                let mut got = Vec::new();
                if !reach_blocked && hi > lo {
                    for k in 0..want {
                        let (s0, s1) = (
                            lo + (hi - lo) * k as f64 / want as f64,
                            lo + (hi - lo) * (k + 1) as f64 / want as f64,
                        );
                        // Within its share of the joint, clear of the
                        // neighbouring shares' dowels.
                        let mid = 0.5 * (s0 + s1);
                        let half = 0.5 * (s1 - s0) - r - 0.5 * c;
                        if half < 0.0 {
                            continue;
                        }
                        let steps = (half / 2.0).floor() as usize;
                        for j in 0..=2 * steps {
                            let off =
                                2.0 * j.div_ceil(2) as f64 * if j % 2 == 1 { 1.0 } else { -1.0 };
                            let u = mid + off;
                            let apart = |q: &[f64; 2]| (q[0] - u).abs() >= 2.0 * r + c;
                            if !(out.iter().all(apart) && got.iter().all(apart)) {
                                continue;
                            }
                            if let Some(z) = self.fits(axis, at, u) {
                                got.push([u, z]);
                                break;
                            }
                        }
                    }
                }
                // A sliver contact where the cross cuts of two strips nearly
                // meet is located by the blocks' other joints.
                if got.len() < 2 && len >= 2.0 * (d + r + c) {
                    notes.push(format!(
                        "the joint at {name} = {at:.1} mm, {a0:.0} to {a1:.0} mm along it, has {} dowel{} \
                         (too short or too thin for two of {} mm)",
                        got.len(),
                        if got.len() == 1 { "" } else { "s" },
                        self.spec.diameter_mm
                    ));
                }
                out.extend(got);
            }
        }
        out
    }

    /// The centre height of a dowel at `u` on the plane `p[axis] = at`, if
    /// its hole, with a wall around it, stays inside the material of both
    /// blocks and clear of the pin holes.
    fn fits(&self, axis: usize, at: f64, u: f64) -> Option<f64> {
        let (r, d, c) = (
            0.5 * self.spec.diameter_mm,
            self.spec.depth_mm,
            wall(self.spec),
        );
        let (nt, nu) = (
            ((2.0 * (d + c)) / 5.0).ceil() as usize + 1,
            ((2.0 * (r + c)) / 2.5).ceil() as usize + 1,
        );
        let mut hmin = f64::INFINITY;
        for i in 0..nt {
            let t = at - d - c + 2.0 * (d + c) * i as f64 / (nt - 1) as f64;
            for j in 0..nu {
                let s = u - r - c + 2.0 * (r + c) * j as f64 / (nu - 1) as f64;
                let (x, y) = if axis == 0 { (t, s) } else { (s, t) };
                hmin = hmin.min(self.top.at(x, y)?);
            }
        }
        if hmin < 2.0 * (r + c) {
            return None;
        }
        let z = 0.5 * hmin;
        for p in self.pins {
            let (pa, pu) = if axis == 0 { (p.x, p.y) } else { (p.y, p.x) };
            let da = ((pa - at).abs() - d).max(0.0);
            let du = ((pu - u).abs() - r).max(0.0);
            if da.hypot(du) < 0.5 * p.diameter + c {
                let bottom = self.top.at(p.x, p.y).unwrap_or(0.0) - p.depth;
                if bottom < z + r + c {
                    return None;
                }
            }
        }
        Some(z)
    }
}

/// Which blocks each dowel joins: the blocks holding the mouth ring's first
/// vertex (the same point on both joint faces).
fn locate_dowels(
    blocks: &[Block],
    a: usize,
    strips: &[f64],
    strip_dowels: &[Vec<[f64; 2]>],
    cross: &[Vec<f64>],
    cross_dowels: &[Vec<Vec<[f64; 2]>>],
    r: f64,
) -> Vec<Dowel> {
    let b = 1 - a;
    let mut dowels: Vec<(Vec3, usize)> = Vec::new();
    for (&p, ds) in strips.iter().zip(strip_dowels) {
        dowels.extend(ds.iter().map(|&uz| (plane_point(a, p, uz), a)));
    }
    for (cs, dss) in cross.iter().zip(cross_dowels) {
        for (&q, ds) in cs.iter().zip(dss) {
            dowels.extend(ds.iter().map(|&uz| (plane_point(b, q, uz), b)));
        }
    }
    let key = |p: &Vec3| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()];
    let mut owner: HashMap<[u64; 3], Vec<usize>> = dowels
        .iter()
        .map(|(c, axis)| (key(&ring(*axis, c, r, 0)), Vec::new()))
        .collect();
    // Mouth vertices lie exactly on a cut plane: look up only those.
    let mut planes_a: Vec<f64> = strips.to_vec();
    planes_a.sort_by(f64::total_cmp);
    let mut planes_b: Vec<f64> = cross.iter().flatten().copied().collect();
    planes_b.sort_by(f64::total_cmp);
    let on = |p: &[f64], x: f64| p.binary_search_by(|q| q.total_cmp(&x)).is_ok();
    for (k, bl) in blocks.iter().enumerate() {
        for v in &bl.solid.vertices {
            if !(on(&planes_a, v[a]) || on(&planes_b, v[b])) {
                continue;
            }
            if let Some(o) = owner.get_mut(&key(v)) {
                if o.last() != Some(&k) {
                    o.push(k);
                }
            }
        }
    }
    dowels
        .iter()
        .map(|&(centre, axis)| {
            let o = &owner[&key(&ring(axis, &centre, r, 0))];
            let pair = [
                o.first().copied().unwrap_or(0),
                o.get(1).copied().unwrap_or(0),
            ];
            Dowel {
                centre,
                axis,
                blocks: pair,
            }
        })
        .collect()
}

/// The point `(u, z)` of the plane `p[axis] = at`.
fn plane_point(axis: usize, at: f64, [u, z]: [f64; 2]) -> Vec3 {
    if axis == 0 {
        Vec3::new(at, u, z)
    } else {
        Vec3::new(u, at, z)
    }
}

/// Vertex `j` of a dowel ring of radius `r` about `c`, in the plane
/// `p[axis] = c[axis]`.
fn ring(axis: usize, c: &Vec3, r: f64, j: usize) -> Vec3 {
    let th = std::f64::consts::TAU * j as f64 / DOWEL_SIDES as f64;
    let (du, dz) = (r * th.cos(), r * th.sin());
    if axis == 0 {
        Vec3::new(c.x, c.y + du, c.z + dz)
    } else {
        Vec3::new(c.x + du, c.y, c.z + dz)
    }
}

/// Cut a closed solid by the plane `p[axis] = at` into the parts below and
/// above `at`, each closed by the cross-section with the dowel holes
/// `dowels` (`(u, z)` on the plane) drilled `depth` into both.
fn clip(
    solid: &Solid,
    axis: usize,
    at: f64,
    dowels: &[[f64; 2]],
    spec: &DowelSpec,
    avoid: &[(f64, f64)],
) -> Result<(Solid, Solid, f64)> {
    let v = &solid.vertices;
    // As far from this piece's vertices (its earlier cuts' section points
    // too) as the window allows.
    let at = place_plane(v, axis, at, avoid)?;
    let below: Vec<bool> = v.iter().map(|p| p[axis] < at).collect();
    // Old vertices of each side first, in order.
    let mut map = [vec![usize::MAX; v.len()], vec![usize::MAX; v.len()]];
    let mut verts: [Vec<Vec3>; 2] = [Vec::new(), Vec::new()];
    for (k, p) in v.iter().enumerate() {
        let s = usize::from(!below[k]);
        map[s][k] = verts[s].len();
        verts[s].push(*p);
    }
    let base = [verts[0].len(), verts[1].len()];
    // Section points: one per crossed edge, the same for both sides.
    let mut xs: Vec<Vec3> = Vec::new();
    let mut xid: HashMap<(usize, usize), usize> = HashMap::new();
    let mut cross_point = |i: usize, j: usize, xs: &mut Vec<Vec3>| -> usize {
        let key = (i.min(j), i.max(j));
        *xid.entry(key).or_insert_with(|| {
            let (p, q) = (v[key.0], v[key.1]);
            let t = (at - p[axis]) / (q[axis] - p[axis]);
            let mut m = p + t * (q - p);
            m[axis] = at;
            xs.push(m);
            xs.len() - 1
        })
    };
    let mut tris: [Vec<[usize; 3]>; 2] = [Vec::new(), Vec::new()];
    let mut segs: Vec<[usize; 2]> = Vec::new();
    for t in &solid.triangles {
        let s = t.map(|k| below[k]);
        if s[0] == s[1] && s[1] == s[2] {
            let side = usize::from(!s[0]);
            tris[side].push(t.map(|k| map[side][k]));
            continue;
        }
        // The vertex alone on its side, then the other two in winding order.
        let lone = (0..3)
            .find(|&e| s[e] != s[(e + 1) % 3] && s[e] != s[(e + 2) % 3])
            .unwrap_or(0);
        let (l, n1, n2) = (t[lone], t[(lone + 1) % 3], t[(lone + 2) % 3]);
        let i1 = cross_point(l, n1, &mut xs);
        let i2 = cross_point(l, n2, &mut xs);
        let ls = usize::from(!below[l]);
        let os = 1 - ls;
        tris[ls].push([map[ls][l], base[ls] + i1, base[ls] + i2]);
        tris[os].push([base[os] + i1, map[os][n1], map[os][n2]]);
        tris[os].push([base[os] + i1, map[os][n2], base[os] + i2]);
        segs.push([i1, i2]);
    }
    for side in &mut verts {
        side.extend(&xs);
    }
    // The cross-section in plane coordinates (u, z), with the dowel rings.
    let u_of = |p: &Vec3| if axis == 0 { p.y } else { p.x };
    let r = 0.5 * spec.diameter_mm;
    let mut pts: Vec<Point2<f64>> = xs.iter().map(|p| Point2::new(u_of(p), p.z)).collect();
    let mut edges = segs.clone();
    let ring_start = pts.len();
    for &uz in dowels {
        let c = plane_point(axis, at, uz);
        let first = pts.len();
        for j in 0..DOWEL_SIDES {
            let q = ring(axis, &c, r, j);
            pts.push(Point2::new(u_of(&q), q.z));
            edges.push([first + j, first + (j + 1) % DOWEL_SIDES]);
        }
    }
    let cap = triangulate_section(pts.clone(), edges).map_err(|e| {
        Error::Numerical(format!(
            "cutting at {} = {at:.4} mm ({} section points, {} dowels): {e}",
            ["x", "y"][axis],
            xs.len(),
            dowels.len()
        ))
    })?;
    let mut normal = Vec3::zeros();
    normal[axis] = 1.0;
    for s in 0..2 {
        // The part below `at` faces +axis across the cut, the other −axis.
        let want = if s == 0 { normal } else { -normal };
        let (vs, ts) = (&mut verts[s], &mut tris[s]);
        let first = vs.len();
        for p in &pts[ring_start..] {
            let q = if axis == 0 {
                Vec3::new(at, p.x, p.y)
            } else {
                Vec3::new(p.x, at, p.y)
            };
            vs.push(q);
        }
        let idx = |k: usize| {
            if k < ring_start {
                base[s] + k
            } else {
                first + k - ring_start
            }
        };
        for t in &cap {
            push_facing(vs, ts, t.map(idx), &want);
        }
        // Each dowel: a blind hole into this side.
        let into = if s == 0 { -1.0 } else { 1.0 } * spec.depth_mm;
        for (h, &uz) in dowels.iter().enumerate() {
            let mouth = first + h * DOWEL_SIDES;
            let c = plane_point(axis, at, uz);
            let mut end_c = c;
            end_c[axis] += into;
            let end = vs.len();
            for j in 0..DOWEL_SIDES {
                vs.push(ring(axis, &end_c, r, j));
            }
            let centre = vs.len();
            vs.push(end_c);
            for j in 0..DOWEL_SIDES {
                let k = (j + 1) % DOWEL_SIDES;
                let mid = 0.5 * (vs[mouth + j] + vs[end + k]);
                let mut inward = c - mid;
                inward[axis] = 0.0;
                push_facing(vs, ts, [mouth + j, mouth + k, end + k], &inward);
                push_facing(vs, ts, [mouth + j, end + k, end + j], &inward);
                push_facing(vs, ts, [centre, end + j, end + k], &want);
            }
        }
    }
    let [v0, v1] = verts;
    let [t0, t1] = tris;
    Ok((
        compact(Solid {
            vertices: v0,
            triangles: t0,
        }),
        compact(Solid {
            vertices: v1,
            triangles: t1,
        }),
        at,
    ))
}

/// The plane position within [`WINDOW_MM`] of `at` that lies mid-way in the
/// widest gap between the vertices' coordinates along `axis` (the nearest
/// of equal gaps) and keeps the `avoid` reaches: section points then stay
/// apart, even in an STL's single precision, and no vertex is on the plane.
fn place_plane(v: &[Vec3], axis: usize, at: f64, avoid: &[(f64, f64)]) -> Result<f64> {
    let mut near: Vec<f64> = v
        .iter()
        .map(|p| p[axis])
        .filter(|&x| (x - at).abs() <= WINDOW_MM)
        .collect();
    near.push(at - WINDOW_MM);
    near.push(at + WINDOW_MM);
    near.sort_by(f64::total_cmp);
    let mut best: Option<(f64, f64)> = None;
    for w in near.windows(2) {
        let (gap, mid) = (w[1] - w[0], 0.5 * (w[0] + w[1]));
        if gap < 2.0 * PLANE_CLEARANCE_MM || avoid.iter().any(|&(c, r)| (c - mid).abs() < r) {
            continue;
        }
        let better =
            best.is_none_or(|(g, m)| gap > g || (gap == g && (mid - at).abs() < (m - at).abs()));
        if better {
            best = Some((gap, mid));
        }
    }
    best.map(|(_, m)| m).ok_or_else(|| {
        Error::Numerical(format!(
            "no cut plane near {} = {at} keeps clear of the vertices",
            ["x", "y"][axis]
        ))
    })
}

/// Cut `solid` by the planes `p[axis] = planes[k]` (ascending), each with
/// its dowels: the pieces in order. The middle plane first, so each
/// triangle is visited about log₂(planes) times; `planes` are updated to
/// the positions used.
fn cut_through(
    solid: Solid,
    axis: usize,
    planes: &mut [f64],
    dowels: &[Vec<[f64; 2]>],
    spec: &DowelSpec,
    avoid: &[(f64, f64)],
) -> Result<Vec<Solid>> {
    if planes.is_empty() {
        return Ok(vec![solid]);
    }
    let m = planes.len() / 2;
    let (left, right, used) = clip(&solid, axis, planes[m], &dowels[m], spec, avoid)?;
    drop(solid);
    planes[m] = used;
    let (lo, hi) = planes.split_at_mut(m);
    let (l, r) = rayon::join(
        || cut_through(left, axis, lo, &dowels[..m], spec, avoid),
        || cut_through(right, axis, &mut hi[1..], &dowels[m + 1..], spec, avoid),
    );
    let mut out = l?;
    out.extend(r?);
    Ok(out)
}

/// Triangles (indices into `pts`) of the region enclosed by the closed
/// polylines `edges`, holes included (odd nesting depth is inside).
fn triangulate_section(pts: Vec<Point2<f64>>, edges: Vec<[usize; 2]>) -> Result<Vec<[usize; 3]>> {
    if pts.is_empty() {
        return Ok(Vec::new());
    }
    let n = pts.len();
    let mut conflict = None;
    let cdt: ConstrainedDelaunayTriangulation<Point2<f64>> =
        ConstrainedDelaunayTriangulation::try_bulk_load_cdt(pts.clone(), edges, |e| {
            conflict.get_or_insert(e);
        })
        .map_err(|e| Error::Numerical(format!("cross-section triangulation failed: {e}")))?;
    if cdt.num_vertices() != n {
        return Err(Error::Numerical(format!(
            "the cross-section of a cut repeats a point ({} of {n} points distinct)",
            cdt.num_vertices()
        )));
    }
    if let Some([i, j]) = conflict {
        return Err(Error::Numerical(format!(
            "the cross-section of a cut crosses itself at the edge ({:.4}, {:.4})–({:.4}, {:.4})",
            pts[i].x, pts[i].y, pts[j].x, pts[j].y
        )));
    }
    Ok(odd_depth_triangles(&cdt))
}

/// Drop unused vertices (keeping the order of the rest).
pub(super) fn compact(s: Solid) -> Solid {
    let mut used = vec![usize::MAX; s.vertices.len()];
    let mut vertices = Vec::new();
    let triangles = s
        .triangles
        .iter()
        .map(|t| {
            t.map(|k| {
                if used[k] == usize::MAX {
                    used[k] = vertices.len();
                    vertices.push(s.vertices[k]);
                }
                used[k]
            })
        })
        .collect();
    Solid {
        vertices,
        triangles,
    }
}

/// The connected parts of a solid (sharing vertices), ordered by their
/// lowest corner.
fn components(s: &Solid) -> Vec<Solid> {
    let n = s.vertices.len();
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    for t in &s.triangles {
        for e in 1..3 {
            let (a, b) = (find(&mut parent, t[0]), find(&mut parent, t[e]));
            if a != b {
                parent[a.max(b)] = a.min(b);
            }
        }
    }
    let mut groups: Vec<Vec<[usize; 3]>> = Vec::new();
    let mut slot = vec![usize::MAX; n];
    for t in &s.triangles {
        let r = find(&mut parent, t[0]);
        if slot[r] == usize::MAX {
            slot[r] = groups.len();
            groups.push(Vec::new());
        }
        groups[slot[r]].push(*t);
    }
    if groups.len() == 1 {
        return vec![s.clone()];
    }
    let mut parts: Vec<Solid> = groups
        .into_iter()
        .map(|triangles| {
            compact(Solid {
                vertices: s.vertices.clone(),
                triangles,
            })
        })
        .collect();
    if parts.len() > 1 {
        parts.sort_by(|a, b| {
            let (la, lb) = (bounds(&a.vertices).0, bounds(&b.vertices).0);
            la.x.total_cmp(&lb.x).then(la.y.total_cmp(&lb.y))
        });
    }
    parts
}
