//! Steps 1–6 of §5.2.1 joined, as `isopanel flex PHI PHI2` runs them.
//!
//! In: one grid in two isometric states Φ and Φ′ (same rows × cols) and a
//! [`FlexJob`]. Out: a [`FlexRun`] — the conjugate directions common to both
//! (step 2), each family smoothed (step 3), the planar-quad net on Φ and Φ′
//! at the same parameters (step 3), its positions `M_0 … M_T` with rigid
//! planar faces (steps 4–5, paper §5.2.1: "the constraints of (1) are
//! replaced by `‖v_i − v_j‖² − ‖v_i′ − v_j′‖² = 0` for all pairs … in the
//! same face"), and the figures (step 6) with the distance of `M_T` to Φ′.
//!
//! Refusals (exit 2): grids that differ in size or are not isometric
//! (`‖I − I′‖/‖I‖` above [`MAX_ISOMETRY_REL`]: not two states of one
//! bending), and a pair without conjugate directions anywhere (a rigid
//! motion, `II′ ∝ II`: nothing to follow).

use std::path::Path;

use crate::flex::conjugate::{conjugate_field, ConjugateField, Flag};
use crate::flex::metrics::{flex_metrics, FlexMetrics};
use crate::flex::net::{conjugate_net, ConjugateNet};
use crate::flex::smooth::smooth_family;
use crate::flex::solve::{interpolated, solve_path, FlexOptions, FlexPath, FlexProblem};
use crate::mesh::layout::GridSurface;
use crate::mesh::trimesh::SurfaceIndex;
use crate::mesh::Grid;
use crate::{Error, Result, Vec3};

/// Largest `max_v ‖I − I′‖/‖I‖` accepted between Φ and Φ′. `isopanel bend`
/// keeps its edges to ~1e-4; 5% is far beyond any bending and still
/// catches two unrelated grids.
pub const MAX_ISOMETRY_REL: f64 = 0.05;

/// What `isopanel flex` asks for.
#[derive(Clone, Debug)]
pub struct FlexJob {
    /// Quads of the net along its longer side.
    pub quads: usize,
    /// `T`: the net's positions are `M_0 … M_T`.
    pub steps: usize,
    /// Strength of the direction smoothing ([`smooth_family`]).
    pub smoothing: f64,
    pub options: FlexOptions,
}

impl Default for FlexJob {
    fn default() -> Self {
        FlexJob {
            quads: 12,
            steps: 4,
            smoothing: 1.0,
            options: FlexOptions::default(),
        }
    }
}

/// Everything [`flex_pair`] made.
pub struct FlexRun {
    pub field: ConjugateField,
    /// The two families after smoothing, `(du, dv)` per vertex of Φ.
    pub families: [Vec<[f64; 2]>; 2],
    pub net: ConjugateNet,
    pub path: FlexPath,
    pub metrics: FlexMetrics,
    /// Largest distance of `M_T`'s vertices to Φ′ (its spline), relative to
    /// Φ′'s bounding-box diagonal.
    pub end_distance: f64,
}

/// Steps 1–6 (module docs); messages name `file` (Φ′'s path, or both).
pub fn flex_pair(phi: &Grid, phi2: &Grid, job: &FlexJob, file: &Path) -> Result<FlexRun> {
    if job.steps == 0 {
        return Err(Error::Usage("--steps must be at least 1".into()));
    }
    let field = conjugate_field(phi, phi2, file)?;
    if !(field.isometry_rel <= MAX_ISOMETRY_REL) {
        return Err(Error::input(
            file,
            format!(
                "the two grids are not isometric (first fundamental forms differ by {:.3} relative, \
                 more than {MAX_ISOMETRY_REL}); give two states of one bending, e.g. frames of `isopanel bend`",
                field.isometry_rel
            ),
        ));
    }
    // Weights: the confidence |λ2 − λ1| where the two directions are defined
    // and distinct. K < 0 keeps its weight: the ratio of Remark 6 is
    // unbounded there, but the conjugate directions are fine.
    let weights: Vec<f64> = field
        .at
        .iter()
        .map(|c| {
            let defined = matches!(c.flag, Flag::Reliable | Flag::NegativeCurvature);
            if defined && c.confidence.is_finite() {
                c.confidence
            } else {
                0.0
            }
        })
        .collect();
    if weights.iter().all(|&w| w <= 0.0) {
        return Err(Error::input(
            file,
            "the second grid is a rigid motion of the first (II′ ∝ II at every vertex): there are no \
             conjugate directions to follow; give a bending, e.g. the last frame of `isopanel bend`",
        ));
    }
    let fam = |k: usize| -> Vec<[f64; 2]> { field.at.iter().map(|c| c.dirs[k]).collect() };
    let families = [
        smooth_family(phi, &fam(0), &weights, job.smoothing, file)?,
        smooth_family(phi, &fam(1), &weights, job.smoothing, file)?,
    ];
    let net = conjugate_net(phi, phi2, [&families[0], &families[1]], job.quads, file)?;

    let init = interpolated(&net.m, &net.m2, job.steps);
    let start: Vec<(Vec3, Vec3)> = net
        .m
        .pts
        .iter()
        .zip(&net.normals)
        .map(|(p, n)| (*p, *n))
        .collect();
    let end: Vec<(Vec3, Vec3)> = net
        .m2
        .pts
        .iter()
        .zip(&net.normals2)
        .map(|(p, n)| (*p, *n))
        .collect();
    let path = solve_path(
        &FlexProblem {
            init: &init,
            start_planes: Some(&start),
            end_planes: Some(&end),
            fix_first: false,
            drive: None,
        },
        &job.options,
    )?;
    let metrics = flex_metrics(&path.positions)?;
    let last = path.positions.last().expect("T + 1 ≥ 2 positions");
    let end_distance = distance_to_grid(phi2, &last.pts) / phi2.bbox_diagonal();
    Ok(FlexRun {
        field,
        families,
        net,
        path,
        metrics,
        end_distance,
    })
}

/// Largest distance of `pts` to the spline through `g`: the closest point
/// on `g`'s triangles, then refined on the spline
/// ([`GridSurface::closest_from`]).
pub fn distance_to_grid(g: &Grid, pts: &[Vec3]) -> f64 {
    let index = SurfaceIndex::from_grid(g);
    let surf = GridSurface::new(g.clone());
    let tris = &index.mesh().triangles;
    let (su, sv) = ((g.rows - 1) as f64, (g.cols - 1) as f64);
    let uv_of = |v: usize| [(v / g.cols) as f64 / su, (v % g.cols) as f64 / sv];
    pts.iter()
        .map(|p| {
            let (foot, bary) = index.closest_with_barycentric(p);
            let t = tris[foot.triangle];
            let mut uv0 = [0.0; 2];
            for (k, &v) in t.iter().enumerate() {
                let q = uv_of(v);
                uv0[0] += bary[k] * q[0];
                uv0[1] += bary[k] * q[1];
            }
            let (_, q) = surf.closest_from(p, uv0);
            (q - p).norm().min(foot.distance)
        })
        .fold(0.0, f64::max)
}
