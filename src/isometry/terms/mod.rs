//! The energy terms of the paper, each a [`crate::lsq::Term`].

pub mod close;
pub mod edge;
pub mod fair;
pub mod iso;
pub mod orth;
pub mod tangential_fair;
