//! Triangle meshes with a spatial index for closest-point queries (distance, foot point, normal).
