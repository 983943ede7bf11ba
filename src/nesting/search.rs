//! Ruin-and-recreate over the sheets of a bottom-left fill.
//!
//! In: pieces and the sheets of a first fill, an iteration budget
//! (`effort`). Out: the sheets, never using more of them. Each iteration
//! is one of two moves, drawn from a fixed-seed generator, so a budget is
//! a number of moves, not a time, and the result is the same on every run:
//! - *drain the weakest*: move the parts of the least-filled sheet that the
//!   others take (largest first, each to the first sheet that takes it);
//!   the sheet goes when all of them move;
//! - *repack*: take the least-filled sheet and one or two others, clear
//!   them and fill them again from their parts in a perturbed
//!   largest-first order; kept when it needs fewer sheets, or as many with
//!   a sum of squared filled areas at least as large (which drains the
//!   weakest sheet, so a later move can empty it).
//!
//! Not in the paper.

use super::fill::{first_fit, Piece, Setup, SheetLayout};

/// splitmix64: a tiny, well-known generator; the seed is fixed.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in 0..n (n > 0).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
}

/// The fixed seed of every nesting.
pub const SEED: u64 = 0x1505_a9e1;

/// Iterations between two progress reports.
pub const PROGRESS_BATCH: u32 = 10;

/// Index of the least-filled sheet (the first of equals).
fn weakest(sheets: &[SheetLayout]) -> usize {
    let mut w = 0;
    for (k, s) in sheets.iter().enumerate() {
        if s.area < sheets[w].area {
            w = k;
        }
    }
    w
}

fn pieces_of(sheet: &SheetLayout) -> Vec<usize> {
    sheet.spots.iter().map(|(s, _)| s.piece).collect()
}

/// Largest first; ties by index.
fn by_area(pieces: &[Piece], ids: &mut [usize]) {
    ids.sort_by(|&a, &b| pieces[b].area.total_cmp(&pieces[a].area).then(a.cmp(&b)));
}

/// Move what parts of sheet `w` the other sheets take (largest first, each
/// to the first that takes it); `None` if none moves. Moving area off the
/// least-filled sheet always raises the sum of squared filled areas; an
/// emptied sheet goes.
fn drain_weakest(
    setup: &Setup,
    pieces: &[Piece],
    sheets: &[SheetLayout],
    w: usize,
) -> Option<Vec<SheetLayout>> {
    let mut ids = pieces_of(&sheets[w]);
    by_area(pieces, &mut ids);
    let mut rest: Vec<SheetLayout> = sheets
        .iter()
        .enumerate()
        .filter(|&(k, _)| k != w)
        .map(|(_, s)| s.clone())
        .collect();
    let mut stay = Vec::new();
    for i in ids {
        if !rest.iter_mut().any(|s| s.insert(setup, i, &pieces[i])) {
            stay.push(i);
        }
    }
    if stay.len() == sheets[w].spots.len() {
        return None;
    }
    if !stay.is_empty() {
        // The parts that stay, refilled onto a fresh sheet in their order.
        let mut left = Vec::new();
        first_fit(setup, pieces, &stay, &mut left);
        if left.len() != 1 {
            return None;
        }
        rest.insert(w, left.pop().expect("one sheet"));
    }
    Some(rest)
}

/// Improve `sheets` by `effort` moves; `progress` gets the moves done.
pub fn improve(
    setup: &Setup,
    pieces: &[Piece],
    sheets: &mut Vec<SheetLayout>,
    effort: u32,
    progress: &dyn Fn(u64),
) {
    let mut rng = Rng::new(SEED);
    for it in 0..effort {
        if it % PROGRESS_BATCH == 0 {
            progress(it as u64);
        }
        if sheets.len() < 2 {
            break;
        }
        let w = weakest(sheets);
        if rng.unit() < 0.2 {
            if let Some(rest) = drain_weakest(setup, pieces, sheets, w) {
                *sheets = rest;
            }
            continue;
        }
        // The weakest and one or two others.
        let k = (2 + rng.below(2)).min(sheets.len());
        // The others from the least-filled third: weak sheets' parts are
        // the ones that may share a sheet instead.
        let mut by_fill: Vec<usize> = (0..sheets.len()).collect();
        by_fill.sort_by(|&a, &b| sheets[a].area.total_cmp(&sheets[b].area).then(a.cmp(&b)));
        let pool = sheets.len().div_ceil(3).max(k).min(sheets.len());
        let mut chosen = vec![w];
        while chosen.len() < k {
            let c = by_fill[rng.below(pool)];
            if !chosen.contains(&c) {
                chosen.push(c);
            }
        }
        chosen.sort_unstable();
        let mut ids: Vec<usize> = chosen.iter().flat_map(|&c| pieces_of(&sheets[c])).collect();
        // Largest first, perturbed: each area scaled by up to +40 %.
        let keys: Vec<(f64, usize)> = ids
            .iter()
            .map(|&i| (pieces[i].area * (1.0 + 0.4 * rng.unit()), i))
            .collect();
        let mut keyed = keys;
        keyed.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        ids = keyed.into_iter().map(|(_, i)| i).collect();
        let mut fresh: Vec<SheetLayout> = Vec::new();
        first_fit(setup, pieces, &ids, &mut fresh);
        let placed: usize = fresh.iter().map(|s| s.spots.len()).sum();
        if placed != ids.len() || fresh.len() > k {
            continue;
        }
        let sq = |v: &mut dyn Iterator<Item = f64>| v.map(|a| a * a).sum::<f64>();
        let old = sq(&mut chosen.iter().map(|&c| sheets[c].area));
        let new = sq(&mut fresh.iter().map(|s| s.area));
        if fresh.len() < k || new >= old {
            // The new sheets take the chosen ones' places; emptied ones go.
            let mut fresh = fresh.into_iter();
            let mut next: Vec<SheetLayout> = Vec::with_capacity(sheets.len());
            for (idx, s) in std::mem::take(sheets).into_iter().enumerate() {
                if chosen.contains(&idx) {
                    if let Some(f) = fresh.next() {
                        next.push(f);
                    }
                } else {
                    next.push(s);
                }
            }
            *sheets = next;
        }
    }
    progress(effort as u64);
}
