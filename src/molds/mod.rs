//! Molds of constant Gaussian curvature: plane, sphere, pseudosphere.

pub mod plane;
pub mod pseudosphere;
pub mod sphere;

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
}
