//! Bottom-left fill of irregular parts on sheets, with jagua-rs as the
//! collision oracle (`docs/design.md`, "Fabrication outputs").
//!
//! In: the parts' outlines (mm, own frames) and the stock [`Rules`]. Out:
//! [`Piece`]s (a part prepared for collision queries, with its allowed
//! orientations) and [`SheetLayout`]s that take pieces at the lowest-cost
//! position a deterministic search finds.
//!
//! The search, per orientation: start points where the part's box touches
//! the usable area's lower left corner or the right / top side of an
//! already placed box (plus the gap); from each feasible start the part
//! slides down, then left, then down and left again (bisection to
//! [`SLIDE_TOL_MM`]); the position of least x_max + [`Y_WEIGHT`]·y_max wins,
//! ties to the first in a fixed order. Candidates are evaluated in parallel
//! and reduced in that fixed order, so the result does not depend on the
//! thread count.
//!
//! Clearances: jagua-rs inflates each part by `infl` (a polygonal round
//! offset, 0.1 rad per chord, whose chords fall short of the true offset by
//! less than a factor cos(0.06)) and needs the inflated part inside the
//! container and clear of the other inflated parts. With infl = gap/2 + a,
//! two parts are at least 2·infl·cos(0.06) ≥ gap + 0.015 mm apart; with a
//! container of the sheet shrunk by edge_margin − infl + b, a part is at
//! least edge_margin + b − infl·(1 − cos 0.06) ≥ edge_margin + 0.01 mm from
//! the sheet's edge. a and b also cover jagua-rs's f32 arithmetic. The
//! shape jagua-rs inflates is the outline simplified within [`SIMPLIFY_MM`]
//! and inflated that much more, so it still contains the outline inflated
//! by `infl`.
//! Not in the paper.

use std::sync::Arc;

use crate::fabricate::pins::convex_hull;
use jagua_rs::collision_detection::hazards::filter::NoFilter;
use jagua_rs::collision_detection::CDEConfig;
use jagua_rs::entities::{Container, Item, Layout, PItemKey};
use jagua_rs::geometry::fail_fast::SPSurrogateConfig;
use jagua_rs::geometry::geo_enums::RotationRange;
use jagua_rs::geometry::geo_traits::Transformable;
use jagua_rs::geometry::primitives::{Point, SPolygon};
use jagua_rs::geometry::shape_modification::{ShapeModifyConfig, ShapeModifyMode};
use jagua_rs::geometry::{AllowedOrientations, DTransformation, OriginalShape};
use rayon::prelude::*;

use super::{bbox, Rules};
use crate::config::StockRotation;
use crate::fabricate::part::{signed_area, Placement};

/// Precision of a slide (mm): a part stops within this of its contact.
pub const SLIDE_TOL_MM: f64 = 0.5;
/// Weight of the top edge against the right edge in a position's cost: fill
/// the sheet from the left, in columns, so the free space stays one strip.
pub const Y_WEIGHT: f64 = 0.25;
fn cde_config() -> CDEConfig {
    CDEConfig {
        item_surrogate_config: SPSurrogateConfig {
            n_pole_limits: [(16, 0.0), (8, 0.75), (4, 0.9)],
            ff_pole_area_ratio: 0.5,
        },
    }
}

/// Margin for f32 rounding (mm), from the sheet's size: coordinates up to
/// the sheet's size round by well under a millionth of it.
fn f32_margin(rules: &Rules) -> f64 {
    0.01 + 1e-6 * rules.sheet[0].abs().max(rules.sheet[1].abs())
}

/// How far (mm) a collision shape's boundary may be from its outline's: the
/// Ramer–Douglas–Peucker tolerance, made up for by inflating that much more.
pub const SIMPLIFY_MM: f64 = 0.2;

/// `outline` (closed, first point not repeated) simplified by
/// Ramer–Douglas–Peucker within `eps`; the outline itself when that leaves
/// fewer than 3 points.
fn simplify(outline: &[[f64; 2]], eps: f64) -> Vec<[f64; 2]> {
    use geo::Simplify;
    let mut ring: Vec<geo::Coord<f64>> = outline
        .iter()
        .map(|p| geo::coord! { x: p[0], y: p[1] })
        .collect();
    ring.push(ring[0]);
    let s = geo::LineString::new(ring).simplify(eps);
    let mut out: Vec<[f64; 2]> = s.0.iter().map(|c| [c.x, c.y]).collect();
    out.pop();
    if out.len() >= 3 {
        out
    } else {
        outline.to_vec()
    }
}

