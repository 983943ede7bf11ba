//! Vertical pin holes drilled into a mold's milled surface
//! (`docs/design.md`, "Molds").
//!
//! In: a [`MoldSolid`] (mm) and holes `(x, y, diameter, depth)` in its STL
//! coordinates. Out: the solid with each hole drilled vertically (3-axis) to
//! `depth` below the surface at the hole's centre, flat-bottomed, a
//! polygon of [`PIN_SIDES`] sides; still closed, watertight and consistently
//! wound. Per hole, the top triangles near it are removed; the ring between
//! their outline and the hole's mouth (its vertices on the faceted surface)
//! is triangulated in plan view (constrained Delaunay, `spade`), then the
//! hole's wall and bottom are added.

use std::collections::HashMap;

use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation};

use crate::error::{Error, Result};
use crate::fabricate::blocks::PinHole;
use crate::fabricate::mold_stl::{MoldSolid, Solid};
use crate::fabricate::section::{odd_depth_triangles, push_facing};
use crate::fabricate::top_height::TopHeight;
use crate::Vec3;

/// Sides of a pin hole's polygon.
pub const PIN_SIDES: usize = 24;

/// `mold`'s solid with `holes` drilled into its top. Holes off the top
/// surface, too close to its edge or to each other, or reaching the base,
/// are refused (`Error::Input`, file "mold").
pub fn drill(mold: &MoldSolid, holes: &[PinHole]) -> Result<Solid> {
    let top = TopHeight::new(mold);
    let n_top = mold.top_vertices;
    let mut s = mold.solid.clone();
    let mut taken: Vec<([f64; 2], f64)> = Vec::new();
    for (k, h) in holes.iter().enumerate() {
        let what = format!("pin hole {} at ({:.1}, {:.1}) mm", k + 1, h.x, h.y);
        let r = 0.5 * h.diameter;
        if !(r > 0.0 && h.depth > 0.0) {
            return Err(refuse(format!(
                "{what}: its diameter and depth must be positive"
            )));
        }
        let reach = hole_reach(r);
        if let Some((c, _)) = taken.iter().find(|(c, q)| {
            (c[0] - h.x).hypot(c[1] - h.y) < 2.0 * (reach.max(*q)) * std::f64::consts::SQRT_2
        }) {
            return Err(refuse(format!(
                "{what} is too close to the hole at ({:.1}, {:.1}) mm",
                c[0], c[1]
            )));
        }
        taken.push(([h.x, h.y], reach));
        let h0 = top
            .at(h.x, h.y)
            .ok_or_else(|| refuse(format!("{what} is off the mold's top surface")))?;
        let zb = h0 - h.depth;
        if zb <= 0.0 {
            return Err(refuse(format!(
                "{what}: {} mm deep reaches through the base (the surface is {h0:.1} mm above it)",
                h.depth
            )));
        }
        let (kept, lp) = patch(&s, n_top, [h.x, h.y], reach).map_err(|why| {
            refuse(format!(
                "{what} is {}",
                match why {
                    Patch::Off => "off the mold's top surface",
                    Patch::Edge => "too close to the mold's edge",
                }
            ))
        })?;
        // Mouth on the faceted surface, bottom flat at `zb`.
        let mouth0 = s.vertices.len();
        for j in 0..PIN_SIDES {
            let th = std::f64::consts::TAU * j as f64 / PIN_SIDES as f64;
            let (x, y) = (h.x + r * th.cos(), h.y + r * th.sin());
            let z = top
                .at(x, y)
                .ok_or_else(|| refuse(format!("{what} is too close to the mold's edge")))?;
            if z <= zb {
                return Err(refuse(format!(
                    "{what}: the surface falls below its bottom"
                )));
            }
            s.vertices.push(Vec3::new(x, y, z));
        }
        let bottom0 = s.vertices.len();
        for j in 0..PIN_SIDES {
            let m = s.vertices[mouth0 + j];
            s.vertices.push(Vec3::new(m.x, m.y, zb));
        }
        let centre = s.vertices.len();
        s.vertices.push(Vec3::new(h.x, h.y, zb));
        // The ring between the outline and the mouth, in plan view.
        let ids: Vec<usize> = lp
            .iter()
            .copied()
            .chain(mouth0..mouth0 + PIN_SIDES)
            .collect();
        let pts: Vec<Point2<f64>> = ids
            .iter()
            .map(|&v| Point2::new(s.vertices[v].x, s.vertices[v].y))
            .collect();
        let m = lp.len();
        let mut edges: Vec<[usize; 2]> = (0..m).map(|i| [i, (i + 1) % m]).collect();
        edges.extend((0..PIN_SIDES).map(|j| [m + j, m + (j + 1) % PIN_SIDES]));
        let ring = annulus(pts, edges).map_err(|e| Error::Numerical(format!("{what}: {e}")))?;
        let mut tris = kept;
        let up = Vec3::z();
        for t in ring {
            push_facing(&s.vertices, &mut tris, t.map(|i| ids[i]), &up);
        }
        let axis = Vec3::new(h.x, h.y, 0.0);
        for j in 0..PIN_SIDES {
            let k = (j + 1) % PIN_SIDES;
            let mid = 0.5 * (s.vertices[mouth0 + j] + s.vertices[bottom0 + k]);
            let mut inward = axis - mid;
            inward.z = 0.0;
            push_facing(
                &s.vertices,
                &mut tris,
                [mouth0 + j, mouth0 + k, bottom0 + k],
                &inward,
            );
            push_facing(
                &s.vertices,
                &mut tris,
                [mouth0 + j, bottom0 + k, bottom0 + j],
                &inward,
            );
            push_facing(
                &s.vertices,
                &mut tris,
                [centre, bottom0 + j, bottom0 + k],
                &up,
            );
        }
        s.triangles = tris;
    }
    // The removed patches' inner vertices are no longer used.
    Ok(crate::fabricate::blocks::compact(s))
}

