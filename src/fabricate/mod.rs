//! Fabrication outputs: mold solids (STL) and cut files (DXF), in millimetres.

pub mod assembly;
pub mod blocks;
pub mod drill;
pub mod dxf;
pub mod flatten;
pub mod labels;
pub mod mold_stl;
pub mod orient;
pub mod part;
pub mod pins;
pub mod section;
pub mod top_height;
