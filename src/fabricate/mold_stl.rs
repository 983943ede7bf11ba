//! Mold solids as STL (`docs/design.md`, "Molds"; paper §5.1.1,
//! "construction of molds").
//!
//! In: a mold surface patch (a spherical cap, a band of the pseudosphere, or
//! any height field `z = h(x, y)` over a rectangle or disk), the offset from
//! the mold surface to the milled surface (half the panel thickness), the base
//! thickness, all in millimetres. Out: a closed, consistently oriented
//! (outward normals), watertight triangle solid — the milled top surface, side
//! walls, a flat base at `z = 0` — written as binary STL (f32, mm).
//!
//! The top surface must be a height field over the base for a 3-axis mill:
//! every top triangle must face upwards and the footprint's boundary must not
//! cross itself; otherwise the builder refuses with an error saying why.
//! Top vertices lie exactly on the (offset) surface; the sampling density is
//! chosen from the surface's curvature so that the faceting (chord sag) stays
//! below `max_sag_mm` (0.01 mm by default).

use std::collections::BTreeMap;
use std::path::Path;

use nalgebra::{Isometry3, Rotation3, Translation3, UnitQuaternion};

use crate::error::{Error, Result};
use crate::Vec3;

/// Default largest distance between the faceted and the exact milled surface.
pub const DEFAULT_MAX_SAG_MM: f64 = 0.01;

/// Refuse meshes beyond this many top vertices (a tolerance that cannot be met
/// at a sane size is a configuration problem, not something to grind through):
/// about 100 MB of binary STL per mold (two top triangles of 50 bytes per
/// vertex, plus walls and base). The shipped samples' largest mold needs
/// about 230 000.
pub const MAX_TOP_VERTICES: usize = 1_000_000;

/// The key that sets the faceting tolerance, named by every refusal of a
/// mold too finely faceted.
pub const FACETING_KEY: &str = "fabrication.faceting_tolerance_mm";

/// A triangle solid in millimetres; triangles wind counter-clockwise seen from
/// outside.
#[derive(Clone, Debug, PartialEq)]
pub struct Solid {
    pub vertices: Vec<Vec3>,
    pub triangles: Vec<[usize; 3]>,
}

/// A mold solid and where its surface came from.
#[derive(Clone, Debug)]
pub struct MoldSolid {
    pub solid: Solid,
    /// Canonical mold coordinates (mm) → STL coordinates. Sphere: centre at
    /// the origin, cap about +z (convex) or −z (concave). Pseudosphere: see
    /// [`pseudosphere_point`]. Apply it to panel outlines and trim lines to
    /// put them on the mold.
    pub placement: Isometry3<f64>,
    /// The first `top_vertices` vertices of the solid are the milled surface.
    pub top_vertices: usize,
    /// Sampling of the top surface (rows × columns, or rings × sectors).
    pub resolution: (usize, usize),
}

/// Which side of the pseudosphere the panel lies on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PanelSide {
    /// Away from the axis (the side of the outward normal).
    Outside,
    /// Towards the axis.
    Inside,
}

/// Size of a spherical cap.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CapSize {
    /// Angle between the cap axis and its rim, seen from the centre (radians).
    HalfAngle(f64),
    /// Radius of the cap's circular footprint seen from above (mm).
    FootprintRadius(f64),
}

/// Footprint of a general height-field mold.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Footprint {
    Rect { x: (f64, f64), y: (f64, f64) },
    Disk { centre: [f64; 2], radius: f64 },
}

/// A top surface before extrusion: vertices, triangles and the boundary loop.
#[derive(Clone, Debug)]
struct TopSurface {
    points: Vec<Vec3>,
    triangles: Vec<[usize; 3]>,
    boundary: Vec<usize>,
    /// Whether the footprint is convex (then the base is a fan).
    convex_footprint: bool,
}

