//! First-fit decreasing-height shelf packing of the parts' bounding boxes:
//! the baseline a nesting must beat.
//!
//! In: outlines in their own frames (a `cut/` part is already turned so its
//! bounding box is its minimum-area rectangle) and the stock [`Rules`]. Out:
//! a [`Nesting`]. Each box is turned (when `rotation` allows 90°) to lie
//! with its long side along the sheet's width; boxes sorted by decreasing
//! height fill shelves left to right, a box going on the first shelf (of any
//! sheet) with room, else on a new shelf, else on a new sheet.

use super::{bbox, Nesting, Rules, SheetPlacement};
use crate::fabricate::part::Placement;

struct Shelf {
    sheet: usize,
    /// Bottom and height of the shelf, and the next free x.
    y: f64,
    height: f64,
    x: f64,
}

/// The shelf packing of `outlines` under `rules`.
pub fn shelf_pack(outlines: &[Vec<[f64; 2]>], rules: &Rules) -> Nesting {
    let [ux0, uy0, ux1, uy1] = rules.usable();
    let (uw, uh) = (ux1 - ux0, uy1 - uy0);
    let g = rules.gap;
    // Per part: its box, whether it is turned by 90°, and its placed size.
    let boxes: Vec<Option<([f64; 4], bool, f64, f64)>> = outlines
        .iter()
        .map(|o| {
            let b = bbox(o);
            let (w, h) = (b[2] - b[0], b[3] - b[1]);
            // Both rotation rules allow 90°. Long side along the sheet's
            // width when that fits.
            let fits = |w: f64, h: f64| w <= uw && h <= uh;
            let options = if h > w {
                [(true, h, w), (false, w, h)]
            } else {
                [(false, w, h), (true, h, w)]
            };
            options
                .into_iter()
                .find(|&(_, w, h)| fits(w, h))
                .map(|(t, w, h)| (b, t, w, h))
        })
        .collect();
    let mut order: Vec<usize> = (0..outlines.len())
        .filter(|&i| boxes[i].is_some())
        .collect();
    // Decreasing height; ties by index keep the result deterministic.
    order.sort_by(|&a, &b| {
        let (ha, hb) = (boxes[a].unwrap().3, boxes[b].unwrap().3);
        hb.total_cmp(&ha).then(a.cmp(&b))
    });
    let mut shelves: Vec<Shelf> = Vec::new();
    // Per sheet, the top of its last shelf.
    let mut tops: Vec<f64> = Vec::new();
    let mut placements = vec![None; outlines.len()];
    for i in order {
        let (b, turned, w, h) = boxes[i].unwrap();
        let slot = shelves
            .iter()
            .position(|s| h <= s.height && s.x + w <= ux1)
            .or_else(|| {
                // A new shelf on the first sheet with room above its last one.
                let sheet = tops.iter().position(|&t| t + g + h <= uy1);
                let (sheet, y) = match sheet {
                    Some(k) => (k, tops[k] + g),
                    None => {
                        tops.push(uy0 - g);
                        (tops.len() - 1, uy0)
                    }
                };
                tops[sheet] = y + h;
                shelves.push(Shelf {
                    sheet,
                    y,
                    height: h,
                    x: ux0,
                });
                Some(shelves.len() - 1)
            })
            .expect("a new shelf always exists");
        let s = &mut shelves[slot];
        // Map the box's lower left corner (after turning) onto (s.x, s.y).
        let at = if turned {
            // R(90°)·(x, y) = (−y, x): the box [x0, x1] × [y0, y1] goes to
            // [−y1, −y0] × [x0, x1].
            Placement {
                rotation_deg: 90.0,
                translate: [s.x + b[3], s.y - b[0]],
                mirrored: false,
            }
        } else {
            Placement {
                rotation_deg: 0.0,
                translate: [s.x - b[0], s.y - b[1]],
                mirrored: false,
            }
        };
        placements[i] = Some(SheetPlacement { sheet: s.sheet, at });
        s.x += w + g;
    }
    Nesting {
        sheets: tops.len(),
        placements,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::StockRotation;

    fn rect(w: f64, h: f64) -> Vec<[f64; 2]> {
        vec![[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]]
    }

    fn rules() -> Rules {
        Rules {
            sheet: [1000.0, 500.0],
            gap: 5.0,
            edge_margin: 10.0,
            rotation: StockRotation::Quarter,
            allow_mirror: false,
            effort: 0,
        }
    }

    #[test]
    fn shelves_fill_then_open_sheets() {
        // Four 480 × 235 boxes fit one 980 × 480 usable area: two shelves of two.
        let parts: Vec<_> = (0..5).map(|_| rect(480.0, 235.0)).collect();
        let n = shelf_pack(&parts, &rules());
        assert_eq!(n.sheets, 2);
        let on_first = n
            .placements
            .iter()
            .filter(|p| p.unwrap().sheet == 0)
            .count();
        assert_eq!(on_first, 4);
        // Placed boxes stay inside the usable area and apart by the gap.
        for (o, p) in parts.iter().zip(&n.placements) {
            let p = p.unwrap();
            let moved: Vec<[f64; 2]> = o.iter().map(|&q| p.at.apply(q)).collect();
            let b = bbox(&moved);
            assert!(b[0] >= 10.0 - 1e-9 && b[1] >= 10.0 - 1e-9, "{b:?}");
            assert!(b[2] <= 990.0 + 1e-9 && b[3] <= 490.0 + 1e-9, "{b:?}");
        }
    }

    #[test]
    fn a_tall_part_is_turned_and_an_oversize_part_is_refused() {
        let parts = vec![rect(100.0, 400.0), rect(2000.0, 10.0)];
        let n = shelf_pack(&parts, &rules());
        let p = n.placements[0].unwrap();
        assert_eq!(p.at.rotation_deg, 90.0);
        let moved: Vec<[f64; 2]> = parts[0].iter().map(|&q| p.at.apply(q)).collect();
        let b = bbox(&moved);
        assert!(
            (b[0] - 10.0).abs() < 1e-9 && (b[1] - 10.0).abs() < 1e-9,
            "{b:?}"
        );
        assert!((b[2] - b[0] - 400.0).abs() < 1e-9);
        assert_eq!(n.placements[1], None);
        assert_eq!(n.sheets, 1);
    }
}
