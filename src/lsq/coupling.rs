//! Which couplings of the variables the normal matrix keeps
//! (`docs/design.md`, "The least-squares engine").
//!
//! In: where a driver's grid vertices live among the variables
//! ([`GridVars`]) and a [`Coupling`] rule. Out: the rule pattern
//! construction applies to each pair of variables a Jacobian row couples
//! (`Layout::keeps`). Dropped pairs are majorized (see [`Coupling`]), which
//! keeps the gradient exact and the minimizers of the paper's energies
//! unchanged while making the Cholesky factor of a fairness-coupled grid
//! (§2.2.2, (3)) far sparser.

/// Where the vertices of a `rows × cols` grid live in the variable vector:
/// block `(offset, stride)` gives vertex `k` the variables
/// `offset + stride·k .. offset + stride·(k+1)` (e.g. the coordinates of
/// `M'`, or one normal offset per vertex of `M`). It gives the engine a
/// nested-dissection order
/// ([`Solver::set_grid_nested_dissection`](super::Solver::set_grid_nested_dissection))
/// and tells [`Coupling::Faces`] which vertices share a face.
#[derive(Clone, Debug, PartialEq)]
pub struct GridVars {
    pub rows: usize,
    pub cols: usize,
    pub blocks: Vec<(usize, usize)>,
}

impl GridVars {
    /// The three coordinates of each vertex, from variable `offset` on.
    pub fn coords(rows: usize, cols: usize, offset: usize) -> GridVars {
        GridVars {
            rows,
            cols,
            blocks: vec![(offset, 3)],
        }
    }

    /// The grid vertex variable `v` belongs to, if any.
    fn vertex(&self, v: usize) -> Option<usize> {
        let n = self.rows * self.cols;
        self.blocks
            .iter()
            .find(|&&(o, s)| v >= o && v < o + s * n)
            .map(|&(o, s)| (v - o) / s)
    }

    fn share_face(&self, a: usize, b: usize) -> bool {
        match (self.vertex(a), self.vertex(b)) {
            (Some(p), Some(q)) => {
                let c = self.cols;
                (p / c).abs_diff(q / c) <= 1 && (p % c).abs_diff(q % c) <= 1
            }
            _ => true,
        }
    }
}

/// Which pairs of variables keep their entry in the damped normal matrix.
///
/// A pair that is dropped is *majorized*: its entry `h_pq` is removed and
/// `|h_pq|` added to both diagonal entries, which adds the positive
/// semidefinite `[[|h|, −h], [−h, |h|]]`. The model Hessian then bounds
/// `JᵀWJ` from above, so every step minimizes a majorizing quadratic, the
/// gain ratio still governs the damping, and the gradient `JᵀWr` is exact
/// (minimizers are unchanged). Fairness triples (3) couple vertices two
/// apart, which widens every separator of the grid: on a 32×32 grid they
/// double the Cholesky factor and triple its flops.
///
/// The price is slower progress in smooth modes that only fairness
/// stiffens (the majorizer grows like ω², fairness like ω⁴): on the
/// isometric mapping, whose bending shape fairness selects, L-err after 10
/// rounds rises from 4.7e-4 to 5e-2, so the mapping keeps `All`.
/// Registration, where the mold fixes the shape and fairness only steadies
/// the first rounds, uses `Faces`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Coupling {
    /// Every pair the Jacobian couples keeps its entry (exact Gauss–Newton).
    #[default]
    All,
    /// Only variables of vertices sharing a face of the [`GridVars`] grid
    /// keep their entry; variables outside the grid keep all of theirs.
    Faces,
}

/// The solver's grid and coupling rule, as pattern construction sees them.
pub(crate) struct Layout<'a> {
    pub(crate) grid: Option<&'a GridVars>,
    pub(crate) coupling: Coupling,
}

impl Layout<'_> {
    #[inline]
    pub(crate) fn keeps(&self, a: usize, b: usize) -> bool {
        match (self.coupling, self.grid) {
            (Coupling::Faces, Some(g)) => g.share_face(a, b),
            _ => true,
        }
    }
}
