//! The sphere mold.
