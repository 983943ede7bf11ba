//! Checkerboard isometry (1),(2) and isometry up to scale (§4).
