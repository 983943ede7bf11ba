//! Flexible quad meshes with planar faces (paper §5.2.1, Fig. 11) and the
//! extremal ratio of normal curvatures under a bending (Remark 6).
//!
//! In: one quad grid in two isometric states Φ and Φ′ (for example frames of
//! `isopanel bend`), or a planar-quad net. Out: a planar-quad net M that
//! follows the conjugate directions common to Φ and Φ′, its positions
//! M_0 … M_T with rigid planar faces, and the figures that say how rigid,
//! how planar and how flexible they are. One step per file, in the order
//! the data flows (`docs/flex.md` has the derivations):
//!
//! | file | step |
//! |---|---|
//! | [`crate::curvature::forms`] | 1. first and second fundamental forms per vertex |
//! | `conjugate.rs` | 2. conjugate directions from `det(II′ − λ II) = 0`; Remark 6's ratios |
//! | `smooth.rs` | 3a. each family smoothed by angle doubling, weighted by confidence |
//! | `net.rs` | 3b. the net: coordinates whose level sets follow the families, resampled on Φ and Φ′ |
//! | `terms.rs` | 5. the terms: rigid faces, planar faces, closeness, gauge |
//! | `solve.rs` | 4–5. intermediate positions and the least squares over all M_k |
//! | `own.rs` | a given net flexed along its own flexion (`flex --net`) |
//! | `metrics.rs` | 6. planarity, rigidity, σ₇/σ₁, Procrustes, Voss residuals |
//! | `pipeline.rs` | steps 1–6 joined, as `isopanel flex` runs them |

pub mod conjugate;
pub mod metrics;
pub mod net;
pub mod own;
pub mod pipeline;
pub mod smooth;
pub mod solve;
pub mod terms;
