//! One window of the joint step: a block of neighbouring panels optimized
//! together (paper §5.1.1, last step; energy in [`super`]).
//!
//! In: the window's panels (their design grids `M₀` on the design surface,
//! design normals, current normal offsets `h` and on-mold panels `M'`, placed
//! molds), a halo — the ring of neighbour vertices just outside the window,
//! held fixed — and the weights. Out: new `M'` per panel and new offsets `h`
//! on the window's interior, including its inner seams (model units).
//!
//! The variables are `x = [M'_0 | … | M'_{P-1} | h]`, with `h` one offset per
//! vertex of the union grid (seam vertices once). The window's outer boundary
//! and halo are fixed; the fairness triples reach into the halo, so the
//! window leaves its neighbours tangentially instead of making a kink where
//! it stops.

use crate::error::Result;
use crate::isometry::metrics::l_err;
use crate::isometry::terms::close::PlaneTerm;
use crate::isometry::terms::edge::EdgeLengthTerm;
use crate::isometry::terms::fair::FairTerm;
use crate::isometry::terms::iso::IsoTerm;
use crate::isometry::terms::orth::OrthTerm;
use crate::lsq::{Solver, Term, Weighted};
use crate::mesh::{Grid, Normalization};
use crate::molds::PlacedMold;
use crate::registration::along_normals::{moved, AlongNormals};
use crate::registration::joint::terms::{Offsets, SeamFair};
use crate::Vec3;

/// The weights of the joint energy and its stopping rule.
#[derive(Clone, Copy, Debug)]
pub struct Weights {
    pub iso: f64,
    pub edge: f64,
    pub mold: f64,
    pub orth: f64,
    /// Fairness of each `M'` (0: left out).
    pub fair_mold_side: f64,
    /// Fairness of the design side's displacement on the union polylines.
    pub fair_seams: f64,
    /// Closeness of the design side to the design.
    pub close_panel: f64,
    pub epsilon: f64,
    pub iterations: usize,
    /// Stop once the largest update is at most this (normalized units).
    pub step_tolerance: f64,
}

/// One panel as the window sees it (model units).
pub struct PanelIn<'a> {
    /// Position in the window: row and column of panels.
    pub at: (usize, usize),
    pub base: &'a Grid,
    pub normals: &'a [Vec3],
    pub h: &'a [f64],
    pub on_mold: &'a Grid,
    pub mold: &'a PlacedMold,
}

/// A halo vertex: union position `(row, col)`, and its point, normal and
/// offset (model units).
pub struct HaloIn {
    pub at: (usize, usize),
    pub base: Vec3,
    pub normal: Vec3,
    pub h: f64,
}

/// What a window solve gives back, per panel in input order (model units).
pub struct PanelOut {
    pub h: Vec<f64>,
    pub on_mold: Grid,
}

/// The union grid of a window of `wr × wc` panels of `nr × nc` vertices,
/// with a one-vertex halo on every side.
pub struct Union {
    pub rows: usize,
    pub cols: usize,
    nr: usize,
    nc: usize,
}

impl Union {
    pub fn new(wr: usize, wc: usize, nr: usize, nc: usize) -> Self {
        Union {
            rows: wr * (nr - 1) + 3,
            cols: wc * (nc - 1) + 3,
            nr,
            nc,
        }
    }

    /// The union vertex of vertex `(i, j)` of the panel at window `(r, c)`.
    pub fn of(&self, (r, c): (usize, usize), i: usize, j: usize) -> usize {
        (1 + r * (self.nr - 1) + i) * self.cols + 1 + c * (self.nc - 1) + j
    }

    /// Strictly inside the window's rectangle (free).
    fn interior(&self, u: usize) -> bool {
        let (i, j) = (u / self.cols, u % self.cols);
        i >= 2 && j >= 2 && i + 2 < self.rows && j + 2 < self.cols
    }
}

