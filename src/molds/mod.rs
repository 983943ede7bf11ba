//! Molds of constant Gaussian curvature: plane, sphere, pseudosphere
//! (paper §5.1.1, "construction of molds"; `docs/design.md`, "Data model").
//!
//! A [`Mold`] is a surface in canonical position (plane `z = 0`, sphere about
//! the origin, pseudosphere about the `y` axis); a [`PlacedMold`] adds the
//! rigid motion `world = placement · canonical`. Each answers the closest
//! point, the unit normal there and the signed distance analytically (the
//! pseudosphere by a safeguarded 1-D Newton solve on its meridian) — the
//! `y*`, `n*` of the paper's tangent-plane distance (8).

pub mod common_piece;
pub mod hyperbolic;
pub mod plane;
pub mod pseudosphere;
pub mod sphere;

use crate::mesh::Normalization;
use crate::Vec3;
use nalgebra::{Isometry3, Point3, Translation3};

/// The three kinds of constant-curvature mold (paper §5.1.1, "construction of molds").
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum MoldKind {
    /// K = 0: the virtual flat mold; a panel on it is its own cut pattern.
    Plane,
    /// K > 0.
    Sphere,
    /// K < 0.
    Pseudosphere,
}

impl MoldKind {
    pub fn as_str(&self) -> &'static str {
        match self {
            MoldKind::Plane => "plane",
            MoldKind::Sphere => "sphere",
            MoldKind::Pseudosphere => "pseudosphere",
        }
    }

    /// The sign of the kind's Gaussian curvature: 0, +1, −1.
    pub fn sign(&self) -> f64 {
        match self {
            MoldKind::Plane => 0.0,
            MoldKind::Sphere => 1.0,
            MoldKind::Pseudosphere => -1.0,
        }
    }
}

/// A mold surface in canonical position.
///
/// - `Plane`: `z = 0`, normal `+z`.
/// - `Sphere { radius }`: centred at the origin, outward normal.
/// - `Pseudosphere { scale }`: both nappes of the pseudosphere of curvature
///   `−1/scale²` about the `y` axis, meridian `r = a sech t`,
///   `y = ±a (t − tanh t)`, rim circle `r = a` in `y = 0`; normal pointing
///   away from the axis.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Mold {
    Plane,
    Sphere { radius: f64 },
    Pseudosphere { scale: f64 },
}

/// Closest point on a mold: foot point, unit surface normal there (the
/// mold's orientation), and the distance signed by that normal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MoldFoot {
    pub point: Vec3,
    pub normal: Vec3,
    pub signed_distance: f64,
}

impl Mold {
    /// The mold of kind `kind` with Gaussian curvature `k` (`k` ignored for
    /// the plane; its sign is taken from `kind`).
    pub fn with_curvature(kind: MoldKind, k: f64) -> Mold {
        match kind {
            MoldKind::Plane => Mold::Plane,
            MoldKind::Sphere => Mold::Sphere {
                radius: k.abs().powf(-0.5),
            },
            MoldKind::Pseudosphere => Mold::Pseudosphere {
                scale: k.abs().powf(-0.5),
            },
        }
    }

    /// The unit mold of a kind (radius or scale 1), used for registration up to scale.
    pub fn unit(kind: MoldKind) -> Mold {
        Mold::with_curvature(kind, 1.0)
    }

    pub fn kind(&self) -> MoldKind {
        match self {
            Mold::Plane => MoldKind::Plane,
            Mold::Sphere { .. } => MoldKind::Sphere,
            Mold::Pseudosphere { .. } => MoldKind::Pseudosphere,
        }
    }

    /// Gaussian curvature: `0`, `1/R²`, `−1/a²`.
    pub fn gaussian_curvature(&self) -> f64 {
        match *self {
            Mold::Plane => 0.0,
            Mold::Sphere { radius } => 1.0 / (radius * radius),
            Mold::Pseudosphere { scale } => -1.0 / (scale * scale),
        }
    }

    /// The size parameter: sphere radius or pseudosphere scale (0 for the plane).
    pub fn size(&self) -> f64 {
        match *self {
            Mold::Plane => 0.0,
            Mold::Sphere { radius } => radius,
            Mold::Pseudosphere { scale } => scale,
        }
    }

    /// This mold scaled by `s` about the canonical origin.
    pub fn scaled(&self, s: f64) -> Mold {
        match *self {
            Mold::Plane => Mold::Plane,
            Mold::Sphere { radius } => Mold::Sphere { radius: radius * s },
            Mold::Pseudosphere { scale } => Mold::Pseudosphere { scale: scale * s },
        }
    }

    /// Closest point in canonical coordinates.
    pub fn closest(&self, q: &Vec3) -> MoldFoot {
        match *self {
            Mold::Plane => plane::closest(q),
            Mold::Sphere { radius } => sphere::closest(radius, q),
            Mold::Pseudosphere { scale } => pseudosphere::closest(scale, q),
        }
    }
}

/// A mold under a rigid placement: `world = placement · canonical`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlacedMold {
    pub mold: Mold,
    pub placement: Isometry3<f64>,
}

impl PlacedMold {
    pub fn new(mold: Mold, placement: Isometry3<f64>) -> Self {
        PlacedMold { mold, placement }
    }

    /// The mold scaled by `s` about its own origin (the sphere's centre, a
    /// point of the pseudosphere's axis), in the same placement.
    pub fn resized(&self, s: f64) -> PlacedMold {
        PlacedMold::new(self.mold.scaled(s), self.placement)
    }

    /// Closest point, normal and signed distance in world coordinates.
    pub fn closest(&self, p: &Vec3) -> MoldFoot {
        let q = self.placement.inverse_transform_point(&Point3::from(*p));
        let f = self.mold.closest(&q.coords);
        MoldFoot {
            point: self
                .placement
                .transform_point(&Point3::from(f.point))
                .coords,
            normal: self.placement.transform_vector(&f.normal),
            signed_distance: f.signed_distance,
        }
    }

    /// A world point of canonical coordinates `q`.
    pub fn to_world(&self, q: &Vec3) -> Vec3 {
        self.placement.transform_point(&Point3::from(*q)).coords
    }

    /// Canonical coordinates of a world point.
    pub fn to_canonical(&self, p: &Vec3) -> Vec3 {
        self.placement
            .inverse_transform_point(&Point3::from(*p))
            .coords
    }

    /// The same mold seen in the coordinates of `n.forward` (the panel
    /// normalized to unit size): sizes and translation divided by the scale.
    pub fn normalized(&self, n: &Normalization) -> PlacedMold {
        let t = (self.placement.translation.vector - n.center) / n.scale;
        PlacedMold {
            mold: self.mold.scaled(1.0 / n.scale),
            placement: Isometry3::from_parts(Translation3::from(t), self.placement.rotation),
        }
    }

    /// Inverse of [`PlacedMold::normalized`]: back to model coordinates.
    pub fn denormalized(&self, n: &Normalization) -> PlacedMold {
        let t = self.placement.translation.vector * n.scale + n.center;
        PlacedMold {
            mold: self.mold.scaled(n.scale),
            placement: Isometry3::from_parts(Translation3::from(t), self.placement.rotation),
        }
    }
}
