//! Global registration: the initial rigid placement of a mold against a
//! panel (paper §5.1.1, "local panel optimization", first alignment;
//! `docs/design.md`, "Registration" and "Geometry facts").
//!
//! In: a panel grid, its curvature summary and a mold in canonical position.
//! Out: the [`PlacedMold`] close to the panel.
//!
//! - Plane: the PCA plane through the centroid, normal oriented like the panel's.
//! - Sphere of known radius `R`: an algebraic sphere fit for the direction
//!   of the centre, then Gauss–Newton on `Σ(|p − c| − R)²`, the centre kept
//!   on the concave side of the panel.
//! - Pseudosphere of scale `a`: the meridian parameter from
//!   `sinh² t = |k_parallel / k_meridian|` with the principal directions
//!   along meridian and parallel (four candidates: which principal direction
//!   is the meridian, and which way it runs), the best by squared distance,
//!   then rigid point-to-plane ICP against the mold (Pottmann et al. 2006).

use crate::curvature::panel::PanelCurvature;
use crate::mesh::pca::principal_axes;
use crate::mesh::Grid;
use crate::molds::{pseudosphere, Mold, PlacedMold};
use crate::Vec3;
use nalgebra::{
    Isometry3, Matrix3, Matrix4, Matrix6, Rotation3, Translation3, UnitQuaternion, Vector4, Vector6,
};

/// Iterations of rigid ICP after the curvature-based pseudosphere placement.
const ICP_ITERATIONS: usize = 60;

/// The initial placement of `mold` against `panel` (see module docs).
pub fn place(panel: &Grid, pc: &PanelCurvature, mold: &Mold) -> PlacedMold {
    match mold {
        Mold::Plane => fit_plane(panel, &pc.normal),
        Mold::Sphere { radius } => fit_sphere(panel, *radius),
        Mold::Pseudosphere { scale } => {
            let start = place_pseudosphere_by_curvature(panel, pc, *scale);
            icp(panel, &start, ICP_ITERATIONS)
        }
        // The rotational pipeline places its panels from Ψ's own grid;
        // anything else starts from the canonical position.
        Mold::Revolution(_) => icp(
            panel,
            &PlacedMold::new(mold.clone(), Isometry3::identity()),
            ICP_ITERATIONS,
        ),
    }
}

/// The rigid motion `T` minimizing `Σ |T·source_k − target_k|²` over
/// corresponding points (Kabsch: the SVD of the cross-covariance, with the
/// reflection removed).
pub fn rigid_fit(source: &[Vec3], target: &[Vec3]) -> Isometry3<f64> {
    let n = source.len().min(target.len());
    if n == 0 {
        return Isometry3::identity();
    }
    let (cs, ct) = (centroid(&source[..n]), centroid(&target[..n]));
    let mut h = Matrix3::zeros();
    for (s, t) in source.iter().zip(target) {
        h += (s - cs) * (t - ct).transpose();
    }
    let svd = h.svd(true, true);
    let (Some(u), Some(vt)) = (svd.u, svd.v_t) else {
        return Isometry3::translation(ct.x - cs.x, ct.y - cs.y, ct.z - cs.z);
    };
    let d = (vt.transpose() * u.transpose()).determinant().signum();
    let r = vt.transpose() * Matrix3::from_diagonal(&Vec3::new(1.0, 1.0, d)) * u.transpose();
    let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    Isometry3::from_parts(Translation3::from(ct - rot * cs), rot)
}

fn centroid(pts: &[Vec3]) -> Vec3 {
    pts.iter().sum::<Vec3>() / pts.len() as f64
}

/// Mean vertex normal, oriented like the grid's face normals.
fn mean_normal(g: &Grid) -> Vec3 {
    let s: Vec3 = g
        .vertex_normals()
        .iter()
        .filter(|n| n.iter().all(|x| x.is_finite()))
        .sum();
    if s.norm() > 0.0 {
        s.normalize()
    } else {
        Vec3::z()
    }
}

/// A right-handed rotation whose third column is `z` and whose first lies
/// along `x_hint` projected off `z` (any perpendicular if degenerate).
fn frame_with_z(z: &Vec3, x_hint: &Vec3) -> UnitQuaternion<f64> {
    let z = z.normalize();
    let mut x = x_hint - z * x_hint.dot(&z);
    if x.norm() < 1e-9 * (1.0 + x_hint.norm()) {
        let e = if z.x.abs() < 0.9 {
            Vec3::x()
        } else {
            Vec3::y()
        };
        x = e - z * e.dot(&z);
    }
    let x = x.normalize();
    let y = z.cross(&x);
    // Orthonormal by construction; `from_matrix` would iterate towards the
    // nearest rotation without bound, forever on non-finite input.
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(Matrix3::from_columns(
        &[x, y, z],
    )))
}

