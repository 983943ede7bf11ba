//! Seam metrics between neighbouring panels: kink angle and gap
//! (`docs/design.md`, "The report").
//!
//! In: every placed panel as a [`Grid`] (model units, any resolution). Out:
//! the seams (pairs of panels sharing a boundary curve) and, per panel, the
//! largest kink angle and gap over its seams ([`Seams`]).
//!
//! Neighbours are found geometrically, so grid layouts and OBJ groups are
//! treated alike: a boundary vertex `p` of panel A lies on the boundary
//! polyline of panel B when its distance to it is at most
//! `tolerance_rel ×` the shorter of the boundary edges next to `p` and the
//! nearest boundary segment of B (boundaries split at the same parameter
//! lines coincide up to resampling; a panel meeting A only at a corner is
//! about one edge length away from A's next vertex, so it does not match).
//! A and B are neighbours when at least one boundary edge of one lies with
//! both ends on the other — one shared point is not a seam.
//!
//! - gap of a seam = the largest distance of a seam vertex of either side to
//!   the other side's boundary polyline;
//! - joints wider than the matching distance: a boundary edge of A that is
//!   on no seam looks outwards (in its boundary face's plane, away from the
//!   face) for the nearest boundary of another panel B, up to
//!   [`SeamOptions::gap_reach_rel`] × A's mean side length. When B's nearest
//!   point lies ahead (within 60° of the outward direction), A and B are
//!   neighbours across an open joint: the distance — boundary to nearest
//!   boundary — is a gap of their seam and the angle between the two
//!   boundary faces' normals a kink. An opening wider than that reach is a
//!   hole between panels, not a joint;
//! - kink of a seam = the largest angle between the normal of the boundary
//!   face of A at a seam edge and the normal of the boundary face of B at the
//!   point of B's boundary closest to that edge's midpoint. Normals are the
//!   faces' inscribed-parallelogram normals (paper Remark 4); the angle is
//!   taken between lines (`atan2(|n_A×n_B|, |n_A·n_B|)`), so panels wound in
//!   opposite directions still compare.
//! - jet kink of a seam (`kink_jet_*`): the same angle between one-sided
//!   jet normals — a cubic jet fitted to each panel's 5 × 5 window at
//!   its boundary vertex, which lies inside the panel ([`jets_on_grid_at`]),
//!   averaged over the edge's two ends. The face-normal kink includes the
//!   discretization angle of the faces (3.7° on a coarse design with no
//!   kink at all); the jets measure the surfaces' tangent planes at the
//!   seam itself, which is what the joint step (`registration::joint`)
//!   improves. Both are reported; the `kink_max_deg` tolerance judges the
//!   face-normal kink. Cubic, because the measure should read no kink on a
//!   smooth design: on the two-panel design of tests/joint.rs (17 × 17
//!   panels) the unmoved design reads 0.061° mean with quadratic jets,
//!   0.0067° with cubic ones (quartic 0.0001°, but it follows a one-row
//!   crease of a moved design side into a 7.5° reading where cubic reads
//!   1.4°).
//!
//! Deterministic: candidates are processed in index order; results are
//! collected in panel order.

use crate::curvature::jets::{jets_on_grid_at, JetOptions};
use crate::mesh::Grid;
use crate::Vec3;
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rayon::prelude::*;
use std::collections::BTreeMap;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SeamOptions {
    /// Matching distance as a fraction of the local boundary edge length.
    pub tolerance_rel: f64,
    /// How far an unmatched boundary edge looks for a panel across an open
    /// joint, as a fraction of its panel's mean side (a quarter of the
    /// boundary's length).
    pub gap_reach_rel: f64,
}

impl Default for SeamOptions {
    fn default() -> Self {
        SeamOptions {
            tolerance_rel: 0.25,
            gap_reach_rel: 0.25,
        }
    }
}

/// One shared boundary between panels `a < b`.
#[derive(Clone, Debug, PartialEq)]
pub struct Seam {
    pub a: usize,
    pub b: usize,
    /// Seam edges found (both sides counted).
    pub edges: usize,
    pub kink_max_deg: f64,
    /// Largest and mean angle between one-sided jet normals over the seam
    /// edges (degrees).
    pub kink_jet_max_deg: f64,
    pub kink_jet_mean_deg: f64,
    /// Model units.
    pub gap_max: f64,
}

/// Seams and their per-panel maxima (0 for a panel without neighbours).
#[derive(Clone, Debug, PartialEq)]
pub struct Seams {
    /// Sorted by `(a, b)`.
    pub seams: Vec<Seam>,
    pub kink_max_deg: Vec<f64>,
    /// Per panel, the largest jet kink over its seams.
    pub kink_jet_max_deg: Vec<f64>,
    /// Model units.
    pub gap_max: Vec<f64>,
}

