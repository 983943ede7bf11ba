//! Mold solids as STL.
