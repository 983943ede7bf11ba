//! isopanel — isometric paneling of freeform architectural skins onto molds
//! of constant Gaussian curvature, after Jiang et al. 2021, "Using isometries
//! for computational design and fabrication" (ACM TOG 40(4)).
//!
//! The library is the product; `src/main.rs` is a thin command-line shell over
//! it. Folders mirror the pipeline (`docs/design.md`, "The pipeline"):
//!
//! | module | pipeline step |
//! |---|---|
//! | [`mesh`] | quad grids, triangle meshes, OBJ/STL/PLY, samples, panel layout |
//! | [`curvature`] | Gaussian curvature by osculating jets (Cazals & Pouget 2003) |
//! | [`cluster`] | flat / K>0 / K<0 split and 1-D k-means on K (paper §5.1.1) |
//! | [`molds`] | plane, sphere, pseudosphere: closest point, normal, distance |
//! | [`lsq`] | the sparse least-squares engine (LM) every optimization uses |
//! | [`isometry`] | the paper's terms, mapping, i-fields, Killing fields, bending (§2, §3, §5.2.2) |
//! | [`registration`] | global placement and Algorithm 1 (§4, §5.1.1) |
//! | [`fabricate`] | mold STL, cut DXF |
//! | [`report`] | tolerance report (JSON, CSV, HTML) |
//! | [`rotational`] | paneling with molds of rotational symmetry via near-Killing fields (§5.1.2) |
//! | [`flex`] | flexible planar-quad meshes and normal-curvature ratios (§5.2.1, Remark 6) |
//! | [`pipeline`] | `analyze` and `run`, joining the steps |

pub mod cli;
pub mod cluster;
pub mod config;
pub mod curvature;
pub mod error;
pub mod fabricate;
pub mod flex;
pub mod isometry;
pub mod lsq;
pub mod mesh;
pub mod molds;
pub mod nesting;
pub mod param;
pub mod pipeline;
pub mod registration;
pub mod report;
pub mod rotational;

pub use error::{Error, Result};

/// 3-vectors everywhere: points, normals, velocities.
pub type Vec3 = nalgebra::Vector3<f64>;
