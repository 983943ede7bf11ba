//! A panel's feasible interval of mold curvatures (paper §5.1, "this set is
//! as small as possible"; `docs/design.md`, "Fewest molds").
//!
//! In: the panel's best curvature `|K*|` (registration up to scale, §4),
//! its merit there, and a probe `merit(|K|)`: the merit of registering the
//! panel onto a mold of curvature `K` (≤ 1 within the per-panel
//! tolerances). Out: [`Feasible`] — the interval `F = [lo, hi] ∋ K*` on which
//! the probed merit is at most `target` (1, the tolerance itself, for a
//! panel whose merit at `K*` is already above `target`), found to a resolution of
//! `resolution` in `ln |K|`, and every probe made.
//!
//! Per side of `K*`, in `x = ln(|K| / |K*|)`:
//! 1. probe the end of the search range, `x = ±reach`, and if it passes the
//!    middle `±reach/2` too; if both pass, the interval is cut at the range's
//!    end (`*_capped`): we never claim more than we probed;
//! 2. otherwise the edge lies before the first failing probe: a bracket
//!    `[x_pass, x_fail]`
//!    shrunk by regula falsi on `merit − target` with the Illinois rule
//!    (the merit grows about linearly in `|x|` away from `K*`), each estimate
//!    straddled by a second probe `0.9·resolution` past it, until the
//!    bracket is narrower than `resolution` (or `max_probes` are spent): 3–5
//!    probes where bisection needs 7.
//!
//! The end reported is always a probed passing point (or `K*` itself).
//! Every probe inside the returned interval passed, so the sampled merit
//! is an interval there; where it is not, the bracket keeps the part next
//! to `K*` (the largest sub-interval containing `K*` that the probes see).

/// Search parameters (defaults: ×4 each way, 2% resolution).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SearchOptions {
    /// `ln` of the widest factor searched on each side of `K*`.
    pub reach: f64,
    /// Stop when the bracket in `ln |K|` is narrower than this.
    pub resolution: f64,
    /// The merit a probe must reach to count as inside.
    pub target: f64,
    /// At most this many probes per side.
    pub max_probes: usize,
}

impl Default for SearchOptions {
    fn default() -> Self {
        SearchOptions {
            reach: 4f64.ln(),
            resolution: 1.02f64.ln(),
            target: FEASIBLE_MERIT,
            max_probes: 10,
        }
    }
}

/// The merit an interval's probes must reach: a tenth below the tolerance,
/// so the final registration (on a mold between the probes, refined onto
/// the common piece) keeps a margin.
pub const FEASIBLE_MERIT: f64 = 0.9;

/// One panel's feasible interval in `|K|`.
#[derive(Clone, Debug, PartialEq)]
pub struct Feasible {
    /// The best curvature `|K*|`.
    pub k_star: f64,
    /// The merit at `K*`.
    pub merit_star: f64,
    /// `[lo, hi]`, `lo ≤ |K*| ≤ hi`; `K*` ± the resolution when even `K*`
    /// is out of tolerance.
    pub lo: f64,
    pub hi: f64,
    /// The end was cut at the search range (the panel may take more).
    pub lo_capped: bool,
    pub hi_capped: bool,
    /// `(|K|, merit)` of every probe, in the order made.
    pub probes: Vec<(f64, f64)>,
}

impl Feasible {
    /// Whether a mold exists for the panel at all: within tolerance at K*.
    pub fn serviceable(&self) -> bool {
        self.merit_star <= 1.0
    }

    /// `[lo, hi]`.
    pub fn interval(&self) -> [f64; 2] {
        [self.lo, self.hi]
    }

    /// Shrink the interval so it excludes `k` (a mold curvature on which the
    /// panel failed): the end on `k`'s side moves just inside it, never past
    /// `K*`.
    pub fn exclude(&mut self, k: f64, o: &SearchOptions) {
        let step = (-o.resolution).exp();
        if k >= self.k_star {
            self.hi = (k * step).max(self.k_star).min(self.hi);
            self.hi_capped = false;
        } else {
            self.lo = (k / step).min(self.k_star).max(self.lo);
            self.lo_capped = false;
        }
    }
}

