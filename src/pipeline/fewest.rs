//! The fewest molds that meet the tolerances (paper §5.1: "a set of molds
//! ... as small as possible"; `docs/design.md`, "Fewest molds").
//!
//! In: the analysis (panels, curvatures), the design surface and the
//! config. Out: [`Fewest`] — the mold clustering, each curved panel's
//! feasible interval of mold curvatures, and every panel's registration on
//! its chosen mold (the run continues from these; nothing is registered
//! twice).
//!
//! 1. Flat panels are flat as `clustering.flat_threshold` decides.
//! 2. Per curved panel, in parallel: registration up to scale (§4) gives
//!    its best curvature `K*`; the feasible interval around it is found by
//!    registering the panel onto trial molds ([`cluster::feasible`], each
//!    trial judged by [`crate::pipeline::register::probe`]). A panel that misses its
//!    tolerances even at `K*` gets `K*` within the search's resolution; no
//!    mold of its kind serves it and the report says so.
//! 3. Per kind, the minimum point cover of the intervals
//!    ([`cluster::cover`]): each group is one mold, its curvature the
//!    geometric middle of its members' `K*` moved into the common part of
//!    their intervals.
//! 4. Verify: every panel is registered onto its mold as the run does. A
//!    curved panel that fails there has its interval cut so it excludes that
//!    curvature, the cover is redone and the panels whose mold changed are
//!    registered again; at most [`ROUNDS`] rounds. What still fails is
//!    reported as failing.
//!
//! `clustering.max_molds` caps the curved molds of both kinds; a cover
//! that needs more is refused, naming the key. With `clustering.compare`,
//! the smallest k-means per kind whose panels all pass is found too
//! (`kmeans_baseline`) and its mold count reported beside ours.
//!
//! Every step is a pure function of its panel and mold (the thread's
//! solvers keep only patterns and symbolic factorizations), results are
//! gathered in panel order, so the outcome does not depend on the thread
//! count.

use rayon::prelude::*;

use crate::cluster::assign::{from_groups, split, Split};
use crate::cluster::cover::min_point_cover;
use crate::cluster::feasible::{feasible_interval, Feasible, SearchOptions};
use crate::cluster::{self, ClusterMethod, ClusterParams, Clustering};
use crate::config::Config;
use crate::molds::{Mold, MoldKind};
use crate::pipeline::analyze::Analysis;
use crate::pipeline::design_surface::DesignQuery;
use crate::pipeline::progress::Progress;
use crate::pipeline::register::{probe, probe_merit, register_panels, with_registrar, Registered};
use crate::registration::RegistrationParams;
use crate::Result;

/// Verification rounds at most (the first included).
pub const ROUNDS: usize = 3;

/// Probes register the panel's grid subsampled to at most this many
/// vertices a side.
pub const PROBE_SIDE: usize = 17;

/// Largest k tried per kind by the k-means baseline.
pub const KMEANS_MAX_K: usize = 12;

/// One curved panel's interval in signed curvature (model units).
#[derive(Clone, Debug, PartialEq)]
pub struct PanelInterval {
    /// `[lo, hi]`, `lo ≤ hi` (both negative for a pseudosphere panel).
    pub k_interval: [f64; 2],
    /// The best curvature (registration up to scale).
    pub k_star: f64,
    /// The merit at `K*` (≤ 1: some mold of its kind serves the panel).
    pub merit_star: f64,
    /// Registrations made to find it (up to scale and the probes).
    pub probes: usize,
}

/// The k-means baseline of `clustering.compare`.
#[derive(Clone, Debug, PartialEq)]
pub struct KmeansBaseline {
    /// Smallest k per kind (sphere, pseudosphere) whose panels all pass;
    /// `None` where no k up to [`KMEANS_MAX_K`] does (0 for an absent kind).
    pub k: [Option<usize>; 2],
    /// Molds of that clustering, the flat one included (`None` if a kind
    /// found no k).
    pub molds: Option<usize>,
}

/// What the stage chose.
pub struct Fewest {
    pub clustering: Clustering,
    /// Per panel (`None` for flat panels).
    pub intervals: Vec<Option<PanelInterval>>,
    /// Every panel's registration on its mold, in panel order.
    pub registered: Vec<Registered>,
    /// Verification rounds made.
    pub rounds: usize,
    pub baseline: Option<KmeansBaseline>,
    /// Wall time of the interval search (step 2).
    pub search_time: std::time::Duration,
}

/// Per kind: its curved panels and their search results.
struct Kind {
    kind: MoldKind,
    panels: Vec<usize>,
    feasible: Vec<Feasible>,
}

