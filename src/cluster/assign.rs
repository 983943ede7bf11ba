//! Assigning a mold to every panel by the paper's k-means (paper §5.1.1,
//! "Clustering"; `clustering.method = "kmeans"`), and the parts the fewest
//! molds share with it: the flat / K>0 / K<0 [`split`] and the
//! [`Clustering`] built from groups ([`from_groups`]).
//!
//! In: each panel's area-weighted mean Gaussian curvature `K_mean` and area,
//! and [`ClusterParams`].
//! Out: [`Clustering`] — the molds (`F` plane, `S1..` spheres, `N1..`
//! pseudospheres) with their curvature `K_i` and panels, and each panel's mold.
//!
//! 1. A panel is intrinsically flat when the dimensionless total curvature
//!    `|K_mean|·area` (the area of its Gauss image) is below
//!    `flat_threshold`. Default 1e-3: bending such a panel flat needs an
//!    in-plane strain of about `|K|·A/(6π)` ≈ 5e-5 (geodesic circles of
//!    radius `r` have circumference `2πr(1 − K r²/6)`), far below what sheet
//!    materials take up elastically. `K_mean = 0` and non-finite `K_mean`
//!    (a panel whose curvature could not be measured) are flat too.
//! 2. Panels with `K > 0` and `K < 0` are clustered separately by exact 1-D
//!    k-means ([`super::kmeans1d`]) into at most `positive_molds` /
//!    `negative_molds` clusters, weighted by panel area. With 0 molds of a
//!    sign, its panels go to the flat mold.
//! 3. Clusters whose centres agree within `merge_tolerance`, i.e.
//!    `|K_a − K_b| ≤ tol·min(|K_a|, |K_b|)`, are merged — closest adjacent pair
//!    first, repeatedly — so there are never more molds than the data needs.
//! 4. Mold curvature `K_i` = area-weighted mean of its panels' `K_mean`
//!    (exact when they are all equal); `F` has `K = 0`.
//!
//! Ids: `F`, then `S1..Sk` by increasing `K`, then `N1..Nk` by increasing
//! `|K|` (for both kinds: flattest first). `molds` lists them in that order,
//! only the ones used; each mold's `panels` are increasing indices.

use super::kmeans1d::{kmeans_1d, weighted_mean};
use crate::molds::MoldKind;

/// How curved panels get their molds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ClusterMethod {
    /// The fewest molds that meet the per-panel tolerances: feasible
    /// curvature intervals and their minimum point cover
    /// (`crate::pipeline::fewest`).
    #[default]
    Fewest,
    /// The paper's recipe: `positive_molds` / `negative_molds` clusters of
    /// mean K ([`assign`]).
    Kmeans,
}

impl ClusterMethod {
    pub fn as_str(self) -> &'static str {
        match self {
            ClusterMethod::Fewest => "fewest",
            ClusterMethod::Kmeans => "kmeans",
        }
    }
}

/// Clustering parameters (`[clustering]` of the project config).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ClusterParams {
    /// `fewest` (default) or `kmeans`.
    pub method: ClusterMethod,
    /// `fewest`: at most this many curved molds of both kinds together.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_molds: Option<usize>,
    /// `fewest`: also find the smallest k-means that passes and report its
    /// mold count beside ours.
    pub compare: bool,
    /// Panels with `|K_mean|·area` below this are flat (dimensionless).
    pub flat_threshold: f64,
    /// `kmeans`: at most this many sphere molds (the paper uses 5).
    pub positive_molds: usize,
    /// `kmeans`: at most this many pseudosphere molds (the paper uses 5).
    pub negative_molds: usize,
    /// Relative tolerance under which two clusters are one mold.
    pub merge_tolerance: f64,
}

impl Default for ClusterParams {
    fn default() -> Self {
        ClusterParams {
            method: ClusterMethod::Fewest,
            max_molds: None,
            compare: false,
            flat_threshold: 1e-3,
            positive_molds: 5,
            negative_molds: 5,
            merge_tolerance: 0.01,
        }
    }
}

/// One mold and the panels assigned to it.
#[derive(Clone, Debug, PartialEq)]
pub struct MoldCluster {
    /// `F`, `S1..`, `N1..`.
    pub id: String,
    pub kind: MoldKind,
    /// The mold's Gaussian curvature `K_i` (0 for `F`).
    pub curvature: f64,
    /// Indices of its panels, increasing.
    pub panels: Vec<usize>,
}

/// Molds and the mold of every panel.
#[derive(Clone, Debug, PartialEq)]
pub struct Clustering {
    pub molds: Vec<MoldCluster>,
    /// `panel_mold[p]` indexes `molds`.
    pub panel_mold: Vec<usize>,
}

/// The panels of each kind before molds are chosen: the flat ones (see the
/// module docs, step 1) and the curved ones of each sign, increasing indices.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Split {
    pub flat: Vec<usize>,
    pub positive: Vec<usize>,
    pub negative: Vec<usize>,
}

