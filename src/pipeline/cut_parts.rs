//! Every panel's blank as a [`Part`]: what `cut/<panel>.dxf` draws and what
//! the nesting places (`docs/design.md`, "Fabrication outputs").
//!
//! In: per panel its blank in the flattening's frame (mm): the outline to
//! cut, the trim line (curved panels), the drill holes and the boundary
//! loop of its grid; its flat grid and on-mold grid with the placed mold
//! (for the side that faces the mold); the panels across its boundary
//! edges; ids, material and thickness. Out: the [`Part`] in its own frame
//! and the motion flattening frame → part frame ([`Placement`]).
//!
//! - Side: the part is drawn as seen from the side away from its mold (the
//!   mold's outward normal), so the face one reads lies up on the mold; a
//!   flattening seen from the other side is mirrored.
//! - Orientation: [`orientation`] (minimum-area rectangle along X, lower-left
//!   corner at the origin), the same for flat and curved parts.
//! - Loops: no segment shorter than [`MIN_SEGMENT_MM`], `CUT` counter-clockwise.
//! - Labels: [`crate::fabricate::labels`], inside the trim line (flat parts:
//!   the outline), clear of the holes.
//!
//! Neighbours: a boundary edge of panel A lies on panel B when its midpoint
//! is within a quarter of the shorter of the two edges from B's boundary,
//! the matching rule of [`crate::report::seams`], tried against the panels
//! that module found to share a seam with A.

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::fabricate::dxf::DrillHole;
use crate::fabricate::labels::{self, EdgeRun};
use crate::fabricate::orient::{clean_loop, counter_clockwise, orientation, MIN_SEGMENT_MM};
use crate::fabricate::part::{bbox, signed_area, Part, Placement};
use crate::mesh::Grid;
use crate::molds::PlacedMold;
use crate::report::seams::Seams;
use crate::Vec3;

/// Line of the block on a curved part: the face one reads is up.
pub const SIDE_UP_CURVED: &str = "UP - MOLD SIDE DOWN";
/// The same on a flat part (its mold is the table).
pub const SIDE_UP_FLAT: &str = "THIS SIDE UP";

/// One panel's blank, in the flattening's frame (mm).
pub struct Blank<'a> {
    pub panel_id: &'a str,
    pub mold_id: &'a str,
    pub outline: Vec<[f64; 2]>,
    /// The trim line inside the blank (curved panels).
    pub trim: Option<Vec<[f64; 2]>>,
    pub drill: Vec<DrillHole>,
    /// The grid's boundary loop in this frame, and the grid's size.
    pub boundary: Vec<[f64; 2]>,
    pub rows: usize,
    pub cols: usize,
    /// Per boundary loop edge `t` (from loop vertex `t` to `t+1`), the id of
    /// the panel across it.
    pub across: Vec<Option<String>>,
    /// Whether this frame shows the part from its mold's side.
    pub mirrored: bool,
    pub curved: bool,
    /// "material" (may be empty) and the panel thickness (mm).
    pub material: Option<&'a str>,
    pub thickness_mm: f64,
}

/// Whether the flat grid `flat` (z = 0, same indexing as `on_mold`), seen
/// from +z, shows the on-mold panel from its mold's side (the mold's
/// normal, at the panel's centroid, points away from the mold).
pub fn shows_mold_side(flat: &Grid, on_mold: &Grid, mold: &PlacedMold) -> bool {
    let (mut turn, mut normal) = (0.0, Vec3::zeros());
    for f in on_mold.faces() {
        let (p, q) = (&flat.pts, &on_mold.pts);
        turn += (p[f[2]] - p[f[0]]).cross(&(p[f[3]] - p[f[1]])).z;
        normal += (q[f[2]] - q[f[0]]).cross(&(q[f[3]] - q[f[1]]));
    }
    let n = on_mold.pts.len() as f64;
    let c = on_mold.pts.iter().fold(Vec3::zeros(), |s, p| s + p) / n;
    let out = mold.closest(&c).normal;
    turn * normal.dot(&out) < 0.0
}

