//! The plane mold in canonical position `z = 0` with normal `+z`: orthogonal
//! projection (paper §5.1.1, the flat "virtual mold").

use super::MoldFoot;
use crate::Vec3;

/// Closest point on `z = 0`.
pub fn closest(q: &Vec3) -> MoldFoot {
    MoldFoot {
        point: Vec3::new(q.x, q.y, 0.0),
        normal: Vec3::z(),
        signed_distance: q.z,
    }
}
