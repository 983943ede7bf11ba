//! The locating-pin stage: mold holes and blank holes for every curved mold
//! (`docs/design.md`, "Fabrication outputs"; the geometry is in
//! [`crate::fabricate::pins`]).
//!
//! In: per panel of a mold its on-mold panel `M'` (model units), its
//! flattened blank (mm, same grid indexing), its placed mold and its map
//! model → STL ([`ModelToSolid`]); the mold solid; `[fabrication]`. Out: a
//! [`MoldPins`]: the mold's holes in STL mm (x, y, the milled surface's
//! height z, diameter, depth, the panels using it) and per panel its two
//! holes and where they lie on the blank.
//!
//! A mold hole at STL (x, y) is carried to a blank as follows: the point of
//! the panel's mold surface above (x, y) (found by moving along the surface's
//! tangent plane and projecting back onto the mold, a few steps), taken back
//! to model coordinates, is mapped onto the blank by the inverse of the
//! flattening → on-mold map, extended past the panel by the nearest face's
//! affine map ([`blank_point`]). Its error is the extension's sag (the mold
//! point's distance from that face's plane) and spread (the difference to
//! the second nearest face's extension), both reported.

use nalgebra::Matrix3;

use crate::config::Fabrication;
use crate::error;
use crate::fabricate::dxf::{setup_dxf_bytes, DrillHole, SetupSheet};
use crate::fabricate::mold_stl::MoldSolid;
use crate::fabricate::pins::{
    blank_point, choose_holes, convex_hull, distance_to_polygon, point_in_polygon, HoleLayout,
    TRIM_CLEARANCE,
};
use crate::fabricate::top_height::TopHeight;
use crate::mesh::Grid;
use crate::molds::PlacedMold;
use crate::pipeline::mold_solids::ModelToSolid;
use crate::Vec3;

/// A hole drilled vertically into a mold solid (STL mm).
#[derive(Clone, Debug, PartialEq)]
pub struct MoldHole {
    /// "H1", "H2", … along the mold's long axis.
    pub id: String,
    pub x: f64,
    pub y: f64,
    /// Height of the milled surface at (x, y): the hole's mouth.
    pub z: f64,
    pub diameter: f64,
    pub depth: f64,
    /// Ids of the panels whose pins go into it.
    pub panels: Vec<String>,
}

/// One panel's two pins.
#[derive(Clone, Debug, PartialEq)]
pub struct PanelPins {
    /// Indices into [`MoldPins::holes`].
    pub holes: [usize; 2],
    /// The matching blank holes (mm, in the blank's flat coordinates).
    pub blank: [[f64; 2]; 2],
    /// The tangent-plane extension's sag and spread at the two holes (mm).
    pub sag_mm: f64,
    pub spread_mm: f64,
}

/// The pins of one mold.
#[derive(Clone, Debug, PartialEq)]
pub struct MoldPins {
    pub holes: Vec<MoldHole>,
    /// The milled surface's outline seen from above (convex hull, STL mm).
    pub footprint: Vec<[f64; 2]>,
    /// Per panel, in the order given: its pins, or why it has none.
    pub panels: Vec<Result<PanelPins, String>>,
}

/// One panel of the mold, as the stage needs it.
pub struct PinPanel<'a> {
    pub id: &'a str,
    pub on_mold: &'a Grid,
    /// The flattened blank (mm), if the panel could be flattened.
    pub flat: Option<&'a Grid>,
    pub mold: &'a PlacedMold,
    pub to_solid: &'a ModelToSolid,
    /// Panels of one group sit on the same part of the mold and share its
    /// holes: the whole mold is one group, except a band of a surface of
    /// revolution, where each panel row is one (its rows lie one above the
    /// other along the meridian, and shared holes would need long tabs).
    pub group: usize,
}

/// The holes to drill into the mold's milled top.
pub fn drill_list(p: &MoldPins) -> Vec<crate::fabricate::blocks::PinHole> {
    p.holes
        .iter()
        .map(|h| crate::fabricate::blocks::PinHole {
            x: h.x,
            y: h.y,
            diameter: h.diameter,
            depth: h.depth,
        })
        .collect()
}