/// The grid's first row direction, a deterministic in-plane axis.
fn row_direction(g: &Grid) -> Vec3 {
    g.at(0, g.cols - 1) - g.at(0, 0)
}

/// PCA plane: through the centroid, normal the least-variance direction
/// oriented along `normal_hint`, canonical `x` along the most-variance one.
pub fn fit_plane(panel: &Grid, normal_hint: &Vec3) -> PlacedMold {
    let pa = principal_axes(&panel.pts);
    let c = pa.centroid;
    let mut n = pa.axes[2];
    if n.dot(normal_hint) < 0.0 {
        n = -n;
    }
    let mut x = pa.axes[0];
    // Deterministic sign of the in-plane axis.
    if x.dot(&row_direction(panel)) < 0.0 {
        x = -x;
    }
    PlacedMold::new(
        Mold::Plane,
        Isometry3::from_parts(Translation3::from(c), frame_with_z(&n, &x)),
    )
}

/// Sphere of radius `radius` fitted to the panel (see module docs); the
/// canonical `+z` pole is placed at the panel's middle.
pub fn fit_sphere(panel: &Grid, radius: f64) -> PlacedMold {
    let c0 = centroid(&panel.pts);
    let pts: Vec<Vec3> = panel.pts.iter().map(|p| p - c0).collect();
    let mid = panel.centre() - c0;
    let n = mean_normal(panel);
    // The centroid of a curved panel lies on its concave side.
    let concave = if (Vec3::zeros() - mid).dot(&n) >= 0.0 {
        n
    } else {
        -n
    };

    // Algebraic fit |p|² = 2 c·p + d, for the direction of the centre.
    let mut a = Matrix4::zeros();
    let mut b = Vector4::zeros();
    for p in &pts {
        let row = Vector4::new(2.0 * p.x, 2.0 * p.y, 2.0 * p.z, 1.0);
        a += row * row.transpose();
        b += row * p.norm_squared();
    }
    let dir = match a.cholesky().map(|ch| ch.solve(&b)) {
        Some(s) if s.iter().all(|x| x.is_finite()) => {
            let c_alg = Vec3::new(s[0], s[1], s[2]);
            let d = c_alg - mid;
            if d.dot(&concave) > 0.0 && d.norm() > 0.0 {
                d.normalize()
            } else {
                concave
            }
        }
        _ => concave,
    };
    let mut c = mid + dir * radius;

    // Gauss–Newton on Σ(|p − c| − R)².
    for _ in 0..100 {
        let mut jtj = Matrix3::zeros();
        let mut jtr = Vec3::zeros();
        for p in &pts {
            let d = p - c;
            let l = d.norm();
            if l == 0.0 {
                continue;
            }
            let j = -d / l;
            jtj += j * j.transpose();
            jtr += j * (l - radius);
        }
        let Some(step) = jtj.cholesky().map(|ch| ch.solve(&(-jtr))) else {
            break;
        };
        c += step;
        if step.norm() <= 1e-15 * radius.max(1.0) {
            break;
        }
    }
    let centre = c + c0;
    let pole = panel.centre() - centre;
    PlacedMold::new(
        Mold::Sphere { radius },
        Isometry3::from_parts(
            Translation3::from(centre),
            frame_with_z(&pole, &row_direction(panel)),
        ),
    )
}

/// The pseudosphere of scale `scale` placed so that the panel's middle lies
/// on it at the meridian parameter of its principal curvature ratio, the
/// surface normals agreeing and the principal directions along meridian and
/// parallel. Of the four such placements, the one nearest the panel.
pub fn place_pseudosphere_by_curvature(
    panel: &Grid,
    pc: &PanelCurvature,
    scale: f64,
) -> PlacedMold {
    let n = pc.normal;
    let p0 = pc.centre;
    // With the mold normal N, k_meridian = 1/(a sinh t) > 0 and
    // k_parallel = −sinh t / a < 0: the meridian is the principal direction
    // of positive curvature with respect to N.
    let candidates = [(n, pc.d1, pc.k1, pc.k2), (-n, pc.d2, -pc.k2, -pc.k1)];
    let mut best: Option<(f64, PlacedMold)> = None;
    for (nw, dm, k_mer, k_par) in candidates {
        if k_mer.is_nan() || k_mer <= 0.0 {
            continue;
        }
        let sinh = (k_par.abs() / k_mer).sqrt().clamp(0.05, 50.0);
        let t = sinh.asinh();
        for sign in [1.0, -1.0] {
            let m = placement_at(scale, t, &p0, &nw, &(dm * sign));
            let e = squared_distance(panel, &m);
            if best.as_ref().is_none_or(|(b, _)| e < *b) {
                best = Some((e, m));
            }
        }
    }
    best.map(|(_, m)| m).unwrap_or_else(|| {
        // No principal direction of positive curvature either way (a flat
        // panel): start mid-band with the meridian along d1.
        placement_at(scale, 1.0, &p0, &n, &pc.d1)
    })
}