impl Solid {
    /// `Σ (a · (b × c)) / 6`: positive for a closed solid with outward normals.
    pub fn signed_volume(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|k| self.vertices[k]);
                a.dot(&b.cross(&c))
            })
            .sum::<f64>()
            / 6.0
    }

    /// Closed-manifold check: every directed edge used exactly once, its
    /// reverse exactly once, no degenerate triangle. `Err` names the first
    /// offending edge or triangle.
    pub fn check_closed(&self) -> std::result::Result<(), String> {
        let mut directed: BTreeMap<(usize, usize), usize> = BTreeMap::new();
        for (f, t) in self.triangles.iter().enumerate() {
            if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
                return Err(format!("triangle {f} repeats a vertex: {t:?}"));
            }
            let [a, b, c] = t.map(|k| self.vertices[k]);
            if (b - a).cross(&(c - a)).norm() <= 0.0 {
                return Err(format!("triangle {f} has zero area"));
            }
            for e in 0..3 {
                *directed.entry((t[e], t[(e + 1) % 3])).or_default() += 1;
            }
        }
        for (&(a, b), &n) in &directed {
            if n != 1 {
                return Err(format!(
                    "edge {a}->{b} used {n} times in the same direction"
                ));
            }
            if directed.get(&(b, a)) != Some(&1) {
                return Err(format!("edge {a}->{b} has no opposite edge {b}->{a}"));
            }
        }
        Ok(())
    }

    /// Binary STL bytes (f32, mm, zero header, facet normals from the winding).
    pub fn stl_bytes(&self) -> Vec<u8> {
        let tris: Vec<stl_io::Triangle> = self
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|k| self.vertices[k]);
                let n = (b - a).cross(&(c - a));
                let n = if n.norm() > 0.0 { n.normalize() } else { n };
                let v = |p: Vec3| stl_io::Vector::new([p.x as f32, p.y as f32, p.z as f32]);
                stl_io::Triangle {
                    normal: v(n),
                    vertices: [v(a), v(b), v(c)],
                }
            })
            .collect();
        let mut buf = Vec::with_capacity(84 + 50 * tris.len());
        stl_io::write_stl(&mut buf, tris.iter()).expect("writing to memory cannot fail");
        buf
    }

    /// Write as binary STL.
    pub fn write_stl(&self, path: &Path) -> Result<()> {
        std::fs::write(path, self.stl_bytes()).map_err(|source| Error::Output {
            path: path.to_path_buf(),
            source,
        })
    }
}

/// A canonical point of the pseudosphere of scale `a` (rim radius `a`, axis
/// `y`, rim at `y = 0`): `a · (sech t cos φ, t − tanh t, sech t sin φ)`,
/// `t ≥ 0`. The meridian `φ = 0` lies in the half-plane `x > 0, z = 0`.
pub fn pseudosphere_point(a: f64, t: f64, phi: f64) -> Vec3 {
    let (s, th) = (1.0 / t.cosh(), t.tanh());
    a * Vec3::new(s * phi.cos(), t - th, s * phi.sin())
}

/// Unit normal of the pseudosphere pointing away from its axis.
pub fn pseudosphere_normal(t: f64, phi: f64) -> Vec3 {
    let (s, th) = (1.0 / t.cosh(), t.tanh());
    Vec3::new(th * phi.cos(), s, th * phi.sin())
}

/// A spherical-cap mold with the default sag tolerance. The panel's mid-surface
/// lies on the sphere of `radius_mm`; the milled surface is offset by
/// `offset_mm` (half the panel thickness) away from the panel, towards the mold
/// body: radius `R − offset` for a convex (dome) mold, on which the panel lies
/// outside the sphere, `R + offset` for a concave (bowl) mold.
pub fn sphere_mold(
    radius_mm: f64,
    cap: CapSize,
    offset_mm: f64,
    convex: bool,
    base_mm: f64,
) -> Result<MoldSolid> {
    sphere_mold_with(
        radius_mm,
        cap,
        offset_mm,
        convex,
        base_mm,
        DEFAULT_MAX_SAG_MM,
    )
}