/// Optimize one window; `solver` must have been made by [`solver_for`] for
/// this window's shape and halo.
pub fn solve(
    panels: &[PanelIn],
    halo: &[HaloIn],
    union: &Union,
    w: &Weights,
    delta_panel_max: Option<f64>,
    solver: &mut Solver,
) -> Result<Vec<PanelOut>> {
    let (nr, nc) = (union.nr, union.nc);
    let n = nr * nc;
    let nu = union.rows * union.cols;
    // Normalized like a single panel (centre at the window's centre, unit =
    // the mean panel diagonal), so the weights mean what they mean there.
    let centre =
        panels.iter().flat_map(|p| p.base.pts.iter()).sum::<Vec3>() / (panels.len() * n) as f64;
    let scale = panels.iter().map(|p| p.base.bbox_diagonal()).sum::<f64>() / panels.len() as f64;
    let nz = Normalization {
        center: centre,
        scale,
    };
    let maps: Vec<Vec<usize>> = panels
        .iter()
        .map(|p| (0..n).map(|k| union.of(p.at, k / nc, k % nc)).collect())
        .collect();
    let mut base = vec![Vec3::zeros(); nu];
    let mut normals = vec![Vec3::z(); nu];
    let h_off = 3 * n * panels.len();
    let mut x = vec![0.0; h_off + nu];
    let mut present = vec![false; nu];
    for (p, map) in panels.iter().zip(&maps) {
        for (k, &u) in map.iter().enumerate() {
            if !present[u] {
                base[u] = nz.forward(&p.base.pts[k]);
                normals[u] = p.normals[k];
                x[h_off + u] = p.h[k] / scale;
                present[u] = true;
            }
        }
    }
    for v in halo {
        let u = v.at.0 * union.cols + v.at.1;
        base[u] = nz.forward(&v.base);
        normals[u] = v.normal;
        x[h_off + u] = v.h / scale;
        present[u] = true;
    }
    for (pi, p) in panels.iter().enumerate() {
        for (k, q) in p.on_mold.pts.iter().enumerate() {
            let q = nz.forward(q);
            x[3 * (pi * n + k)..3 * (pi * n + k) + 3].copy_from_slice(&[q.x, q.y, q.z]);
        }
    }
    let molds: Vec<PlacedMold> = panels.iter().map(|p| p.mold.normalized(&nz)).collect();
    let free: Vec<usize> = (0..nu)
        .filter(|&u| union.interior(u) && present[u])
        .collect();
    let triples = union_triples(union, &present, &|u| union.interior(u));

    let iso = IsoTerm::between(nr, nc, 3 * n, 0);
    let edges = EdgeLengthTerm::between(nr, nc, 3 * n, 0);
    // Each panel's two-mesh terms, seen through the window's variables.
    let views = |inner| panel_views(inner, &maps, h_off, &base, &normals);
    let (iso_views, edge_views) = (views(&iso), views(&edges));
    let fair_mp: Vec<FairTerm> = (0..panels.len())
        .map(|pi| FairTerm::new(nr, nc, 3 * n * pi))
        .collect();
    let seam_fair = SeamFair {
        triples,
        h_offset: h_off,
        normals: &normals,
    };
    let offsets = Offsets {
        vertices: free.clone(),
        h_offset: h_off,
    };
    let cap = delta_panel_max.map(|t| crate::registration::local::PANEL_CAP * t / scale);

    solver.reset_damping();
    let mut before = x.clone();
    for _ in 0..w.iterations {
        // Foot points on each mold for its M', and E_orth at the current M'.
        let close: Vec<PlaneTerm> = molds
            .iter()
            .enumerate()
            .map(|(pi, m)| {
                let feet = (0..n)
                    .map(|k| {
                        let b = 3 * (pi * n + k);
                        let f = m.closest(&Vec3::new(x[b], x[b + 1], x[b + 2]));
                        (k, f.point, f.normal)
                    })
                    .collect();
                PlaneTerm::new(feet, 3 * n * pi, w.epsilon).named("close_mold")
            })
            .collect();
        let orth: Vec<OrthTerm> = (0..panels.len())
            .map(|pi| {
                let s = &x[3 * n * pi..3 * n * (pi + 1)];
                let g = Grid::new(nr, nc, (0..n).map(|k| vertex(s, k)).collect());
                OrthTerm::new(&g, 3 * n * pi, Some(s.to_vec()))
            })
            .collect();
        let mut list: Vec<Weighted> = Vec::new();
        for pi in 0..panels.len() {
            list.push(Weighted::new(w.iso, &iso_views[pi]));
            list.push(Weighted::new(w.edge, &edge_views[pi]));
            list.push(Weighted::new(w.mold, &close[pi]));
            list.push(Weighted::new(w.orth, &orth[pi]));
            if w.fair_mold_side > 0.0 {
                list.push(Weighted::new(w.fair_mold_side, &fair_mp[pi]));
            }
        }
        list.push(Weighted::new(w.fair_seams, &seam_fair));
        list.push(Weighted::new(w.close_panel, &offsets));
        before.copy_from_slice(&x);
        solver.step(&list, &mut x)?;
        if let Some(c) = cap {
            for &u in &free {
                x[h_off + u] = x[h_off + u].clamp(-c, c);
            }
        }
        let moved = x
            .iter()
            .zip(&before)
            .fold(0.0f64, |a, (p, q)| a.max((p - q).abs()));
        if moved <= w.step_tolerance {
            break;
        }
    }
    if !x.iter().all(|v| v.is_finite()) {
        return Err(crate::error::Error::Numerical(
            "joint seam optimization diverged (non-finite vertices)".into(),
        ));
    }
    Ok(maps
        .iter()
        .enumerate()
        .map(|(pi, map)| PanelOut {
            h: map.iter().map(|&u| x[h_off + u] * scale).collect(),
            on_mold: Grid::new(
                nr,
                nc,
                (0..n)
                    .map(|k| nz.inverse(&vertex(&x[3 * n * pi..], k)))
                    .collect(),
            ),
        })
        .collect())
}

