//! Fairness, paper §2.2.2, equation (3).
//!
//! In: grid size and the variable offset of a mesh. Out: for every triple
//! `(i, j, k)` of consecutive vertices along a grid polyline (both
//! directions) the three coordinates of the second difference
//! `Δ_ijk = v_i − 2v_j + v_k`. `E_fair = Σ |Δ_ijk|²`.

use crate::lsq::{Rows, Term};

/// Consecutive triples of a `rows × cols` grid (same order as `Grid::triples`).
pub(crate) fn grid_triples(rows: usize, cols: usize) -> Vec<[usize; 3]> {
    let v = |a: usize, b: usize| a * cols + b;
    let mut t = Vec::new();
    for i in 0..rows {
        for j in 1..cols - 1 {
            t.push([v(i, j - 1), v(i, j), v(i, j + 1)]);
        }
    }
    for i in 1..rows - 1 {
        for j in 0..cols {
            t.push([v(i - 1, j), v(i, j), v(i + 1, j)]);
        }
    }
    t
}

/// `E_fair` of (3) on the grid at `offset`.
#[derive(Clone, Debug)]
pub struct FairTerm {
    triples: Vec<[usize; 3]>,
    offset: usize,
}

impl FairTerm {
    pub fn new(rows: usize, cols: usize, offset: usize) -> Self {
        FairTerm {
            triples: grid_triples(rows, cols),
            offset,
        }
    }
}

impl Term for FairTerm {
    fn name(&self) -> &str {
        "fair"
    }

    fn eval(&self, x: &[f64], out: &mut Rows) {
        let o = self.offset;
        for t in &self.triples {
            for d in 0..3 {
                let (a, b, c) = (o + 3 * t[0] + d, o + 3 * t[1] + d, o + 3 * t[2] + d);
                out.push(x[a] - 2.0 * x[b] + x[c], &[(a, 1.0), (b, -2.0), (c, 1.0)]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lsq::jacobian_fd_error;
    use crate::mesh::Grid;
    use crate::Vec3;

    #[test]
    fn jacobian_and_planes() {
        let g = Grid::from_fn(4, 5, (0.0, 1.0), (0.0, 1.0), |u, v| {
            Vec3::new(u, v, (u * 3.0).sin() * v)
        });
        let t = FairTerm::new(4, 5, 0);
        assert!(jacobian_fd_error(&t, &g.to_flat(), 1e-6) < 1e-8);
        // An affine grid has zero fairness energy.
        let p = Grid::from_fn(4, 5, (0.0, 1.0), (0.0, 1.0), |u, v| {
            Vec3::new(u + 0.3 * v, 2.0 * v, 0.5 * u - v)
        });
        let mut r = Rows::new();
        t.eval(&p.to_flat(), &mut r);
        assert_eq!(r.len(), 3 * (4 * 3 + 2 * 5));
        assert!(r.energy_from(0) < 1e-28);
    }
}
