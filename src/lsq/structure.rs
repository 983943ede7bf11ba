//! Row groups of the Jacobian and the pattern of `JᵀJ` they induce; the
//! scatter-add assembly of `JᵀWJ` and `JᵀWr` (`docs/design.md`, "The
//! least-squares engine").
//!
//! In: one evaluation's [`Rows`] (their pattern) and a numbering of the
//! free variables. Out: a [`Structure`] — row groups with their column
//! unions, the lower-triangular CSC pattern of `JᵀJ` (plus the whole
//! diagonal, for the damping) and, per group, the value slot of every pair
//! of its union — so that each LM iteration assembles the normal equations
//! by a dense kernel per group and a scatter, with no sorting or search.
//! Built once per term pattern (the pattern contract of [`crate::lsq::term`]).

use faer::sparse::SymbolicSparseColMatRef;

use crate::error::{Error, Result};
use crate::lsq::coupling::{cells_keep, Layout};
use crate::lsq::kernel::{group_kernel, GroupBlock, BLOCK_ROWS, GROUP_MAX_COLS};
use crate::lsq::Rows;

/// An entry or column that is not a free variable.
pub(crate) const NONE: u32 = u32::MAX;

/// Rows are grouped for assembly: a run of consecutive rows whose free
/// columns are all columns of one of its rows (e.g. the three residuals of
/// one face, or the three coordinates of one tangential-fairness triple),
/// and later runs whose columns all lie in such a group's union (the same
/// face's orthogonality rows). A group accumulates its dense block
/// `Σ w g gᵀ` locally and scatters it once, so the pattern is unchanged and
/// the scatter traffic drops; each row's outer product touches only its
/// own columns of the union.
const GROUP_LOOKAHEAD: usize = 8;

/// Row groups and their column unions over some numbering of the free
/// variables, and the lower-triangular CSC pattern of `JᵀJ` they induce.
pub(crate) struct Structure {
    /// Per Jacobian entry: position in its group's union, or `NONE` if fixed.
    ent_local: Vec<u32>,
    /// Per Jacobian entry: its free column, or `NONE` if fixed.
    ent_col: Vec<u32>,
    /// Group `g` owns rows `grp_rows[grp_row[g]..grp_row[g+1]]`, union
    /// columns `union_col[grp_col[g]..grp_col[g+1]]`, slots from `grp_slot[g]`.
    grp_rows: Vec<u32>,
    grp_row: Vec<usize>,
    grp_col: Vec<usize>,
    grp_slot: Vec<usize>,
    union_col: Vec<u32>,
    /// Per group, the lower-triangle pairs `(p, q ≤ p)` of its union.
    slots: Vec<u32>,
    pub(crate) col_ptr: Vec<u32>,
    pub(crate) row_idx: Vec<u32>,
    pub(crate) diag_slot: Vec<usize>,
    /// Slots with the `DECOUPLED` bit index this table: the diagonal slots
    /// of the pair's two variables, which receive `|h_pq|` each.
    decoupled: Vec<(u32, u32)>,
}

/// `a ⊆ b` for sorted, deduplicated lists.
fn is_subset(a: &[u32], b: &[u32]) -> bool {
    let mut j = 0;
    a.iter().all(|x| {
        while j < b.len() && b[j] < *x {
            j += 1;
        }
        j < b.len() && b[j] == *x
    })
}

/// Marks a slot of a decoupled pair (see [`Coupling`](crate::lsq::Coupling)).
const DECOUPLED: u32 = 1 << 31;

