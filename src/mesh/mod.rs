//! Meshes: the structured quad [`grid::Grid`], triangle meshes with
//! closest-point queries, file input/output, built-in samples, panel layout.

pub mod grid;
pub mod io;
pub mod layout;
pub mod ply;
pub mod samples;
pub mod trimesh;
pub mod vtk;

pub use grid::{Grid, Normalization};