/// The feasible interval around `k_star` (`> 0`, finite) with merit
/// `merit_star` there; `probe(|K|)` gives the merit on a mold of curvature
/// `|K|`.
pub fn feasible_interval(
    k_star: f64,
    merit_star: f64,
    mut probe: impl FnMut(f64) -> f64,
    o: &SearchOptions,
) -> Feasible {
    let mut f = Feasible {
        k_star,
        merit_star,
        lo: k_star,
        hi: k_star,
        lo_capped: false,
        hi_capped: false,
        probes: Vec::new(),
    };
    // NaN never passes. Out of tolerance even at K*: no mold serves the
    // panel; the search's resolution around K*, so that such panels with
    // nearly equal K* share one mold.
    if !(merit_star <= 1.0) {
        let step = o.resolution.exp();
        (f.lo, f.hi) = (k_star / step, k_star * step);
        return f;
    }
    // Within tolerance but without the margin at K*: the tolerance itself
    // (the final registration verifies it).
    let o = &SearchOptions {
        target: if merit_star <= o.target {
            o.target
        } else {
            1.0
        },
        ..*o
    };
    for side in [-1.0, 1.0] {
        let mut eval = |x: f64| {
            let k = k_star * (side * x).exp();
            let m = probe(k);
            f.probes.push((k, m));
            m
        };
        let (x, capped) = edge(&mut eval, merit_star, o);
        let k = k_star * (side * x).exp();
        if side < 0.0 {
            (f.lo, f.lo_capped) = (k, capped);
        } else {
            (f.hi, f.hi_capped) = (k, capped);
        }
    }
    f
}

/// The farthest passing `x ∈ [0, reach]` next to 0 on one side (see the
/// module docs) and whether it is the range's end.
fn edge(eval: &mut impl FnMut(f64) -> f64, merit0: f64, o: &SearchOptions) -> (f64, bool) {
    let g = |m: f64| {
        if m.is_nan() {
            f64::INFINITY
        } else {
            m - o.target
        }
    };
    let (mut b, mut gb) = (o.reach, g(eval(o.reach)));
    if gb <= 0.0 {
        // The sampled check that the merit is an interval: the middle too.
        let mid = 0.5 * o.reach;
        let g_mid = g(eval(mid));
        if g_mid <= 0.0 {
            return (o.reach, true);
        }
        (b, gb) = (mid, g_mid);
    }
    gb = gb.min(1e6);
    let mut br = Bracket {
        a: 0.0,
        ga: g(merit0),
        b,
        gb,
        last_side: 0,
    };
    let mut probes = 1;
    while br.b - br.a > o.resolution && probes < o.max_probes {
        let w = br.b - br.a;
        let secant = br.a + w * (-br.ga) / (br.gb - br.ga);
        let x = if secant.is_finite() {
            let r = 0.5 * o.resolution;
            secant.clamp(br.a + r, br.b - r)
        } else {
            0.5 * (br.a + br.b)
        };
        let passed = br.shrink(x, g(eval(x)));
        probes += 1;
        // Straddle the estimate: one probe just past it on the other side,
        // so a good estimate closes the bracket to the resolution at once.
        let y = if passed {
            x + 0.9 * o.resolution
        } else {
            x - 0.9 * o.resolution
        };
        if br.b - br.a > o.resolution && y > br.a && y < br.b && probes < o.max_probes {
            br.shrink(y, g(eval(y)));
            probes += 1;
        }
    }
    (br.a, false)
}

/// Regula falsi's bracket: `g ≤ 0` (inside) at `a`, `g > 0` at `b`.
struct Bracket {
    a: f64,
    ga: f64,
    b: f64,
    gb: f64,
    /// Which end the last probe replaced (1: `a`, −1: `b`).
    last_side: i8,
}