/// [`sphere_mold`] with an explicit faceting tolerance.
pub fn sphere_mold_with(
    radius_mm: f64,
    cap: CapSize,
    offset_mm: f64,
    convex: bool,
    base_mm: f64,
    max_sag_mm: f64,
) -> Result<MoldSolid> {
    positive("sphere radius (mm)", radius_mm)?;
    positive("base thickness (mm)", base_mm)?;
    positive("faceting tolerance (mm)", max_sag_mm)?;
    finite("mold offset (mm)", offset_mm)?;
    let rm = if convex {
        radius_mm - offset_mm
    } else {
        radius_mm + offset_mm
    };
    positive("milled sphere radius (radius − offset, mm)", rm)?;
    let theta_max = match cap {
        CapSize::HalfAngle(a) => a,
        CapSize::FootprintRadius(r) => {
            positive("cap footprint radius (mm)", r)?;
            if r >= rm {
                return Err(undercut(format!(
                    "a cap of footprint radius {r} mm on a sphere of milled radius {rm} mm reaches past the equator"
                )));
            }
            (r / rm).asin()
        }
    };
    positive("cap half-angle (rad)", theta_max)?;
    // Caps past the equator are caught by the height-field check below; a
    // half-angle of π or more is not a cap at all.
    if theta_max >= std::f64::consts::PI {
        return Err(config(format!(
            "a cap of half-angle {theta_max} rad reaches past the sphere's far pole (π)"
        )));
    }
    // Chord sag of a step `Δ` on a circle of radius ρ is ρΔ²/8; a quarter of the
    // tolerance per direction keeps the triangles' deviation below it.
    let step = (8.0 * 0.25 * max_sag_mm / rm).sqrt();
    let rings = count(theta_max / step, 2);
    let sectors = count(std::f64::consts::TAU * theta_max.sin() / step, 12);
    check_size(rings * sectors, &sag(max_sag_mm))?;
    // The cap about −z for a bowl: the panel lies inside the sphere, on its bottom.
    let zsign = if convex { 1.0 } else { -1.0 };
    let at = |theta: f64, phi: f64| {
        rm * Vec3::new(
            theta.sin() * phi.cos(),
            theta.sin() * phi.sin(),
            zsign * theta.cos(),
        )
    };
    let top = polar_top(rings, sectors, at(0.0, 0.0), |k, s| {
        at(
            theta_max * k as f64 / rings as f64,
            std::f64::consts::TAU * s as f64 / sectors as f64,
        )
    });
    let (solid, shift) = extrude(top, base_mm)?;
    Ok(MoldSolid {
        top_vertices: 1 + rings * sectors,
        solid,
        placement: Isometry3::from_parts(Translation3::from(shift), UnitQuaternion::identity()),
        resolution: (rings, sectors),
    })
}

/// A pseudosphere band mold with the default sag tolerance: the meridian range
/// `t ∈ [t0, t1]` (see [`pseudosphere_point`]) and `φ ∈ [−half_width, half_width]`
/// of the pseudosphere of scale `scale_mm`, offset by `offset_mm` away from
/// the panel's side, rotated so that its mean panel-side normal is +z (the
/// meridian direction, `t` increasing, along +x), centred over the origin.
pub fn pseudosphere_mold(
    scale_mm: f64,
    t_range: [f64; 2],
    half_width: f64,
    offset_mm: f64,
    side: PanelSide,
    base_mm: f64,
) -> Result<MoldSolid> {
    pseudosphere_mold_with(
        scale_mm,
        t_range,
        half_width,
        offset_mm,
        side,
        base_mm,
        DEFAULT_MAX_SAG_MM,
    )
}

