//! The dense kernel of the engine's assembly (`docs/design.md`, "The
//! least-squares engine").
//!
//! In: one row group's Jacobian rows as a dense block `G` over the group's
//! union of `u ≤ 32` columns, with row weights `W` and residuals `r`. Out:
//! `h += GᵀWG` (full `u × u`) and `gsum += GᵀWr`, which the structure then
//! scatters. Unions of 3 to 16 columns (one face, one fairness triple) get
//! register-blocked code; the CPU's widest vector unit is chosen at run
//! time, without fused multiply-adds, so every CPU gives the same bits.

/// The widest row group's union of columns (see `structure.rs`): the
/// block's capacity.
pub(crate) const GROUP_MAX_COLS: usize = 32;

/// Rows of a [`GroupBlock`] between two kernel calls.
pub(crate) const BLOCK_ROWS: usize = 16;

/// One row group's Jacobian rows as a dense block over its union of `u`
/// columns, and the accumulated `h = GᵀWG` (full `u × u`, row-major) and
/// `gsum = GᵀWr`.
pub(crate) struct GroupBlock {
    pub(crate) u: usize,
    pub(crate) m: usize,
    pub(crate) g: [f64; BLOCK_ROWS * GROUP_MAX_COLS],
    pub(crate) w: [f64; BLOCK_ROWS],
    pub(crate) wr: [f64; BLOCK_ROWS],
    pub(crate) h: [f64; GROUP_MAX_COLS * GROUP_MAX_COLS],
    pub(crate) gsum: [f64; GROUP_MAX_COLS],
}

impl GroupBlock {
    pub(crate) fn new() -> Box<GroupBlock> {
        Box::new(GroupBlock {
            u: 0,
            m: 0,
            g: [0.0; BLOCK_ROWS * GROUP_MAX_COLS],
            w: [0.0; BLOCK_ROWS],
            wr: [0.0; BLOCK_ROWS],
            h: [0.0; GROUP_MAX_COLS * GROUP_MAX_COLS],
            gsum: [0.0; GROUP_MAX_COLS],
        })
    }

    pub(crate) fn start(&mut self, u: usize) {
        self.u = u;
        self.m = 0;
        self.h[..u * u].iter_mut().for_each(|v| *v = 0.0);
        self.gsum[..u].iter_mut().for_each(|v| *v = 0.0);
    }

    /// A zeroed row of `G` with weight `w` and weighted residual `wr`.
    pub(crate) fn next_row(&mut self, w: f64, wr: f64) -> &mut [f64] {
        let (m, u) = (self.m, self.u);
        self.w[m] = w;
        self.wr[m] = wr;
        self.m += 1;
        let row = &mut self.g[m * u..(m + 1) * u];
        row.iter_mut().for_each(|v| *v = 0.0);
        row
    }
}

/// `h += GᵀWG`, `gsum += GᵀWr` over the block's rows, which it then empties.
#[inline(always)]
fn group_block(b: &mut GroupBlock) {
    match b.u {
        3 => block_n::<3>(b),
        4 => block_n::<4>(b),
        6 => block_n::<6>(b),
        9 => block_n::<9>(b),
        12 => block_n::<12>(b),
        16 => block_n::<16>(b),
        _ => block_any(b),
    }
    b.m = 0;
}

/// [`group_block`] for a union of `N` columns: each row `p` of `h` is
/// accumulated in registers over the block's rows and stored once.
#[inline(always)]
fn block_n<const N: usize>(b: &mut GroupBlock) {
    let m = b.m;
    for p in 0..N {
        let mut acc = [0.0f64; N];
        let mut gp = 0.0;
        for r in 0..m {
            let row: &[f64; N] = b.g[r * N..r * N + N].try_into().expect("N columns");
            let a = b.w[r] * row[p];
            gp += b.wr[r] * row[p];
            for q in 0..N {
                acc[q] += a * row[q];
            }
        }
        b.gsum[p] += gp;
        let out: &mut [f64; N] = (&mut b.h[p * N..p * N + N]).try_into().expect("N columns");
        for q in 0..N {
            out[q] += acc[q];
        }
    }
}

#[inline(always)]
fn block_any(b: &mut GroupBlock) {
    let (m, u) = (b.m, b.u);
    for p in 0..u {
        for r in 0..m {
            let row = &b.g[r * u..(r + 1) * u];
            let a = b.w[r] * row[p];
            b.gsum[p] += b.wr[r] * row[p];
            for (hq, &gq) in b.h[p * u..(p + 1) * u].iter_mut().zip(row) {
                *hq += a * gq;
            }
        }
    }
}

/// The group kernel for this CPU: [`group_block`] compiled for AVX2 where
/// the CPU has it (the crate's baseline is SSE2). No fused multiply-adds
/// are formed either way, so both give the same bits.
pub(crate) fn group_kernel() -> fn(&mut GroupBlock) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            return |b| {
                // SAFETY: the CPU supports AVX2 (checked above).
                unsafe { group_block_avx2(b) }
            };
        }
    }
    |b| group_block(b)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn group_block_avx2(b: &mut GroupBlock) {
    group_block(b)
}
