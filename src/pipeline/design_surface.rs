//! Closest points on the design surface, one small query structure per panel
//! (the `y*`, `n*` of the design-side closeness term (8) in paper §5.1.1, and
//! δ_panel of the report).
//!
//! In: the analysed design ([`Analysis`]) and one panel of its layout. Out: a
//! [`DesignSurface`] for that panel, answering foot point and unit normal.
//!
//! - **Smooth** (grid layout without a reference mesh): the panels were
//!   sampled from a smooth surface — the bicubic interpolant of the OBJ grid
//!   ([`GridSurface`]) or the analytic sample — so distances are measured to
//!   that surface, not to its coarser triangulation (whose chord sag, ~0.3 mm
//!   on the wave roof, would otherwise show up as δ_panel of an unmoved panel).
//!   The foot is found by Newton's method on `½|S(u,v) − p|²` from the nearest
//!   of an 8 × 8 subsample of the panel's own vertices, whose parameters are
//!   known. About 1 µs per query.
//! - **Own spline** (groups layout without a reference mesh): each panel was
//!   resampled from the spline through its group's grid; the spline through
//!   the panel's own grid stands in for it (the same Newton projection).
//! - **Mesh** (a reference mesh is given): the exact closest point on the
//!   triangles of the reference near the panel (its bounding box grown by
//!   half its diagonal), indexed per panel — a small R-tree answers several
//!   times faster than one over the whole surface.

use crate::config::{Config, LayoutMode, ParamMode};
use crate::mesh::layout::{GridSurface, Panel};
use crate::mesh::samples::ParamSurface;
use crate::mesh::trimesh::{SurfaceIndex, TriMesh};
use crate::param::MeshSurface;
use crate::pipeline::analyze::{param_surface, resolve_param, Analysis, Design};
use crate::registration::DesignSurface;
use crate::Vec3;

/// Position and derivatives `[S, S_u, S_v, S_uu, S_uv, S_vv]` of a surface
/// over `[0,1]²`.
trait Derivatives: Sync {
    fn derivatives(&self, u: f64, v: f64) -> [Vec3; 6];
}

impl Derivatives for GridSurface {
    fn derivatives(&self, u: f64, v: f64) -> [Vec3; 6] {
        self.eval_derivatives(u, v)
    }
}

/// An analytic surface known only by its points: central differences.
struct Differenced<'a>(&'a dyn ParamSurface);

impl Derivatives for Differenced<'_> {
    fn derivatives(&self, u: f64, v: f64) -> [Vec3; 6] {
        differenced(self.0, u, v)
    }
}

/// The smooth surface over a mesh's `uv` or harmonic parametrization
/// ([`MeshSurface`]), owned: central differences.
struct OwnedDifferenced(MeshSurface);

impl Derivatives for OwnedDifferenced {
    fn derivatives(&self, u: f64, v: f64) -> [Vec3; 6] {
        differenced(&self.0, u, v)
    }
}

/// `[S, S_u, S_v, S_uu, S_uv, S_vv]` by central differences.
fn differenced(surface: &dyn ParamSurface, u: f64, v: f64) -> [Vec3; 6] {
    const H: f64 = 1e-4;
    let s = |a: f64, b: f64| surface.eval(a, b);
    let p = s(u, v);
    let (up, um, vp, vm) = (s(u + H, v), s(u - H, v), s(u, v + H), s(u, v - H));
    let su = (up - um) / (2.0 * H);
    let sv = (vp - vm) / (2.0 * H);
    let suu = (up - 2.0 * p + um) / (H * H);
    let svv = (vp - 2.0 * p + vm) / (H * H);
    let suv =
        (s(u + H, v + H) - s(u + H, v - H) - s(u - H, v + H) + s(u - H, v - H)) / (4.0 * H * H);
    [p, su, sv, suu, suv, svv]
}

/// The whole design surface, ready to hand out per-panel query structures.
pub struct DesignQuery<'a>(Query<'a>);

