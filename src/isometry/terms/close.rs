//! Closeness to points and tangent planes (8),(9).
