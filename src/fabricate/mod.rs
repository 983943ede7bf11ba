//! Fabrication outputs: mold solids (STL) and cut files (DXF), in millimetres.

pub mod dxf;
pub mod flatten;
pub mod mold_stl;
pub mod pins;