/// The panels across every boundary loop edge of every panel (`designs`:
/// the panels in one frame; `seams`: which pairs share a seam).
pub fn across_edges(designs: &[Grid], seams: &Seams) -> Vec<Vec<Option<usize>>> {
    let loops: Vec<Vec<Vec3>> = designs
        .iter()
        .map(|g| g.boundary_loop().iter().map(|&k| g.pts[k]).collect())
        .collect();
    let mut near: Vec<Vec<usize>> = vec![Vec::new(); designs.len()];
    for s in &seams.seams {
        near[s.a].push(s.b);
        near[s.b].push(s.a);
    }
    (0..designs.len())
        .into_par_iter()
        .map(|a| {
            let la = &loops[a];
            let m = la.len();
            (0..m)
                .map(|t| {
                    let (p, q) = (la[t], la[(t + 1) % m]);
                    let mid = (p + q) * 0.5;
                    let l = (q - p).norm();
                    let mut best: Option<(f64, usize)> = None;
                    for &b in &near[a] {
                        let lb = &loops[b];
                        let n = lb.len();
                        for s in 0..n {
                            let (u, v) = (lb[s], lb[(s + 1) % n]);
                            let d = crate::report::seams::segment_distance(&mid, &u, &v);
                            if d <= 0.25 * l.min((v - u).norm())
                                && best.is_none_or(|(bd, _)| d < bd)
                            {
                                best = Some((d, b));
                            }
                        }
                    }
                    best.map(|(_, b)| b)
                })
                .collect()
        })
        .collect()
}

/// The side (0..4: along i = 0, j = cols−1, i = rows−1, j = 0) of boundary
/// loop edge `t`.
fn side_of(t: usize, rows: usize, cols: usize) -> usize {
    let ends = [cols - 1, cols - 1 + rows - 1, 2 * (cols - 1) + rows - 1];
    ends.iter().position(|&e| t < e).unwrap_or(3)
}

/// A closed polygon approximating a circle (the side-up mark).
fn ring(c: [f64; 2], r: f64, n: usize) -> Vec<[f64; 2]> {
    (0..n)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / n as f64;
            [c[0] + r * a.cos(), c[1] + r * a.sin()]
        })
        .collect()
}

