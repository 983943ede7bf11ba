//! Exact weighted 1-D k-means by dynamic programming (the clustering step of
//! paper §5.1.1; the paper uses Lloyd's algorithm, which in 1-D we can replace
//! by the exact optimum — deterministic and independent of a start).
//!
//! In: values `x_i`, positive weights `w_i`, a cluster count `k ≥ 1`.
//! Out: [`KMeans1d`] — clusters as contiguous runs of the sorted values
//! minimizing `Σ_i w_i (x_i − μ_c(i))²`, with centres `μ_c` the weighted
//! means, ordered by increasing centre.
//!
//! Method: sort (ties by input index), merge equal values into one weighted
//! atom (equal values are never split), then the classic DP over atoms
//! `D[c][j] = min_i D[c−1][i] + SSE(i..j)` with `SSE` from shifted prefix
//! sums, `O(k m²)` for `m` distinct values. The number of clusters is
//! `min(k, m)`: never more clusters than distinct values. Ties between equal
//! costs go to the smallest split index (the earliest start of the last
//! cluster), so the result is a pure function of the input.

/// Result of [`kmeans_1d`].
#[derive(Clone, Debug, PartialEq)]
pub struct KMeans1d {
    /// Weighted cluster means, strictly increasing.
    pub centres: Vec<f64>,
    /// Cluster of each input value (index into `centres`).
    pub labels: Vec<usize>,
    /// The minimized weighted sum of squared deviations.
    pub cost: f64,
}

/// Weighted mean of `members` (indices into `values`), computed around the
/// smallest member so that equal values give their value exactly.
pub fn weighted_mean(values: &[f64], weights: &[f64], members: &[usize]) -> f64 {
    let x0 = members
        .iter()
        .map(|&i| values[i])
        .fold(f64::INFINITY, f64::min);
    let (mut sw, mut sd) = (0.0, 0.0);
    for &i in members {
        sw += weights[i];
        sd += weights[i] * (values[i] - x0);
    }
    let hi = members
        .iter()
        .map(|&i| values[i])
        .fold(f64::NEG_INFINITY, f64::max);
    (x0 + sd / sw).clamp(x0, hi)
}

