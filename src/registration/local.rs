//! Local registration: Algorithm 1.
