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
pub mod revolution;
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
    /// A surface of revolution Ψ of varying curvature (paper §5.1.2).
    Revolution,
}

impl MoldKind {
    pub fn as_str(&self) -> &'static str {
        match self {
            MoldKind::Plane => "plane",
            MoldKind::Sphere => "sphere",
            MoldKind::Pseudosphere => "pseudosphere",
            MoldKind::Revolution => "revolution",
        }
    }

    /// The sign of the kind's Gaussian curvature: 0, +1, −1 (0 for a
    /// surface of revolution, whose curvature varies).
    pub fn sign(&self) -> f64 {
        match self {
            MoldKind::Plane | MoldKind::Revolution => 0.0,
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
/// - `Revolution`: the surface of revolution of a meridian about the `z`
///   axis ([`revolution`]); shared, since every panel of a band holds it.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Mold {
    Plane,
    Sphere { radius: f64 },
    Pseudosphere { scale: f64 },
    Revolution(std::sync::Arc<revolution::Revolution>),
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
    /// The mold of a constant-curvature kind `kind` with Gaussian curvature
    /// `k` (`k` ignored for the plane; its sign is taken from `kind`).
    ///
    /// A surface of revolution has no one curvature: it is built from its
    /// meridian ([`Mold::revolution`]), and asking for one by curvature is a
    /// bug in the caller.
    pub fn with_curvature(kind: MoldKind, k: f64) -> Mold {
        match kind {
            MoldKind::Plane => Mold::Plane,
            MoldKind::Sphere => Mold::Sphere {
                radius: k.abs().powf(-0.5),
            },
            MoldKind::Pseudosphere => Mold::Pseudosphere {
                scale: k.abs().powf(-0.5),
            },
            MoldKind::Revolution => {
                panic!("a surface of revolution is built from its meridian, not a curvature")
            }
        }
    }

    /// The surface of revolution of meridian knots `(r, h)` ([`revolution`]).
    pub fn revolution(knots: Vec<[f64; 2]>) -> crate::Result<Mold> {
        Ok(Mold::Revolution(std::sync::Arc::new(
            revolution::Revolution::new(knots)?,
        )))
    }

    /// The unit mold of a constant-curvature kind (radius or scale 1), used
    /// for registration up to scale.
    pub fn unit(kind: MoldKind) -> Mold {
        Mold::with_curvature(kind, 1.0)
    }

    pub fn kind(&self) -> MoldKind {
        match self {
            Mold::Plane => MoldKind::Plane,
            Mold::Sphere { .. } => MoldKind::Sphere,
            Mold::Pseudosphere { .. } => MoldKind::Pseudosphere,
            Mold::Revolution(_) => MoldKind::Revolution,
        }
    }

    /// Gaussian curvature: `0`, `1/R²`, `−1/a²`; for a surface of
    /// revolution, at its middle knot (it varies along the meridian).
    pub fn gaussian_curvature(&self) -> f64 {
        match self {
            Mold::Plane => 0.0,
            Mold::Sphere { radius } => 1.0 / (radius * radius),
            Mold::Pseudosphere { scale } => -1.0 / (scale * scale),
            Mold::Revolution(r) => r.gaussian_curvature(0.5 * (r.knots().len() - 1) as f64),
        }
    }

    /// The size parameter: sphere radius or pseudosphere scale (0 for the
    /// plane), the largest meridian radius of a surface of revolution.
    pub fn size(&self) -> f64 {
        match self {
            Mold::Plane => 0.0,
            Mold::Sphere { radius } => *radius,
            Mold::Pseudosphere { scale } => *scale,
            Mold::Revolution(r) => r.knots().iter().map(|k| k[0]).fold(0.0, f64::max),
        }
    }

    /// This mold scaled by `s > 0` about the canonical origin.
    pub fn scaled(&self, s: f64) -> Mold {
        match self {
            Mold::Plane => Mold::Plane,
            Mold::Sphere { radius } => Mold::Sphere { radius: radius * s },
            Mold::Pseudosphere { scale } => Mold::Pseudosphere { scale: scale * s },
            // A scale that leaves no valid meridian (s ≤ 0, overflow)
            // keeps the mold as it is.
            Mold::Revolution(r) => r
                .scaled(s)
                .map(|r| Mold::Revolution(std::sync::Arc::new(r)))
                .unwrap_or_else(|_| self.clone()),
        }
    }

    /// Closest point in canonical coordinates.
    pub fn closest(&self, q: &Vec3) -> MoldFoot {
        match self {
            Mold::Plane => plane::closest(q),
            Mold::Sphere { radius } => sphere::closest(*radius, q),
            Mold::Pseudosphere { scale } => pseudosphere::closest(*scale, q),
            Mold::Revolution(r) => r.closest(q),
        }
    }
}

/// A mold under a rigid placement: `world = placement · canonical`.
#[derive(Clone, Debug, PartialEq)]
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
