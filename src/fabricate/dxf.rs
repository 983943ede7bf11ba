//! DXF cut files.