impl Structure {
    /// `full[c]`: the full variable of numbered free variable `c`, for the
    /// layout's coupling rule.
    pub(crate) fn build(
        rows: &Rows,
        reduced: &[u32],
        n_free: usize,
        layout: &Layout,
        full: &[usize],
    ) -> Result<Structure> {
        let n_rows = rows.len();
        // Distinct free columns per row, sorted: row `k`'s are
        // `rc[rc_ptr[k]..rc_ptr[k + 1]]` (one flat array, no allocation per row).
        let mut rc: Vec<u32> = Vec::with_capacity(rows.cols.len());
        let mut rc_ptr: Vec<usize> = Vec::with_capacity(n_rows + 1);
        rc_ptr.push(0);
        for k in 0..n_rows {
            let start = rc.len();
            rc.extend(
                rows.cols[rows.ptr[k]..rows.ptr[k + 1]]
                    .iter()
                    .map(|&c| reduced[c])
                    .filter(|&c| c != NONE),
            );
            let d = &mut rc[start..];
            d.sort_unstable();
            let mut len = usize::from(!d.is_empty());
            for i in 1..d.len() {
                if d[i] != d[len - 1] {
                    d[len] = d[i];
                    len += 1;
                }
            }
            rc.truncate(start + len);
            rc_ptr.push(rc.len());
        }
        let rcol = |k: usize| &rc[rc_ptr[k]..rc_ptr[k + 1]];
        // Greedy grouping of consecutive rows with a short lookahead. The
        // union's size is counted with a per-column stamp (the run's first
        // row) instead of sorting it at every lookahead step.
        let mut runs: Vec<(usize, usize, Vec<u32>)> = Vec::new();
        let mut stamp = vec![u32::MAX; n_free];
        let mut k = 0;
        while k < n_rows {
            let mark = k as u32;
            let mut best = k;
            let first = rcol(k);
            for &c in first {
                stamp[c as usize] = mark;
            }
            let mut n_uni = first.len();
            let mut widest = first.len();
            for e in k + 1..(k + GROUP_LOOKAHEAD).min(n_rows) {
                let r = rcol(e);
                for &c in r {
                    if stamp[c as usize] != mark {
                        stamp[c as usize] = mark;
                        n_uni += 1;
                    }
                }
                if n_uni > GROUP_MAX_COLS {
                    break;
                }
                widest = widest.max(r.len());
                if widest == n_uni {
                    best = e;
                }
            }
            let mut u: Vec<u32> = rc[rc_ptr[k]..rc_ptr[best + 1]].to_vec();
            u.sort_unstable();
            u.dedup();
            runs.push((k, best + 1, u));
            k = best + 1;
        }
        drop(stamp);
        // Runs whose columns all lie in an earlier group's union join that
        // group (e.g. a face's orthogonality rows join its isometry rows,
        // a vertex triple's plain-fairness rows its tangential ones): one
        // dense block and one scatter instead of two.
        // Per free column, the groups whose union holds it and its position
        // in that union.
        let mut hosts_of: Vec<Vec<(usize, usize)>> = vec![Vec::new(); n_free];
        let mut members: Vec<Vec<usize>> = Vec::new(); // group → its runs
        let mut unions: Vec<Vec<u32>> = Vec::new();
        for (r, (_, _, u)) in runs.iter().enumerate() {
            let host = u.first().and_then(|c| {
                hosts_of[*c as usize]
                    .iter()
                    .map(|&(h, _)| h)
                    .filter(|&h| unions[h].len() >= u.len() && is_subset(u, &unions[h]))
                    .min_by_key(|&h| unions[h].len())
            });
            match host {
                Some(h) => members[h].push(r),
                None => {
                    let g = unions.len();
                    for (i, &c) in u.iter().enumerate() {
                        hosts_of[c as usize].push((g, i));
                    }
                    unions.push(u.clone());
                    members.push(vec![r]);
                }
            }
        }
        let mut grp_rows: Vec<u32> = Vec::with_capacity(n_rows);
        let mut grp_row = vec![0];
        let mut grp_col = vec![0];
        let mut union_col: Vec<u32> = Vec::new();
        let mut ent_local = vec![NONE; rows.cols.len()];
        // Position of each column in the current group's union.
        let mut local = vec![NONE; n_free];
        for (u, runs_of) in unions.iter().zip(&members) {
            for (i, &c) in u.iter().enumerate() {
                local[c as usize] = i as u32;
            }
            for &r in runs_of {
                let (r0, r1, _) = runs[r];
                for row in r0..r1 {
                    grp_rows.push(row as u32);
                    for e in rows.ptr[row]..rows.ptr[row + 1] {
                        let c = reduced[rows.cols[e]];
                        if c != NONE {
                            ent_local[e] = local[c as usize];
                        }
                    }
                }
            }
            grp_row.push(grp_rows.len());
            union_col.extend_from_slice(u);
            grp_col.push(union_col.len());
        }
        drop((rc, rc_ptr, local));
        let n_groups = grp_row.len() - 1;

        // Lower-triangle pattern, plus the whole diagonal (damping), column
        // by column from the groups holding each column (`hosts_of`): a
        // stamp per row keeps each entry once, so only distinct rows are
        // sorted. Then each group pair's slot is read off the column's
        // positions, with no search.
        let mut grp_slot = Vec::with_capacity(n_groups + 1);
        grp_slot.push(0usize);
        for g in 0..n_groups {
            let u = grp_col[g + 1] - grp_col[g];
            grp_slot.push(grp_slot[g] + u * (u + 1) / 2);
        }
        let mut slots = vec![NONE; grp_slot[n_groups]];
        let mut col_ptr: Vec<u32> = Vec::with_capacity(n_free + 1);
        let mut row_idx: Vec<u32> = Vec::new();
        col_ptr.push(0);
        let mut stamp = vec![NONE; n_free];
        let mut pos = vec![0u32; n_free];
        let mut list: Vec<u32> = Vec::new();
        let cells = layout.cells(full);
        let keeps = |a: usize, q: usize| match &cells {
            Some(c) => cells_keep(c[a], c[q]),
            None => true,
        };
        for q in 0..n_free {
            list.clear();
            list.push(q as u32);
            stamp[q] = q as u32;
            for &(g, pq) in &hosts_of[q] {
                let u = &union_col[grp_col[g]..grp_col[g + 1]];
                for (p, &a) in u.iter().enumerate().skip(pq) {
                    // u is sorted: a ≥ q. A stamped row is kept (the
                    // diagonal always is); the slot holds the row for now.
                    let kept = stamp[a as usize] == q as u32
                        || keeps(a as usize, q) && {
                            stamp[a as usize] = q as u32;
                            list.push(a);
                            true
                        };
                    if kept {
                        slots[grp_slot[g] + p * (p + 1) / 2 + pq] = a;
                    }
                }
            }
            list.sort_unstable();
            let base = row_idx.len();
            if base + list.len() >= (i32::MAX as usize) / 2 {
                return Err(Error::Numerical("normal-equation pattern too large".into()));
            }
            for (i, &r) in list.iter().enumerate() {
                pos[r as usize] = (base + i) as u32;
            }
            row_idx.extend_from_slice(&list);
            col_ptr.push(row_idx.len() as u32);
            // Slot of pair (p, pq) of group g: `grp_slot[g] + p(p+1)/2 + pq`;
            // kept ones now get their position in the column.
            for &(g, pq) in &hosts_of[q] {
                let n_u = grp_col[g + 1] - grp_col[g];
                for p in pq..n_u {
                    let slot = &mut slots[grp_slot[g] + p * (p + 1) / 2 + pq];
                    if *slot != NONE {
                        *slot = pos[*slot as usize];
                    }
                }
            }
        }
        drop((stamp, pos, list, hosts_of));
        let diag_slot: Vec<usize> = (0..n_free).map(|c| col_ptr[c] as usize).collect();
        // Decoupled pairs, numbered in group order: both diagonal slots.
        let mut decoupled = Vec::new();
        for g in 0..n_groups {
            let u = &union_col[grp_col[g]..grp_col[g + 1]];
            let mut slot = grp_slot[g];
            for p in 0..u.len() {
                for &q in &u[..=p] {
                    if slots[slot] == NONE {
                        slots[slot] = DECOUPLED | decoupled.len() as u32;
                        decoupled.push((
                            diag_slot[u[p] as usize] as u32,
                            diag_slot[q as usize] as u32,
                        ));
                    }
                    slot += 1;
                }
            }
        }
        let ent_col = rows.cols.iter().map(|&c| reduced[c]).collect();
        Ok(Structure {
            ent_local,
            ent_col,
            grp_rows,
            grp_row,
            grp_col,
            grp_slot,
            union_col,
            slots,
            col_ptr,
            row_idx,
            diag_slot,
            decoupled,
        })
    }

