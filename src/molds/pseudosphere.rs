//! The pseudosphere mold.