/// Which union vertices exist: the panels' and the halo's.
pub fn present(union: &Union, panels: &[(usize, usize)], halo: &[HaloIn]) -> Vec<bool> {
    let mut m = vec![false; union.rows * union.cols];
    for &at in panels {
        for i in 0..union.nr {
            for j in 0..union.nc {
                m[union.of(at, i, j)] = true;
            }
        }
    }
    for v in halo {
        m[v.at.0 * union.cols + v.at.1] = true;
    }
    m
}

/// One term over `[M'_p | M_p]` per panel, seen through the window's
/// variables (`M'_p` at `3·n·p`, the offsets at `h_off`).
fn panel_views<'a>(
    inner: &'a dyn Term,
    maps: &'a [Vec<usize>],
    h_off: usize,
    base: &'a [Vec3],
    normals: &'a [Vec3],
) -> Vec<AlongNormals<'a>> {
    maps.iter()
        .enumerate()
        .map(|(pi, map)| AlongNormals {
            inner,
            mp_offset: 3 * map.len() * pi,
            h_offset: h_off,
            index: map,
            base,
            normals,
        })
        .collect()
}

/// The solver for a window of `panels` panels of `nr × nc` vertices on
/// `union`, whose vertices `present` exist (the halo may be partial).
pub fn solver_for(panels: usize, union: &Union, present: &[bool]) -> Solver {
    let n = union.nr * union.nc;
    let nu = union.rows * union.cols;
    let h_off = 3 * n * panels;
    let fixed: Vec<usize> = (0..nu)
        .filter(|&u| !(union.interior(u) && present[u]))
        .map(|u| h_off + u)
        .collect();
    Solver::new(h_off + nu, &fixed)
}

/// Consecutive triples along the union grid's rows and columns whose three
/// vertices exist and at least one is free.
fn union_triples(union: &Union, present: &[bool], free: &dyn Fn(usize) -> bool) -> Vec<[usize; 3]> {
    let (r, c) = (union.rows, union.cols);
    let mut t = Vec::new();
    let mut add = |a: usize, b: usize, d: usize| {
        if present[a] && present[b] && present[d] && (free(a) || free(b) || free(d)) {
            t.push([a, b, d]);
        }
    };
    for i in 0..r {
        for j in 1..c - 1 {
            add(i * c + j - 1, i * c + j, i * c + j + 1);
        }
    }
    for i in 1..r - 1 {
        for j in 0..c {
            add((i - 1) * c + j, i * c + j, (i + 1) * c + j);
        }
    }
    t
}

#[inline]
fn vertex(x: &[f64], k: usize) -> Vec3 {
    Vec3::new(x[3 * k], x[3 * k + 1], x[3 * k + 2])
}

/// The merit figures of one panel after a solve (model units): L-err,
/// largest distance of `M'` to its mold, largest `|h|`.
pub fn figures(
    base: &Grid,
    normals: &[Vec3],
    h: &[f64],
    on_mold: &Grid,
    mold: &PlacedMold,
) -> (f64, f64, f64) {
    let m = design_side(base, normals, h);
    let d_mold = on_mold
        .pts
        .iter()
        .map(|q| mold.closest(q).signed_distance.abs())
        .fold(0.0f64, f64::max);
    let d_panel = h.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    (l_err(&m, on_mold), d_mold, d_panel)
}

/// `M = M₀ + h·n`.
pub fn design_side(base: &Grid, normals: &[Vec3], h: &[f64]) -> Grid {
    Grid::new(base.rows, base.cols, moved(&base.pts, normals, h))
}