impl Kind {
    /// The cover's groups as `(signed K, panels)`.
    fn groups(&self) -> Vec<(f64, Vec<usize>)> {
        let iv: Vec<[f64; 2]> = self.feasible.iter().map(Feasible::interval).collect();
        min_point_cover(&iv)
            .groups
            .into_iter()
            .map(|g| {
                // The curvature nearest to every member's best one, in
                // ratio (the geometric middle of their K*), moved into the
                // common part: panels of one curvature keep exactly it
                // (their design side need not make up a mismatch), and the
                // group's worst mismatch is as small as the cover allows.
                let best = g
                    .members
                    .iter()
                    .map(|&m| self.feasible[m].k_star)
                    .fold([f64::INFINITY, 0.0f64], |[a, b], k| [a.min(k), b.max(k)]);
                (
                    self.kind.sign() * g.nearest(best),
                    g.members.iter().map(|&m| self.panels[m]).collect(),
                )
            })
            .collect()
    }
}

/// The fewest molds for the panels of `a` (see the module docs).
pub fn choose(
    cfg: &Config,
    a: &Analysis,
    query: &DesignQuery,
    progress: Progress,
) -> Result<Fewest> {
    let n = a.panels.len();
    let k_mean: Vec<f64> = a.per_panel.iter().map(|p| p.curvature.k_mean).collect();
    let area: Vec<f64> = a.per_panel.iter().map(|p| p.curvature.area).collect();
    let Split {
        flat,
        positive,
        negative,
    } = split(&k_mean, &area, cfg.clustering.flat_threshold);
    let opts = SearchOptions::default();

    let curved: Vec<(usize, MoldKind)> = positive
        .iter()
        .map(|&i| (i, MoldKind::Sphere))
        .chain(negative.iter().map(|&i| (i, MoldKind::Pseudosphere)))
        .collect();
    let t = std::time::Instant::now();
    let stage = progress.stage("mold curvatures", curved.len());
    let found: Vec<Feasible> = curved
        .par_iter()
        .map(|&(i, kind)| {
            let f = search(cfg, a, query, i, kind, &opts);
            stage.inc();
            f
        })
        .collect();
    stage.finish();
    let search_time = t.elapsed();
    let mut kinds = [
        Kind {
            kind: MoldKind::Sphere,
            panels: positive.clone(),
            feasible: found[..positive.len()].to_vec(),
        },
        Kind {
            kind: MoldKind::Pseudosphere,
            panels: negative.clone(),
            feasible: found[positive.len()..].to_vec(),
        },
    ];

    let mut clustering = cover(cfg, n, &flat, &kinds)?;
    let mut registered = register_on(
        cfg,
        a,
        query,
        &clustering,
        &(0..n).collect::<Vec<_>>(),
        progress,
    );
    let params = cfg.registration_params();
    let mut rounds = 1;
    while rounds < ROUNDS {
        // Cut the interval of every serviceable panel that failed its mold.
        let mut changed = false;
        for kind in &mut kinds {
            for (t, &i) in kind.panels.iter().enumerate() {
                let f = &mut kind.feasible[t];
                let fails = !(probe_merit(&registered[i].fit, &params) <= 1.0);
                if fails && f.serviceable() {
                    let k = clustering.molds[clustering.panel_mold[i]].curvature.abs();
                    let before = f.interval();
                    f.exclude(k, &opts);
                    changed |= f.interval() != before;
                }
            }
        }
        if !changed {
            break;
        }
        let next = cover(cfg, n, &flat, &kinds)?;
        // Panels whose mold curvature changed are registered again.
        let again: Vec<usize> = (0..n)
            .filter(|&i| {
                let k = |c: &Clustering| c.molds[c.panel_mold[i]].curvature;
                k(&next) != k(&clustering)
            })
            .collect();
        let redone = register_on(cfg, a, query, &next, &again, progress);
        for (i, r) in again.into_iter().zip(redone) {
            registered[i] = r;
        }
        clustering = next;
        rounds += 1;
    }

    let mut intervals: Vec<Option<PanelInterval>> = vec![None; n];
    for kind in &kinds {
        let sign = kind.kind.sign();
        for (t, &i) in kind.panels.iter().enumerate() {
            let f = &kind.feasible[t];
            let (a, b) = (sign * f.lo, sign * f.hi);
            intervals[i] = Some(PanelInterval {
                k_interval: [a.min(b), a.max(b)],
                k_star: sign * f.k_star,
                merit_star: f.merit_star,
                probes: f.probes.len() + 1,
            });
        }
    }
    let baseline = if cfg.clustering.compare {
        Some(kmeans_baseline(
            cfg,
            a,
            query,
            (&k_mean, &area),
            [&positive, &negative],
            !flat.is_empty(),
            progress,
        ))
    } else {
        None
    };
    Ok(Fewest {
        clustering,
        intervals,
        registered,
        rounds,
        baseline,
        search_time,
    })
}

