//! `sheets/nesting.json`: where every nested part went.
//!
//! In: the panels' ids (in the order of the nested outlines) and the
//! [`Nesting`]. Out: `{"sheets": N, "parts": [{"panel", "sheet",
//! "rotation_deg", "translate_mm": [x, y], "mirrored"}]}`, where p′ = R·S·p + t
//! maps the part's `cut/` coordinates onto its sheet (S mirrors y when
//! `mirrored`, which only `allow_mirror` permits). `sheet` is 1-based, the
//! number in the sheet's file name (`sheet-001.dxf` is sheet 1). A part that
//! fits no sheet is not listed (its panel fails `fits_sheet`).

use super::Nesting;
use serde::{Deserialize, Serialize};

/// The whole file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NestingJson {
    pub sheets: usize,
    pub parts: Vec<NestedPart>,
}

/// One placed part.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NestedPart {
    pub panel: String,
    /// 1-based, as in `sheet-NNN.dxf`.
    pub sheet: usize,
    pub rotation_deg: f64,
    pub translate_mm: [f64; 2],
    pub mirrored: bool,
}

impl NestingJson {
    /// The file's content for `nesting`, whose placements are in the order
    /// of `panels`; parts sorted by sheet, then by panel order.
    pub fn new<S: AsRef<str>>(panels: &[S], nesting: &Nesting) -> NestingJson {
        let mut parts: Vec<(usize, NestedPart)> = panels
            .iter()
            .zip(&nesting.placements)
            .enumerate()
            .filter_map(|(k, (id, p))| {
                p.map(|p| {
                    (
                        k,
                        NestedPart {
                            panel: id.as_ref().to_string(),
                            sheet: p.sheet + 1,
                            rotation_deg: p.at.rotation_deg,
                            translate_mm: p.at.translate,
                            mirrored: p.at.mirrored,
                        },
                    )
                })
            })
            .collect();
        parts.sort_by_key(|(k, p)| (p.sheet, *k));
        NestingJson {
            sheets: nesting.sheets,
            parts: parts.into_iter().map(|(_, p)| p).collect(),
        }
    }

    /// Pretty-printed JSON with a final newline.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut v = serde_json::to_vec_pretty(self).expect("plain data serializes");
        v.push(b'\n');
        v
    }
}

#[cfg(test)]
mod tests {
    use super::super::SheetPlacement;
    use super::*;
    use crate::fabricate::part::Placement;

    #[test]
    fn sheets_are_numbered_from_one_and_unplaced_parts_are_left_out() {
        let at = Placement {
            rotation_deg: 90.0,
            translate: [12.5, 30.0],
            mirrored: false,
        };
        let n = Nesting {
            sheets: 2,
            placements: vec![
                Some(SheetPlacement { sheet: 1, at }),
                None,
                Some(SheetPlacement {
                    sheet: 0,
                    at: Placement::IDENTITY,
                }),
            ],
        };
        let j = NestingJson::new(&["A", "B", "C"], &n);
        assert_eq!(j.sheets, 2);
        assert_eq!(j.parts.len(), 2);
        assert_eq!((j.parts[0].panel.as_str(), j.parts[0].sheet), ("C", 1));
        assert_eq!((j.parts[1].panel.as_str(), j.parts[1].sheet), ("A", 2));
        let text = String::from_utf8(j.to_bytes()).unwrap();
        let back: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(back["parts"][1]["translate_mm"][0], 12.5);
        assert_eq!(back["parts"][1]["rotation_deg"], 90.0);
        assert_eq!(back["parts"][1]["mirrored"], false);
    }
}