/// [`pseudosphere_mold`] with an explicit faceting tolerance.
pub fn pseudosphere_mold_with(
    scale_mm: f64,
    [t0, t1]: [f64; 2],
    half_width: f64,
    offset_mm: f64,
    side: PanelSide,
    base_mm: f64,
    max_sag_mm: f64,
) -> Result<MoldSolid> {
    let a = scale_mm;
    positive("pseudosphere scale (mm)", a)?;
    positive("base thickness (mm)", base_mm)?;
    positive("faceting tolerance (mm)", max_sag_mm)?;
    positive("band half-width (rad)", half_width)?;
    finite("mold offset (mm)", offset_mm)?;
    if !(t0.is_finite() && t1.is_finite() && t0 > 0.0 && t1 > t0) {
        return Err(config(format!(
            "pseudosphere meridian range [{t0}, {t1}] must satisfy 0 < t0 < t1 (t = 0 is the cusp rim)"
        )));
    }
    if half_width >= std::f64::consts::PI {
        return Err(config(format!(
            "a band of half-width {half_width} rad reaches around the axis (π)"
        )));
    }
    // Milled surface = p − d·n_panel (away from the panel).
    let d = offset_mm.abs();
    let sign_side = match side {
        PanelSide::Outside => 1.0,
        PanelSide::Inside => -1.0,
    };
    let signed_off = -sign_side * offset_mm; // along the outward normal
                                             // Meridian curvature 1/(a sinh t) is largest at t0; an offset of d on the
                                             // concave side shrinks that radius, and must not reach it (a cusp).
    let rho_min = a * t0.sinh();
    if d >= rho_min {
        return Err(undercut(format!(
            "offset {d} mm exceeds the meridian radius of curvature {rho_min:.3} mm at t0 = {t0}: the offset surface folds"
        )));
    }
    let (ts, sectors) = pseudosphere_sampling(a, [t0, t1], half_width, d, max_sag_mm);
    check_size(ts.len() * (sectors + 1), &sag(max_sag_mm))?;
    let phis: Vec<f64> = (0..=sectors)
        .map(|j| -half_width + 2.0 * half_width * j as f64 / sectors as f64)
        .collect();
    let milled =
        |t: f64, phi: f64| pseudosphere_point(a, t, phi) + signed_off * pseudosphere_normal(t, phi);
    // Mean panel-side normal → +z; axis direction (t increasing) → +x.
    let mut up = Vec3::zeros();
    for &t in &ts {
        for &phi in &phis {
            up += sign_side * pseudosphere_normal(t, phi);
        }
    }
    let up = up.normalize();
    let axis = Vec3::y();
    let ex = (axis - up * up.dot(&axis)).normalize();
    let ey = up.cross(&ex);
    let rot = Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_rows(&[
        ex.transpose(),
        ey.transpose(),
        up.transpose(),
    ]));
    let rows = ts.len();
    let cols = phis.len();
    let mut pts = Vec::with_capacity(rows * cols);
    for &t in &ts {
        for &phi in &phis {
            pts.push(rot * milled(t, phi));
        }
    }
    // Centre the footprint over the origin before extrusion.
    let (mut lo, mut hi) = (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY));
    for p in &pts {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    let centre_xy = Vec3::new(0.5 * (lo.x + hi.x), 0.5 * (lo.y + hi.y), 0.0);
    for p in &mut pts {
        *p -= centre_xy;
    }
    let top = grid_top(rows, cols, pts);
    let (solid, shift) = extrude(top, base_mm)?;
    let placement = Isometry3::from_parts(
        Translation3::from(shift - centre_xy),
        UnitQuaternion::from_rotation_matrix(&rot),
    );
    Ok(MoldSolid {
        top_vertices: rows * cols,
        solid,
        placement,
        resolution: (rows, cols),
    })
}

/// The meridian samples and the sector count of a pseudosphere band for a
/// chord sag within `max_sag_mm` (`d` the offset's magnitude).
fn pseudosphere_sampling(
    a: f64,
    [t0, t1]: [f64; 2],
    half_width: f64,
    d: f64,
    max_sag_mm: f64,
) -> (Vec<f64>, usize) {
    let s = 0.25 * max_sag_mm;
    let ts = equidistributed_t(a, t0, t1, d, s);
    // Parallel circles are largest at t0.
    let rho_max = a / t0.cosh() + d;
    let dphi = (8.0 * s / rho_max).sqrt();
    (ts, count(2.0 * half_width / dphi, 4))
}

