//! DXF cut files and mold layout sheets (`docs/design.md`, "Fabrication outputs").
//!
//! In: plain polylines in millimetres (a closed 2-D blank outline, an optional
//! 3-D trim polyline in mold coordinates, an optional 2-D trim line inside the
//! blank) and the panel / mold ids. Out: an ASCII DXF file.
//!
//! Layers: `CUT` (the blank outline, closed LWPOLYLINE), `LABEL` (TEXT
//! "panel-id / mold-id"), `TRIM` (the trim line on the mold as a closed 3-D
//! POLYLINE; in a layout sheet the trim outlines of every panel of a mold),
//! `TRIM_FLAT` (the trim line drawn inside the blank).
//!
//! Traps of the `dxf` crate handled here: `Drawing::new()` writes R12, where
//! LWPOLYLINE is silently dropped, so the version is set to R2000; units are
//! set to millimetres (`$INSUNITS` = 4, metric); `$EXTMIN`/`$EXTMAX` are set
//! from the geometry; the crate stamps the current time and random GUIDs into
//! the header, which we replace by fixed values (GUIDs derived from the file's
//! ids) so the same input gives the same bytes.

use std::path::Path;

use ::dxf::entities::{Entity, EntityType, LwPolyline, Polyline, Text, Vertex};
use ::dxf::enums::{AcadVersion, DrawingUnits, Units};
use ::dxf::tables::Layer;
use ::dxf::{Color, Drawing, LwPolylineVertex, Point};
use chrono::{Local, TimeZone, Utc};
use sha2::{Digest, Sha256};

use crate::error::{Error, Result};

/// Layer of the blank outline.
pub const LAYER_CUT: &str = "CUT";
/// Layer of the labels.
pub const LAYER_LABEL: &str = "LABEL";
/// Layer of the trim line on the mold (3-D) and of layout outlines.
pub const LAYER_TRIM: &str = "TRIM";
/// Layer of the trim line drawn inside the blank.
pub const LAYER_TRIM_FLAT: &str = "TRIM_FLAT";

/// One panel's cut file, all lengths in millimetres.
#[derive(Clone, Debug, PartialEq)]
pub struct CutFile {
    pub panel_id: String,
    pub mold_id: String,
    /// The blank outline, closed (the first point is not repeated).
    pub outline: Vec<[f64; 2]>,
    /// The trim line on the mold, closed, in mold coordinates.
    pub trim_3d: Option<Vec<[f64; 3]>>,
    /// The trim line inside the blank (the flattened panel boundary), closed.
    pub trim_2d: Option<Vec<[f64; 2]>>,
}

/// Write a panel's cut file.
pub fn write_cut_dxf(path: &Path, cut: &CutFile) -> Result<()> {
    write_bytes(path, &cut_dxf_bytes(cut)?)
}

/// Write a mold's layout sheet: every panel's trim outline (in mold
/// coordinates, seen from above) on layer `TRIM`, each labelled with its id.
pub fn write_layout_dxf(
    path: &Path,
    mold_id: &str,
    panels: &[(String, Vec<[f64; 2]>)],
) -> Result<()> {
    write_bytes(path, &layout_dxf_bytes(mold_id, panels)?)
}

/// The bytes [`write_cut_dxf`] writes.
pub fn cut_dxf_bytes(cut: &CutFile) -> Result<Vec<u8>> {
    let what = format!("cut outline of panel {}", cut.panel_id);
    let outline = closed_loop(&cut.outline, &what)?;
    let mut sheet = Sheet::new(&format!("cut/{}/{}", cut.panel_id, cut.mold_id));
    sheet.polyline_2d(&outline, LAYER_CUT);
    if let Some(t) = &cut.trim_2d {
        let t = closed_loop(t, &format!("flat trim line of panel {}", cut.panel_id))?;
        sheet.polyline_2d(&t, LAYER_TRIM_FLAT);
    }
    if let Some(t) = &cut.trim_3d {
        let t = closed_loop(t, &format!("3-D trim line of panel {}", cut.panel_id))?;
        sheet.polyline_3d(&t, LAYER_TRIM);
    }
    sheet.label(&outline, &format!("{} / {}", cut.panel_id, cut.mold_id));
    sheet.bytes()
}

/// The bytes [`write_layout_dxf`] writes.
pub fn layout_dxf_bytes(mold_id: &str, panels: &[(String, Vec<[f64; 2]>)]) -> Result<Vec<u8>> {
    let mut sheet = Sheet::new(&format!("layout/{mold_id}"));
    for (id, outline) in panels {
        let outline = closed_loop(
            outline,
            &format!("layout outline of panel {id} on mold {mold_id}"),
        )?;
        sheet.polyline_2d(&outline, LAYER_TRIM);
        sheet.label(&outline, id);
    }
    sheet.bytes()
}

fn write_bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    std::fs::write(path, bytes).map_err(|source| Error::Output {
        path: path.to_path_buf(),
        source,
    })
}

