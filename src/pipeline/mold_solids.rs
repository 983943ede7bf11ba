//! One millable solid per curved mold, and where each of its panels sits on
//! it (`docs/design.md`, "Molds"; paper §5.1.1,
//! "construction of molds").
//!
//! In: the mold's kind and size (model units), the on-mold panels `M'` of
//! its panels with their placed molds, the `[fabrication]` sizes and the
//! millimetres per model unit. Out: a [`MoldSolid`] (mm) and, per panel, the
//! rigid map from model coordinates to the solid's STL coordinates, so trim
//! lines and setup sheets can be drawn on the solid.
//!
//! Both molds are homogeneous along their symmetries, so every panel is first
//! moved by a symmetry of its mold to a common position:
//! - sphere: rotated about the centre so that the panel's mean direction is
//!   the cap's pole; one convex cap (the panel on the outside) whose
//!   half-angle is the largest panel's angular radius plus the margin;
//! - pseudosphere: panels of the lower nappe (`y < 0`) are first turned by
//!   the half-turn about the `x` axis (`(x,y,z) ↦ (x,−y,−z)`, a proper motion
//!   mapping the pseudosphere onto itself, so panels keep their handedness),
//!   then rotated about the axis to the common meridian `φ = 0`; the mold is
//!   the band `t ∈ [t0, t1]`, `|φ| ≤ w` they need, grown by the margin along
//!   the meridian (arc length `a ln cosh t`) and the parallel, the panel on
//!   the outside (away from the axis).
//!
//! The milled surface is offset by half the panel thickness away from the
//! panel, so the panel's mid-surface lies on the mold surface.

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};

use crate::config::Fabrication;
use crate::error::{Error, Result};
use crate::fabricate::mold_stl::{pseudosphere_mold, sphere_mold, CapSize, MoldSolid, PanelSide};
use crate::mesh::Grid;
use crate::molds::{Mold, PlacedMold};
use crate::Vec3;

/// A mold solid and, per panel (in the order given), its map model → STL (mm).
pub struct BuiltMold {
    pub solid: MoldSolid,
    pub to_solid: Vec<ModelToSolid>,
}

/// Model coordinates → canonical mold (by the panel's placement) → the
/// common position (a symmetry of the mold) → mm → STL coordinates.
#[derive(Clone, Copy, Debug)]
pub struct ModelToSolid {
    canonical: Isometry3<f64>,
    align: UnitQuaternion<f64>,
    mm: f64,
    solid: Isometry3<f64>,
}

impl ModelToSolid {
    pub fn apply(&self, p: &Vec3) -> Vec3 {
        let q = self.canonical.transform_point(&Point3::from(*p));
        let q = self.align * q.coords * self.mm;
        self.solid.transform_point(&Point3::from(q)).coords
    }

    /// This map followed by a motion of the STL coordinates (a symmetry of
    /// the solid's surface, e.g. a turn of a sphere cap about its vertical
    /// axis: the locating-pin stage turns panels so they line up).
    pub fn then(&self, motion: &Isometry3<f64>) -> ModelToSolid {
        ModelToSolid {
            solid: motion * self.solid,
            ..*self
        }
    }
}

/// Build the solid of a curved mold from its panels `(M', placed mold)`.
pub fn build(
    mold: &Mold,
    panels: &[(&Grid, &PlacedMold)],
    fab: &Fabrication,
    mm: f64,
) -> Result<BuiltMold> {
    // Canonical coordinates of each on-mold panel (model units).
    let canon: Vec<(Isometry3<f64>, Vec<Vec3>)> = panels
        .iter()
        .map(|(g, pm)| {
            let inv = pm.placement.inverse();
            let pts = g.pts.iter().map(|p| pm.to_canonical(p)).collect();
            (inv, pts)
        })
        .collect();
    let offset = 0.5 * fab.panel_thickness_mm;
    match *mold {
        Mold::Sphere { radius } => sphere(radius, &canon, fab, offset, mm),
        Mold::Pseudosphere { scale } => pseudosphere(scale, &canon, fab, offset, mm),
        Mold::Plane => Err(Error::Numerical(
            "the flat mold is virtual: it has no solid".into(),
        )),
    }
}

fn mean(pts: &[Vec3]) -> Vec3 {
    pts.iter().sum::<Vec3>() / pts.len().max(1) as f64
}