/// Clear space (mm) left between a box pushed into the usable area's
/// corner and jagua-rs's container, so the corner position is feasible.
const TOUCH_MM: f64 = 0.005;

/// jagua-rs's inflation of each part (mm): with the chord shortfall, two
/// inflated parts that do not touch are at least gap + 0.015 mm apart.
pub fn inflation(rules: &Rules) -> f64 {
    0.5 * rules.gap + f32_margin(rules) + 0.001 * rules.gap
}

/// How far inside the edge margin a part's box must stay (mm): with the
/// chord shortfall, a part is then at least edge_margin + 0.01 mm from the
/// sheet's edge.
pub fn wall_safety(rules: &Rules) -> f64 {
    f32_margin(rules) + 0.002 * inflation(rules)
}

/// One allowed orientation of a piece: p ↦ R(deg)·S·p (S mirrors y).
#[derive(Clone, Debug)]
pub struct Orient {
    pub deg: f64,
    pub mirrored: bool,
    rad: f32,
    /// Box of the turned, centred outline.
    pub bb: [f64; 4],
}

/// A part ready for collision queries.
pub struct Piece {
    pub item: Arc<Item>,
    pub area: f64,
    /// The outline's box centre: the piece is `outline − centre` in jagua.
    centre: [f64; 2],
    pub orients: Vec<Orient>,
}

impl Piece {
    /// The placement of the part whose centred copy sits turned by
    /// `orients[o]` at `pos`: p′ = R·S·(p − c) + pos.
    pub fn placement(&self, o: usize, pos: [f64; 2]) -> Placement {
        let or = &self.orients[o];
        let at = Placement {
            rotation_deg: or.deg,
            translate: [0.0, 0.0],
            mirrored: or.mirrored,
        };
        let rc = at.apply(self.centre);
        Placement {
            translate: [pos[0] - rc[0], pos[1] - rc[1]],
            ..at
        }
    }

    fn transform(&self, o: usize, pos: [f64; 2]) -> DTransformation {
        let or = &self.orients[o];
        DTransformation::new(or.rad, (pos[0] as f32, pos[1] as f32)).with_reflection(or.mirrored)
    }
}

/// The angles (degrees) tried for a part under `rotation = "free"`: the
/// multiples of 90° of no turn, of the minimum-area box's turn and of the
/// turns that lay each of the two longest hull edges along x.
fn free_angles(outline: &[[f64; 2]]) -> Vec<f64> {
    let hull = convex_hull(outline);
    let n = hull.len();
    let mut edges: Vec<(f64, f64)> = (0..n)
        .map(|k| {
            let (a, b) = (hull[k], hull[(k + 1) % n]);
            let d = [b[0] - a[0], b[1] - a[1]];
            // Turn by −(edge direction): the edge lies along +x.
            (d[0].hypot(d[1]), -d[1].atan2(d[0]).to_degrees())
        })
        .collect();
    // The minimum-area box's turn puts its long side along x.
    let base_turn = -crate::fabricate::orient::min_area_rect(&hull)
        .angle
        .to_degrees();
    let mut base = vec![0.0, base_turn];
    edges.sort_by(|a, b| b.0.total_cmp(&a.0));
    base.extend(edges.iter().take(2).map(|e| e.1));
    let mut out: Vec<f64> = Vec::new();
    for b in base {
        for k in 0..4 {
            let a = (b + 90.0 * k as f64).rem_euclid(360.0);
            // Snap near-multiples of 90° so "no turn" reads 0, 90, ...
            let a = if (a / 90.0 - (a / 90.0).round()).abs() < 1e-9 {
                ((a / 90.0).round() * 90.0).rem_euclid(360.0)
            } else {
                a
            };
            let dup = out.iter().any(|&o| {
                let d = (o - a).rem_euclid(360.0);
                d < 1e-6 || d > 360.0 - 1e-6
            });
            if !dup {
                out.push(a);
            }
        }
    }
    out
}

