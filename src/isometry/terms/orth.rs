//! Linearized isometry / orthogonality (4),(6) for a velocity field.
