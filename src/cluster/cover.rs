//! The fewest molds for given feasible intervals: minimum point cover of
//! intervals (paper §5.1: "this set is as small as possible";
//! `docs/design.md`, "Fewest molds").
//!
//! In: one closed interval `[lo_p, hi_p]` per panel (of one mold kind, in
//! `|K|`). Out: [`Cover`] — the fewest points such that every interval
//! contains one, and each interval's group.
//!
//! Greedy by right end (Kleinberg & Tardos §4.1): sort by `hi`; put a point
//! at the `hi` of the first interval not yet covered; every interval
//! containing that point joins its group; repeat. It is optimal: the first
//! uncovered interval `I` must hold some point of any cover, and no point of
//! `I` stabs more of the remaining intervals than `hi(I)` does, since every
//! remaining interval ends at or after `hi(I)`. Each group's intervals all
//! contain its point, so their common part `[max lo, min hi]` is not empty.
//!
//! Ties are broken by `(hi, lo, index)`, so the result is a pure function of
//! the input.

/// One group of a [`Cover`].
#[derive(Clone, Debug, PartialEq)]
pub struct Group {
    /// The stabbing point (the `hi` of the group's first interval).
    pub point: f64,
    /// Indices of the intervals it stabs, increasing.
    pub members: Vec<usize>,
    /// The common part of its members' intervals `[max lo, min hi]`.
    pub common: [f64; 2],
}

impl Group {
    /// The point of the common part nearest, in ratio, to every value of
    /// `[lo, hi]` (`0 < lo ≤ hi`): their geometric middle `√(lo·hi)` moved
    /// into the common part. The fewest molds place a mold there for its
    /// members' best curvatures `[K*min, K*max]`.
    pub fn nearest(&self, [lo, hi]: [f64; 2]) -> f64 {
        (lo * hi).sqrt().clamp(self.common[0], self.common[1])
    }
}

/// The groups of a minimum point cover, by increasing point.
#[derive(Clone, Debug, PartialEq)]
pub struct Cover {
    pub groups: Vec<Group>,
    /// `group_of[p]` indexes `groups`.
    pub group_of: Vec<usize>,
}

/// Minimum point cover of `intervals` (`[lo, hi]`, `lo ≤ hi`, finite).
///
/// Panics on an interval that is not finite or has `lo > hi`.
pub fn min_point_cover(intervals: &[[f64; 2]]) -> Cover {
    for (i, &[lo, hi]) in intervals.iter().enumerate() {
        assert!(
            lo.is_finite() && hi.is_finite() && lo <= hi,
            "interval {i} is not a finite [lo, hi]: [{lo}, {hi}]"
        );
    }
    let mut order: Vec<usize> = (0..intervals.len()).collect();
    order.sort_by(|&a, &b| {
        let (x, y) = (intervals[a], intervals[b]);
        x[1].total_cmp(&y[1])
            .then(x[0].total_cmp(&y[0]))
            .then(a.cmp(&b))
    });
    let mut group_of = vec![usize::MAX; intervals.len()];
    let mut groups: Vec<Group> = Vec::new();
    for &first in &order {
        if group_of[first] != usize::MAX {
            continue;
        }
        let point = intervals[first][1];
        let g = groups.len();
        // Every uncovered interval that contains the point: those after
        // `first` in the order end at or after it, so only `lo` decides.
        let members: Vec<usize> = order
            .iter()
            .copied()
            .filter(|&q| group_of[q] == usize::MAX && intervals[q][0] <= point)
            .filter(|&q| intervals[q][1] >= point)
            .collect();
        let mut common = [f64::NEG_INFINITY, f64::INFINITY];
        for &q in &members {
            group_of[q] = g;
            common[0] = common[0].max(intervals[q][0]);
            common[1] = common[1].min(intervals[q][1]);
        }
        let mut members = members;
        members.sort_unstable();
        groups.push(Group {
            point,
            members,
            common,
        });
    }
    Cover { groups, group_of }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The size of a minimum cover by exhaustion: candidate points are the
    /// right ends (some minimum cover uses only right ends), every subset
    /// of them by increasing size.
    fn brute_force(iv: &[[f64; 2]]) -> usize {
        let mut ends: Vec<f64> = iv.iter().map(|i| i[1]).collect();
        ends.sort_by(f64::total_cmp);
        ends.dedup();
        let m = ends.len();
        (0..1usize << m)
            .filter(|mask| {
                iv.iter().all(|i| {
                    (0..m).any(|b| mask & (1 << b) != 0 && i[0] <= ends[b] && ends[b] <= i[1])
                })
            })
            .map(|mask| mask.count_ones() as usize)
            .min()
            .unwrap_or(0)
    }

    /// A small deterministic generator (xorshift), so the test needs no
    /// crate and always sees the same instances.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    #[test]
    fn greedy_equals_brute_force_on_1000_random_instances() {
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        let mut sizes = [0usize; 13];
        for case in 0..1000 {
            let n = 1 + (rng.next() * 12.0) as usize;
            // Mix of widths, with shared ends now and then (ties).
            let iv: Vec<[f64; 2]> = (0..n)
                .map(|_| {
                    // Positive, as curvature magnitudes are.
                    let a = 1.0 + (rng.next() * 20.0).round() / 2.0;
                    let w = if rng.next() < 0.2 {
                        0.0
                    } else {
                        (rng.next() * 6.0).round() / 2.0
                    };
                    [a, a + w]
                })
                .collect();
            let c = min_point_cover(&iv);
            assert_eq!(c.groups.len(), brute_force(&iv), "case {case}: {iv:?}");
            for (p, i) in iv.iter().enumerate() {
                let g = &c.groups[c.group_of[p]];
                assert!(i[0] <= g.point && g.point <= i[1], "case {case}: {p}");
                assert!(g.common[0] <= g.common[1], "case {case}");
                // The members' midpoints' range, as the fewest molds use it.
                let mids = g.members.iter().map(|&m| 0.5 * (iv[m][0] + iv[m][1]));
                let best = mids.fold([f64::INFINITY, 0.0f64], |[a, b], x| [a.min(x), b.max(x)]);
                let k = g.nearest(best);
                assert!(i[0] <= k && k <= i[1], "case {case}: mold outside {i:?}");
            }
            sizes[c.groups.len()] += 1;
        }
        // The instances reach covers of many sizes, not just 1 or 2.
        assert!(sizes.iter().filter(|&&s| s > 0).count() >= 5, "{sizes:?}");
    }

    #[test]
    fn three_separated_intervals_need_three_points_two_overlapping_two() {
        let c = min_point_cover(&[[1.0, 1.2], [2.0, 2.4], [4.0, 4.8], [1.1, 1.3]]);
        assert_eq!(c.groups.len(), 3);
        assert_eq!(c.groups[0].members, vec![0, 3]);
        assert_eq!(c.groups[0].common, [1.1, 1.2]);
        let c = min_point_cover(&[[1.0, 2.1], [2.0, 4.1], [4.0, 4.8]]);
        assert_eq!(c.groups.len(), 2);
        assert!(min_point_cover(&[]).groups.is_empty());
    }
}
