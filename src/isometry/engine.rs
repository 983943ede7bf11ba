//! Gauss-Newton / Levenberg-Marquardt over Terms with faer sparse Cholesky.