/// The orientations `rules` allow for `outline` (centred at the origin).
fn orientations(outline: &[[f64; 2]], centred: &[[f64; 2]], rules: &Rules) -> Vec<Orient> {
    let angles = match rules.rotation {
        StockRotation::Quarter => vec![0.0, 90.0, 180.0, 270.0],
        StockRotation::Free => free_angles(outline),
    };
    let mirrors: &[bool] = if rules.allow_mirror {
        &[false, true]
    } else {
        &[false]
    };
    let mut out = Vec::new();
    for &m in mirrors {
        for &deg in &angles {
            let at = Placement {
                rotation_deg: deg,
                translate: [0.0, 0.0],
                mirrored: m,
            };
            let moved: Vec<[f64; 2]> = centred.iter().map(|&p| at.apply(p)).collect();
            out.push(Orient {
                deg,
                mirrored: m,
                rad: deg.to_radians() as f32,
                bb: bbox(&moved),
            });
        }
    }
    out
}

/// Everything the fill needs, built once per nesting.
pub struct Setup {
    pub rules: Rules,
    pub container: Container,
    /// Usable area shrunk by the safety: boxes must lie inside.
    pub inner: [f64; 4],
    /// Gap between boxes when stacking start points.
    pub step_gap: f64,
    /// jagua-rs's inflation of every part.
    pub infl: f64,
}

impl Setup {
    /// `None` when the sheet has no usable area.
    pub fn new(rules: &Rules) -> Option<Setup> {
        // A box at the usable area shrunk by `b + TOUCH_MM` puts the
        // straight sides of the inflated part TOUCH_MM inside a container of
        // the sheet shrunk by m − infl + b; the part's rounded corners reach
        // at most infl·(1 − cos 0.06) < 0.002·infl nearer, which b covers.
        let infl = inflation(rules);
        let b = wall_safety(rules);
        let [w, h] = rules.sheet;
        let shrink = rules.edge_margin - infl + b;
        let (x0, y0, x1, y1) = (shrink, shrink, w - shrink, h - shrink);
        let u = rules.usable();
        let e = b + TOUCH_MM + SIMPLIFY_MM;
        let inner = [u[0] + e, u[1] + e, u[2] - e, u[3] - e];
        if !(inner[2] > inner[0] && inner[3] > inner[1] && x1 > x0 && y1 > y0) {
            return None;
        }
        let rect = SPolygon::new(vec![
            Point(x0 as f32, y0 as f32),
            Point(x1 as f32, y0 as f32),
            Point(x1 as f32, y1 as f32),
            Point(x0 as f32, y1 as f32),
        ])
        .ok()?;
        let container = Container::new(
            OriginalShape {
                shape: rect,
                pre_transform: DTransformation::empty(),
                modify_mode: ShapeModifyMode::Deflate,
                modify_config: ShapeModifyConfig::default(),
            },
            vec![],
            cde_config(),
        )
        .ok()?;
        Some(Setup {
            rules: rules.clone(),
            container,
            inner,
            step_gap: 2.0 * (infl + SIMPLIFY_MM) + TOUCH_MM,
            infl,
        })
    }