/// How many top vertices [`pseudosphere_mold_with`] needs for these
/// arguments (to refuse a mold before building it).
pub fn pseudosphere_top_vertices(
    scale_mm: f64,
    t_range: [f64; 2],
    half_width: f64,
    offset_mm: f64,
    max_sag_mm: f64,
) -> usize {
    let (ts, sectors) =
        pseudosphere_sampling(scale_mm, t_range, half_width, offset_mm.abs(), max_sag_mm);
    ts.len().saturating_mul(sectors + 1)
}

/// A general height-field mold: `z = h(x, y)` (mm, must be > 0: the base is at
/// `z = 0`) over a rectangle or disk, sampled with spacing `spacing_mm`.
pub fn height_field_mold(
    footprint: &Footprint,
    spacing_mm: f64,
    h: impl Fn(f64, f64) -> f64,
) -> Result<Solid> {
    positive("sampling spacing (mm)", spacing_mm)?;
    let top = match *footprint {
        Footprint::Rect { x, y } => {
            if !(x.1 > x.0 && y.1 > y.0) {
                return Err(config(format!("empty rectangle footprint {x:?} × {y:?}")));
            }
            let nx = count((x.1 - x.0) / spacing_mm, 1) + 1;
            let ny = count((y.1 - y.0) / spacing_mm, 1) + 1;
            check_size(nx * ny, &spacing(spacing_mm))?;
            let mut pts = Vec::with_capacity(nx * ny);
            for i in 0..ny {
                let yy = y.0 + (y.1 - y.0) * i as f64 / (ny - 1) as f64;
                for j in 0..nx {
                    let xx = x.0 + (x.1 - x.0) * j as f64 / (nx - 1) as f64;
                    pts.push(Vec3::new(xx, yy, h(xx, yy)));
                }
            }
            grid_top(ny, nx, pts)
        }
        Footprint::Disk { centre, radius } => {
            positive("disk footprint radius (mm)", radius)?;
            let rings = count(radius / spacing_mm, 2);
            let sectors = count(std::f64::consts::TAU * radius / spacing_mm, 12);
            check_size(rings * sectors, &spacing(spacing_mm))?;
            let at = |r: f64, phi: f64| {
                let (xx, yy) = (centre[0] + r * phi.cos(), centre[1] + r * phi.sin());
                Vec3::new(xx, yy, h(xx, yy))
            };
            polar_top(rings, sectors, at(0.0, 0.0), |k, s| {
                at(
                    radius * k as f64 / rings as f64,
                    std::f64::consts::TAU * s as f64 / sectors as f64,
                )
            })
        }
    };
    if let Some(p) = top.points.iter().find(|p| p.z.is_nan() || p.z <= 0.0) {
        return Err(config(format!(
            "height field must stay above the base plane z = 0; h({:.3}, {:.3}) = {}",
            p.x, p.y, p.z
        )));
    }
    extrude_in_place(top)
}

/// Sample `t ∈ [t0, t1]` so that each meridian step has chord sag ≈ `s`:
/// equidistribute `∫ √(κ/8s) ds` with the meridian curvature `κ = 1/(a sinh t)`
/// (raised by the offset `d` on its concave side) and `ds = a tanh t dt`.
fn equidistributed_t(a: f64, t0: f64, t1: f64, d: f64, s: f64) -> Vec<f64> {
    const N: usize = 4096;
    let density = |t: f64| {
        let rho = a * t.sinh();
        let kappa = 1.0 / (rho - d);
        (kappa / (8.0 * s)).sqrt() * a * t.tanh() * (1.0 + d / rho)
    };
    let mut cum = vec![0.0; N + 1];
    let dt = (t1 - t0) / N as f64;
    for k in 0..N {
        let (ta, tb) = (t0 + k as f64 * dt, t0 + (k + 1) as f64 * dt);
        cum[k + 1] = cum[k] + 0.5 * (density(ta) + density(tb)) * dt;
    }
    let steps = count(cum[N], 2);
    let mut ts = Vec::with_capacity(steps + 1);
    let mut k = 0;
    for i in 0..=steps {
        if i == steps {
            ts.push(t1);
            break;
        }
        let target = cum[N] * i as f64 / steps as f64;
        while k < N - 1 && cum[k + 1] < target {
            k += 1;
        }
        let w = if cum[k + 1] > cum[k] {
            (target - cum[k]) / (cum[k + 1] - cum[k])
        } else {
            0.0
        };
        ts.push(t0 + (k as f64 + w.clamp(0.0, 1.0)) * dt);
    }
    ts
}

