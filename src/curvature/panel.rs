//! Per-panel curvature summary (paper §5.1.1: clustering uses "the average
//! value of K of the panel").
//!
//! In: a panel's quad grid and its per-vertex jets ([`super::jets`]).
//! Out: [`PanelCurvature`] — area-weighted means of `K`, `k1`, `k2`; the
//! panel's area, a centre point, and normal and principal directions there.
//!
//! Vertex area = a quarter of the areas of the incident quads, quad area =
//! `|(v2−v0)×(v3−v1)|/2` (the inscribed parallelogram of paper Remark 4).
//! Vertices with non-finite jets (degenerate neighbourhoods) are left out of
//! the means.

use super::jets::PointCurvature;
use crate::mesh::Grid;
use crate::Vec3;

/// Curvature summary of one panel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PanelCurvature {
    /// Area-weighted mean Gaussian curvature `K` (what clustering uses).
    pub k_mean: f64,
    /// Area-weighted mean of the maximal principal curvature.
    pub k1: f64,
    /// Area-weighted mean of the minimal principal curvature.
    pub k2: f64,
    /// Principal direction of `k1` near the centre (unit, tangent to `normal`).
    pub d1: Vec3,
    /// `normal × d1`.
    pub d2: Vec3,
    /// Unit normal at the centre (jets' orientation, i.e. like the grid's).
    pub normal: Vec3,
    /// Middle of the grid: the central vertex, or the mean of the 2 or 4
    /// central vertices for even sizes.
    pub centre: Vec3,
    /// Total area.
    pub area: f64,
}

/// Area of quad `f` of `g`.
pub fn quad_area(g: &Grid, f: [usize; 4]) -> f64 {
    let p = &g.pts;
    0.5 * (p[f[2]] - p[f[0]]).cross(&(p[f[3]] - p[f[1]])).norm()
}

/// Vertex areas: a quarter of each incident quad's area.
pub fn vertex_areas(g: &Grid) -> Vec<f64> {
    let mut a = vec![0.0; g.pts.len()];
    for f in g.faces() {
        let q = 0.25 * quad_area(g, f);
        for v in f {
            a[v] += q;
        }
    }
    a
}

/// The area-weighted summary of `pc` (one entry per vertex of `g`).
///
/// Panics if `pc.len() != g.vertex_count()`.
pub fn panel_curvature(g: &Grid, pc: &[PointCurvature]) -> PanelCurvature {
    assert_eq!(pc.len(), g.vertex_count(), "one jet per grid vertex");
    let va = vertex_areas(g);
    let area: f64 = va.iter().sum();
    let finite = |c: &PointCurvature| c.gauss.is_finite() && c.k1.is_finite() && c.k2.is_finite();

    let (mut w, mut sk, mut s1, mut s2) = (0.0, 0.0, 0.0, 0.0);
    for (c, a) in pc.iter().zip(&va) {
        if finite(c) {
            w += a;
            sk += a * c.gauss;
            s1 += a * c.k1;
            s2 += a * c.k2;
        }
    }
    let mean = |s: f64| if w > 0.0 { s / w } else { f64::NAN };

    let central = g.central_vertices();
    let centre = central.iter().map(|&k| g.pts[k]).sum::<Vec3>() / central.len() as f64;
    let normal = {
        let s: Vec3 = central.iter().map(|&k| pc[k].normal).sum();
        if s.norm() > 0.0 {
            s.normalize()
        } else {
            Vec3::z()
        }
    };

    // d1: area-weighted average over the middle third of the grid of the
    // (sign-aligned) k1 line field, projected to the tangent plane. A wider
    // window than the centre alone steadies it where the panel is near umbilic.
    let reference = pc[central[0]].d1;
    let (ri, rj) = ((g.rows / 6).max(1), (g.cols / 6).max(1));
    let (mi, mj) = (g.rows / 2, g.cols / 2);
    let mut acc = Vec3::zeros();
    for i in mi.saturating_sub(ri)..(mi + ri).min(g.rows - 1) + 1 {
        for j in mj.saturating_sub(rj)..(mj + rj).min(g.cols - 1) + 1 {
            let k = g.idx(i, j);
            let d = pc[k].d1;
            if d.iter().all(|x| x.is_finite()) {
                let s = if d.dot(&reference) < 0.0 { -1.0 } else { 1.0 };
                acc += d * (s * va[k]);
            }
        }
    }
    let mut d1 = acc - normal * acc.dot(&normal);
    if d1.norm() < 1e-12 * (1.0 + acc.norm()) {
        d1 = reference - normal * reference.dot(&normal);
    }
    let d1 = d1.normalize();
    let d2 = normal.cross(&d1);

    PanelCurvature {
        k_mean: mean(sk),
        k1: mean(s1),
        k2: mean(s2),
        d1,
        d2,
        normal,
        centre,
        area,
    }
}