enum Query<'a> {
    Smooth {
        surface: Box<dyn Derivatives + 'a>,
        rows: usize,
        cols: usize,
    },
    /// Groups layout: every panel is its own group's spline.
    PerPanel,
    Mesh(TriMesh),
}

impl<'a> DesignQuery<'a> {
    /// The query structure `run` uses for `a` (see the module docs).
    pub fn new(cfg: &Config, a: &'a Analysis) -> DesignQuery<'a> {
        DesignQuery::of(cfg, &a.design, a.reference.as_ref())
    }

    /// [`DesignQuery::new`] from the analysis's design surface and
    /// reference mesh alone (so the rest of the analysis stays free to change).
    pub fn of(cfg: &Config, design: &'a Design, reference: Option<&TriMesh>) -> DesignQuery<'a> {
        let rows = cfg.layout.rows.unwrap_or(1);
        let cols = cfg.layout.cols.unwrap_or(1);
        if let Some(r) = reference {
            return DesignQuery(Query::Mesh(r.clone()));
        }
        DesignQuery(match (cfg.layout.mode, design) {
            (LayoutMode::Grid, Design::Sample { surface, .. }) => Query::Smooth {
                surface: Box::new(Differenced(surface.as_ref())),
                rows,
                cols,
            },
            (LayoutMode::Grid, Design::Obj { grid: Some(g), .. })
                if resolve_param(cfg, design) == ParamMode::Grid =>
            {
                Query::Smooth {
                    surface: Box::new(GridSurface::new(g.clone())),
                    rows,
                    cols,
                }
            }
            (LayoutMode::Groups, _) => Query::PerPanel,
            // uv or harmonic parametrization: the smooth surface the panels
            // were sampled from (the same parameters, so the same seeds)
            (LayoutMode::Grid, Design::Obj { mesh, path, .. }) => {
                match param_surface(cfg, path, mesh, resolve_param(cfg, design)) {
                    Ok(s) => Query::Smooth {
                        surface: Box::new(OwnedDifferenced(s)),
                        rows,
                        cols,
                    },
                    Err(_) => Query::Mesh(design.trimesh()),
                }
            }
        })
    }

    /// Which method answers the queries (for the manifest).
    pub fn method(&self) -> &'static str {
        match self.0 {
            Query::Smooth { .. } => "smooth surface (Newton on the parametrization)",
            Query::PerPanel => "smooth surface of each group (Newton on the panel's spline)",
            Query::Mesh(_) => "triangle mesh (exact closest point, per-panel R-tree)",
        }
    }

    /// The design surface near panel `p` whose vertices were sampled at
    /// the design parameters `uv` (one per vertex; the rotational layout's
    /// panels, which are no regular split of the parameter square).
    pub fn for_panel_at(&self, p: &Panel, uv: &[[f64; 2]]) -> Box<dyn DesignSurface + '_> {
        match &self.0 {
            Query::Smooth { surface, .. } => {
                let g = &p.grid;
                let seeds = seed_lines(g.rows - 1)
                    .into_iter()
                    .flat_map(|i| seed_lines(g.cols - 1).into_iter().map(move |j| g.idx(i, j)))
                    .filter_map(|k| uv.get(k).map(|&w| (g.pts[k], w)))
                    .collect();
                Box::new(Patch {
                    surface: surface.as_ref(),
                    seeds,
                })
            }
            _ => self.for_panel(p),
        }
    }

    /// The design surface near panel `p`.
    pub fn for_panel(&self, p: &Panel) -> Box<dyn DesignSurface + '_> {
        match (&self.0, p.row, p.col) {
            (
                Query::Smooth {
                    surface,
                    rows,
                    cols,
                },
                Some(r),
                Some(c),
            ) => Box::new(Patch::new(surface.as_ref(), p, (r, c), (*rows, *cols))),
            (Query::Smooth { .. }, _, _) => {
                unreachable!("grid layouts give every panel a row and a column")
            }
            (Query::PerPanel, _, _) => Box::new(OwnSpline::new(p)),
            (Query::Mesh(mesh), _, _) => Box::new(local_index(mesh, p)),
        }
    }
}