impl Seams {
    /// The mean jet kink over all seam edges (degrees; 0 without seams).
    pub fn kink_jet_mean_deg(&self) -> f64 {
        let (sum, n) = self.seams.iter().fold((0.0, 0usize), |(s, n), e| {
            (s + e.kink_jet_mean_deg * e.edges as f64, n + e.edges)
        });
        if n == 0 {
            0.0
        } else {
            sum / n as f64
        }
    }
}

/// One panel's boundary as a closed polyline.
struct Boundary {
    /// Boundary loop as grid vertex indices.
    loop_idx: Vec<usize>,
    pts: Vec<Vec3>,
    /// One-sided jet normal at each loop vertex.
    jet_normals: Vec<Vec3>,
}

impl Boundary {
    fn new(g: &Grid) -> Self {
        let loop_idx = g.boundary_loop();
        let pts = loop_idx.iter().map(|&k| g.pts[k]).collect();
        let opts = JetOptions {
            degree: 3,
            neighbours: 24,
            refits: 0,
        };
        let jet_normals = jets_on_grid_at(g, &opts, &loop_idx)
            .into_iter()
            .map(|c| c.normal)
            .collect();
        Boundary {
            loop_idx,
            pts,
            jet_normals,
        }
    }
    /// The jet normal of segment `s`: its ends' mean.
    fn jet_normal(&self, s: usize) -> Vec3 {
        let m = self.jet_normals[s] + self.jet_normals[(s + 1) % self.len()];
        m.try_normalize(0.0).unwrap_or(self.jet_normals[s])
    }
    fn len(&self) -> usize {
        self.pts.len()
    }
    /// Segment `s` runs from loop vertex `s` to `s+1` (cyclically).
    fn segment(&self, s: usize) -> (Vec3, Vec3) {
        (self.pts[s], self.pts[(s + 1) % self.len()])
    }
    fn segment_length(&self, s: usize) -> f64 {
        let (a, b) = self.segment(s);
        (b - a).norm()
    }
    /// The shorter of the two boundary edges at loop vertex `t`.
    fn local_edge(&self, t: usize) -> f64 {
        let prev = (t + self.len() - 1) % self.len();
        self.segment_length(t).min(self.segment_length(prev))
    }
}

/// Mean boundary segment length.
fn mean_edge(b: &Boundary) -> f64 {
    (0..b.len()).map(|s| b.segment_length(s)).sum::<f64>() / b.len().max(1) as f64
}

/// Distance from `p` to segment `[a, b]`.
pub(crate) fn segment_distance(p: &Vec3, a: &Vec3, b: &Vec3) -> f64 {
    (p - segment_foot(p, a, b)).norm()
}

/// The face of grid `g` that has the boundary edge between grid vertices
/// `k1`, `k2` as a side.
fn boundary_face(g: &Grid, k1: usize, k2: usize) -> [usize; 4] {
    let (i1, j1) = (k1 / g.cols, k1 % g.cols);
    let (i2, j2) = (k2 / g.cols, k2 % g.cols);
    if i1 == i2 {
        let i = if i1 == 0 { 0 } else { g.rows - 2 };
        g.face(i, j1.min(j2))
    } else {
        debug_assert_eq!(j1, j2, "boundary loop edges are grid edges");
        let j = if j1 == 0 { 0 } else { g.cols - 2 };
        g.face(i1.min(i2), j)
    }
}

/// Angle in degrees between the lines of two unit normals.
fn line_angle_deg(a: &Vec3, b: &Vec3) -> f64 {
    a.cross(b).norm().atan2(a.dot(b).abs()).to_degrees()
}

/// All panels' boundary vertices in one k-d tree, with the search radius
/// that is sure to reach every segment within matching distance.
struct Index {
    tree: ImmutableKdTree<f64, 3>,
    /// Tree item → (panel, loop vertex).
    owner: Vec<(usize, usize)>,
    radius: f64,
    /// The longest boundary segment (a segment within `d` of a point has an
    /// end within `d + longest / 2`).
    longest: f64,
}

impl Index {
    fn new(bounds: &[Boundary], opts: &SeamOptions) -> Self {
        let mut pts = Vec::new();
        let mut owner = Vec::new();
        let mut longest: f64 = 0.0;
        for (b, bd) in bounds.iter().enumerate() {
            for t in 0..bd.len() {
                let p = bd.pts[t];
                pts.push([p.x, p.y, p.z]);
                owner.push((b, t));
                longest = longest.max(bd.segment_length(t));
            }
        }
        let tree = ImmutableKdTree::new_from_slice(&pts).expect("finite boundary points");
        // A segment within d of p has an end within d + length/2 of p; the
        // matching distance is at most tolerance_rel × length.
        let radius = longest * (opts.tolerance_rel + 0.5) * 1.000001;
        Index {
            tree,
            owner,
            radius,
            longest,
        }
    }

