//! Built-in analytic design surfaces as structured quad grids, in metres.
