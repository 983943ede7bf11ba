//! One millable solid per curved mold, and where each of its panels sits on
//! it (`docs/design.md`, "Molds"; paper §5.1.1,
//! "construction of molds").
//!
//! In: the mold's kind and size (model units), the on-mold panels `M'` of
//! its panels with their placed molds — already moved onto the mold's common
//! piece ([`crate::pipeline::pieces`]): in canonical coordinates the sphere
//! panels are centred on the pole `+z`, long axes along `x`, the
//! pseudosphere panels centred on one point of the upper nappe — the
//! `[fabrication]` sizes and the millimetres per model unit. Out: a
//! [`MoldSolid`] (mm) and, per panel, the rigid map from model coordinates to
//! the solid's STL coordinates, so trim lines and setup sheets can be drawn
//! on the solid.
//!
//! - sphere: the cap over the rectangle (seen from above) that covers the
//!   union of the panels plus `fabrication.mold_margin_mm`, a height field
//!   sampled finely enough for the faceting tolerance;
//! - pseudosphere: the band `t ∈ [t0, t1]`, `|φ| ≤ w` covering the piece,
//!   grown by the margin along the meridian (arc length `a ln cosh t`) and
//!   the parallel, the panel on the outside (away from the axis). A panel
//!   still on the lower nappe (`y < 0`: one the pieces stage could not move)
//!   is turned by the half-turn about the `x` axis (`(x,y,z) ↦ (x,−y,−z)`, a
//!   proper motion mapping the pseudosphere onto itself).
//!
//! The milled surface is offset by half the panel thickness away from the
//! panel, so the panel's mid-surface lies on the mold surface. The faceting
//! follows `fabrication.faceting_tolerance_mm`.
//!
//! A mold that cannot be made is a [`Refused`]: too large (a cap reaching
//! past 80° from the pole, a band of more than a turn, more top vertices than
//! [`MAX_TOP_VERTICES`]) or not millable (an undercut, panels thicker than
//! the sphere), with the split of its panels estimated to make it; the
//! pipeline fails that mold's panels and goes on.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use crate::config::Fabrication;
use crate::error::Error;
use crate::fabricate::mold_stl::{
    height_field_mold, pseudosphere_mold_with, pseudosphere_top_vertices, Footprint, MoldSolid,
    PanelSide, FACETING_KEY, MAX_TOP_VERTICES,
};
use crate::mesh::Grid;
use crate::molds::revolution::Revolution;
use crate::molds::{Mold, PlacedMold};
use crate::report::cause::Cause;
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
}

/// Why a mold was not built.
#[derive(Clone, Debug, PartialEq)]
pub struct Refused {
    /// [`Cause::TooLargeForMold`] or [`Cause::MoldUnmillable`].
    pub cause: Cause,
    /// What is wrong and what to change (without the mold's id).
    pub msg: String,
    /// Cut its panels `split × split` to make it smaller, when that helps.
    pub split: Option<usize>,
}

/// Build the solid of a curved mold from its panels `(M', placed mold)`.
pub fn build(
    mold: &Mold,
    panels: &[(&Grid, &PlacedMold)],
    fab: &Fabrication,
    mm: f64,
) -> std::result::Result<BuiltMold, Refused> {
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
    match mold {
        Mold::Sphere { radius } => sphere(*radius, &canon, fab, offset, mm),
        Mold::Pseudosphere { scale } => pseudosphere(*scale, &canon, fab, offset, mm),
        Mold::Revolution(psi) => revolution(psi, &canon, fab, offset, mm),
        Mold::Plane => Err(refused(Error::Numerical(
            "the flat mold is virtual: it has no solid".into(),
        ))),
    }
}

/// A refusal of the solid builder: not millable (with the keys that make
/// the mold smaller), or an internal error — which fails this mold only, its
/// message saying it is a bug.
fn refused(e: Error) -> Refused {
    match e {
        Error::Input { msg, .. } => Refused {
            cause: Cause::MoldUnmillable,
            msg: format!(
                "{msg}; to make the mold smaller use smaller panels (more layout.rows and layout.cols) \
                 or a smaller fabrication.mold_margin_mm"
            ),
            split: Some(2),
        },
        other => Refused {
            cause: Cause::MoldUnmillable,
            msg: other.to_string(),
            split: None,
        },
    }
}

/// The split that makes a mold `ratio` times too large (in length) fit.
fn split_for(ratio: f64) -> Option<usize> {
    (ratio.is_finite() && ratio > 0.0).then(|| (ratio.ceil() as usize).clamp(2, 64))
}

