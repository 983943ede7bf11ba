//! DXF cut files and mold setup sheets (`docs/design.md`, "Fabrication outputs").
//!
//! In: a [`Part`] (a blank in its own frame: outline, drill holes, marks,
//! labels), or a setup sheet (a panel's trim outline on its mold seen from
//! above, the 3-D trim line, the mold footprint, the holes), mm. Out: an
//! ASCII DXF file.
//!
//! Cut files hold the layers `CUT` (the outline, one closed LWPOLYLINE,
//! counter-clockwise), `DRILL` (pin holes, CIRCLE of the hole's diameter),
//! `MARK` (the trim line and the side-up mark: not for cutting) and `LABEL`
//! (TEXT) only, all inside the part's outline. Setup sheets add `TRIM` (the
//! panel's trim outline seen from above), `TRIM_3D` (the trim line on the
//! mold as a closed 3-D POLYLINE in the solid's STL coordinates) and
//! `OUTLINE` (the mold footprint).
//!
//! Traps of the `dxf` crate handled here: `Drawing::new()` writes R12, where
//! LWPOLYLINE is silently dropped, so the version is set to R2000; units are
//! set to millimetres (`$INSUNITS` = 4, metric); `$EXTMIN`/`$EXTMAX` are set
//! from the geometry; the crate stamps the current time and random GUIDs into
//! the header, which we replace by fixed values (GUIDs derived from the file's
//! ids) so the same input gives the same bytes; it writes the TABLE heads
//! without a handle (group 5) and owner (group 330), which readers repair on
//! load (ezdxf's audit: "invalid table head handle", once per table), so
//! [`Sheet::bytes`] gives each head a fresh handle past the crate's and moves
//! `$HANDSEED` on.

use std::path::Path;

use ::dxf::entities::{Circle, Entity, EntityType, Line, LwPolyline, Polyline, Text, Vertex};
use ::dxf::enums::{AcadVersion, DrawingUnits, Units};
use ::dxf::tables::Layer;
use ::dxf::{Color, Drawing, LwPolylineVertex, Point};
use chrono::{Local, TimeZone, Utc};
use sha2::{Digest, Sha256};

use super::part::{Part, Placement};
use crate::error::{Error, Result};

/// Layer of the blank outline.
pub const LAYER_CUT: &str = "CUT";
/// Layer of the labels.
pub const LAYER_LABEL: &str = "LABEL";
/// Layer of a setup sheet's trim outline (seen from above).
pub const LAYER_TRIM: &str = "TRIM";
/// Layer of a setup sheet's trim line on the mold (3-D, STL coordinates).
pub const LAYER_TRIM_3D: &str = "TRIM_3D";
/// Layer of pin holes (blank: drilled through; setup sheet: the mold's holes).
pub const LAYER_DRILL: &str = "DRILL";
/// Layer of a setup sheet's mold outline (the solid's footprint).
pub const LAYER_OUTLINE: &str = "OUTLINE";

/// A round hole seen from above (mm).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DrillHole {
    pub at: [f64; 2],
    pub diameter: f64,
}

/// One panel's setup sheet on its mold, in mold (STL) coordinates seen from
/// above, mm.
#[derive(Clone, Debug, PartialEq)]
pub struct SetupSheet {
    pub panel_id: String,
    pub mold_id: String,
    /// The panel's trim outline, closed.
    pub trim: Vec<[f64; 2]>,
    /// The same trim line on the mold in 3-D (STL mm), closed, if known.
    pub trim_3d: Option<Vec<[f64; 3]>>,
    /// The mold solid's footprint, closed.
    pub mold_outline: Vec<[f64; 2]>,
    /// The mold holes this panel's pins go into, with their ids.
    pub holes: Vec<(String, DrillHole)>,
}

/// Write a part's cut file.
pub fn write_part_dxf(path: &Path, part: &Part) -> Result<()> {
    write_bytes(path, &part_dxf_bytes(part)?)
}

/// Write a panel's setup sheet.
pub fn write_setup_dxf(path: &Path, sheet: &SetupSheet) -> Result<()> {
    write_bytes(path, &setup_dxf_bytes(sheet)?)
}