/// `K*` and the feasible interval of curved panel `i` of kind `kind`.
fn search(
    cfg: &Config,
    a: &Analysis,
    query: &DesignQuery,
    i: usize,
    kind: MoldKind,
    opts: &SearchOptions,
) -> Feasible {
    // A probe stops once it is inside (its own registration would go on
    // to spend unused δ budget on isometry).
    let params = RegistrationParams {
        stop_at_merit: Some(opts.target),
        ..cfg.registration_params()
    };
    let panel = &a.panels[i];
    let pc = &a.per_panel[i].curvature;
    let surface = query.for_panel(panel);
    // Probes on every other grid line: a model of the merit, verified at
    // full resolution by the final registration.
    let coarse = panel.grid.subsampled(PROBE_SIDE, PROBE_SIDE);
    let merit_on = |k: f64| {
        probe(
            &coarse,
            pc,
            &Mold::with_curvature(kind, k),
            surface.as_ref(),
            &params,
        )
    };
    // The best curvature, up to scale with the design side fixed; if that
    // fails, the jets' estimate.
    let full = cfg.registration_params();
    let best = with_registrar(|r| r.register_up_to_scale(&panel.grid, kind, &full));
    let (k_star, fixed_merit) = match best {
        Ok((fit, k)) if k.is_finite() && k != 0.0 => (k.abs(), probe_merit(&fit, &full)),
        _ => (pc.k_mean.abs(), f64::NAN),
    };
    // Fixed-design merit within target: the free design can only do better
    // (its registration restarts with the design fixed when it does not).
    let merit_star = if fixed_merit <= opts.target {
        fixed_merit
    } else {
        merit_on(k_star)
    };
    feasible_interval(k_star, merit_star, merit_on, opts)
}

/// The clustering of the current intervals, refused if it needs more
/// curved molds than `clustering.max_molds`.
fn cover(cfg: &Config, n: usize, flat: &[usize], kinds: &[Kind; 2]) -> Result<Clustering> {
    let sphere = kinds[0].groups();
    let pseudo = kinds[1].groups();
    if let Some(cap) = cfg.clustering.max_molds {
        let need = sphere.len() + pseudo.len();
        if need > cap {
            return Err(cfg.value_error(
                "clustering.max_molds",
                format!(
                    "the tolerances need at least {need} curved molds ({} sphere, {} pseudosphere) \
                     and max_molds is {cap}: raise clustering.max_molds, loosen [tolerance] \
                     (delta_mold_max_mm, delta_panel_max_mm, l_err_max) or use smaller panels",
                    sphere.len(),
                    pseudo.len()
                ),
            ));
        }
    }
    Ok(from_groups(n, flat.to_vec(), sphere, pseudo))
}

/// Register the panels `which` on their molds of `c`.
fn register_on(
    cfg: &Config,
    a: &Analysis,
    query: &DesignQuery,
    c: &Clustering,
    which: &[usize],
    progress: Progress,
) -> Vec<Registered> {
    let molds: Vec<Mold> = c
        .molds
        .iter()
        .map(|m| Mold::with_curvature(m.kind, m.curvature))
        .collect();
    register_panels(cfg, a, &c.panel_mold, &molds, query, which, progress)
}

/// The smallest k-means per kind whose panels all pass their per-panel
/// tolerances (the paper's recipe at its best k), for comparison.
fn kmeans_baseline(
    cfg: &Config,
    a: &Analysis,
    query: &DesignQuery,
    (k_mean, area): (&[f64], &[f64]),
    curved: [&[usize]; 2],
    has_flat: bool,
    progress: Progress,
) -> KmeansBaseline {
    let params = cfg.registration_params();
    let mut ks = [None; 2];
    let mut molds = usize::from(has_flat);
    for (slot, members) in curved.into_iter().enumerate() {
        if members.is_empty() {
            ks[slot] = Some(0);
            continue;
        }
        for k in 1..=KMEANS_MAX_K.min(members.len()) {
            let p = ClusterParams {
                method: ClusterMethod::Kmeans,
                positive_molds: if slot == 0 { k } else { 0 },
                negative_molds: if slot == 1 { k } else { 0 },
                ..cfg.clustering.clone()
            };
            let c = cluster::assign(k_mean, area, &p);
            let r = register_on(cfg, a, query, &c, members, progress);
            if r.iter().all(|r| probe_merit(&r.fit, &params) <= 1.0) {
                ks[slot] = Some(k);
                molds += c.molds.iter().filter(|m| m.kind != MoldKind::Plane).count();
                break;
            }
        }
    }
    KmeansBaseline {
        k: ks,
        molds: ks.iter().all(Option::is_some).then_some(molds),
    }
}