/// The rigid motion taking the canonical pseudosphere point at `(t, φ=0)`
/// to `p0`, its normal to `normal` and its meridian direction (increasing
/// `t`) to `meridian` (projected off `normal`).
fn placement_at(scale: f64, t: f64, p0: &Vec3, normal: &Vec3, meridian: &Vec3) -> PlacedMold {
    let c = pseudosphere::point(scale, t, 0.0);
    let nc = pseudosphere::normal(t, 0.0);
    let tc = Vec3::new(-1.0 / t.cosh(), t.tanh(), 0.0);
    let bc = nc.cross(&tc);
    let nw = normal.normalize();
    let mut tw = meridian - nw * meridian.dot(&nw);
    if tw.norm() < 1e-12 {
        let e = if nw.x.abs() < 0.9 {
            Vec3::x()
        } else {
            Vec3::y()
        };
        tw = e - nw * e.dot(&nw);
    }
    let tw = tw.normalize();
    let bw = nw.cross(&tw);
    let r = Matrix3::from_columns(&[nw, tw, bw]) * Matrix3::from_columns(&[nc, tc, bc]).transpose();
    let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    let trans = p0 - rot * c;
    PlacedMold::new(
        Mold::Pseudosphere { scale },
        Isometry3::from_parts(Translation3::from(trans), rot),
    )
}

/// `Σ d²` of the panel's vertices to the mold.
pub fn squared_distance(panel: &Grid, mold: &PlacedMold) -> f64 {
    panel
        .pts
        .iter()
        .map(|p| mold.closest(p).signed_distance.powi(2))
        .sum()
}

/// Rigid point-to-plane ICP: moves the mold (not the panel) to minimize
/// `Σ ⟨p − p*, n*⟩²` over the panel's vertices (every other grid line, for
/// speed), feet refreshed each step, a step halved while it does not lower
/// `Σ d²`; stops once a step gains less than a millionth of the energy.
pub fn icp(panel: &Grid, start: &PlacedMold, iterations: usize) -> PlacedMold {
    let pts: Vec<Vec3> = (0..panel.rows)
        .filter(|i| i % 2 == 0 || *i == panel.rows - 1)
        .flat_map(|i| {
            (0..panel.cols)
                .filter(|j| j % 2 == 0 || *j == panel.cols - 1)
                .map(move |j| (i, j))
        })
        .map(|(i, j)| panel.at(i, j))
        .collect();
    let c = centroid(&pts);
    let size = panel.bbox_diagonal().max(f64::MIN_POSITIVE);
    let sq = |m: &PlacedMold| -> f64 {
        pts.iter()
            .map(|p| m.closest(p).signed_distance.powi(2))
            .sum()
    };
    let mut mold = start.clone();
    let mut energy = sq(&mold);
    for _ in 0..iterations {
        // Normal equations of the linearized point motion p ↦ p + ω×(p−c) + τ
        // (lever arms in units of the panel size for conditioning).
        let mut a = Matrix6::zeros();
        let mut b = Vector6::zeros();
        for p in &pts {
            let f = mold.closest(p);
            let arm = (p - c) / size;
            let j =
                Vector6::from_iterator(arm.cross(&f.normal).iter().chain(f.normal.iter()).copied());
            a += j * j.transpose();
            b += j * f.signed_distance;
        }
        // Rotation about a pseudosphere's axis is free: a tiny Tikhonov term.
        let damp = 1e-12 * a.trace();
        for k in 0..6 {
            a[(k, k)] += damp;
        }
        let Some(x) = a.cholesky().map(|ch| ch.solve(&(-b))) else {
            break;
        };
        let omega = Vec3::new(x[0], x[1], x[2]) / size;
        let tau = Vec3::new(x[3], x[4], x[5]);
        let mut gained = 0.0;
        let mut frac = 1.0;
        for _ in 0..8 {
            // Points move by M; the mold moves by M⁻¹.
            let rot = UnitQuaternion::from_scaled_axis(omega * frac);
            let motion = Isometry3::from_parts(Translation3::from(c + tau * frac), rot)
                * Isometry3::from_parts(Translation3::from(-c), UnitQuaternion::identity());
            let trial = PlacedMold::new(mold.mold.clone(), motion.inverse() * mold.placement);
            let e = sq(&trial);
            if e < energy {
                gained = energy - e;
                mold = trial;
                energy = e;
                break;
            }
            frac *= 0.5;
        }
        if gained <= 1e-6 * (energy + gained) {
            break;
        }
    }
    mold
}