/// The bytes of a part's cut file: the part drawn with
/// [`Placement::IDENTITY`] on layers `CUT`, `DRILL`, `MARK`, `LABEL`.
/// Refuses (an internal failure) an outline or mark that is not a finite
/// loop, or a hole that is not a finite round hole.
pub fn part_dxf_bytes(part: &Part) -> Result<Vec<u8>> {
    let who = format!("panel {}", part.panel_id);
    let outline = closed_loop(&part.outline, &format!("cut outline of {who}"))?;
    if outline.len() != part.outline.len() {
        return Err(Error::Numerical(format!(
            "cut outline of {who}: its last point repeats the first"
        )));
    }
    for (pts, closed) in &part.marks {
        if *closed {
            closed_loop(pts, &format!("a closed mark of {who}"))?;
        } else if let Some(k) = pts.iter().position(|p| p.iter().any(|c| !c.is_finite())) {
            return Err(Error::Numerical(format!(
                "a mark of {who}: point {k} is not finite"
            )));
        }
    }
    for h in &part.drill {
        hole(h, &format!("a pin hole of {who}"))?;
    }
    for l in &part.labels {
        if !(l.at.iter().all(|v| v.is_finite()) && l.height > 0.0 && l.rotation_deg.is_finite()) {
            return Err(Error::Numerical(format!(
                "label {:?} of {who} is not a finite text",
                l.value
            )));
        }
    }
    let mut sheet = Sheet::new(&format!("cut/{}/{}", part.panel_id, part.mold_id));
    part.draw(&mut sheet, &Placement::IDENTITY);
    sheet.bytes()
}

/// The bytes [`write_setup_dxf`] writes: the mold outline (`OUTLINE`), the
/// panel's trim line on the mold (`TRIM_3D`, if given), its trim outline
/// seen from above (`TRIM`) labelled "panel / mold" at its centroid, and
/// each hole (`DRILL`: its circle and a centre cross) labelled with its id
/// beside it, on the side away from the panel.
pub fn setup_dxf_bytes(s: &SetupSheet) -> Result<Vec<u8>> {
    let who = format!("panel {} on mold {}", s.panel_id, s.mold_id);
    let trim = closed_loop(&s.trim, &format!("setup trim outline of {who}"))?;
    let outline = closed_loop(&s.mold_outline, &format!("mold outline of {who}"))?;
    let mut sheet = Sheet::new(&format!("setup/{}/{}", s.mold_id, s.panel_id));
    sheet.layer(LAYER_TRIM, 5);
    sheet.layer(LAYER_TRIM_3D, 3);
    sheet.layer(LAYER_OUTLINE, 8);
    sheet.polyline_2d(&outline, LAYER_OUTLINE);
    sheet.polyline_2d(&trim, LAYER_TRIM);
    if let Some(t) = &s.trim_3d {
        let t = closed_loop(t, &format!("3-D trim line of {who}"))?;
        sheet.polyline_3d(&t, LAYER_TRIM_3D);
    }
    let (c, _, _) = centroid_and_size(&trim);
    sheet.label(&trim, &format!("{} / {}", s.panel_id, s.mold_id));
    for (id, h) in &s.holes {
        hole(h, &format!("hole {id} of {who}"))?;
        let r = 0.5 * h.diameter;
        sheet.circle(h.at, r, LAYER_DRILL);
        // A cross through the centre, for setting out the hole.
        let arm = 1.5 * h.diameter;
        sheet.line(
            [h.at[0] - arm, h.at[1]],
            [h.at[0] + arm, h.at[1]],
            LAYER_DRILL,
        );
        sheet.line(
            [h.at[0], h.at[1] - arm],
            [h.at[0], h.at[1] + arm],
            LAYER_DRILL,
        );
        let height = 2.0 * h.diameter;
        let width = text_width(id, height);
        let x = if h.at[0] >= c[0] {
            h.at[0] + 1.5 * r
        } else {
            h.at[0] - 1.5 * r - width
        };
        sheet.text([x, h.at[1] - 0.5 * height], height, id, LAYER_LABEL);
    }
    sheet.bytes()
}

/// Estimated width of a left-justified TEXT: 0.75 · height per character,
/// a little over the standard font's advance (ezdxf measures 0.69 for
/// "R01C01 / S1"), so boxes and extents err on the large side.
pub(crate) fn text_width(value: &str, height: f64) -> f64 {
    0.75 * height * value.chars().count() as f64
}

fn hole(h: &DrillHole, what: &str) -> Result<()> {
    if h.at.iter().chain([&h.diameter]).all(|v| v.is_finite()) && h.diameter > 0.0 {
        Ok(())
    } else {
        Err(Error::Numerical(format!(
            "{what}: centre {:?}, diameter {} is not a finite round hole",
            h.at, h.diameter
        )))
    }
}