/// Exact weighted k-means of finite `values` with positive finite `weights`.
///
/// Panics if the lengths differ, `k == 0` while values are given, or a value
/// or weight is not finite / a weight not positive.
#[allow(clippy::needless_range_loop)] // the DP reads clearest with indices
pub fn kmeans_1d(values: &[f64], weights: &[f64], k: usize) -> KMeans1d {
    assert_eq!(values.len(), weights.len(), "one weight per value");
    if values.is_empty() {
        return KMeans1d {
            centres: Vec::new(),
            labels: Vec::new(),
            cost: 0.0,
        };
    }
    assert!(k >= 1, "k-means needs at least one cluster");
    assert!(
        values.iter().all(|x| x.is_finite()),
        "k-means values must be finite"
    );
    assert!(
        weights.iter().all(|w| w.is_finite() && *w > 0.0),
        "k-means weights must be positive"
    );

    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_by(|&a, &b| values[a].total_cmp(&values[b]).then(a.cmp(&b)));

    // Atoms: runs of equal values.
    let mut atoms: Vec<(f64, f64, Vec<usize>)> = Vec::new(); // (value, weight, members)
    for &i in &order {
        match atoms.last_mut() {
            Some((x, w, m)) if *x == values[i] => {
                *w += weights[i];
                m.push(i);
            }
            _ => atoms.push((values[i], weights[i], vec![i])),
        }
    }
    let m = atoms.len();
    let kk = k.min(m);

    // Prefix sums of w, w·d, w·d² with d = x − shift (shift = weighted mean)
    // to keep the cancellation in SSE = Σwd² − (Σwd)²/Σw small.
    let wsum: f64 = atoms.iter().map(|a| a.1).sum();
    let shift = atoms[0].0 + atoms.iter().map(|a| a.1 * (a.0 - atoms[0].0)).sum::<f64>() / wsum;
    let mut p0 = vec![0.0; m + 1];
    let mut p1 = vec![0.0; m + 1];
    let mut p2 = vec![0.0; m + 1];
    for (t, a) in atoms.iter().enumerate() {
        let d = a.0 - shift;
        p0[t + 1] = p0[t] + a.1;
        p1[t + 1] = p1[t] + a.1 * d;
        p2[t + 1] = p2[t] + a.1 * d * d;
    }
    let sse = |i: usize, j: usize| -> f64 {
        // atoms i..j (exclusive), j > i
        let w = p0[j] - p0[i];
        let s = p1[j] - p1[i];
        (p2[j] - p2[i] - s * s / w).max(0.0)
    };

    // d[c][j]: best cost of the first j atoms in c+1 clusters; from[c][j]: start of the last cluster.
    let mut d = vec![vec![f64::INFINITY; m + 1]; kk];
    let mut from = vec![vec![0usize; m + 1]; kk];
    for j in 1..=m {
        d[0][j] = sse(0, j);
    }
    for c in 1..kk {
        for j in c + 1..=m {
            let (mut best, mut arg) = (f64::INFINITY, c);
            for i in c..j {
                let v = d[c - 1][i] + sse(i, j);
                if v < best {
                    best = v;
                    arg = i;
                }
            }
            d[c][j] = best;
            from[c][j] = arg;
        }
    }

    // Backtrack the segment starts.
    let mut starts = vec![0usize; kk];
    let mut j = m;
    for c in (1..kk).rev() {
        starts[c] = from[c][j];
        j = starts[c];
    }
    let mut labels = vec![0usize; values.len()];
    let mut centres = Vec::with_capacity(kk);
    for c in 0..kk {
        let end = if c + 1 < kk { starts[c + 1] } else { m };
        let members: Vec<usize> = atoms[starts[c]..end]
            .iter()
            .flat_map(|a| a.2.iter().copied())
            .collect();
        for &i in &members {
            labels[i] = c;
        }
        centres.push(weighted_mean(values, weights, &members));
    }
    KMeans1d {
        centres,
        labels,
        cost: d[kk - 1][m],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brute force over all contiguous partitions of sorted distinct values.
    fn brute(values: &[f64], k: usize) -> f64 {
        let n = values.len();
        let mut best = f64::INFINITY;
        // Each of the n-1 gaps is a cut or not; exactly k-1 cuts.
        for mask in 0u32..(1 << (n - 1)) {
            if mask.count_ones() as usize != k - 1 {
                continue;
            }
            let mut cost = 0.0;
            let mut start = 0;
            for e in 0..n {
                if e == n - 1 || mask & (1 << e) != 0 {
                    let seg = &values[start..=e];
                    let mu = seg.iter().sum::<f64>() / seg.len() as f64;
                    cost += seg.iter().map(|x| (x - mu) * (x - mu)).sum::<f64>();
                    start = e + 1;
                }
            }
            best = best.min(cost);
        }
        best
    }

    #[test]
    fn matches_brute_force() {
        let v = [0.3, 1.1, 1.2, 2.9, 3.0, 3.05, 5.5, 7.0, 7.1, 9.9];
        let w = vec![1.0; v.len()];
        for k in 1..=5 {
            let r = kmeans_1d(&v, &w, k);
            let b = brute(&v, k);
            assert!((r.cost - b).abs() < 1e-12, "k={k}: {} vs {b}", r.cost);
            assert_eq!(r.centres.len(), k);
            assert!(r.centres.windows(2).all(|c| c[0] < c[1]));
        }
    }

    #[test]
    fn weights_pull_the_centre() {
        let r = kmeans_1d(&[1.0, 2.0], &[3.0, 1.0], 1);
        assert!((r.centres[0] - 1.25).abs() < 1e-15);
    }

    #[test]
    fn equal_values_stay_together_and_are_exact() {
        let v = [0.1, 0.1, 0.1, 0.7, 0.7];
        let r = kmeans_1d(&v, &[1.0, 2.0, 3.0, 1.0, 1.0], 5);
        assert_eq!(r.centres, vec![0.1, 0.7]);
        assert_eq!(r.labels, vec![0, 0, 0, 1, 1]);
        assert_eq!(r.cost, 0.0);
    }

    #[test]
    fn ties_take_the_earliest_split() {
        // 0, 1, 2 into 2 clusters: {0}{1,2} and {0,1}{2} cost the same;
        // the earliest start of the last cluster is index 1.
        let r = kmeans_1d(&[2.0, 0.0, 1.0], &[1.0; 3], 2);
        assert_eq!(r.labels, vec![1, 0, 1]);
        assert_eq!(r.centres, vec![0.0, 1.5]);
    }
}
