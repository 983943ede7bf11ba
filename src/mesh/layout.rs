//! Panel layout: grid detection from connectivity, rows × cols split or OBJ groups, resampling.