fn write_bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    std::fs::write(path, bytes).map_err(|source| Error::Output {
        path: path.to_path_buf(),
        source,
    })
}

/// A closed loop without a repeated last point; refuses short or non-finite input
/// (an internal failure: the pipeline produced a bad polyline).
pub(crate) fn closed_loop<const D: usize>(pts: &[[f64; D]], what: &str) -> Result<Vec<[f64; D]>> {
    let mut v = pts.to_vec();
    if v.len() > 1 && v.first() == v.last() {
        v.pop();
    }
    if v.len() < 3 {
        return Err(Error::Numerical(format!(
            "{what}: {} points, a closed outline needs at least 3",
            v.len()
        )));
    }
    if let Some(k) = v.iter().position(|p| p.iter().any(|c| !c.is_finite())) {
        return Err(Error::Numerical(format!("{what}: point {k} is not finite")));
    }
    Ok(v)
}

/// A drawing being filled, with the running extents of its geometry: the
/// small API every DXF of the crate is drawn with (2-D / 3-D closed
/// polylines, circles, lines and texts on named layers).
pub(crate) struct Sheet {
    drawing: Drawing,
    layers: Vec<String>,
    lo: [f64; 3],
    hi: [f64; 3],
}

impl Sheet {
    /// An empty R2000 drawing in mm with a part's layers (`CUT`, `DRILL`,
    /// `MARK`, `LABEL`; other drawings declare theirs); `identity`
    /// (e.g. "cut/R01C01/S1") seeds its fixed GUIDs.
    pub(crate) fn new(identity: &str) -> Sheet {
        let mut d = Drawing::new();
        let h = &mut d.header;
        h.version = AcadVersion::R2000;
        h.default_drawing_units = Units::Millimeters;
        h.drawing_units = DrawingUnits::Metric;
        // Fixed dates: the DXF epoch (1900-01-01) plus a fixed number of days,
        // computed in the same time zone the crate subtracts, so the written
        // Julian date does not depend on the machine's time zone.
        let epoch_local = Local
            .with_ymd_and_hms(1900, 1, 1, 0, 0, 0)
            .earliest()
            .expect("1900-01-01 exists in every time zone");
        let epoch_utc = Utc.with_ymd_and_hms(1900, 1, 1, 0, 0, 0).unwrap();
        let age = chrono::Duration::days(46_022); // 2026-01-01
        h.creation_date = epoch_local + age;
        h.update_date = epoch_local + age;
        h.creation_date_universal = epoch_utc + age;
        h.update_date_universal = epoch_utc + age;
        h.fingerprint_guid = guid("fingerprint", identity);
        h.version_guid = guid("version", identity);
        let mut sheet = Sheet {
            drawing: d,
            layers: Vec::new(),
            lo: [f64::INFINITY; 3],
            hi: [f64::NEG_INFINITY; 3],
        };
        for (name, color) in [
            (LAYER_CUT, 1u8),
            (LAYER_DRILL, 6),
            (super::part::LAYER_MARK, 4),
            (LAYER_LABEL, 7),
        ] {
            sheet.layer(name, color);
        }
        sheet
    }

    /// Declare a layer with an ACI colour (a no-op if it exists).
    pub(crate) fn layer(&mut self, name: &str, color: u8) {
        if self.layers.iter().any(|l| l == name) {
            return;
        }
        self.layers.push(name.to_string());
        self.drawing.add_layer(Layer {
            name: name.to_string(),
            color: Color::from_index(color),
            ..Default::default()
        });
    }

    fn extend(&mut self, p: [f64; 3]) {
        for ((lo, hi), v) in self.lo.iter_mut().zip(self.hi.iter_mut()).zip(p) {
            *lo = lo.min(v);
            *hi = hi.max(v);
        }
    }

    fn add(&mut self, specific: EntityType, layer: &str) {
        self.layer(layer, 7);
        let mut e = Entity::new(specific);
        e.common.layer = layer.to_string();
        self.drawing.add_entity(e);
    }

    /// A closed 2-D polyline (LWPOLYLINE); the first point is not repeated.
    pub(crate) fn polyline_2d(&mut self, pts: &[[f64; 2]], layer: &str) {
        self.polyline_open_or_closed(pts, true, layer);
    }

    /// A 2-D polyline (LWPOLYLINE), closed or open.
    pub(crate) fn polyline_open_or_closed(&mut self, pts: &[[f64; 2]], closed: bool, layer: &str) {
        let mut lw = LwPolyline::default();
        lw.set_is_closed(closed);
        for p in pts {
            self.extend([p[0], p[1], 0.0]);
            lw.vertices.push(LwPolylineVertex {
                x: p[0],
                y: p[1],
                ..Default::default()
            });
        }
        self.add(EntityType::LwPolyline(lw), layer);
    }