/// The pins of a mold solid and its panels.
pub fn mold_pins(panels: &[PinPanel], solid: &MoldSolid, fab: &Fabrication) -> MoldPins {
    let d = fab.pin_diameter_mm;
    let top: Vec<[f64; 2]> = solid.solid.vertices[..solid.top_vertices]
        .iter()
        .map(|v| [v.x, v.y])
        .collect();
    let footprint = convex_hull(&top);
    let trims: Vec<Vec<[f64; 2]>> = panels
        .iter()
        .map(|p| {
            p.on_mold
                .boundary_loop()
                .iter()
                .map(|&k| {
                    let q = p.to_solid.apply(&p.on_mold.pts[k]);
                    [q.x, q.y]
                })
                .collect()
        })
        .collect();

    // The milled surface's point under each hole, from the STL's top facets:
    // the walk onto each panel's mold starts there (a hole may lie far from
    // a panel on a long band).
    let top = TopHeight::new(solid);
    let under_xy = |p: [f64; 2]| top.at(p[0], p[1]).map(|z| Vec3::new(p[0], p[1], z));
    // On the milled surface: the point and eight around it at the edge
    // clearance lie on top facets.
    // The drill's own test last: near the rim the top facets are large, and
    // a spot clear of the edge can still need a patch reaching it.
    let on_surface = |p: [f64; 2], r: f64| {
        under_xy(p).is_some()
            && (0..8).all(|k| {
                let a = k as f64 * std::f64::consts::FRAC_PI_4;
                under_xy([p[0] + r * a.cos(), p[1] + r * a.sin()]).is_some()
            })
            && crate::fabricate::drill::drillable(solid, p[0], p[1], d)
    };
    let layout = grouped_holes(panels, &trims, &footprint, &on_surface, d);
    let under: Vec<Option<Vec3>> = layout.holes.iter().map(|h| under_xy(*h)).collect();
    let mut holes: Vec<MoldHole> = layout
        .holes
        .iter()
        .enumerate()
        .map(|(k, h)| MoldHole {
            id: format!("H{}", k + 1),
            x: h[0],
            y: h[1],
            z: f64::NAN,
            diameter: d,
            depth: fab.pin_depth_mm,
            panels: Vec::new(),
        })
        .collect();
    let half = 0.5 * fab.panel_thickness_mm;
    let per_panel: Vec<Result<PanelPins, String>> = panels
        .iter()
        .zip(&layout.panels)
        .map(|(p, pick)| {
            let pick = pick.clone()?;
            let flat = p.flat.ok_or_else(|| {
                "the panel has no flattened blank to carry its pin holes to".to_string()
            })?;
            let affine = Affine::of(p.to_solid);
            let mut blank = [[0.0; 2]; 2];
            let (mut sag, mut spread) = (0.0f64, 0.0f64);
            for (slot, &h) in pick.iter().enumerate() {
                let target = [holes[h].x, holes[h].y];
                let (s_model, n_model, s_stl, n_stl) = surface_above(target, under[h], p, &affine)
                    .ok_or_else(|| {
                        format!("the mold surface above hole {} was not found", holes[h].id)
                    })?;
                if holes[h].z.is_nan() {
                    // The milled surface lies half a thickness below the
                    // panel's mid-surface along the normal; vertically that
                    // is half / n_z (locally parallel surfaces).
                    holes[h].z = s_stl.z - half / n_stl.z;
                }
                let b = blank_point(flat, p.on_mold, &s_model, &n_model);
                blank[slot] = b.at;
                sag = sag.max(b.sag * affine.scale);
                spread = spread.max(b.spread);
            }
            Ok(PanelPins {
                holes: pick,
                blank,
                sag_mm: sag,
                spread_mm: spread,
            })
        })
        .collect();
    for (p, pins) in panels.iter().zip(&per_panel) {
        if let Ok(pins) = pins {
            for &h in &pins.holes {
                holes[h].panels.push(p.id.to_string());
            }
        }
    }
    // A hole no panel could be carried to is not drilled.
    let keep: Vec<bool> = holes.iter().map(|h| !h.panels.is_empty()).collect();
    if keep.iter().all(|&k| k) {
        return MoldPins {
            holes,
            footprint,
            panels: per_panel,
        };
    }
    let mut renumber = vec![usize::MAX; holes.len()];
    let mut kept = Vec::new();
    for (k, h) in holes.into_iter().enumerate() {
        if keep[k] {
            renumber[k] = kept.len();
            kept.push(MoldHole {
                id: format!("H{}", kept.len() + 1),
                ..h
            });
        }
    }
    let per_panel = per_panel
        .into_iter()
        .map(|r| {
            r.map(|p| PanelPins {
                holes: [renumber[p.holes[0]], renumber[p.holes[1]]],
                ..p
            })
        })
        .collect();
    MoldPins {
        holes: kept,
        footprint,
        panels: per_panel,
    }
}

