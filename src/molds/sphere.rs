//! The sphere mold of radius `R` centred at the origin: radial projection,
//! outward normal, signed distance `|q| − R` (paper §5.1.1).

use super::MoldFoot;
use crate::Vec3;

/// Closest point on the sphere of radius `radius` about the origin. The
/// centre itself is equidistant from every point; it is sent to `+z`.
pub fn closest(radius: f64, q: &Vec3) -> MoldFoot {
    let d = q.norm();
    let normal = if d > 0.0 { q / d } else { Vec3::z() };
    MoldFoot {
        point: normal * radius,
        normal,
        signed_distance: d - radius,
    }
}