    /// A closed 3-D POLYLINE; the first point is not repeated.
    pub(crate) fn polyline_3d(&mut self, pts: &[[f64; 3]], layer: &str) {
        let mut pl = Polyline::default();
        pl.set_is_3d_polyline(true);
        pl.set_is_closed(true);
        for p in pts {
            self.extend(*p);
            pl.add_vertex(&mut self.drawing, Vertex::new(Point::new(p[0], p[1], p[2])));
        }
        self.add(EntityType::Polyline(pl), layer);
    }

    /// A circle in the drawing plane.
    pub(crate) fn circle(&mut self, centre: [f64; 2], radius: f64, layer: &str) {
        self.extend([centre[0] - radius, centre[1] - radius, 0.0]);
        self.extend([centre[0] + radius, centre[1] + radius, 0.0]);
        let c = Circle::new(Point::new(centre[0], centre[1], 0.0), radius);
        self.add(EntityType::Circle(c), layer);
    }

    /// A line segment in the drawing plane.
    pub(crate) fn line(&mut self, a: [f64; 2], b: [f64; 2], layer: &str) {
        self.extend([a[0], a[1], 0.0]);
        self.extend([b[0], b[1], 0.0]);
        let l = Line::new(Point::new(a[0], a[1], 0.0), Point::new(b[0], b[1], 0.0));
        self.add(EntityType::Line(l), layer);
    }

    /// A left-justified TEXT whose lower left corner is `at`; its box is
    /// estimated by [`text_width`] for the extents.
    pub(crate) fn text(&mut self, at: [f64; 2], height: f64, value: &str, layer: &str) {
        self.extend([at[0], at[1], 0.0]);
        self.extend([at[0] + text_width(value, height), at[1] + height, 0.0]);
        let t = Text {
            location: Point::new(at[0], at[1], 0.0),
            text_height: height,
            value: value.to_string(),
            ..Default::default()
        };
        self.add(EntityType::Text(t), layer);
    }

    /// A left-justified TEXT from `at` (its lower left corner) along the
    /// direction `rotation_deg`; the extents take its rotated box.
    pub(crate) fn text_rotated(
        &mut self,
        at: [f64; 2],
        height: f64,
        rotation_deg: f64,
        value: &str,
        layer: &str,
    ) {
        let (s, c) = rotation_deg.to_radians().sin_cos();
        let w = text_width(value, height);
        for (u, v) in [(0.0, 0.0), (w, 0.0), (w, height), (0.0, height)] {
            self.extend([at[0] + c * u - s * v, at[1] + s * u + c * v, 0.0]);
        }
        let t = Text {
            location: Point::new(at[0], at[1], 0.0),
            text_height: height,
            rotation: rotation_deg,
            value: value.to_string(),
            ..Default::default()
        };
        self.add(EntityType::Text(t), layer);
    }

    /// A text label on `LABEL` centred (approximately) at the outline's area
    /// centroid, sized to the outline.
    pub(crate) fn label(&mut self, outline: &[[f64; 2]], value: &str) {
        let (c, w, h) = centroid_and_size(outline);
        let height = (0.06 * w.min(h)).clamp(1.0, 100.0);
        let half = 0.5 * text_width(value, height);
        self.text(
            [c[0] - half, c[1] - 0.5 * height],
            height,
            value,
            LAYER_LABEL,
        );
    }

    /// The DXF bytes, with the extents set and the table heads given handles.
    pub(crate) fn bytes(mut self) -> Result<Vec<u8>> {
        if self.lo[0].is_finite() {
            let h = &mut self.drawing.header;
            h.minimum_drawing_extents = Point::new(self.lo[0], self.lo[1], self.lo[2]);
            h.maximum_drawing_extents = Point::new(self.hi[0], self.hi[1], self.hi[2]);
            h.minimum_drawing_limits = Point::new(self.lo[0], self.lo[1], 0.0);
            h.maximum_drawing_limits = Point::new(self.hi[0], self.hi[1], 0.0);
        }
        let mut buf = Vec::new();
        self.drawing
            .save(&mut buf)
            .map_err(|e| Error::Numerical(format!("DXF serialization failed: {e}")))?;
        table_head_handles(&buf)
    }
}