/// A rows × cols grid surface (row-major points); footprint assumed convex
/// only if checked later.
fn grid_top(rows: usize, cols: usize, points: Vec<Vec3>) -> TopSurface {
    let idx = |i: usize, j: usize| i * cols + j;
    let mut triangles = Vec::with_capacity(2 * (rows - 1) * (cols - 1));
    for i in 0..rows - 1 {
        for j in 0..cols - 1 {
            let f = [idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)];
            triangles.push([f[0], f[1], f[2]]);
            triangles.push([f[0], f[2], f[3]]);
        }
    }
    let mut boundary = Vec::with_capacity(2 * (rows + cols));
    boundary.extend((0..cols).map(|j| idx(0, j)));
    boundary.extend((1..rows).map(|i| idx(i, cols - 1)));
    boundary.extend((0..cols - 1).rev().map(|j| idx(rows - 1, j)));
    boundary.extend((1..rows - 1).rev().map(|i| idx(i, 0)));
    TopSurface {
        points,
        triangles,
        boundary,
        convex_footprint: false,
    }
}

/// A polar surface: vertex 0 the centre, ring `k ∈ 1..=rings`, sector
/// `s ∈ 0..sectors` at `1 + (k−1)·sectors + s`; the footprint is a disk.
fn polar_top(
    rings: usize,
    sectors: usize,
    centre: Vec3,
    at: impl Fn(usize, usize) -> Vec3,
) -> TopSurface {
    let mut points = Vec::with_capacity(1 + rings * sectors);
    points.push(centre);
    for k in 1..=rings {
        for s in 0..sectors {
            points.push(at(k, s));
        }
    }
    let v = |k: usize, s: usize| 1 + (k - 1) * sectors + s % sectors;
    let mut triangles = Vec::with_capacity(sectors * (2 * rings - 1));
    for s in 0..sectors {
        triangles.push([0, v(1, s), v(1, s + 1)]);
    }
    for k in 1..rings {
        for s in 0..sectors {
            triangles.push([v(k, s), v(k + 1, s), v(k + 1, s + 1)]);
            triangles.push([v(k, s), v(k + 1, s + 1), v(k, s + 1)]);
        }
    }
    let boundary = (0..sectors).map(|s| v(rings, s)).collect();
    TopSurface {
        points,
        triangles,
        boundary,
        convex_footprint: true,
    }
}

/// Shift the top surface so its lowest point is at `z = base_mm`, then extrude.
/// Returns the solid and the shift applied.
fn extrude(mut top: TopSurface, base_mm: f64) -> Result<(Solid, Vec3)> {
    let zmin = top.points.iter().map(|p| p.z).fold(f64::INFINITY, f64::min);
    let shift = Vec3::new(0.0, 0.0, base_mm - zmin);
    for p in &mut top.points {
        *p += shift;
    }
    Ok((extrude_in_place(top)?, shift))
}

