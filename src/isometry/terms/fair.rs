//! TEMPORARY stand-in for helper `engine`'s FairTerm (contract signature);
//! replaced by theirs when h/engine is merged.

use crate::isometry::{Rows, Term};

pub struct FairTerm {
    triples: Vec<[usize; 3]>,
    offset: usize,
}

impl FairTerm {
    pub fn new(rows: usize, cols: usize, offset: usize) -> Self {
        let g = crate::mesh::Grid::new(rows, cols, vec![crate::Vec3::zeros(); rows * cols]);
        FairTerm {
            triples: g.triples(),
            offset,
        }
    }
}

impl Term for FairTerm {
    fn name(&self) -> &str {
        "fair"
    }
    fn eval(&self, x: &[f64], out: &mut Rows) {
        for t in &self.triples {
            for c in 0..3 {
                let v = |k: usize| self.offset + 3 * k + c;
                out.push(
                    x[v(t[0])] - 2.0 * x[v(t[1])] + x[v(t[2])],
                    &[(v(t[0]), 1.0), (v(t[1]), -2.0), (v(t[2]), 1.0)],
                );
            }
        }
    }
}
