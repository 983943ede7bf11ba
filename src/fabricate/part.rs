//! A blank as a cutting shop receives it: one part in its own frame.
//!
//! In: the part's outline, holes, marks and labels (mm, the part's frame).
//! Out: the same drawn onto a DXF [`Sheet`] under a rigid motion, so that a
//! cut file (`cut/<panel>.dxf`, the identity motion) and a nested stock
//! sheet (`sheets/sheet-NNN.dxf`, the nesting's motion) are drawn by the one
//! function and cannot disagree.
//!
//! Layers: `CUT` (the outline, one closed LWPOLYLINE, counter-clockwise),
//! `DRILL` (pin holes, CIRCLE), `MARK` (the trim line and scribe marks: not
//! for cutting), `LABEL` (TEXT for engraving or marking).

use super::dxf::{DrillHole, Sheet, LAYER_CUT, LAYER_DRILL, LAYER_LABEL};

/// Layer of the trim line and scribe marks drawn on a part.
pub const LAYER_MARK: &str = "MARK";

/// One line of text on a part: its lower left corner, height and angle
/// (degrees, counter-clockwise from +X), in the part's frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Label {
    pub at: [f64; 2],
    pub height: f64,
    pub rotation_deg: f64,
    pub value: String,
}

/// One part in its own frame (mm).
#[derive(Clone, Debug, PartialEq)]
pub struct Part {
    pub panel_id: String,
    pub mold_id: String,
    /// The outline to cut, closed (first point not repeated), counter-clockwise.
    pub outline: Vec<[f64; 2]>,
    /// Holes drilled through the part.
    pub drill: Vec<DrillHole>,
    /// Marks, each a polyline and whether it is closed (the trim line is).
    pub marks: Vec<(Vec<[f64; 2]>, bool)>,
    pub labels: Vec<Label>,
}

/// A rigid motion of the plane, optionally with a reflection:
/// p′ = R(θ)·S·p + t, where S mirrors y (S = diag(1, −1)) if `mirrored`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    pub rotation_deg: f64,
    pub translate: [f64; 2],
    pub mirrored: bool,
}

impl Placement {
    /// The identity: the part's own frame.
    pub const IDENTITY: Placement = Placement {
        rotation_deg: 0.0,
        translate: [0.0, 0.0],
        mirrored: false,
    };

    /// Where the part's point `p` lands.
    pub fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        let y = if self.mirrored { -p[1] } else { p[1] };
        let (s, c) = self.rotation_deg.to_radians().sin_cos();
        [
            c * p[0] - s * y + self.translate[0],
            s * p[0] + c * y + self.translate[1],
        ]
    }

    /// The direction (degrees) a text at `deg` in the part's frame reads in.
    fn angle(&self, deg: f64) -> f64 {
        let d = if self.mirrored { -deg } else { deg };
        (d + self.rotation_deg).rem_euclid(360.0)
    }
}

impl Part {
    /// Draw the part onto `sheet` moved by `at`. A mirrored text is drawn
    /// readable (not reflected) from its moved corner along its moved
    /// baseline: an engraver cannot write mirrored text anyway.
    pub(crate) fn draw(&self, sheet: &mut Sheet, at: &Placement) {
        let moved = |pts: &[[f64; 2]]| -> Vec<[f64; 2]> {
            let mut v: Vec<[f64; 2]> = pts.iter().map(|&p| at.apply(p)).collect();
            // A reflection reverses the winding; CUT stays counter-clockwise.
            if at.mirrored {
                v.reverse();
            }
            v
        };
        sheet.polyline_2d(&moved(&self.outline), LAYER_CUT);
        for h in &self.drill {
            sheet.circle(at.apply(h.at), 0.5 * h.diameter, LAYER_DRILL);
        }
        for (pts, closed) in &self.marks {
            sheet.polyline_open_or_closed(&moved(pts), *closed, LAYER_MARK);
        }
        for l in &self.labels {
            sheet.text_rotated(
                at.apply(l.at),
                l.height,
                at.angle(l.rotation_deg),
                &l.value,
                LAYER_LABEL,
            );
        }
    }
}

/// Signed area (positive = counter-clockwise) of a closed polygon.
pub fn signed_area(pts: &[[f64; 2]]) -> f64 {
    let n = pts.len();
    0.5 * (0..n)
        .map(|k| {
            let (p, q) = (pts[k], pts[(k + 1) % n]);
            p[0] * q[1] - q[0] * p[1]
        })
        .sum::<f64>()
}

/// Axis-aligned bounding box `[x0, y0, x1, y1]` of points.
pub fn bbox(pts: &[[f64; 2]]) -> [f64; 4] {
    pts.iter().fold(
        [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ],
        |b, p| {
            [
                b[0].min(p[0]),
                b[1].min(p[1]),
                b[2].max(p[0]),
                b[3].max(p[1]),
            ]
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn placement_is_a_rigid_motion() {
        let t = Placement {
            rotation_deg: 90.0,
            translate: [10.0, 5.0],
            mirrored: false,
        };
        let p = t.apply([1.0, 0.0]);
        assert!(
            (p[0] - 10.0).abs() < 1e-12 && (p[1] - 6.0).abs() < 1e-12,
            "{p:?}"
        );
        let m = Placement {
            mirrored: true,
            ..Placement::IDENTITY
        };
        assert_eq!(m.apply([2.0, 3.0]), [2.0, -3.0]);
        assert_eq!(Placement::IDENTITY.angle(30.0), 30.0);
        assert_eq!(m.angle(30.0), 330.0);
    }

    #[test]
    fn signed_area_of_a_ccw_square() {
        let sq = [[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]];
        assert_eq!(signed_area(&sq), 4.0);
    }
}