/// Orient the top surface upwards, check it is a height field, add side walls
/// and a base at `z = 0`.
fn extrude_in_place(mut top: TopSurface) -> Result<Solid> {
    let proj_area = |t: &[usize; 3], p: &[Vec3]| {
        let (a, b, c) = (p[t[0]], p[t[1]], p[t[2]]);
        0.5 * ((b.x - a.x) * (c.y - a.y) - (c.x - a.x) * (b.y - a.y))
    };
    let total: f64 = top
        .triangles
        .iter()
        .map(|t| proj_area(t, &top.points))
        .sum();
    if total < 0.0 {
        for t in &mut top.triangles {
            t.swap(1, 2);
        }
    }
    for (f, t) in top.triangles.iter().enumerate() {
        if proj_area(t, &top.points) <= 0.0 {
            let [a, b, c] = t.map(|k| top.points[k]);
            let n = (b - a).cross(&(c - a)).normalize();
            let tilt = n.z.abs().min(1.0).acos().to_degrees();
            let centre = (a + b + c) / 3.0;
            return Err(undercut(format!(
                "top triangle {f} at ({:.1}, {:.1}, {:.1}) mm faces {} (normal {tilt:.1}° from vertical{})",
                centre.x,
                centre.y,
                centre.z,
                if n.z <= 0.0 { "down or sideways" } else { "up" },
                if n.z > 0.0 { ", folded over a neighbour" } else { "" }
            )));
        }
    }
    // The boundary loop must run the way the top triangles traverse it.
    let b = &mut top.boundary;
    let (b0, b1) = (b[0], b[1]);
    let forward = top
        .triangles
        .iter()
        .any(|t| (0..3).any(|e| t[e] == b0 && t[(e + 1) % 3] == b1));
    if !forward {
        b.reverse();
    }
    check_simple_boundary(&top.points, &top.boundary)?;

    let n_top = top.points.len();
    let mut vertices = top.points.clone();
    let mut triangles = top.triangles.clone();
    let m = top.boundary.len();
    // Base vertices under the boundary (fan base) or under every top vertex.
    let base_of: Vec<usize> = if top.convex_footprint {
        let first = vertices.len();
        for &k in &top.boundary {
            let p = top.points[k];
            vertices.push(Vec3::new(p.x, p.y, 0.0));
        }
        let c = top.boundary.iter().map(|&k| top.points[k]).sum::<Vec3>() / m as f64;
        let centre = vertices.len();
        vertices.push(Vec3::new(c.x, c.y, 0.0));
        for k in 0..m {
            triangles.push([centre, first + (k + 1) % m, first + k]);
        }
        (0..m).map(|k| first + k).collect()
    } else {
        for k in 0..n_top {
            let p = top.points[k];
            vertices.push(Vec3::new(p.x, p.y, 0.0));
        }
        for t in &top.triangles {
            triangles.push([n_top + t[0], n_top + t[2], n_top + t[1]]);
        }
        top.boundary.iter().map(|&k| n_top + k).collect()
    };
    for k in 0..m {
        let (bk, bk1) = (top.boundary[k], top.boundary[(k + 1) % m]);
        let (dk, dk1) = (base_of[k], base_of[(k + 1) % m]);
        triangles.push([bk1, bk, dk]);
        triangles.push([bk1, dk, dk1]);
    }
    Ok(Solid {
        vertices,
        triangles,
    })
}

/// Refuse a footprint whose boundary crosses itself (the projection would
/// fold: not a height field).
fn check_simple_boundary(p: &[Vec3], b: &[usize]) -> Result<()> {
    let m = b.len();
    let seg = |k: usize| (p[b[k]], p[b[(k + 1) % m]]);
    let orient =
        |a: &Vec3, c: &Vec3, d: &Vec3| (c.x - a.x) * (d.y - a.y) - (d.x - a.x) * (c.y - a.y);
    // Bounding boxes of segments, to skip most pairs cheaply.
    for i in 0..m {
        let (a, c) = seg(i);
        for j in i + 2..m {
            if i == 0 && j == m - 1 {
                continue; // neighbours across the loop's start
            }
            let (d, e) = seg(j);
            if a.x.max(c.x) < d.x.min(e.x)
                || d.x.max(e.x) < a.x.min(c.x)
                || a.y.max(c.y) < d.y.min(e.y)
                || d.y.max(e.y) < a.y.min(c.y)
            {
                continue;
            }
            let (o1, o2) = (orient(&a, &c, &d), orient(&a, &c, &e));
            let (o3, o4) = (orient(&d, &e, &a), orient(&d, &e, &c));
            if o1 * o2 < 0.0 && o3 * o4 < 0.0 {
                return Err(undercut(format!(
                    "the footprint's boundary crosses itself near ({:.1}, {:.1}) mm",
                    a.x, a.y
                )));
            }
        }
    }
    Ok(())
}

fn sag(mm: f64) -> String {
    format!("to stay within {mm} mm of the exact surface")
}

fn spacing(mm: f64) -> String {
    format!("at {mm} mm spacing")
}

