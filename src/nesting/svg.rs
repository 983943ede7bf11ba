//! A small SVG thumbnail of one nested sheet, for the report.
//!
//! In: the outlines on the sheet (each in its part's frame) with their
//! placements, and the stock [`Rules`]. Out: an SVG string: the sheet, its
//! usable area (the edge margin) dashed, and each placed outline filled.
//! Coordinates are in mm with y up (flipped once by the root group) and
//! written with one decimal, so the same nesting gives the same text.

use super::Rules;
use crate::fabricate::part::Placement;
use std::fmt::Write;

/// Width of the thumbnail in CSS pixels; its height follows the sheet.
const THUMB_WIDTH_PX: f64 = 160.0;

/// The SVG thumbnail of a sheet holding `parts`.
pub fn sheet_svg(parts: &[(&[[f64; 2]], Placement)], rules: &Rules) -> String {
    let [w, h] = rules.sheet;
    let [x0, y0, x1, y1] = rules.usable();
    let px_h = THUMB_WIDTH_PX * h / w;
    // Strokes stay about one pixel wide whatever the sheet's size.
    let stroke = w / THUMB_WIDTH_PX;
    let mut s = String::new();
    let _ = write!(
        s,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{:.0}\" height=\"{:.0}\" viewBox=\"0 0 {} {}\">",
        THUMB_WIDTH_PX,
        px_h.max(1.0),
        num(w),
        num(h)
    );
    let _ = write!(s, "<g transform=\"matrix(1 0 0 -1 0 {})\">", num(h));
    let _ = write!(
        s,
        "<rect x=\"0\" y=\"0\" width=\"{}\" height=\"{}\" fill=\"#f4f1ea\" stroke=\"#555\" stroke-width=\"{}\"/>",
        num(w),
        num(h),
        num(stroke)
    );
    let _ = write!(
        s,
        "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"#aaa\" stroke-dasharray=\"{}\" stroke-width=\"{}\"/>",
        num(x0),
        num(y0),
        num((x1 - x0).max(0.0)),
        num((y1 - y0).max(0.0)),
        num(4.0 * stroke),
        num(stroke)
    );
    for (outline, at) in parts {
        s.push_str("<polygon points=\"");
        for (k, &p) in outline.iter().enumerate() {
            let q = at.apply(p);
            if k > 0 {
                s.push(' ');
            }
            let _ = write!(s, "{},{}", num(q[0]), num(q[1]));
        }
        let _ = write!(
            s,
            "\" fill=\"#7fa7c9\" stroke=\"#1f4e79\" stroke-width=\"{}\"/>",
            num(stroke)
        );
    }
    s.push_str("</g></svg>");
    s
}

/// One decimal, without "-0.0".
fn num(v: f64) -> String {
    let t = format!("{v:.1}");
    if t == "-0.0" {
        "0.0".to_string()
    } else {
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::StockRotation;

    #[test]
    fn a_thumbnail_draws_each_part_where_it_is_placed() {
        let rules = Rules {
            sheet: [3000.0, 1500.0],
            gap: 5.2,
            edge_margin: 10.0,
            rotation: StockRotation::Quarter,
            allow_mirror: false,
            effort: 0,
        };
        let sq: Vec<[f64; 2]> = vec![[0.0, 0.0], [100.0, 0.0], [100.0, 100.0], [0.0, 100.0]];
        let at = Placement {
            rotation_deg: 90.0,
            translate: [210.0, 20.0],
            mirrored: false,
        };
        let svg = sheet_svg(&[(&sq, at)], &rules);
        assert!(svg.starts_with("<svg") && svg.ends_with("</svg>"));
        assert_eq!(svg.matches("<polygon").count(), 1);
        // (100, 0) turned by 90° lands at (0, 100) + t.
        assert!(svg.contains("210.0,120.0"), "{svg}");
        assert!(svg.contains("width=\"160\" height=\"80\""), "{svg}");
        assert_eq!(svg, sheet_svg(&[(&sq, at)], &rules));
    }
}
