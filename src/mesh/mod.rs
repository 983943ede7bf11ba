//! Meshes: the structured quad [`grid::Grid`], triangle meshes with
//! closest-point queries, file input/output, built-in samples, panel layout.

pub mod fmt;
pub mod grid;
pub mod io;
pub mod layout;
pub mod pca;
pub mod ply;
pub mod poly;
pub mod samples;
pub mod topology;
pub mod trimesh;
pub mod vtk;

pub use grid::{Grid, Normalization};
pub use io::{read_mesh, read_obj, read_obj_grid, read_stl, write_obj_grid};
pub use layout::{
    check_split, detect_grid, split_design_grid, split_grid, split_groups, GridSurface, Panel,
};
pub use ply::{colormap_diverging, write_ply_colored};
pub use poly::PolyMesh;
pub use samples::{ParamSurface, SampleInfo};
pub use trimesh::{Foot, SurfaceIndex, TriMesh};