/// A sample count `⌈x⌉`, at least `min`, saturated just past
/// [`MAX_TOP_VERTICES`] so that products of two counts cannot overflow and
/// [`check_size`] refuses them (NaN counts as too many).
fn count(x: f64, min: usize) -> usize {
    let cap = (MAX_TOP_VERTICES + 1) as f64;
    // `f64::min` returns the other operand for NaN, so NaN gives `cap`.
    (x.ceil().min(cap) as usize).max(min)
}

/// Refuse a top surface of `n` vertices sampled `what` (e.g. "within 0.01
/// mm of the exact surface").
fn check_size(n: usize, what: &str) -> Result<()> {
    if n > MAX_TOP_VERTICES {
        return Err(config(format!(
            "the mold is too large: its top surface needs {} vertices {what} (limit {MAX_TOP_VERTICES}, \
             about 100 MB of STL); raise {FACETING_KEY} (a coarser faceting) or make the mold smaller",
            if n > MAX_TOP_VERTICES * 2 { format!("more than {}", MAX_TOP_VERTICES * 2) } else { n.to_string() }
        )));
    }
    Ok(())
}

fn positive(what: &str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(config(format!("{what} must be a positive number, got {v}")))
    }
}

fn finite(what: &str, v: f64) -> Result<()> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(config(format!("{what} must be finite, got {v}")))
    }
}

/// A mold request that cannot be met (the caller wraps it with the mold id).
fn config(msg: String) -> Error {
    Error::input("mold", msg)
}

fn undercut(msg: String) -> Error {
    Error::input(
        "mold",
        format!(
            "the mold surface is not a height field over its base (undercut): {msg}; a 3-axis mill cannot make it"
        ),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err<T>(r: Result<T>) -> String {
        match r {
            Ok(_) => panic!("expected an error"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn flat_box_volume() {
        let s = height_field_mold(
            &Footprint::Rect {
                x: (0.0, 10.0),
                y: (0.0, 20.0),
            },
            2.5,
            |_, _| 3.0,
        )
        .unwrap();
        s.check_closed().unwrap();
        assert!((s.signed_volume() - 600.0).abs() < 1e-9);
    }

    #[test]
    fn disk_cylinder_volume() {
        let s = height_field_mold(
            &Footprint::Disk {
                centre: [5.0, -2.0],
                radius: 10.0,
            },
            0.5,
            |_, _| 2.0,
        )
        .unwrap();
        s.check_closed().unwrap();
        // inscribed polygon of 126 sectors
        let n = 126.0f64;
        let poly = 0.5 * n * 100.0 * (std::f64::consts::TAU / n).sin();
        assert!((s.signed_volume() - 2.0 * poly).abs() < 1e-9 * poly);
    }

    #[test]
    fn refuses_hemisphere_and_below_base() {
        for convex in [true, false] {
            let e = err(sphere_mold(
                100.0,
                CapSize::HalfAngle(1.7),
                1.0,
                convex,
                5.0,
            ));
            assert!(e.contains("undercut"), "{e}");
            assert!(e.contains("faces down or sideways"), "{e}");
        }
        assert!(sphere_mold(100.0, CapSize::HalfAngle(1.5), 1.0, true, 5.0).is_ok());
        let e = err(height_field_mold(
            &Footprint::Rect {
                x: (0.0, 1.0),
                y: (0.0, 1.0),
            },
            0.5,
            |x, _| x - 0.5,
        ));
        assert!(e.contains("above the base"), "{e}");
    }

    #[test]
    fn refuses_wide_pseudosphere_band() {
        // Near the rim the pseudosphere is almost an annulus: even a wide band
        // is a height field there; on the tube part it is not.
        assert!(pseudosphere_mold(1000.0, [0.5, 1.5], 2.2, 2.0, PanelSide::Outside, 10.0).is_ok());
        let e = err(pseudosphere_mold(
            1000.0,
            [2.0, 4.0],
            2.2,
            2.0,
            PanelSide::Outside,
            10.0,
        ));
        assert!(e.contains("undercut"), "{e}");
    }
}