    pub(crate) fn symbolic(&self, n: usize) -> SymbolicSparseColMatRef<'_, u32> {
        debug_assert_eq!(self.col_ptr.len(), n + 1);
        // SAFETY: built by `Structure::build`: `col_ptr` is non-decreasing
        // from 0 to `row_idx.len()`, every column's row indices are sorted,
        // unique and below `n` (checked once in `Pattern::build`).
        unsafe { SymbolicSparseColMatRef::new_unchecked(n, n, &self.col_ptr, None, &self.row_idx) }
    }

    /// `g = JᵀWr`, and the change of `√W·J` from `kept` (a copy made by
    /// [`Structure::weighted_jacobian`] for the same pattern): returns
    /// `(‖√W J − kept‖², ‖√W J‖²)` over the free entries. One pass over the
    /// rows, none over the normal matrix.
    pub(crate) fn gradient_and_change(
        &self,
        rows: &Rows,
        weights: &[f64],
        kept: &[f64],
        g: &mut [f64],
    ) -> (f64, f64) {
        g.iter_mut().for_each(|v| *v = 0.0);
        let (mut diff, mut norm) = (0.0f64, 0.0f64);
        for row in 0..rows.len() {
            let w = weights[row];
            let (wr, sw) = (w * rows.res[row], w.sqrt());
            let (mut d_row, mut n_row) = (0.0, 0.0);
            for e in rows.ptr[row]..rows.ptr[row + 1] {
                let c = self.ent_col[e];
                if c != NONE {
                    let v = rows.vals[e];
                    g[c as usize] += wr * v;
                    let (a, k) = (sw * v, kept[e]);
                    d_row += (a - k) * (a - k);
                    n_row += a * a;
                }
            }
            diff += d_row;
            norm += n_row;
        }
        (diff, norm)
    }

    /// `out[e] = √w·J_e` per Jacobian entry (0 on fixed columns).
    pub(crate) fn weighted_jacobian(&self, rows: &Rows, weights: &[f64], out: &mut Vec<f64>) {
        out.clear();
        out.resize(rows.vals.len(), 0.0);
        for row in 0..rows.len() {
            let sw = weights[row].sqrt();
            for e in rows.ptr[row]..rows.ptr[row + 1] {
                if self.ent_col[e] != NONE {
                    out[e] = sw * rows.vals[e];
                }
            }
        }
    }

    /// `δᵀJᵀWJδ = Σ_k w_k (J_k δ)²`, the Gauss–Newton model's curvature
    /// along `δ` (over free columns).
    pub(crate) fn model_curvature(&self, rows: &Rows, weights: &[f64], delta: &[f64]) -> f64 {
        (0..rows.len())
            .map(|row| {
                let jd: f64 = (rows.ptr[row]..rows.ptr[row + 1])
                    .filter(|&e| self.ent_col[e] != NONE)
                    .map(|e| rows.vals[e] * delta[self.ent_col[e] as usize])
                    .sum();
                weights[row] * jd * jd
            })
            .sum()
    }

    /// Scatter-add `JᵀWJ` into `a` and `JᵀWr` into `g` (both zeroed first).
    ///
    /// Each group's rows are gathered into a dense `m × u` block `G` over
    /// the group's union of columns; `GᵀWG` is formed by a small dense kernel
    /// (`kernel::group_block`) and its lower triangle scattered to the group's
    /// slots.
    pub(crate) fn assemble(&self, rows: &Rows, weights: &[f64], a: &mut [f64], g: &mut [f64]) {
        a.iter_mut().for_each(|v| *v = 0.0);
        g.iter_mut().for_each(|v| *v = 0.0);
        let mut blk = GroupBlock::new();
        let kernel = group_kernel();
        for grp in 0..self.grp_row.len() - 1 {
            let cols = &self.union_col[self.grp_col[grp]..self.grp_col[grp + 1]];
            let u = cols.len();
            if u == 0 {
                continue;
            }
            blk.start(u);
            let mut any = false;
            for &row in &self.grp_rows[self.grp_row[grp]..self.grp_row[grp + 1]] {
                let row = row as usize;
                let w = weights[row];
                if w == 0.0 {
                    continue;
                }
                any = true;
                if blk.m == BLOCK_ROWS {
                    kernel(&mut blk);
                }
                let gr = blk.next_row(w, w * rows.res[row]);
                for e in rows.ptr[row]..rows.ptr[row + 1] {
                    let l = self.ent_local[e];
                    if l != NONE {
                        gr[l as usize] += rows.vals[e];
                    }
                }
            }
            if !any {
                continue;
            }
            kernel(&mut blk);
            for (&c, &v) in cols.iter().zip(&blk.gsum[..u]) {
                g[c as usize] += v;
            }
            let mut slots = self.slots[self.grp_slot[grp]..].iter();
            for p in 0..u {
                for &v in &blk.h[p * u..=p * u + p] {
                    let slot = *slots.next().expect("one slot per pair");
                    if slot & DECOUPLED == 0 {
                        a[slot as usize] += v;
                    } else {
                        let (sp, sq) = self.decoupled[(slot & !DECOUPLED) as usize];
                        a[sp as usize] += v.abs();
                        a[sq as usize] += v.abs();
                    }
                }
            }
        }
    }
}