/// The grid lines `0..=n` a panel's seeds sit on: nine, evenly spread.
fn seed_lines(n: usize) -> Vec<usize> {
    let mut s: Vec<usize> = (0..=8).map(|k| k * n / 8).collect();
    s.dedup();
    s
}

/// The smooth surface near one panel: seeds with known parameters.
struct Patch<'a> {
    surface: &'a dyn Derivatives,
    seeds: Vec<(Vec3, [f64; 2])>,
}

impl<'a> Patch<'a> {
    fn new(
        surface: &'a dyn Derivatives,
        p: &Panel,
        (r, c): (usize, usize),
        (rows, cols): (usize, usize),
    ) -> Self {
        let g = &p.grid;
        // The parameters `split_grid` sampled the panel at.
        let (nu, nv) = (g.rows - 1, g.cols - 1);
        let mut seeds = Vec::new();
        for i in seed_lines(nu) {
            for j in seed_lines(nv) {
                let u = (r * nu + i) as f64 / (rows * nu) as f64;
                let v = (c * nv + j) as f64 / (cols * nv) as f64;
                seeds.push((g.at(i, j), [u, v]));
            }
        }
        Patch { surface, seeds }
    }
}

/// A panel that is a whole group of the design: the spline through its
/// own grid, the panel at parameters `(i/(n−1), j/(m−1))`.
struct OwnSpline {
    surface: GridSurface,
    seeds: Vec<(Vec3, [f64; 2])>,
}

impl OwnSpline {
    fn new(p: &Panel) -> Self {
        let surface = GridSurface::new(p.grid.clone());
        let patch = Patch::new(&surface, p, (0, 0), (1, 1));
        let seeds = patch.seeds;
        OwnSpline { surface, seeds }
    }
}

impl DesignSurface for OwnSpline {
    fn foot(&self, p: &Vec3) -> (Vec3, Vec3) {
        Patch {
            surface: &self.surface,
            seeds: self.seeds.clone(),
        }
        .foot(p)
    }
}

impl DesignSurface for Patch<'_> {
    fn foot(&self, p: &Vec3) -> (Vec3, Vec3) {
        let start = self
            .seeds
            .iter()
            .min_by(|a, b| {
                (a.0 - p)
                    .norm_squared()
                    .total_cmp(&(b.0 - p).norm_squared())
            })
            .expect("a panel has vertices")
            .1;
        project(self.surface, p, start)
    }
}

/// Newton's method on `½|S(u,v) − p|²` over `[0,1]²` (Gauss–Newton where
/// the Hessian is not positive definite, steps halved while they neither
/// lower the distance nor shrink the gradient — near the foot the distance
/// is flat to round-off, the gradient is not); returns the foot and the unit
/// normal `S_u × S_v`.
fn project(s: &dyn Derivatives, p: &Vec3, start: [f64; 2]) -> (Vec3, Vec3) {
    let [mut u, mut v] = start;
    let mut d = s.derivatives(u, v);
    let grad = |d: &[Vec3; 6]| {
        let r = d[0] - p;
        [d[1].dot(&r), d[2].dot(&r)]
    };
    let gnorm = |g: [f64; 2]| g[0].abs() + g[1].abs();
    let mut f = (d[0] - p).norm_squared();
    for _ in 0..30 {
        let r = d[0] - p;
        let (su, sv) = (d[1], d[2]);
        let g = grad(&d);
        let gn = [su.norm_squared(), su.dot(&sv), sv.norm_squared()];
        let full = [
            gn[0] + d[3].dot(&r),
            gn[1] + d[4].dot(&r),
            gn[2] + d[5].dot(&r),
        ];
        let det = |h: &[f64; 3]| h[0] * h[2] - h[1] * h[1];
        let h = if full[0] > 0.0 && det(&full) > 0.0 {
            full
        } else {
            gn
        };
        let dt = det(&h);
        if dt.is_nan() || dt <= 0.0 || gnorm(g) == 0.0 {
            break;
        }
        let mut du = -(h[2] * g[0] - h[1] * g[1]) / dt;
        let mut dv = -(h[0] * g[1] - h[1] * g[0]) / dt;
        let mut moved = 0.0;
        for _ in 0..20 {
            let (nu, nv) = ((u + du).clamp(0.0, 1.0), (v + dv).clamp(0.0, 1.0));
            let nd = s.derivatives(nu, nv);
            let nf = (nd[0] - p).norm_squared();
            let flat = nf <= f * (1.0 + 1e-12) && gnorm(grad(&nd)) < 0.5 * gnorm(g);
            if nf < f || flat {
                moved = (nu - u).abs() + (nv - v).abs();
                (u, v, d, f) = (nu, nv, nd, nf);
                break;
            }
            du *= 0.5;
            dv *= 0.5;
        }
        if moved <= 1e-15 {
            break;
        }
    }
    let n = d[1].cross(&d[2]);
    let l = n.norm();
    (d[0], if l > 0.0 { n / l } else { Vec3::z() })
}