/// The part of a blank and the motion flattening frame → part frame.
pub fn build_part(b: &Blank) -> Result<(Part, Placement)> {
    let at = orientation(&b.outline, b.mirrored);
    let moved = |pts: &[[f64; 2]]| -> Vec<[f64; 2]> { pts.iter().map(|&p| at.apply(p)).collect() };
    let bad = |what: &str| {
        Error::Numerical(format!(
            "panel {}: its {what} has fewer than 3 points {MIN_SEGMENT_MM} mm apart",
            b.panel_id
        ))
    };
    let outline = counter_clockwise(
        clean_loop(&moved(&b.outline), MIN_SEGMENT_MM).ok_or_else(|| bad("cut outline"))?,
    );
    let trim = match &b.trim {
        Some(t) => Some(counter_clockwise(
            clean_loop(&moved(t), MIN_SEGMENT_MM).ok_or_else(|| bad("trim line"))?,
        )),
        None => None,
    };
    let drill: Vec<DrillHole> = b
        .drill
        .iter()
        .map(|h| DrillHole {
            at: at.apply(h.at),
            diameter: h.diameter,
        })
        .collect();

    // Edge runs: consecutive boundary edges on one side with one neighbour.
    let boundary = moved(&b.boundary);
    let reversed = signed_area(&boundary) < 0.0;
    let m = boundary.len();
    let mut runs: Vec<EdgeRun> = Vec::new();
    let mut t = 0;
    while t < m.min(b.across.len()) {
        let Some(id) = &b.across[t] else {
            t += 1;
            continue;
        };
        let side = side_of(t, b.rows, b.cols);
        let mut end = t + 1;
        while end < m.min(b.across.len())
            && b.across[end].as_ref() == Some(id)
            && side_of(end, b.rows, b.cols) == side
        {
            end += 1;
        }
        let mut path: Vec<[f64; 2]> = (t..=end).map(|k| boundary[k % m]).collect();
        if reversed {
            path.reverse();
        }
        runs.push(EdgeRun {
            path,
            value: id.clone(),
        });
        t = end;
    }

    // Heights from the part's size: 1/50 of its short side, 3 to 60 mm.
    let [x0, y0, x1, y1] = bbox(&outline);
    let short = (x1 - x0).min(y1 - y0);
    let height = (short / 50.0).clamp(labels::MIN_HEIGHT_MM, 60.0);
    let edge_height = (0.75 * height).max(labels::MIN_HEIGHT_MM);
    let thickness = match b.material.filter(|m| !m.is_empty()) {
        Some(m) => format!("{m}, {} mm", b.thickness_mm),
        None => format!("{} mm", b.thickness_mm),
    };
    let lines = vec![
        format!("{} / {}", b.panel_id, b.mold_id),
        thickness,
        if b.curved {
            SIDE_UP_CURVED
        } else {
            SIDE_UP_FLAT
        }
        .to_string(),
    ];
    let region = trim.as_deref().unwrap_or(&outline);
    let placed = labels::place(region, &drill, &lines, &runs, height, edge_height);
    let mut marks: Vec<(Vec<[f64; 2]>, bool)> = Vec::new();
    if let Some(t) = &trim {
        marks.push((t.clone(), true));
    }
    if let Some((c, r)) = placed.side_mark {
        // A circle with a dot: the conventional "towards the viewer" sign.
        marks.push((ring(c, r, 24), true));
        marks.push((ring(c, 0.2 * r, 8), true));
    }
    Ok((
        Part {
            panel_id: b.panel_id.to_string(),
            mold_id: b.mold_id.to_string(),
            outline,
            drill,
            marks,
            labels: placed.labels,
        },
        at,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fabricate::labels::label_corners;
    use crate::fabricate::pins::point_in_polygon;

    #[test]
    fn a_turned_mirrored_blank_becomes_a_clean_upright_part() {
        // A 2000 × 1000 blank turned by 30°, seen from the mold's side, a
        // micrometre segment in its outline.
        let (s, c) = (30f64.to_radians().sin(), 30f64.to_radians().cos());
        let turn = |p: [f64; 2]| [c * p[0] - s * p[1] + 500.0, s * p[0] + c * p[1] - 80.0];
        let outline: Vec<[f64; 2]> = [
            [0.0, 0.0],
            [1e-3, 0.0],
            [2000.0, 0.0],
            [2000.0, 1000.0],
            [0.0, 1000.0],
        ]
        .map(turn)
        .to_vec();
        let trim: Vec<[f64; 2]> = [[30.0, 30.0], [1970.0, 30.0], [1970.0, 970.0], [30.0, 970.0]]
            .map(turn)
            .to_vec();
        let blank = Blank {
            panel_id: "R02C02",
            mold_id: "S1",
            outline,
            trim: Some(trim.clone()),
            drill: vec![DrillHole {
                at: turn([15.0, 500.0]),
                diameter: 8.0,
            }],
            boundary: trim,
            rows: 2,
            cols: 2,
            across: vec![Some("R01C02".into()), None, Some("R03C02".into()), None],
            mirrored: true,
            curved: true,
            material: Some("birch ply"),
            thickness_mm: 18.0,
        };
        let (part, at) = build_part(&blank).unwrap();
        assert!(at.mirrored);
        assert_eq!(part.outline.len(), 4);
        assert!(signed_area(&part.outline) > 0.0);
        let (lo, hi) = part.outline.iter().fold(
            ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]),
            |(lo, hi), p| {
                (
                    [lo[0].min(p[0]), lo[1].min(p[1])],
                    [hi[0].max(p[0]), hi[1].max(p[1])],
                )
            },
        );
        assert!(lo[0].abs() < 1e-9 && lo[1].abs() < 1e-9);
        assert!((hi[0] - 2000.0).abs() < 1e-6 && (hi[1] - 1000.0).abs() < 1e-6);
        let values: Vec<&str> = part.labels.iter().map(|l| l.value.as_str()).collect();
        assert_eq!(
            values,
            [
                "R02C02 / S1",
                "birch ply, 18 mm",
                SIDE_UP_CURVED,
                "R01C02",
                "R03C02"
            ]
        );
        let trim = &part.marks[0].0;
        for l in &part.labels {
            assert!((l.height - 20.0).abs() < 1e-9 || (l.height - 15.0).abs() < 1e-9);
            for k in label_corners(l) {
                assert!(point_in_polygon(&k, trim), "{l:?}");
            }
        }
        // Trim line, side-up circle and its dot.
        assert_eq!(part.marks.len(), 3);
    }
}