    /// The piece for `outline` (index `idx`), or `None` when the outline
    /// cannot be handled at all (not finite, or no area).
    pub fn piece(&self, idx: usize, outline: &[[f64; 2]]) -> Option<Piece> {
        if outline.len() < 3 || outline.iter().flatten().any(|v| !v.is_finite()) {
            return None;
        }
        let b = bbox(outline);
        let centre = [0.5 * (b[0] + b[2]), 0.5 * (b[1] + b[3])];
        let centred: Vec<[f64; 2]> = outline
            .iter()
            .map(|p| [p[0] - centre[0], p[1] - centre[1]])
            .collect();
        // The collision shape is the outline simplified to within
        // SIMPLIFY_MM, inflated by that much more: it still contains the
        // outline inflated by `infl` (import cost grows fast with vertices).
        let infl = self.infl + SIMPLIFY_MM;
        let simple = simplify(&centred, SIMPLIFY_MM);
        let make = |pts: &[[f64; 2]]| -> Option<Arc<Item>> {
            let poly = SPolygon::new(
                pts.iter()
                    .map(|p| Point(p[0] as f32, p[1] as f32))
                    .collect(),
            )
            .ok()?;
            let shape = OriginalShape {
                shape: poly,
                pre_transform: DTransformation::empty(),
                modify_mode: ShapeModifyMode::Inflate,
                modify_config: ShapeModifyConfig {
                    offset: Some(infl as f32),
                    // Inflating simplification: fewer edges, never smaller.
                    simplify_tolerance: Some(0.001),
                    narrow_concavity_cutoff: None,
                },
            };
            let orient = AllowedOrientations::new(RotationRange::Continuous, vec![]).ok()?;
            Item::new(
                idx,
                idx as u64,
                shape,
                orient,
                None,
                cde_config().item_surrogate_config,
            )
            .ok()
            .map(Arc::new)
        };
        // A polygon jagua-rs refuses (e.g. self-touching) is nested as its
        // box, which contains it: still safe, only looser.
        let item = make(&simple).or_else(|| {
            let e = 0.01;
            let r = [
                [b[0] - centre[0] - e, b[1] - centre[1] - e],
                [b[2] - centre[0] + e, b[1] - centre[1] - e],
                [b[2] - centre[0] + e, b[3] - centre[1] + e],
                [b[0] - centre[0] - e, b[3] - centre[1] + e],
            ];
            make(&r)
        })?;
        Some(Piece {
            item,
            area: signed_area(outline).abs(),
            centre,
            orients: orientations(outline, &centred, &self.rules),
        })
    }
}

/// A part on a sheet: its piece, orientation and position.
#[derive(Clone, Copy, Debug)]
pub struct Spot {
    pub piece: usize,
    pub orient: usize,
    pub pos: [f64; 2],
    /// Absolute box of the placed outline.
    pub bb: [f64; 4],
}

/// One sheet being filled.
#[derive(Clone)]
pub struct SheetLayout {
    layout: Layout,
    pub spots: Vec<(Spot, PItemKey)>,
    /// Area of the parts on it (mm²).
    pub area: f64,
}

impl SheetLayout {
    pub fn new(setup: &Setup) -> SheetLayout {
        SheetLayout {
            layout: Layout::new(setup.container.clone()),
            spots: Vec::new(),
            area: 0.0,
        }
    }

    pub(crate) fn feasible(&self, setup: &Setup, piece: &Piece, o: usize, pos: [f64; 2]) -> bool {
        let b = piece.orients[o].bb;
        // Positions are rounded to f32: allow that much (jagua-rs decides).
        let [x0, y0, x1, y1] = setup.inner;
        let e = 1e-3;
        if b[0] + pos[0] < x0 - e
            || b[1] + pos[1] < y0 - e
            || b[2] + pos[0] > x1 + e
            || b[3] + pos[1] > y1 + e
        {
            return false;
        }
        let t = piece.transform(o, pos).compose();
        let cde = self.layout.cde();
        let shape = piece.item.shape_cd();
        if cde.detect_surrogate_collision(shape.surrogate(), &t, &NoFilter) {
            return false;
        }
        let moved = shape.transform_clone(&t);
        !cde.detect_poly_collision(&moved, &NoFilter)
    }