/// A [`SurfaceIndex`] of the triangles of `mesh` whose bounding boxes meet
/// the panel's bounding box grown by half its diagonal (all of them if none do).
fn local_index(mesh: &TriMesh, p: &Panel) -> SurfaceIndex {
    let (lo, hi) = p.grid.bbox();
    let grow = Vec3::repeat(0.5 * p.grid.bbox_diagonal());
    let (lo, hi) = (lo - grow, hi + grow);
    let near = |t: &[usize; 3]| {
        let (mut a, mut b) = (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY));
        for &k in t {
            a = a.inf(&mesh.vertices[k]);
            b = b.sup(&mesh.vertices[k]);
        }
        (0..3).all(|d| a[d] <= hi[d] && b[d] >= lo[d])
    };
    let picked: Vec<&[usize; 3]> = mesh.triangles.iter().filter(|t| near(t)).collect();
    if picked.is_empty() {
        return SurfaceIndex::new(mesh.clone());
    }
    let mut remap = vec![usize::MAX; mesh.vertices.len()];
    let mut vertices = Vec::new();
    let triangles = picked
        .into_iter()
        .map(|t| {
            t.map(|k| {
                if remap[k] == usize::MAX {
                    remap[k] = vertices.len();
                    vertices.push(mesh.vertices[k]);
                }
                remap[k]
            })
        })
        .collect();
    SurfaceIndex::new(TriMesh {
        vertices,
        triangles,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::layout::split_grid;
    use crate::mesh::Grid;

    /// A paraboloid grid: the feet of points off the smooth surface are
    /// exact (Newton) and normal to it.
    #[test]
    fn smooth_feet_are_orthogonal_and_on_the_surface() {
        let f = |x: f64, y: f64| Vec3::new(x, y, 0.05 * (x * x + 0.5 * y * y));
        let g = Grid::from_fn(41, 41, (-5.0, 5.0), (-5.0, 5.0), f);
        let s = GridSurface::new(g);
        let panels = split_grid(&s, 4, 4, 16);
        let p = &panels[5];
        let patch = Patch::new(&s, p, (1, 1), (4, 4));
        for k in [0, 17, 100, 255] {
            let q = p.grid.pts[k] + Vec3::new(0.01, -0.02, 0.3);
            let (foot, n) = patch.foot(&q);
            let r = q - foot;
            assert!(
                r.cross(&n).norm() < 1e-9 * r.norm(),
                "not normal: {r:?} {n:?}"
            );
            assert!((r.norm() - 0.3).abs() < 0.05);
        }
        // A panel vertex is its own foot.
        let (foot, _) = patch.foot(&p.grid.pts[40]);
        assert!((foot - p.grid.pts[40]).norm() < 1e-12);
    }
}