    /// For each other panel near `p`: (panel, closest segment, distance,
    /// segment length), in panel order.
    fn near(&self, bounds: &[Boundary], p: &Vec3, not: usize) -> Vec<(usize, usize, f64, f64)> {
        self.near_within(bounds, p, not, self.radius)
    }

    /// [`Index::near`] for segments with an end within `radius` of `p`.
    fn near_within(
        &self,
        bounds: &[Boundary],
        p: &Vec3,
        not: usize,
        radius: f64,
    ) -> Vec<(usize, usize, f64, f64)> {
        let mut hits: Vec<(usize, usize)> = self
            .tree
            .query(&[p.x, p.y, p.z])
            .within::<SquaredEuclidean<f64>>(radius * radius)
            .execute()
            .into_iter()
            .map(|r| self.owner[r.item as usize])
            .filter(|&(b, _)| b != not)
            .collect();
        hits.sort_unstable();
        hits.dedup();
        let mut best: BTreeMap<usize, (usize, f64, f64)> = BTreeMap::new();
        for (b, t) in hits {
            let bd = &bounds[b];
            let n = bd.len();
            for s in [(t + n - 1) % n, t] {
                let (a0, a1) = bd.segment(s);
                let d = segment_distance(p, &a0, &a1);
                let e = best.entry(b).or_insert((s, f64::INFINITY, 0.0));
                if d < e.1 {
                    *e = (s, d, bd.segment_length(s));
                }
            }
        }
        best.into_iter()
            .map(|(b, (s, d, l))| (b, s, d, l))
            .collect()
    }
}

/// What one side of a panel pair found: its seam edges (loop index of the
/// first end) and the distances of their end vertices to the other panel.
#[derive(Default)]
struct Side {
    edges: Vec<usize>,
    gap: f64,
    kink: f64,
    kink_jet: f64,
    kink_jet_sum: f64,
}

impl Side {
    fn add(&mut self, t: usize, gap: f64, kink: f64, kink_jet: f64) {
        self.edges.push(t);
        self.gap = self.gap.max(gap);
        self.kink = self.kink.max(kink);
        self.kink_jet = self.kink_jet.max(kink_jet);
        self.kink_jet_sum += kink_jet;
    }
}