/// The holes of each group of panels ([`PinPanel::group`]) chosen on its
/// own — on the milled surface clear of the other groups' panels by the
/// trim clearance — then put together; the whole mold's shared choice when
/// there is one group, or when a group finds no place for its holes.
fn grouped_holes(
    panels: &[PinPanel],
    trims: &[Vec<[f64; 2]>],
    footprint: &[[f64; 2]],
    on_surface: &dyn Fn([f64; 2], f64) -> bool,
    d: f64,
) -> HoleLayout {
    let mut groups: Vec<usize> = panels.iter().map(|p| p.group).collect();
    groups.sort_unstable();
    groups.dedup();
    let shared = || choose_holes(trims, footprint, on_surface, d);
    if groups.len() < 2 {
        return shared();
    }
    let mut holes: Vec<[f64; 2]> = Vec::new();
    let mut picks: Vec<Result<[usize; 2], String>> = vec![Err(String::new()); panels.len()];
    for g in groups {
        let members: Vec<usize> = (0..panels.len())
            .filter(|&k| panels[k].group == g)
            .collect();
        let own: Vec<Vec<[f64; 2]>> = members.iter().map(|&k| trims[k].clone()).collect();
        let clear = TRIM_CLEARANCE * d;
        let others: Vec<&Vec<[f64; 2]>> = (0..panels.len())
            .filter(|&k| panels[k].group != g)
            .map(|k| &trims[k])
            .collect();
        let free = |p: [f64; 2], r: f64| {
            on_surface(p, r)
                && others
                    .iter()
                    .all(|t| !point_in_polygon(&p, t) && distance_to_polygon(&p, t) >= clear)
        };
        let l = choose_holes(&own, footprint, &free, d);
        if l.panels.iter().any(|p| p.is_err()) {
            return shared();
        }
        let base = holes.len();
        holes.extend(&l.holes);
        for (&k, pick) in members.iter().zip(l.panels) {
            picks[k] = pick.map(|[a, b]| [a + base, b + base]);
        }
    }
    HoleLayout {
        holes,
        panels: picks,
    }
}

/// `ModelToSolid` as x ↦ A x + b (a rotation times the mm scale).
struct Affine {
    a: Matrix3<f64>,
    a_inv: Matrix3<f64>,
    b: Vec3,
    scale: f64,
}

impl Affine {
    fn of(t: &ModelToSolid) -> Affine {
        let b = t.apply(&Vec3::zeros());
        let a = Matrix3::from_columns(&[
            t.apply(&Vec3::x()) - b,
            t.apply(&Vec3::y()) - b,
            t.apply(&Vec3::z()) - b,
        ]);
        let scale = a.column(0).norm();
        // A is scale · rotation: its inverse is Aᵀ / scale².
        let a_inv = a.transpose() / (scale * scale);
        Affine { a, a_inv, b, scale }
    }
    fn to_model(&self, q: &Vec3) -> Vec3 {
        self.a_inv * (q - self.b)
    }
}