impl Bracket {
    /// Replace the end on `gx`'s side by `x`; whether `x` is inside.
    fn shrink(&mut self, x: f64, gx: f64) -> bool {
        if gx <= 0.0 {
            (self.a, self.ga) = (x, gx);
            // Illinois: the end kept twice in a row has its value halved.
            if self.last_side == 1 {
                self.gb *= 0.5;
            }
            self.last_side = 1;
            true
        } else {
            (self.b, self.gb) = (x, gx.min(1e6));
            if self.last_side == -1 {
                self.ga *= 0.5;
            }
            self.last_side = -1;
            false
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The model merit of the plan: `√(m*² + c²x²)` with `x = ln(K/K*)`.
    fn model(k_star: f64, m0: f64, c_lo: f64, c_hi: f64) -> impl Fn(f64) -> f64 {
        move |k: f64| {
            let x = (k / k_star).ln();
            let c = if x < 0.0 { c_lo } else { c_hi };
            (m0 * m0 + c * c * x * x).sqrt()
        }
    }

    #[test]
    fn finds_both_edges_of_the_model_within_resolution() {
        let o = SearchOptions::default();
        let m = model(2.0, 0.1, 1.5, 3.0);
        let f = feasible_interval(2.0, m(2.0), &m, &o);
        // Exact edges: c·|x| = √(0.9² − 0.1²).
        let r = (0.81f64 - 0.01).sqrt();
        let (lo, hi) = (2.0 * (-r / 1.5).exp(), 2.0 * (r / 3.0).exp());
        assert!(
            f.lo >= lo && (f.lo / lo).ln() <= o.resolution,
            "{} vs {lo}",
            f.lo
        );
        assert!(
            f.hi <= hi && (hi / f.hi).ln() <= o.resolution,
            "{} vs {hi}",
            f.hi
        );
        assert!(!f.lo_capped && !f.hi_capped);
        // Every probe inside the interval passed.
        for &(k, merit) in &f.probes {
            if k >= f.lo && k <= f.hi {
                assert!(merit <= o.target, "{k}: {merit}");
            }
        }
        assert!(
            f.probes.len() <= 10,
            "{} probes: {:?}",
            f.probes.len(),
            f.probes
        );
    }

    #[test]
    fn a_flat_merit_is_capped_and_a_best_without_margin_is_searched_against_the_tolerance() {
        let o = SearchOptions::default();
        let f = feasible_interval(1.0, 0.2, |_| 0.3, &o);
        assert!(f.lo_capped && f.hi_capped);
        assert!((f.lo - 0.25).abs() < 1e-12 && (f.hi - 4.0).abs() < 1e-12);
        assert_eq!(f.probes.len(), 4);
        // Within tolerance at K* but without the margin: searched against 1.
        let f = feasible_interval(1.0, 0.95, |k: f64| 0.95 + k.ln().abs(), &o);
        assert!(f.serviceable() && !f.lo_capped && !f.hi_capped);
        assert!(f.hi > 1.03 && f.hi < 1.06 && f.lo < 1.0 / 1.03, "{f:?}");
        let f = feasible_interval(1.0, f64::NAN, |_| 0.3, &o);
        assert!(!f.serviceable());
        let f = feasible_interval(1.0, 1.5, |_| 0.3, &o);
        assert!(!f.serviceable() && f.probes.is_empty());
        assert!((f.hi / f.lo).ln() > 0.039 && (f.hi / f.lo).ln() < 0.041);
    }

    #[test]
    fn a_gap_in_the_merit_keeps_the_part_next_to_k_star() {
        // Passes on [1/1.5, 1.5] and again beyond 3: the edge found is 1.5.
        let o = SearchOptions::default();
        let m = |k: f64| {
            let x = k.ln().abs();
            if x <= 1.5f64.ln() || x >= 3f64.ln() {
                0.5
            } else {
                2.0
            }
        };
        let f = feasible_interval(1.0, 0.5, m, &o);
        assert!(f.hi <= 1.5 && f.hi > 1.5 / 1.03, "{}", f.hi);
        assert!(f.lo >= 1.0 / 1.5 && f.lo < 1.03 / 1.5, "{}", f.lo);
    }

    #[test]
    fn exclude_moves_the_end_on_the_failing_side_inside() {
        let o = SearchOptions::default();
        let mut f = feasible_interval(1.0, 0.2, |_| 0.3, &o);
        f.exclude(2.0, &o);
        assert!(f.hi < 2.0 && f.hi > 1.9 && !f.hi_capped);
        f.exclude(0.5, &o);
        assert!(f.lo > 0.5 && f.lo < 0.52);
        f.exclude(1.0, &o);
        assert!(f.hi >= 1.0 && f.lo <= 1.0);
    }
}
