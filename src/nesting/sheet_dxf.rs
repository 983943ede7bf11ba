//! One nested stock sheet as a DXF file (`sheets/sheet-NNN.dxf`).
//!
//! In: the sheet's index, the [`Part`]s on it with their placements, and
//! the stock [`Rules`]. Out: DXF bytes: each part drawn by [`Part::draw`]
//! under its placement (layers `CUT`, `DRILL`, `MARK`, `LABEL`, as in its
//! cut file), and the sheet's border on its own layer `SHEET`, so a CAM
//! program that cuts `CUT` never cuts the border.

use super::Rules;
use crate::error::Result;
use crate::fabricate::dxf::Sheet;
use crate::fabricate::part::{Part, Placement};

/// Layer of the sheet's border (not for cutting).
pub const LAYER_SHEET: &str = "SHEET";

/// The file name of sheet `index` (0-based): `sheet-001.dxf` for index 0.
/// [`super::json::NestingJson`] numbers sheets the same way (1-based).
pub fn sheet_file_name(index: usize) -> String {
    format!("sheet-{:03}.dxf", index + 1)
}

/// The DXF bytes of sheet `index` (0-based) holding `parts`.
pub fn sheet_dxf_bytes(
    index: usize,
    parts: &[(&Part, Placement)],
    rules: &Rules,
) -> Result<Vec<u8>> {
    let mut sheet = Sheet::new(&format!("sheets/{}", sheet_file_name(index)));
    sheet.layer(LAYER_SHEET, 8);
    let [w, h] = rules.sheet;
    sheet.polyline_2d(&[[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]], LAYER_SHEET);
    for (part, at) in parts {
        part.draw(&mut sheet, at);
    }
    sheet.bytes()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::StockRotation;

    #[test]
    fn a_sheet_holds_its_border_and_each_part_on_cut() {
        let part = Part {
            panel_id: "R01C01".into(),
            mold_id: "S1".into(),
            outline: vec![[0.0, 0.0], [100.0, 0.0], [100.0, 50.0], [0.0, 50.0]],
            drill: Vec::new(),
            marks: Vec::new(),
            labels: Vec::new(),
        };
        let rules = Rules {
            sheet: [3000.0, 1500.0],
            gap: 5.2,
            edge_margin: 10.0,
            rotation: StockRotation::Quarter,
            allow_mirror: false,
            effort: 0,
        };
        let at = Placement {
            rotation_deg: 90.0,
            translate: [500.0, 20.0],
            mirrored: false,
        };
        let bytes =
            sheet_dxf_bytes(0, &[(&part, at), (&part, Placement::IDENTITY)], &rules).unwrap();
        let text = String::from_utf8(bytes.clone()).unwrap();
        // (group code, value) pairs; count LWPOLYLINEs per layer.
        let lines: Vec<&str> = text.lines().map(|l| l.trim()).collect();
        let pairs: Vec<(&str, &str)> = lines.chunks(2).map(|c| (c[0], c[1])).collect();
        let lw = |layer: &str| {
            let mut n = 0;
            for (k, &(code, value)) in pairs.iter().enumerate() {
                if code == "0" && value == "LWPOLYLINE" {
                    let on = pairs[k + 1..]
                        .iter()
                        .take_while(|p| p.0 != "0")
                        .any(|p| p.0 == "8" && p.1 == layer);
                    n += on as usize;
                }
            }
            n
        };
        assert_eq!(lw("SHEET"), 1);
        assert_eq!(lw("CUT"), 2);
        assert_eq!(sheet_file_name(11), "sheet-012.dxf");
        // Same input, same bytes.
        assert_eq!(
            bytes,
            sheet_dxf_bytes(0, &[(&part, at), (&part, Placement::IDENTITY)], &rules).unwrap()
        );
    }
}