/// Refuse a top surface of `n` vertices: too finely faceted. Vertices grow
/// like 1/tolerance and like the mold's area.
fn check_vertices(n: usize, fab: &Fabrication) -> std::result::Result<(), Refused> {
    if n <= MAX_TOP_VERTICES {
        return Ok(());
    }
    let ratio = n as f64 / MAX_TOP_VERTICES as f64;
    let tol = fab.faceting_tolerance_mm;
    // Rounded up to two significant digits, so it is enough.
    let need = {
        let x = tol * ratio * 1.05;
        let p = 10f64.powf(x.log10().floor() - 1.0);
        (x / p).ceil() * p
    };
    Err(Refused {
        cause: Cause::TooLargeForMold,
        msg: format!(
            "the mold is too large to facet: within {FACETING_KEY} = {tol} mm of the exact surface its \
             top needs {n} vertices, more than {MAX_TOP_VERTICES} (about 100 MB of STL); \
             raise {FACETING_KEY} to {} mm or more, or use smaller panels (more layout.rows and layout.cols)",
            crate::mesh::fmt::fmt_sig(need, 2)
        ),
        split: split_for(ratio.sqrt()),
    })
}

/// The lowest meridian parameter at which the milled offset surface of a
/// pseudosphere of scale `a_mm` (offset `offset_mm`) still exists: it folds
/// where the meridian's radius of curvature `a sinh t` falls to the offset.
pub fn rim_floor(a_mm: f64, offset_mm: f64) -> f64 {
    (2.0 * offset_mm / a_mm).asinh().max(1e-3)
}

fn sphere(
    radius: f64,
    canon: &[(Isometry3<f64>, Vec<Vec3>)],
    fab: &Fabrication,
    offset: f64,
    mm: f64,
) -> std::result::Result<BuiltMold, Refused> {
    let r_mm = radius * mm;
    if offset >= r_mm {
        return Err(Refused {
            cause: Cause::MoldUnmillable,
            split: None,
            msg: format!(
                "the panels are {} mm thick (fabrication.panel_thickness_mm), more than the sphere's \
                 diameter {:.4} mm: the milled surface, half a thickness inside the sphere, does not exist; \
                 use a thinner fabrication.panel_thickness_mm",
                fab.panel_thickness_mm,
                2.0 * r_mm
            ),
        });
    }
    // The panels' footprint seen from above (mm), grown by the margin.
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for (_, pts) in canon {
        for p in pts {
            if p.z <= 0.0 {
                return Err(refused(Error::Numerical(
                    "a sphere panel was not moved onto its mold's cap".into(),
                )));
            }
            x0 = x0.min(p.x * mm);
            x1 = x1.max(p.x * mm);
            y0 = y0.min(p.y * mm);
            y1 = y1.max(p.y * mm);
        }
    }
    let m = fab.mold_margin_mm;
    let (x0, x1, y0, y1) = (x0 - m, x1 + m, y0 - m, y1 + m);
    let rm = r_mm - offset;
    let reach = [(x0, y0), (x0, y1), (x1, y0), (x1, y1)]
        .iter()
        .map(|(x, y)| x.hypot(*y))
        .fold(0.0f64, f64::max);
    // The cap's corners must stay short of the equator, with a slope a mill can cut.
    let max_tilt = 80f64.to_radians();
    if reach.is_nan() || reach >= rm * max_tilt.sin() {
        // The panels' reach shrinks with their size, the margin does not.
        let room = rm * max_tilt.sin() - m * std::f64::consts::SQRT_2;
        return Err(Refused {
            cause: Cause::TooLargeForMold,
            split: split_for((reach - m * std::f64::consts::SQRT_2) / room).filter(|_| room > 0.0),
            msg: format!(
                "its panels with fabrication.mold_margin_mm = {m} mm cover a {:.0} × {:.0} mm rectangle whose \
                 corners lie {:.1}° from the pole of a sphere of radius {:.1} mm (at most {:.0}°, short of the equator, can be milled from above); \
                 lower fabrication.mold_margin_mm or use smaller panels (more layout.rows and layout.cols)",
                x1 - x0,
                y1 - y0,
                (reach / rm).min(1.0).asin().to_degrees(),
                rm,
                max_tilt.to_degrees()
            ),
        });
    }
    let z_low = (rm * rm - reach * reach).sqrt();
    // Chord sag ρΔ²/8 within a quarter of the tolerance along the surface;
    // a step seen from above is longer on the surface by 1/cos(tilt).
    let spacing = (2.0 * fab.faceting_tolerance_mm * rm).sqrt() * (z_low / rm);
    let base = fab.base_thickness_mm;
    // As the height field counts them.
    let along = |len: f64| (len / spacing).ceil().min(1e12) as usize + 1;
    check_vertices(along(x1 - x0).saturating_mul(along(y1 - y0)), fab)?;
    let solid = rect_solid((x0, x1), (y0, y1), spacing, base, z_low, |x, y| {
        (rm * rm - x * x - y * y).sqrt()
    })?;
    let aligns = vec![UnitQuaternion::identity(); canon.len()];
    Ok(finish(solid, canon, aligns, mm))
}

