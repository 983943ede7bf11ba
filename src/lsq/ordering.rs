//! Fill-reducing elimination orders for the engine's Cholesky
//! factorizations (`docs/design.md`, "The least-squares engine").
//!
//! In: a sparsity pattern (for AMD) or a grid's shape (for nested
//! dissection). Out: a permutation, `order[k]` the variable eliminated
//! `k`-th. The engine folds the order into its numbering of the free
//! variables, so no permutation happens per factorization; the Killing
//! fields' shift-invert factorization (paper §3.2.2) uses the grid order
//! too.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::SymbolicSparseColMatRef;

use crate::error::{Error, Result};
use crate::lsq::GridVars;

/// Nested-dissection order of the vertices of a `rows × cols` grid: split
/// the longer side by a separator of `width` grid lines, order both halves
/// recursively, then the separator (George 1973).
pub(crate) fn grid_nested_dissection(rows: usize, cols: usize, width: usize) -> Vec<usize> {
    fn rec(
        i0: usize,
        i1: usize,
        j0: usize,
        j1: usize,
        w: usize,
        cols: usize,
        out: &mut Vec<usize>,
    ) {
        let (h, b) = (i1 - i0, j1 - j0);
        if h == 0 || b == 0 {
            return;
        }
        if h.max(b) <= 2 * w + 1 {
            for i in i0..i1 {
                for j in j0..j1 {
                    out.push(i * cols + j);
                }
            }
            return;
        }
        if h >= b {
            let s = i0 + (h - w) / 2;
            rec(i0, s, j0, j1, w, cols, out);
            rec(s + w, i1, j0, j1, w, cols, out);
            for i in s..s + w {
                for j in j0..j1 {
                    out.push(i * cols + j);
                }
            }
        } else {
            let s = j0 + (b - w) / 2;
            rec(i0, i1, j0, s, w, cols, out);
            rec(i0, i1, s + w, j1, w, cols, out);
            for i in i0..i1 {
                for j in s..s + w {
                    out.push(i * cols + j);
                }
            }
        }
    }
    let mut out = Vec::with_capacity(rows * cols);
    rec(0, rows, 0, cols, width.max(1), cols, &mut out);
    out
}

/// [`grid_nested_dissection`] of a [`GridVars`] grid as an order over full
/// variables: vertex by vertex, each vertex's variables in every block.
pub(crate) fn grid_vars_order(grid: &GridVars, width: usize) -> Vec<usize> {
    let verts = grid_nested_dissection(grid.rows, grid.cols, width);
    let per: usize = grid.blocks.iter().map(|&(_, s)| s).sum();
    let mut order = Vec::with_capacity(per * verts.len());
    for v in verts {
        for &(o, s) in &grid.blocks {
            order.extend(o + s * v..o + s * (v + 1));
        }
    }
    order
}

/// Approximate minimum degree order (faer's AMD) of a symmetric pattern
/// given by one triangle: `fwd[k]` is the column eliminated `k`-th.
pub(crate) fn amd(n: usize, pattern: SymbolicSparseColMatRef<'_, u32>) -> Result<Vec<usize>> {
    let mut fwd = vec![0u32; n];
    let mut inv = vec![0u32; n];
    let nnz = pattern.row_idx().len();
    let mut mem = MemBuffer::new(faer::sparse::linalg::amd::order_scratch::<u32>(n, nnz));
    faer::sparse::linalg::amd::order(
        &mut fwd,
        &mut inv,
        pattern,
        faer::sparse::linalg::amd::Control::default(),
        MemStack::new(&mut mem),
    )
    .map_err(|e| Error::Numerical(format!("AMD ordering failed: {e:?}")))?;
    Ok(fwd.into_iter().map(|f| f as usize).collect())
}
