//! The plane mold.