fn sphere(
    radius: f64,
    canon: &[(Isometry3<f64>, Vec<Vec3>)],
    fab: &Fabrication,
    offset: f64,
    mm: f64,
) -> Result<BuiltMold> {
    let mut aligns = Vec::with_capacity(canon.len());
    let mut half_angle = 0.0f64;
    for (_, pts) in canon {
        let c = mean(pts);
        let c = if c.norm() > 0.0 {
            c.normalize()
        } else {
            Vec3::z()
        };
        let align = UnitQuaternion::rotation_between(&c, &Vec3::z()).unwrap_or_else(|| {
            // c = −z: any half-turn about a horizontal axis.
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
        });
        for p in pts {
            let d = p.normalize();
            half_angle = half_angle.max(d.dot(&c).clamp(-1.0, 1.0).acos());
        }
        aligns.push(align);
    }
    let r_mm = radius * mm;
    if offset >= r_mm {
        return Err(Error::input(
            "mold",
            format!(
                "the panels are {} mm thick (fabrication.panel_thickness_mm), more than the sphere's \
                 diameter {:.4} mm: the milled surface, half a thickness inside the sphere, does not exist; \
                 use a thinner fabrication.panel_thickness_mm",
                fab.panel_thickness_mm,
                2.0 * r_mm
            ),
        ));
    }
    let panels_angle = half_angle;
    half_angle += fab.mold_margin_mm / r_mm;
    if half_angle >= std::f64::consts::FRAC_PI_2 {
        return Err(Error::input(
            "mold",
            format!(
                "its panels reach {:.1}° from the cap's pole and fabrication.mold_margin_mm = {} mm adds {:.1}° \
                 on a sphere of radius {:.1} mm: a cap past the equator cannot be milled from above; \
                 lower fabrication.mold_margin_mm or use smaller panels (more layout.rows and layout.cols)",
                panels_angle.to_degrees(),
                fab.mold_margin_mm,
                (fab.mold_margin_mm / r_mm).to_degrees(),
                r_mm
            ),
        ));
    }
    let solid = sphere_mold(
        r_mm,
        CapSize::HalfAngle(half_angle),
        offset,
        true,
        fab.base_thickness_mm,
    )
    .map_err(size_hint)?;
    Ok(finish(solid, canon, aligns, mm))
}

fn pseudosphere(
    scale: f64,
    canon: &[(Isometry3<f64>, Vec<Vec3>)],
    fab: &Fabrication,
    offset: f64,
    mm: f64,
) -> Result<BuiltMold> {
    let half_turn = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
    let mut aligns = Vec::with_capacity(canon.len());
    let (mut tmin, mut tmax, mut wmax) = (f64::INFINITY, 0.0f64, 0.0f64);
    for (_, pts) in canon {
        let c = mean(pts);
        let flip = if c.y < 0.0 {
            half_turn
        } else {
            UnitQuaternion::identity()
        };
        let fc = flip * c;
        let about = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), fc.z.atan2(fc.x));
        let align = about * flip;
        for p in pts {
            let q = align * p;
            let r = (q.x * q.x + q.z * q.z).sqrt();
            let t = (scale / r.max(1e-300)).max(1.0).acosh();
            tmin = tmin.min(t);
            tmax = tmax.max(t);
            wmax = wmax.max(q.z.atan2(q.x).abs());
        }
        aligns.push(align);
    }
    let a_mm = scale * mm;
    let m = fab.mold_margin_mm;
    // Meridian arc length from the rim is a·ln cosh t.
    let arc = |t: f64| t.cosh().ln();
    let from_arc = |s: f64| s.max(0.0).exp().acosh();
    // The milled offset surface folds where the meridian's radius of
    // curvature a·sinh t falls to the offset: stay clear of the rim.
    let t_floor = (2.0 * offset / a_mm).asinh().max(1e-3);
    let t0 = from_arc(arc(tmin) - m / a_mm).max(t_floor);
    let t1 = from_arc(arc(tmax) + m / a_mm);
    // The parallel's radius a·sech t is smallest at t1.
    let w = wmax + m / (a_mm / t1.cosh());
    if w >= std::f64::consts::PI {
        return Err(Error::input(
            "mold",
            format!(
            "the pseudosphere band its panels need spans {:.0}° about the axis (with the margin); \
             it cannot be milled as one height field — use more negative molds \
             (clustering.negative_molds), smaller panels (more layout.rows and layout.cols) \
             or a smaller fabrication.mold_margin_mm",
            2.0 * w.to_degrees()
        ),
        ));
    }
    let solid = pseudosphere_mold(
        a_mm,
        [t0, t1],
        w,
        offset,
        PanelSide::Outside,
        fab.base_thickness_mm,
    )
    .map_err(size_hint)?;
    Ok(finish(solid, canon, aligns, mm))
}

/// A mold the builder refuses (too large to facet, an undercut) is made
/// smaller by these keys.
fn size_hint(e: Error) -> Error {
    match e {
        Error::Input { file, msg } => Error::Input {
            file,
            msg: format!(
                "{msg}; to make the mold smaller use smaller panels (more layout.rows and layout.cols) \
                 or a smaller fabrication.mold_margin_mm"
            ),
        },
        other => other,
    }
}

fn finish(
    solid: MoldSolid,
    canon: &[(Isometry3<f64>, Vec<Vec3>)],
    aligns: Vec<UnitQuaternion<f64>>,
    mm: f64,
) -> BuiltMold {
    let to_solid = canon
        .iter()
        .zip(aligns)
        .map(|((inv, _), align)| ModelToSolid {
            canonical: *inv,
            align,
            mm,
            solid: solid.placement,
        })
        .collect();
    BuiltMold { solid, to_solid }
}