    /// Slide from the feasible `pos` along axis `k` towards the usable
    /// area's low side, by bisection.
    fn slide(&self, setup: &Setup, piece: &Piece, o: usize, pos: [f64; 2], k: usize) -> [f64; 2] {
        let low = setup.inner[k] - piece.orients[o].bb[k];
        let at = |v: f64| {
            let mut p = pos;
            p[k] = f32_round(v);
            p
        };
        if self.feasible(setup, piece, o, at(low)) {
            return at(low);
        }
        let (mut lo, mut hi) = (low, pos[k]);
        while hi - lo > SLIDE_TOL_MM {
            let mid = 0.5 * (lo + hi);
            if self.feasible(setup, piece, o, at(mid)) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        at(hi)
    }

    /// The best position for `piece` on this sheet: (cost, orientation,
    /// position), or `None` when it fits nowhere.
    pub fn best(&self, setup: &Setup, piece: &Piece) -> Option<(f64, usize, [f64; 2])> {
        if self.area + piece.area
            > (setup.inner[2] - setup.inner[0]) * (setup.inner[3] - setup.inner[1])
        {
            return None;
        }
        let g = setup.step_gap;
        let mut xs = vec![setup.inner[0]];
        let mut ys = vec![setup.inner[1]];
        for (s, _) in &self.spots {
            xs.push(s.bb[2] + g);
            ys.push(s.bb[3] + g);
        }
        let (xs, ys) = (thin(xs), thin(ys));
        let mut starts: Vec<(usize, [f64; 2])> = Vec::new();
        for o in 0..piece.orients.len() {
            let b = piece.orients[o].bb;
            for &x in &xs {
                for &y in &ys {
                    let pos = [f32_round(x - b[0]), f32_round(y - b[1])];
                    if x + (b[2] - b[0]) <= setup.inner[2] + 1e-3
                        && y + (b[3] - b[1]) <= setup.inner[3] + 1e-3
                    {
                        starts.push((o, pos));
                    }
                }
            }
        }
        let results: Vec<Option<(f64, usize, [f64; 2])>> = starts
            .par_iter()
            .map(|&(o, pos)| {
                if !self.feasible(setup, piece, o, pos) {
                    return None;
                }
                let mut p = pos;
                for _ in 0..2 {
                    p = self.slide(setup, piece, o, p, 1);
                    p = self.slide(setup, piece, o, p, 0);
                }
                let b = piece.orients[o].bb;
                Some((b[2] + p[0] + Y_WEIGHT * (b[3] + p[1]), o, p))
            })
            .collect();
        results
            .into_iter()
            .flatten()
            .fold(None, |best: Option<(f64, usize, [f64; 2])>, c| match best {
                Some(b) if b.0 <= c.0 => Some(b),
                _ => Some(c),
            })
    }

    /// Put `piece` (index `idx`) at orientation `o`, position `pos`.
    pub fn place(&mut self, idx: usize, piece: &Piece, o: usize, pos: [f64; 2]) {
        let b = piece.orients[o].bb;
        let key = self.layout.place_item(&piece.item, piece.transform(o, pos));
        let spot = Spot {
            piece: idx,
            orient: o,
            pos,
            bb: [b[0] + pos[0], b[1] + pos[1], b[2] + pos[0], b[3] + pos[1]],
        };
        self.spots.push((spot, key));
        self.area += piece.area;
    }

    /// Try to put `piece` on this sheet at its best position.
    pub fn insert(&mut self, setup: &Setup, idx: usize, piece: &Piece) -> bool {
        match self.best(setup, piece) {
            Some((_, o, pos)) => {
                self.place(idx, piece, o, pos);
                true
            }
            None => false,
        }
    }

    /// Whether jagua-rs finds no collision among the placed parts.
    pub fn collision_free(&self) -> bool {
        self.layout.is_collision_free()
    }
}

/// At most [`MAX_STARTS_PER_AXIS`] start coordinates per axis: sorted,
/// those within 1 mm of the previous merged, then evenly picked, so a
/// sheet of many small parts costs a bounded search per part.
pub const MAX_STARTS_PER_AXIS: usize = 24;

fn thin(mut v: Vec<f64>) -> Vec<f64> {
    v.sort_by(f64::total_cmp);
    v.dedup_by(|b, a| *b - *a < 1.0);
    if v.len() <= MAX_STARTS_PER_AXIS {
        return v;
    }
    let n = v.len();
    (0..MAX_STARTS_PER_AXIS)
        .map(|k| v[k * (n - 1) / (MAX_STARTS_PER_AXIS - 1)])
        .collect()
}

/// The nearest f32 (positions are exact in jagua-rs's f32 and in our f64).
fn f32_round(v: f64) -> f64 {
    v as f32 as f64
}

/// First-fit: each piece of `order` onto the first of `sheets` that takes
/// it, else onto a new sheet. Pieces that fit no empty sheet are skipped
/// (the caller has filtered them out).
pub fn first_fit(setup: &Setup, pieces: &[Piece], order: &[usize], sheets: &mut Vec<SheetLayout>) {
    for &i in order {
        let p = &pieces[i];
        if sheets.iter_mut().any(|s| s.insert(setup, i, p)) {
            continue;
        }
        let mut s = SheetLayout::new(setup);
        if s.insert(setup, i, p) {
            sheets.push(s);
        }
    }
}
