//! PLY output with vertex colours.