/// Step 1 of the module docs: flat, `K > 0` and `K < 0` panels.
pub fn split(k_mean: &[f64], area: &[f64], flat_threshold: f64) -> Split {
    assert_eq!(k_mean.len(), area.len(), "one area per panel");
    let mut s = Split::default();
    for (i, (&k, &a)) in k_mean.iter().zip(area).enumerate() {
        if !k.is_finite() || k == 0.0 || k.abs() * a < flat_threshold {
            s.flat.push(i);
        } else if k > 0.0 {
            s.positive.push(i);
        } else {
            s.negative.push(i);
        }
    }
    s
}

/// Cluster the panels (`k_mean[p]`, `area[p]`) into molds.
///
/// Areas weight the k-means and the mold curvatures; if any area is not a
/// positive finite number all panels weigh the same.
///
/// Panics if `k_mean.len() != area.len()`.
pub fn assign(k_mean: &[f64], area: &[f64], p: &ClusterParams) -> Clustering {
    let n = k_mean.len();
    let weights: Vec<f64> = if area.iter().all(|a| a.is_finite() && *a > 0.0) {
        area.to_vec()
    } else {
        vec![1.0; n]
    };
    let Split {
        mut flat,
        positive,
        negative,
    } = split(k_mean, area, p.flat_threshold);
    // With 0 molds of a sign, its panels go to the flat mold.
    let pos = if p.positive_molds > 0 {
        positive
    } else {
        flat.extend(positive);
        Vec::new()
    };
    let neg = if p.negative_molds > 0 {
        negative
    } else {
        flat.extend(negative);
        Vec::new()
    };
    flat.sort_unstable();

    let sphere = clusters(&pos, k_mean, &weights, p.positive_molds, p.merge_tolerance);
    let pseudo = clusters(&neg, k_mean, &weights, p.negative_molds, p.merge_tolerance);
    from_groups(n, flat, sphere, pseudo)
}

/// The [`Clustering`] of `n` panels from the flat panels and the sphere and
/// pseudosphere groups `(K_i, panels)` in any order: ids and order as in
/// the module docs (`S` by increasing `K`, `N` by increasing `|K|`).
pub fn from_groups(
    n: usize,
    mut flat: Vec<usize>,
    mut sphere: Vec<(f64, Vec<usize>)>,
    mut pseudo: Vec<(f64, Vec<usize>)>,
) -> Clustering {
    flat.sort_unstable();
    sphere.sort_by(|a, b| a.0.abs().total_cmp(&b.0.abs()));
    pseudo.sort_by(|a, b| a.0.abs().total_cmp(&b.0.abs()));
    let mut molds = Vec::new();
    if !flat.is_empty() {
        molds.push(MoldCluster {
            id: "F".into(),
            kind: MoldKind::Plane,
            curvature: 0.0,
            panels: flat,
        });
    }
    for (kind, prefix, groups) in [
        (MoldKind::Sphere, "S", sphere),
        (MoldKind::Pseudosphere, "N", pseudo),
    ] {
        for (t, (k, mut panels)) in groups.into_iter().enumerate() {
            panels.sort_unstable();
            molds.push(MoldCluster {
                id: format!("{prefix}{}", t + 1),
                kind,
                curvature: k,
                panels,
            });
        }
    }
    let mut panel_mold = vec![0usize; n];
    for (m, c) in molds.iter().enumerate() {
        for &i in &c.panels {
            panel_mold[i] = m;
        }
    }
    Clustering { molds, panel_mold }
}

/// k-means of the panels `members` then tolerance merging; clusters as
/// `(K_i, increasing panel indices)`, ordered by increasing `K_i`.
fn clusters(
    members: &[usize],
    k_mean: &[f64],
    weights: &[f64],
    k: usize,
    tol: f64,
) -> Vec<(f64, Vec<usize>)> {
    if members.is_empty() || k == 0 {
        return Vec::new();
    }
    let values: Vec<f64> = members.iter().map(|&i| k_mean[i]).collect();
    let w: Vec<f64> = members.iter().map(|&i| weights[i]).collect();
    let km = kmeans_1d(&values, &w, k);
    let mut groups: Vec<Vec<usize>> = vec![Vec::new(); km.centres.len()];
    for (t, &l) in km.labels.iter().enumerate() {
        groups[l].push(members[t]);
    }
    let mut cl: Vec<(f64, Vec<usize>)> = km.centres.into_iter().zip(groups).collect();

    // Merge the closest adjacent pair within tolerance until none is left.
    loop {
        let mut best: Option<(usize, f64)> = None;
        for a in 0..cl.len().saturating_sub(1) {
            let (x, y) = (cl[a].0, cl[a + 1].0);
            let gap = (y - x).abs() / x.abs().min(y.abs());
            if gap <= tol && best.is_none_or(|(_, g)| gap < g) {
                best = Some((a, gap));
            }
        }
        let Some((a, _)) = best else { break };
        let (_, tail) = cl.remove(a + 1);
        cl[a].1.extend(tail);
        cl[a].1.sort_unstable();
        cl[a].0 = weighted_mean(k_mean, weights, &cl[a].1);
    }
    for c in &mut cl {
        c.1.sort_unstable();
    }
    cl
}