/// The closest point to `p` on segment `[a, b]`.
fn segment_foot(p: &Vec3, a: &Vec3, b: &Vec3) -> Vec3 {
    let d = b - a;
    let l2 = d.norm_squared();
    let t = if l2 > 0.0 {
        ((p - a).dot(&d) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    a + d * t
}

/// Kink angle and gap of every seam between `panels`, and per panel.
pub fn seams(panels: &[Grid], opts: &SeamOptions) -> Seams {
    let n = panels.len();
    let bounds: Vec<Boundary> = panels.iter().map(Boundary::new).collect();
    if n < 2 {
        return Seams {
            seams: Vec::new(),
            kink_max_deg: vec![0.0; n],
            kink_jet_max_deg: vec![0.0; n],
            gap_max: vec![0.0; n],
        };
    }
    let index = Index::new(&bounds, opts);
    let normal = |a: usize, face: [usize; 4]| panels[a].face_normal(face);

    // Per panel A: for every other panel B it touches, A's seam edges onto B.
    let sides: Vec<BTreeMap<usize, Side>> = (0..n)
        .into_par_iter()
        .map(|a| {
            let bd = &bounds[a];
            let m = bd.len();
            // matched[t]: (B, distance) for every B that vertex t lies on.
            let matched: Vec<Vec<(usize, f64)>> = (0..m)
                .map(|t| {
                    let h = bd.local_edge(t);
                    index
                        .near(&bounds, &bd.pts[t], a)
                        .into_iter()
                        .filter(|&(_, _, d, l)| d <= opts.tolerance_rel * h.min(l))
                        .map(|(b, _, d, _)| (b, d))
                        .collect()
                })
                .collect();
            let dist_to =
                |t: usize, b: usize| matched[t].iter().find(|(bb, _)| *bb == b).map(|&(_, d)| d);
            let mut out: BTreeMap<usize, Side> = BTreeMap::new();
            for (t, here) in matched.iter().enumerate() {
                let t1 = (t + 1) % m;
                for &(b, d0) in here {
                    let Some(d1) = dist_to(t1, b) else { continue };
                    // A seam edge: its face normal against B's boundary face
                    // at the point of B closest to the edge midpoint.
                    let mid = (bd.pts[t] + bd.pts[t1]) * 0.5;
                    let fa = boundary_face(&panels[a], bd.loop_idx[t], bd.loop_idx[t1]);
                    let near_b = index.near(&bounds, &mid, a);
                    let Some(&(_, s, _, _)) = near_b.iter().find(|h| h.0 == b) else {
                        continue;
                    };
                    let bb = &bounds[b];
                    let fb =
                        boundary_face(&panels[b], bb.loop_idx[s], bb.loop_idx[(s + 1) % bb.len()]);
                    let kink = line_angle_deg(&normal(a, fa), &normal(b, fb));
                    let jet = line_angle_deg(&bd.jet_normal(t), &bb.jet_normal(s));
                    out.entry(b).or_default().add(t, d0.max(d1), kink, jet);
                }
            }
            // Edges on no seam: a panel ahead across an open joint.
            let reach = opts.gap_reach_rel * bd.pts.len() as f64 * mean_edge(bd) / 4.0;
            for t in 0..m {
                let t1 = (t + 1) % m;
                let on_seam = matched[t]
                    .iter()
                    .any(|(b, _)| matched[t1].iter().any(|(c, _)| c == b));
                if on_seam || !reach.is_finite() || reach <= 0.0 {
                    continue;
                }
                let (p0, p1) = (bd.pts[t], bd.pts[t1]);
                let mid = (p0 + p1) * 0.5;
                let e = p1 - p0;
                let fa = boundary_face(&panels[a], bd.loop_idx[t], bd.loop_idx[t1]);
                let centre = fa.iter().map(|&k| panels[a].pts[k]).sum::<Vec3>() / 4.0;
                let w = mid - centre;
                let out_dir = w - e * (w.dot(&e) / e.norm_squared().max(f64::MIN_POSITIVE));
                let Some(out_dir) = out_dir.try_normalize(0.0) else {
                    continue;
                };
                for (b, s, d, _) in index.near_within(&bounds, &mid, a, reach + index.longest) {
                    if d > reach || d <= 0.0 {
                        continue;
                    }
                    let bb = &bounds[b];
                    let (q0, q1) = bb.segment(s);
                    let q = segment_foot(&mid, &q0, &q1);
                    if (q - mid).dot(&out_dir) < 0.5 * d {
                        continue;
                    }
                    let fb =
                        boundary_face(&panels[b], bb.loop_idx[s], bb.loop_idx[(s + 1) % bb.len()]);
                    let kink = line_angle_deg(&normal(a, fa), &normal(b, fb));
                    let jet = line_angle_deg(&bd.jet_normal(t), &bb.jet_normal(s));
                    out.entry(b).or_default().add(t, d, kink, jet);
                }
            }
            out
        })
        .collect();

    let mut pairs: BTreeMap<(usize, usize), Seam> = BTreeMap::new();
    for (a, m) in sides.iter().enumerate() {
        for (&b, side) in m {
            let key = (a.min(b), a.max(b));
            let seam = pairs.entry(key).or_insert(Seam {
                a: key.0,
                b: key.1,
                edges: 0,
                kink_max_deg: 0.0,
                kink_jet_max_deg: 0.0,
                // The sum over edges until all sides are in.
                kink_jet_mean_deg: 0.0,
                gap_max: 0.0,
            });
            seam.edges += side.edges.len();
            seam.kink_max_deg = seam.kink_max_deg.max(side.kink);
            seam.kink_jet_max_deg = seam.kink_jet_max_deg.max(side.kink_jet);
            seam.kink_jet_mean_deg += side.kink_jet_sum;
            seam.gap_max = seam.gap_max.max(side.gap);
        }
    }
    let mut seams: Vec<Seam> = pairs.into_values().collect();
    for s in &mut seams {
        s.kink_jet_mean_deg /= s.edges.max(1) as f64;
    }
    let mut kink_max_deg = vec![0.0f64; n];
    let mut kink_jet_max_deg = vec![0.0f64; n];
    let mut gap_max = vec![0.0f64; n];
    for s in &seams {
        for p in [s.a, s.b] {
            kink_max_deg[p] = kink_max_deg[p].max(s.kink_max_deg);
            kink_jet_max_deg[p] = kink_jet_max_deg[p].max(s.kink_jet_max_deg);
            gap_max[p] = gap_max[p].max(s.gap_max);
        }
    }
    Seams {
        seams,
        kink_max_deg,
        kink_jet_max_deg,
        gap_max,
    }
}
