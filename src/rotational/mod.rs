//! Paneling with molds of rotational symmetry (paper §5.1.2, Fig. 10).
//!
//! A design surface Φ that carries a near-Killing field is changed slightly
//! so that it becomes isometric to a surface of revolution Ψ; panels bounded
//! by Ψ's parallels then rotate into a few molds, pieces of Ψ along one
//! meridian. One step per file, in the order the data flows
//! (`docs/rotational.md` has the derivations):
//!
//! | file | step |
//! |---|---|
//! | `field.rs` | 1. the near-Killing field and the dimension gate (only `dim 𝒦 = 1` goes on) |
//! | `aligned.rs` | 2. the grid aligned with the field: rows are parallels, square steps in Killing coordinates |
//! | `strips.rs` | 3. the quads of each strip made congruent (one least-squares problem, shared engine) |
//! | `profile.rs` | 4. Ψ built strip by strip from the strip targets (closed form), family `r = ρ/ω` |
//! | `bands.rs` | 5. mold bands: greedy interval cover of the panel rows |
//!
//! The mold kind itself, closest point and all, is
//! [`crate::molds::revolution`].

pub mod aligned;
pub mod bands;
pub mod field;
pub mod profile;
pub mod strips;