/// A closed loop without a repeated last point; refuses short or non-finite input
/// (an internal failure: the pipeline produced a bad polyline).
pub(super) fn closed_loop<const D: usize>(pts: &[[f64; D]], what: &str) -> Result<Vec<[f64; D]>> {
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

/// A drawing being filled, with the running extents of its geometry.
pub(super) struct Sheet {
    drawing: Drawing,
    lo: [f64; 3],
    hi: [f64; 3],
}

impl Sheet {
    pub(super) fn new(identity: &str) -> Sheet {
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
        for (name, color) in [
            (LAYER_CUT, 1u8),
            (LAYER_LABEL, 7),
            (LAYER_TRIM, 5),
            (LAYER_TRIM_FLAT, 3),
        ] {
            d.add_layer(Layer {
                name: name.to_string(),
                color: Color::from_index(color),
                ..Default::default()
            });
        }
        Sheet {
            drawing: d,
            lo: [f64::INFINITY; 3],
            hi: [f64::NEG_INFINITY; 3],
        }
    }

    fn extend(&mut self, p: [f64; 3]) {
        for ((lo, hi), v) in self.lo.iter_mut().zip(self.hi.iter_mut()).zip(p) {
            *lo = lo.min(v);
            *hi = hi.max(v);
        }
    }

    fn add(&mut self, specific: EntityType, layer: &str) {
        let mut e = Entity::new(specific);
        e.common.layer = layer.to_string();
        self.drawing.add_entity(e);
    }

    pub(super) fn polyline_2d(&mut self, pts: &[[f64; 2]], layer: &str) {
        let mut lw = LwPolyline::default();
        lw.set_is_closed(true);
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

    /// A layer of its own (for drawings beyond the cut files').
    pub(super) fn layer(&mut self, name: &str, color: u8) {
        self.drawing.add_layer(Layer {
            name: name.to_string(),
            color: Color::from_index(color),
            ..Default::default()
        });
    }

    pub(super) fn circle(&mut self, centre: [f64; 2], radius: f64, layer: &str) {
        self.extend([centre[0] - radius, centre[1] - radius, 0.0]);
        self.extend([centre[0] + radius, centre[1] + radius, 0.0]);
        let c = ::dxf::entities::Circle::new(Point::new(centre[0], centre[1], 0.0), radius);
        self.add(EntityType::Circle(c), layer);
    }

    fn polyline_3d(&mut self, pts: &[[f64; 3]], layer: &str) {
        let mut pl = Polyline::default();
        pl.set_is_3d_polyline(true);
        pl.set_is_closed(true);
        for p in pts {
            self.extend(*p);
            pl.add_vertex(&mut self.drawing, Vertex::new(Point::new(p[0], p[1], p[2])));
        }
        self.add(EntityType::Polyline(pl), layer);
    }

    /// A text label centred (approximately) at the outline's area centroid,
    /// sized to the outline.
    pub(super) fn label(&mut self, outline: &[[f64; 2]], value: &str) {
        let (c, w, h) = centroid_and_size(outline);
        let height = (0.06 * w.min(h)).clamp(1.0, 100.0);
        // TEXT with left justification; shift by an estimated half width
        // (0.6 · height per character) to centre it.
        let half = 0.3 * height * value.chars().count() as f64;
        let at = [c[0] - half, c[1] - 0.5 * height];
        self.extend([at[0], at[1], 0.0]);
        self.extend([at[0] + 2.0 * half, at[1] + height, 0.0]);
        let t = Text {
            location: Point::new(at[0], at[1], 0.0),
            text_height: height,
            value: value.to_string(),
            ..Default::default()
        };
        self.add(EntityType::Text(t), LAYER_LABEL);
    }

    pub(super) fn bytes(mut self) -> Result<Vec<u8>> {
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
        Ok(buf)
    }
}

/// A GUID that is a function of the file's identity (not random).
fn guid(kind: &str, identity: &str) -> uuid::Uuid {
    let d = Sha256::digest(format!("isopanel/{kind}/{identity}").as_bytes());
    let mut b = [0u8; 16];
    b.copy_from_slice(&d[..16]);
    uuid::Builder::from_random_bytes(b).into_uuid()
}

/// Area centroid (vertex mean for degenerate polygons) and bounding-box size.
fn centroid_and_size(pts: &[[f64; 2]]) -> ([f64; 2], f64, f64) {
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

    fn square() -> CutFile {
        CutFile {
            panel_id: "R01C01".into(),
            mold_id: "F".into(),
            outline: vec![[0.0, 0.0], [100.0, 0.0], [100.0, 50.0], [0.0, 50.0]],
            trim_3d: Some(vec![[0.0, 0.0, 1.0], [100.0, 0.0, 2.0], [100.0, 50.0, 3.0]]),
            trim_2d: None,
        }
    }

    #[test]
    fn header_units_version_extents() {
        let b = String::from_utf8(cut_dxf_bytes(&square()).unwrap()).unwrap();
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
        let ext_max = value_after("$EXTMAX");
        assert_eq!(ext_max[1].parse::<f64>().unwrap(), 100.0);
        assert_eq!(ext_max[5].parse::<f64>().unwrap(), 3.0);
        assert!(b.contains("LWPOLYLINE"));
        assert!(b.contains("R01C01 / F"));
    }

    #[test]
    fn same_input_same_bytes() {
        let a = cut_dxf_bytes(&square()).unwrap();
        let b = cut_dxf_bytes(&square()).unwrap();
        assert_eq!(a, b);
        let other = CutFile {
            panel_id: "R01C02".into(),
            ..square()
        };
        assert_ne!(a, cut_dxf_bytes(&other).unwrap());
    }

    #[test]
    fn refuses_short_or_nan_outlines() {
        let mut c = square();
        c.outline = vec![[0.0, 0.0], [1.0, 0.0], [0.0, 0.0]];
        assert!(cut_dxf_bytes(&c).is_err());
        c.outline = vec![[0.0, 0.0], [1.0, f64::NAN], [0.0, 1.0]];
        let e = cut_dxf_bytes(&c).unwrap_err().to_string();
        assert!(e.contains("R01C01") && e.contains("point 1"), "{e}");
    }
}