/// Give every `0 TABLE / 2 <name>` head the handle (5) and owner (330 = 0)
/// the crate leaves out, numbered from `$HANDSEED` on, and move `$HANDSEED`
/// past them.
fn table_head_handles(buf: &[u8]) -> Result<Vec<u8>> {
    let bad = |why: &str| Error::Numerical(format!("DXF post-processing: {why}"));
    let text = std::str::from_utf8(buf).map_err(|_| bad("the writer's output is not UTF-8"))?;
    let eol = if text.contains("\r\n") { "\r\n" } else { "\n" };
    let lines: Vec<&str> = text.split(eol).collect();
    let n_pairs = lines.len() / 2;
    let pair = |k: usize| (lines[2 * k].trim(), lines[2 * k + 1]);
    let seed_at = (0..n_pairs)
        .find(|&k| pair(k) == ("9", "$HANDSEED"))
        .map(|k| k + 1)
        .ok_or_else(|| bad("no $HANDSEED"))?;
    let mut seed = u64::from_str_radix(pair(seed_at).1.trim(), 16)
        .map_err(|_| bad("$HANDSEED is not hexadecimal"))?;
    let mut out: Vec<String> = Vec::with_capacity(lines.len() + 32);
    let mut seed_line = 0;
    let mut k = 0;
    while k < n_pairs {
        let (code, value) = pair(k);
        out.push(lines[2 * k].to_string());
        out.push(value.to_string());
        if k == seed_at {
            seed_line = out.len() - 1;
        }
        if (code, value) == ("0", "TABLE") && k + 1 < n_pairs && pair(k + 1).0 == "2" {
            out.push(lines[2 * (k + 1)].to_string());
            out.push(pair(k + 1).1.to_string());
            let has_handle = k + 2 < n_pairs && pair(k + 2).0 == "5";
            if !has_handle {
                out.push("  5".into());
                out.push(format!("{seed:X}"));
                out.push("330".into());
                out.push("0".into());
                seed += 1;
            }
            k += 2;
            continue;
        }
        k += 1;
    }
    out[seed_line] = format!("{seed:X}");
    // What followed the last full pair (the final line break).
    out.extend(lines[2 * n_pairs..].iter().map(|s| s.to_string()));
    Ok(out.join(eol).into_bytes())
}

/// A GUID that is a function of the file's identity (not random).
fn guid(kind: &str, identity: &str) -> uuid::Uuid {
    let d = Sha256::digest(format!("isopanel/{kind}/{identity}").as_bytes());
    let mut b = [0u8; 16];
    b.copy_from_slice(&d[..16]);
    uuid::Builder::from_random_bytes(b).into_uuid()
}

