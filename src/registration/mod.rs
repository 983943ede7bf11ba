//! Isometric registration of panels to molds (paper §4, §5.1.1): global
//! placement ([`global`]), Algorithm 1 and registration up to scale
//! ([`local`]), the design side moving along its normals
//! ([`along_normals`], shared with the joint seam step [`joint`]),
//! per-panel metrics ([`metrics`]).

pub mod along_normals;
pub mod global;
pub mod joint;
pub mod local;
pub mod metrics;

pub use global::place;
pub use local::{
    register, register_to, register_up_to_scale, DesignSurface, PanelFit, Registrar,
    RegistrationParams, RegistrationTiming,
};
pub use metrics::FitMetrics;