fn refuse(msg: String) -> Error {
    Error::input("mold", msg)
}

/// Triangles between the first closed polyline of `edges` and the second
/// one inside it (odd nesting depth from the outside, found by flood fill
/// across the constraint edges).
fn annulus(
    pts: Vec<Point2<f64>>,
    edges: Vec<[usize; 2]>,
) -> std::result::Result<Vec<[usize; 3]>, String> {
    let n = pts.len();
    let mut conflict = false;
    let cdt: ConstrainedDelaunayTriangulation<Point2<f64>> =
        ConstrainedDelaunayTriangulation::try_bulk_load_cdt(pts, edges, |_| conflict = true)
            .map_err(|e| format!("plan-view triangulation failed: {e}"))?;
    if conflict || cdt.num_vertices() != n {
        return Err("the hole's mouth meets the surface's triangulation".into());
    }
    Ok(odd_depth_triangles(&cdt))
}

/// Why no hole fits at a point ([`patch`]).
enum Patch {
    Off,
    Edge,
}

/// The hole's patch at `c` (mm): the top triangles whose plan-view box meets
/// the square of half-side `reach` around it are removed. Returns the
/// triangles kept and the patch's outline, which must lie on the top surface,
/// not on its rim (every outline vertex keeps a top triangle outside).
fn patch(
    s: &Solid,
    n_top: usize,
    c: [f64; 2],
    reach: f64,
) -> std::result::Result<(Vec<[usize; 3]>, Vec<usize>), Patch> {
    let near = |t: &[usize; 3]| {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for &v in t {
            let p = s.vertices[v];
            lo = [lo[0].min(p.x), lo[1].min(p.y)];
            hi = [hi[0].max(p.x), hi[1].max(p.y)];
        }
        lo[0] <= c[0] + reach
            && hi[0] >= c[0] - reach
            && lo[1] <= c[1] + reach
            && hi[1] >= c[1] - reach
    };
    let (gone, kept): (Vec<[usize; 3]>, Vec<[usize; 3]>) = s
        .triangles
        .iter()
        .partition(|t| t.iter().all(|&v| v < n_top) && near(t));
    if gone.is_empty() {
        return Err(Patch::Off);
    }
    // The outline of the removed patch: its edges without a reverse.
    let mut directed: HashMap<(usize, usize), ()> = HashMap::new();
    for t in &gone {
        for e in 0..3 {
            directed.insert((t[e], t[(e + 1) % 3]), ());
        }
    }
    let mut next: HashMap<usize, usize> = HashMap::new();
    let mut first = None;
    for t in &gone {
        for e in 0..3 {
            let (a, b) = (t[e], t[(e + 1) % 3]);
            if !directed.contains_key(&(b, a)) {
                next.insert(a, b);
                first.get_or_insert(a);
            }
        }
    }
    let Some(start) = first else {
        return Err(Patch::Edge);
    };
    let mut lp = vec![start];
    let mut v = next[&start];
    while v != start && lp.len() <= next.len() {
        lp.push(v);
        v = *next.get(&v).ok_or(Patch::Edge)?;
    }
    if lp.len() != next.len() {
        return Err(Patch::Edge);
    }
    let mut touched = vec![false; s.vertices.len()];
    for t in kept.iter().filter(|t| t.iter().all(|&v| v < n_top)) {
        for &v in t {
            touched[v] = true;
        }
    }
    if lp.iter().any(|&v| !touched[v]) {
        return Err(Patch::Edge);
    }
    Ok((kept, lp))
}

/// Whether [`drill`] can drill a hole of `diameter` at `(x, y)` (mm) into
/// `mold`'s top: the test the hole layout asks before it picks a spot.
pub fn drillable(mold: &MoldSolid, x: f64, y: f64, diameter: f64) -> bool {
    let r = 0.5 * diameter;
    patch(&mold.solid, mold.top_vertices, [x, y], hole_reach(r)).is_ok()
}

/// Half-side of the square of top triangles a hole of radius `r` replaces.
fn hole_reach(r: f64) -> f64 {
    r + 0.25 * r + 0.5
}
