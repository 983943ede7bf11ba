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
        // row) instead of sorting it at every lookahead step. A run ends
        // where its widest row holds the whole union, so that row's sorted
        // columns *are* the union: a run is (first row, end, that row), and
        // no union is sorted or copied.
        let mut runs: Vec<(u32, u32, u32)> = Vec::new();
        let mut stamp = vec![u32::MAX; n_free];
        let mut k = 0;
        while k < n_rows {
            let mark = k as u32;
            let (mut best, mut best_row) = (k, k);
            let first = rcol(k);
            for &c in first {
                stamp[c as usize] = mark;
            }
            let mut n_uni = first.len();
            let (mut widest, mut widest_row) = (first.len(), k);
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
                if r.len() > widest {
                    (widest, widest_row) = (r.len(), e);
                }
                if widest == n_uni {
                    (best, best_row) = (e, widest_row);
                }
            }
            runs.push((k as u32, (best + 1) as u32, best_row as u32));
            k = best + 1;
        }
        drop(stamp);
        // Runs whose columns all lie in an earlier group's union join that
        // group (e.g. a face's orthogonality rows join its isometry rows,
        // a vertex triple's plain-fairness rows its tangential ones): one
        // dense block and one scatter instead of two; the host is the
        // smallest such union, the earliest group on a tie. A group's union
        // is again one row's columns (`grp_urow`). The groups holding each
        // column, with its position in their union, are a linked list per
        // column in flat arrays (newest first: `host_head` and the links in
        // `host_ent`), so no `Vec` is allocated per column, run or group.
        let mut grp_urow: Vec<u32> = Vec::new();
        let mut run_grp: Vec<u32> = Vec::with_capacity(runs.len());
        let mut host_head = vec![NONE; n_free];
        let mut host_ent: Vec<(u32, u32, u32)> = Vec::new(); // (group, position, next)
        for &(_, _, ur) in &runs {
            let u = rcol(ur as usize);
            let mut host: Option<(usize, u32)> = None; // (union size, group)
            if let Some(&c0) = u.first() {
                let mut e = host_head[c0 as usize];
                while e != NONE {
                    let (h, _, next) = host_ent[e as usize];
                    let hu = rcol(grp_urow[h as usize] as usize);
                    if hu.len() >= u.len()
                        && host.is_none_or(|b| (hu.len(), h) < b)
                        && is_subset(u, hu)
                    {
                        host = Some((hu.len(), h));
                    }
                    e = next;
                }
            }
            match host {
                Some((_, h)) => run_grp.push(h),
                None => {
                    let g = grp_urow.len() as u32;
                    for (i, &c) in u.iter().enumerate() {
                        let e = host_ent.len() as u32;
                        host_ent.push((g, i as u32, host_head[c as usize]));
                        host_head[c as usize] = e;
                    }
                    grp_urow.push(ur);
                    run_grp.push(g);
                }
            }
        }
        let n_groups = grp_urow.len();
        // Each group's runs in run order (a counting sort of `run_grp`).
        let mut member_ptr = vec![0usize; n_groups + 1];
        for &g in &run_grp {
            member_ptr[g as usize + 1] += 1;
        }
        for g in 0..n_groups {
            member_ptr[g + 1] += member_ptr[g];
        }
        let mut next_member = member_ptr.clone();
        let mut members = vec![0u32; runs.len()];
        for (r, &g) in run_grp.iter().enumerate() {
            members[next_member[g as usize]] = r as u32;
            next_member[g as usize] += 1;
        }
        drop((run_grp, next_member));
        let mut grp_rows: Vec<u32> = Vec::with_capacity(n_rows);
        let mut grp_row = Vec::with_capacity(n_groups + 1);
        let mut grp_col = Vec::with_capacity(n_groups + 1);
        grp_row.push(0);
        grp_col.push(0);
        let mut union_col: Vec<u32> = Vec::new();
        let mut ent_local = vec![NONE; rows.cols.len()];
        // Position of each column in the current group's union.
        let mut local = vec![NONE; n_free];
        for (g, &ur) in grp_urow.iter().enumerate() {
            let u = rcol(ur as usize);
            for (i, &c) in u.iter().enumerate() {
                local[c as usize] = i as u32;
            }
            for &r in &members[member_ptr[g]..member_ptr[g + 1]] {
                let (r0, r1, _) = runs[r as usize];
                for row in r0 as usize..r1 as usize {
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
        // The groups holding each column in group order, flattened.
        let mut host_ptr = vec![0usize; n_free + 1];
        for c in 0..n_free {
            let mut n = 0;
            let mut e = host_head[c];
            while e != NONE {
                n += 1;
                e = host_ent[e as usize].2;
            }
            host_ptr[c + 1] = host_ptr[c] + n;
        }
        let mut hosts = vec![(0u32, 0u32); host_ent.len()];
        for c in 0..n_free {
            // The list is newest first: fill from the end.
            let mut at = host_ptr[c + 1];
            let mut e = host_head[c];
            while e != NONE {
                let (g, i, next) = host_ent[e as usize];
                at -= 1;
                hosts[at] = (g, i);
                e = next;
            }
        }
        drop((
            rc, rc_ptr, local, host_head, host_ent, members, member_ptr, runs, grp_urow,
        ));

        // Lower-triangle pattern, plus the whole diagonal (damping), column
        // by column from the groups holding each column (`hosts`): a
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
        let mut decoupled: Vec<(u32, u32)> = Vec::new();
        let cells = layout.cells(full);
        let keeps = |a: usize, q: usize| match &cells {
            Some(c) => cells_keep(c[a], c[q]),
            None => true,
        };
        for q in 0..n_free {
            list.clear();
            list.push(q as u32);
            stamp[q] = q as u32;
            for &(g, pq) in &hosts[host_ptr[q]..host_ptr[q + 1]] {
                let (g, pq) = (g as usize, pq as usize);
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
            // kept ones now get their position in the column, decoupled
            // ones an entry of `decoupled` (their columns for now).
            for &(g, pq) in &hosts[host_ptr[q]..host_ptr[q + 1]] {
                let (g, pq) = (g as usize, pq as usize);
                let u = &union_col[grp_col[g]..grp_col[g + 1]];
                for (p, &a) in u.iter().enumerate().skip(pq) {
                    let slot = &mut slots[grp_slot[g] + p * (p + 1) / 2 + pq];
                    if *slot != NONE {
                        *slot = pos[*slot as usize];
                    } else {
                        *slot = DECOUPLED | decoupled.len() as u32;
                        decoupled.push((a, q as u32));
                    }
                }
            }
        }
        drop((stamp, pos, list, hosts, host_ptr));
        let diag_slot: Vec<usize> = (0..n_free).map(|c| col_ptr[c] as usize).collect();
        // A decoupled pair's two diagonal slots, now that every column is laid out.
        for d in &mut decoupled {
            *d = (col_ptr[d.0 as usize], col_ptr[d.1 as usize]);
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