/// Area centroid (vertex mean for degenerate polygons) and bounding-box size.
pub(crate) fn centroid_and_size(pts: &[[f64; 2]]) -> ([f64; 2], f64, f64) {
    let (mut a, mut cx, mut cy) = (0.0, 0.0, 0.0);
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for (k, p) in pts.iter().enumerate() {
        let q = pts[(k + 1) % pts.len()];
        let cross = p[0] * q[1] - q[0] * p[1];
        a += cross;
        cx += (p[0] + q[0]) * cross;
        cy += (p[1] + q[1]) * cross;
        for d in 0..2 {
            lo[d] = lo[d].min(p[d]);
            hi[d] = hi[d].max(p[d]);
        }
    }
    let c = if a.abs() > 1e-12 * (hi[0] - lo[0]).max(hi[1] - lo[1]).powi(2) {
        [cx / (3.0 * a), cy / (3.0 * a)]
    } else {
        let n = pts.len() as f64;
        [
            pts.iter().map(|p| p[0]).sum::<f64>() / n,
            pts.iter().map(|p| p[1]).sum::<f64>() / n,
        ]
    };
    (c, hi[0] - lo[0], hi[1] - lo[1])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> Part {
        Part {
            panel_id: "R01C01".into(),
            mold_id: "F".into(),
            outline: vec![[0.0, 0.0], [100.0, 0.0], [100.0, 50.0], [0.0, 50.0]],
            drill: vec![DrillHole {
                at: [10.0, 25.0],
                diameter: 8.0,
            }],
            marks: vec![(
                vec![[20.0, 10.0], [80.0, 10.0], [80.0, 40.0], [20.0, 40.0]],
                true,
            )],
            labels: vec![crate::fabricate::part::Label {
                at: [30.0, 20.0],
                height: 5.0,
                rotation_deg: 0.0,
                value: "R01C01 / F".into(),
            }],
        }
    }

    /// Every TABLE head carries a handle and an owner; handles are unique and
    /// below `$HANDSEED` (what ezdxf's audit checks on load).
    #[test]
    fn table_heads_have_handles() {
        let b = String::from_utf8(part_dxf_bytes(&square()).unwrap()).unwrap();
        let lines: Vec<&str> = b.split("\r\n").collect();
        let pairs: Vec<(&str, &str)> = lines.chunks_exact(2).map(|c| (c[0].trim(), c[1])).collect();
        let mut heads = 0;
        for k in 0..pairs.len() - 3 {
            if pairs[k] == ("0", "TABLE") {
                heads += 1;
                assert_eq!(
                    pairs[k + 2].0,
                    "5",
                    "table {} has no handle",
                    pairs[k + 1].1
                );
                assert_eq!(pairs[k + 3], ("330", "0"));
            }
        }
        assert!(heads >= 7, "{heads} tables");
        let k = pairs.iter().position(|p| *p == ("9", "$HANDSEED")).unwrap();
        // $HANDSEED's own value is written with group 5 too.
        let handles: Vec<u64> = pairs
            .iter()
            .enumerate()
            .filter(|&(j, p)| p.0 == "5" && j != k + 1)
            .map(|(_, p)| u64::from_str_radix(p.1, 16).unwrap())
            .collect();
        let mut sorted = handles.clone();
        sorted.sort();
        sorted.dedup();
        assert_eq!(sorted.len(), handles.len(), "duplicate handles");
        let seed = u64::from_str_radix(pairs[k + 1].1, 16).unwrap();
        assert!(sorted.last().unwrap() < &seed, "{seed:X}");
        assert!(b.contains("CIRCLE") && b.contains("DRILL"));
        // A cut file declares the part's layers only.
        let layers: Vec<&str> = (0..pairs.len())
            .filter(|&k| pairs[k] == ("0", "LAYER"))
            .filter_map(|k| pairs[k..].iter().find(|p| p.0 == "2").map(|p| p.1.trim()))
            .collect();
        assert_eq!(layers, ["0", "CUT", "DRILL", "MARK", "LABEL"], "{layers:?}");
    }

    #[test]
    fn header_units_version_extents() {
        let b = String::from_utf8(part_dxf_bytes(&square()).unwrap()).unwrap();
        let value_after = |var: &str| -> Vec<String> {
            let lines: Vec<&str> = b.lines().map(|l| l.trim()).collect();
            let k = lines
                .iter()
                .position(|l| *l == var)
                .unwrap_or_else(|| panic!("{var} missing"));
            lines[k + 1..k + 7].iter().map(|s| s.to_string()).collect()
        };
        assert_eq!(value_after("$ACADVER")[1], "AC1015");
        assert_eq!(value_after("$INSUNITS")[1], "4");
        // The extents are the part's outline: everything lies inside it.
        let ext_min = value_after("$EXTMIN");
        let ext_max = value_after("$EXTMAX");
        assert_eq!(ext_min[1].parse::<f64>().unwrap(), 0.0);
        assert_eq!(ext_min[3].parse::<f64>().unwrap(), 0.0);
        assert_eq!(ext_max[1].parse::<f64>().unwrap(), 100.0);
        assert_eq!(ext_max[3].parse::<f64>().unwrap(), 50.0);
        assert_eq!(ext_max[5].parse::<f64>().unwrap(), 0.0);
        assert!(b.contains("LWPOLYLINE"));
        assert!(b.contains("R01C01 / F"));
    }

    #[test]
    fn same_input_same_bytes() {
        let a = part_dxf_bytes(&square()).unwrap();
        let b = part_dxf_bytes(&square()).unwrap();
        assert_eq!(a, b);
        let other = Part {
            panel_id: "R01C02".into(),
            ..square()
        };
        assert_ne!(a, part_dxf_bytes(&other).unwrap());
    }

    #[test]
    fn refuses_short_or_nan_outlines() {
        let mut c = square();
        c.outline = vec![[0.0, 0.0], [1.0, 0.0], [0.0, 0.0]];
        assert!(part_dxf_bytes(&c).is_err());
        c.outline = vec![[0.0, 0.0], [1.0, f64::NAN], [0.0, 1.0]];
        let e = part_dxf_bytes(&c).unwrap_err().to_string();
        assert!(e.contains("R01C01") && e.contains("point 1"), "{e}");
        let mut c = square();
        c.drill[0].diameter = 0.0;
        assert!(part_dxf_bytes(&c).is_err());
    }
}
