//! Which couplings of the variables the normal matrix keeps
//! (`docs/design.md`, "The least-squares engine").
//!
//! In: where a driver's grid vertices live among the variables
//! ([`GridVars`]) and a [`Coupling`] rule. Out: the rule pattern
//! construction applies to each pair of variables a Jacobian row couples
//! (`Layout::cells`, `cells_keep`). Dropped pairs are majorized (see [`Coupling`]), which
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
    /// The rule as a table over the variables `full` lists: the grid cell
    /// `(row, col)` of each one's vertex, `None` when every pair is kept.
    /// Pattern construction asks per pair of a group's union; the table
    /// spares it a search and four divisions per pair.
    pub(crate) fn cells(&self, full: &[usize]) -> Option<Vec<[u32; 2]>> {
        match (self.coupling, self.grid) {
            (Coupling::Faces, Some(g)) => Some(
                full.iter()
                    .map(|&v| match g.vertex(v) {
                        Some(p) => [(p / g.cols) as u32, (p % g.cols) as u32],
                        None => [OUTSIDE; 2],
                    })
                    .collect(),
            ),
            _ => None,
        }
    }
}

/// A [`Layout::cells`] entry of a variable outside the grid.
const OUTSIDE: u32 = u32::MAX;

/// Whether the pair keeps its entry, from the two variables' [`Layout::cells`]
/// entries: yes if either lies outside the grid, else if their vertices
/// share a face.
#[inline]
pub(crate) fn cells_keep(a: [u32; 2], b: [u32; 2]) -> bool {
    a[0] == OUTSIDE || b[0] == OUTSIDE || (a[0].abs_diff(b[0]) <= 1 && a[1].abs_diff(b[1]) <= 1)
}
