//! Gaussian curvature of the design surface by osculating jets (Cazals &
//! Pouget 2003) — the "intrinsic patch analysis" of paper §5.1.1.
//!
//! [`jets`]: per-vertex curvature, principal directions and normal;
//! [`forms`]: first and second fundamental forms on a grid (for §5.2.1);
//! [`panel`]: area-weighted per-panel summaries for clustering and placement.

pub mod forms;
pub mod jets;
pub mod panel;

pub use jets::{jets_on_grid, jets_on_points, JetOptions, PointCurvature};
pub use panel::{panel_curvature, vertex_areas, PanelCurvature};