fn pseudosphere(
    scale: f64,
    canon: &[(Isometry3<f64>, Vec<Vec3>)],
    fab: &Fabrication,
    offset: f64,
    mm: f64,
) -> std::result::Result<BuiltMold, Refused> {
    let half_turn = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
    let mut aligns = Vec::with_capacity(canon.len());
    let (mut tmin, mut tmax, mut wmax) = (f64::INFINITY, 0.0f64, 0.0f64);
    for (_, pts) in canon {
        let c = pts.iter().sum::<Vec3>();
        let align = if c.y < 0.0 {
            half_turn
        } else {
            UnitQuaternion::identity()
        };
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
    let t_floor = rim_floor(a_mm, offset);
    let t0 = from_arc(arc(tmin) - m / a_mm).max(t_floor);
    let t1 = from_arc(arc(tmax) + m / a_mm);
    // The parallel's radius a·sech t is smallest at t1.
    let w = wmax + m / (a_mm / t1.cosh());
    if w >= std::f64::consts::PI {
        // The panels' width shrinks with their size, the margin's does not;
        // aim at 330° so the band leaves room to mill.
        let room = 330f64.to_radians() / 2.0 - (w - wmax);
        return Err(Refused {
            cause: Cause::TooLargeForMold,
            split: split_for(wmax / room).filter(|_| room > 0.0),
            msg: format!(
            "the pseudosphere band its panels need spans {:.0}° about the axis (with the margin); \
             it cannot be milled as one height field — use more negative molds \
             (clustering.negative_molds), smaller panels (more layout.rows and layout.cols) \
             or a smaller fabrication.mold_margin_mm",
            2.0 * w.to_degrees()
        ),
        });
    }
    let tol = fab.faceting_tolerance_mm;
    check_vertices(
        pseudosphere_top_vertices(a_mm, [t0, t1], w, offset, tol),
        fab,
    )?;
    let solid = pseudosphere_mold_with(
        a_mm,
        [t0, t1],
        w,
        offset,
        PanelSide::Outside,
        fab.base_thickness_mm,
        tol,
    )
    .map_err(refused)?;
    Ok(finish(solid, canon, aligns, mm))
}

/// A piece of a surface of revolution (paper §5.1.2): turned so the
/// panels' mean normal is `+z` and their parallel runs along `x`, then
/// milled as a height field over the rectangle of the panels plus the
/// margin, like the sphere's cap. The height above `(x, y)` is where the
/// vertical line meets the milled surface (Ψ offset by half the panel
/// thickness towards the mold body), by Newton on the signed distance.
fn revolution(
    psi: &Revolution,
    canon: &[(Isometry3<f64>, Vec<Vec3>)],
    fab: &Fabrication,
    offset: f64,
    mm: f64,
) -> std::result::Result<BuiltMold, Refused> {
    let all: Vec<&Vec3> = canon.iter().flat_map(|(_, p)| p).collect();
    if all.is_empty() {
        return Err(refused(Error::Numerical("a mold without panels".into())));
    }
    let centre = all.iter().copied().sum::<Vec3>() / all.len() as f64;
    let up = all
        .iter()
        .map(|p| psi.closest(p).normal)
        .sum::<Vec3>()
        .try_normalize(1e-12);
    let along = Vec3::z().cross(&centre).try_normalize(1e-12);
    let (Some(up), Some(along)) = (up, along) else {
        return Err(refused(Error::Numerical(
            "the panels of a surface-of-revolution mold have no mean normal".into(),
        )));
    };
    // Frame (e1 along the parallel, e2, e3 = up), e1 made normal to up.
    let e1 = (along - up * along.dot(&up)).normalize();
    let e2 = up.cross(&e1);
    let frame = nalgebra::Matrix3::from_rows(&[e1.transpose(), e2.transpose(), up.transpose()]);
    let align = UnitQuaternion::from_matrix(&frame);
    let to_mm = |p: &Vec3| (align * p) * mm;
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for p in &all {
        let q = to_mm(p);
        x0 = x0.min(q.x);
        x1 = x1.max(q.x);
        y0 = y0.min(q.y);
        y1 = y1.max(q.y);
    }
    let m = fab.mold_margin_mm;
    let (x0, x1, y0, y1) = (x0 - m, x1 + m, y0 - m, y1 + m);
    let psi_mm = psi.scaled(mm).map_err(refused)?;
    let inv = align.inverse();
    let z_start = to_mm(&centre).z;
    // The milled surface's height over (x, y) in the aligned frame (mm),
    // and the normal's vertical component there (NaN: no crossing).
    let height = |x: f64, y: f64| -> (f64, f64) {
        let mut z = z_start;
        for _ in 0..40 {
            let q = inv * Vec3::new(x, y, z);
            let f = psi_mm.closest(&q);
            let nz = (align * f.normal).z;
            if !(nz > 0.05) {
                return (f64::NAN, nz);
            }
            let g = f.signed_distance + offset;
            let dz = g / nz;
            z -= dz;
            if dz.abs() <= 1e-9 * (1.0 + z.abs()) {
                return (z, nz);
            }
        }
        (f64::NAN, 0.0)
    };
    // Tilt and curvature over a coarse sample: the slope a mill can cut, the
    // spacing for the faceting tolerance, the lowest point for the base.
    let (mut z_low, mut nz_min) = (f64::INFINITY, 1.0f64);
    const PROBE: usize = 33;
    for i in 0..PROBE {
        for j in 0..PROBE {
            let x = x0 + (x1 - x0) * j as f64 / (PROBE - 1) as f64;
            let y = y0 + (y1 - y0) * i as f64 / (PROBE - 1) as f64;
            let (z, nz) = height(x, y);
            if !z.is_finite() {
                return Err(Refused {
                    cause: Cause::MoldUnmillable,
                    split: Some(2),
                    msg: format!(
                        "the piece of the surface of revolution its panels need (with fabrication.mold_margin_mm = {m} mm) \
                         is not a height field: it turns more than 87° from its mean normal (normal component {nz:.2}); \
                         use smaller panels (more layout.rows and layout.cols) or a smaller fabrication.mold_margin_mm"
                    ),
                });
            }
            z_low = z_low.min(z);
            nz_min = nz_min.min(nz);
        }
    }
    let max_tilt = 80f64.to_radians();
    if nz_min < max_tilt.cos() {
        return Err(Refused {
            cause: Cause::TooLargeForMold,
            split: Some(2),
            msg: format!(
                "the piece of the surface of revolution its panels need tilts {:.1}° from its mean normal \
                 (at most {:.0}° can be milled from above); use smaller panels (more layout.rows and \
                 layout.cols) or a smaller fabrication.mold_margin_mm",
                nz_min.acos().to_degrees(),
                max_tilt.to_degrees()
            ),
        });
    }
    let kappa = (0..psi.knots().len())
        .map(|i| {
            let (a, b) = psi.principal_curvatures(i as f64);
            a.abs().max(b.abs())
        })
        .fold(0.0f64, f64::max)
        / mm;
    // Chord sag κΔ²/8 within a quarter of the tolerance along the surface,
    // shortened by the tilt as seen from above.
    let spacing = if kappa > 0.0 {
        (2.0 * fab.faceting_tolerance_mm / kappa).sqrt() * nz_min
    } else {
        (x1 - x0).max(y1 - y0)
    };
    let base = fab.base_thickness_mm;
    let count = |len: f64| (len / spacing).ceil().min(1e12) as usize + 1;
    check_vertices(count(x1 - x0).saturating_mul(count(y1 - y0)), fab)?;
    let solid = rect_solid((x0, x1), (y0, y1), spacing, base, z_low, |x, y| {
        height(x, y).0
    })?;
    let aligns = vec![align; canon.len()];
    Ok(finish(solid, canon, aligns, mm))
}

/// The height-field solid over a rectangle (mm) of the milled surface
/// `z(x, y)`, its lowest point `z_low` lifted onto a base `base` thick; the
/// placement takes canonical mm to these STL coordinates.
fn rect_solid(
    x: (f64, f64),
    y: (f64, f64),
    spacing: f64,
    base: f64,
    z_low: f64,
    z: impl Fn(f64, f64) -> f64,
) -> std::result::Result<MoldSolid, Refused> {
    let solid = height_field_mold(&Footprint::Rect { x, y }, spacing, |a, b| {
        z(a, b) - z_low + base
    })
    .map_err(refused)?;
    let top_vertices = solid.vertices.len() / 2;
    let cols = ((x.1 - x.0) / spacing).ceil().max(1.0) as usize + 1;
    Ok(MoldSolid {
        top_vertices,
        resolution: (top_vertices / cols, cols),
        solid,
        placement: Isometry3::from_parts(
            Translation3::new(0.0, 0.0, base - z_low),
            UnitQuaternion::identity(),
        ),
    })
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A piece of the catenoid `r = 5 cosh(z/5)` (metres) and two panels on
    /// it, side by side along the parallel.
    fn catenoid_panels() -> (Mold, Vec<Grid>) {
        let knots: Vec<[f64; 2]> = (0..41)
            .map(|i| {
                let z = -2.0 + 0.1 * i as f64;
                [5.0 * (z / 5.0).cosh(), z]
            })
            .collect();
        let psi = Mold::revolution(knots).unwrap();
        let Mold::Revolution(r) = &psi else {
            unreachable!()
        };
        let panels = [(-0.12, 0.0), (0.0, 0.12)]
            .iter()
            .map(|&(a, b)| Grid::from_fn(9, 9, (12.0, 28.0), (a, b), |t, phi| r.point(t, phi)))
            .collect();
        (psi, panels)
    }

    #[test]
    fn a_surface_of_revolution_is_milled_half_a_thickness_below_its_panels() {
        let (psi, panels) = catenoid_panels();
        let placed = PlacedMold::new(psi.clone(), Isometry3::identity());
        let list: Vec<(&Grid, &PlacedMold)> = panels.iter().map(|g| (g, &placed)).collect();
        let fab = Fabrication::default();
        let mm = 1000.0;
        let built = build(&psi, &list, &fab, mm).unwrap();
        let Mold::Revolution(r) = &psi else {
            unreachable!()
        };
        let s = &built.solid;
        // Every milled vertex lies on Ψ offset by half the panel thickness
        // towards the mold body, back in canonical coordinates.
        let t = &built.to_solid[0];
        let back = |v: &Vec3| {
            let q = s
                .placement
                .inverse_transform_point(&Point3::from(*v))
                .coords
                / mm;
            t.align.inverse() * q
        };
        let mut worst = 0.0f64;
        for v in &s.solid.vertices[..s.top_vertices] {
            let d = r.closest(&back(v)).signed_distance * mm;
            worst = worst.max((d + 0.5 * fab.panel_thickness_mm).abs());
        }
        assert!(worst < 1e-6, "milled surface off by {worst:e} mm");
        // The base sits on z = 0; every panel point is above the top.
        let zmin = s
            .solid
            .vertices
            .iter()
            .map(|v| v.z)
            .fold(f64::INFINITY, f64::min);
        assert!(zmin.abs() < 1e-9, "base at {zmin}");
        for (g, ts) in panels.iter().zip(&built.to_solid) {
            for p in &g.pts {
                let q = ts.apply(p);
                assert!(q.z > fab.base_thickness_mm, "{q:?}");
                // Back on Ψ: the panel's mid-surface lies on the mold.
                assert!(r.closest(&back(&q)).signed_distance.abs() * mm < 1e-6);
            }
        }
        // The footprint is the panels' rectangle plus the margin: the two
        // panels span 2·0.12 rad of a ~5.3 m parallel, 1.6 m of meridian.
        let (lo, hi) = crate::mesh::grid::points_bbox(&s.solid.vertices);
        let (w, l) = (hi.x - lo.x, hi.y - lo.y);
        assert!((1300.0..1450.0).contains(&w), "width {w} mm");
        assert!((1650.0..1800.0).contains(&l), "length {l} mm");
    }

    #[test]
    fn a_piece_turning_too_far_is_refused() {
        let (psi, _) = catenoid_panels();
        let Mold::Revolution(r) = &psi else {
            unreachable!()
        };
        // Half a turn about the axis is no height field.
        let wide = Grid::from_fn(9, 9, (15.0, 25.0), (-1.6, 1.6), |t, phi| r.point(t, phi));
        let placed = PlacedMold::new(psi.clone(), Isometry3::identity());
        let e = build(&psi, &[(&wide, &placed)], &Fabrication::default(), 1000.0)
            .err()
            .unwrap();
        assert!(e.msg.contains("layout.rows"), "{}", e.msg);
    }
}
