//! Gaussian curvature of the design surface (paper §5.1.1, "intrinsic patch analysis").

pub mod jets;
pub mod panel;