/// The point of a panel's mold surface whose STL (x, y) is `target`: model
/// point and normal, STL point and the upward STL normal. Starts from the
/// milled surface's point under the target (if the STL has one) or the
/// panel's boundary vertex nearest to it, and walks in the tangent plane.
fn surface_above(
    target: [f64; 2],
    milled: Option<Vec3>,
    p: &PinPanel,
    t: &Affine,
) -> Option<(Vec3, Vec3, Vec3, Vec3)> {
    let nearest = p
        .on_mold
        .boundary_loop()
        .into_iter()
        .map(|k| p.on_mold.pts[k])
        .min_by(|a, b| {
            let d = |q: &Vec3| {
                let s = t.a * q + t.b;
                (s.x - target[0]).powi(2) + (s.y - target[1]).powi(2)
            };
            d(a).total_cmp(&d(b))
        })?;
    let mut s = milled.map(|q| t.to_model(&q)).unwrap_or(nearest);
    // Steps of at most `STEP` mm keep the tangent-plane walk on the mold
    // over long distances (a hole far along a band).
    const STEP: f64 = 250.0;
    for _ in 0..400 {
        let foot = p.mold.closest(&s);
        let q = t.a * foot.point + t.b;
        let mut n_model = foot.normal.normalize();
        let mut n = (t.a * n_model).normalize();
        if n.z < 0.0 {
            n = -n;
            n_model = -n_model;
        }
        if n.z < 1e-3 {
            return None;
        }
        let (mut dx, mut dy) = (target[0] - q.x, target[1] - q.y);
        let len = dx.hypot(dy);
        // 1 nm: the pseudosphere's closest point is exact to ~1e-12 of its
        // scale (tens of metres), so a tighter stop may never be reached.
        if len < 1e-6 {
            return Some((foot.point, n_model, q, n));
        }
        if len > STEP {
            dx *= STEP / len;
            dy *= STEP / len;
        }
        let dz = -(n.x * dx + n.y * dy) / n.z;
        s = t.to_model(&(q + Vec3::new(dx, dy, dz)));
    }
    None
}

/// Where panel `k` of a mold finds its pins: the blank holes (for the cut
/// file's `DRILL` layer, in the flattening's frame) and the mold holes it uses (for its setup sheet).
pub fn panel_holes(
    pins: &MoldPins,
    k: usize,
) -> Option<(Vec<DrillHole>, Vec<(String, DrillHole)>)> {
    let p = pins.panels.get(k)?.as_ref().ok()?;
    let blank = p
        .blank
        .iter()
        .zip(p.holes)
        .map(|(&at, h)| DrillHole {
            at,
            diameter: pins.holes[h].diameter,
        })
        .collect();
    let mold = p
        .holes
        .iter()
        .map(|&h| {
            let m = &pins.holes[h];
            (
                m.id.clone(),
                DrillHole {
                    at: [m.x, m.y],
                    diameter: m.diameter,
                },
            )
        })
        .collect();
    Some((blank, mold))
}

/// `molds/<mold>/holes.csv`: one row per mold hole, STL mm to the µm.
pub fn holes_csv(pins: &MoldPins) -> String {
    let mut s = String::from("hole,x_mm,y_mm,z_mm,diameter_mm,depth_mm,panels\n");
    for h in &pins.holes {
        s.push_str(&format!(
            "{},{:.3},{:.3},{:.3},{},{},{}\n",
            h.id,
            h.x,
            h.y,
            h.z,
            h.diameter,
            h.depth,
            h.panels.join(";")
        ));
    }
    s
}

/// `molds/<mold>/setup/<panel>.dxf`.
pub fn setup_path(mold: &str, panel: &str) -> String {
    format!("molds/{mold}/setup/{panel}.dxf")
}

/// `molds/<mold>/holes.csv`.
pub fn holes_path(mold: &str) -> String {
    format!("molds/{mold}/holes.csv")
}

/// A panel's setup sheet: its trim outline seen from above on the mold
/// (STL mm), the same trim line in 3-D, the mold's footprint and the holes
/// it uses.
pub fn setup_sheet(
    mold_id: &str,
    panel_id: &str,
    trim: &[[f64; 2]],
    trim_3d: Option<&[[f64; 3]]>,
    pins: &MoldPins,
    k: usize,
) -> error::Result<Vec<u8>> {
    let holes = panel_holes(pins, k).map(|(_, m)| m).unwrap_or_default();
    setup_dxf_bytes(&SetupSheet {
        panel_id: panel_id.to_string(),
        mold_id: mold_id.to_string(),
        trim: trim.to_vec(),
        trim_3d: trim_3d.map(|t| t.to_vec()),
        mold_outline: pins.footprint.clone(),
        holes,
    })
}
