//! One common piece per curved mold: where on its mold each registered
//! panel is moved so that all panels of the mold share one compact piece
//! (paper §5.1.1, "construction of molds"; `docs/design.md`, "Molds").
//!
//! In: the on-mold panels `M'` of one mold in canonical coordinates.
//! Out: per panel, an isometry of the mold that carries it onto the common
//! piece — a rotation about the sphere's centre ([`sphere_moves`]), or a
//! hyperbolic motion of the pseudosphere's upper nappe ([`pseudosphere_moves`],
//! Minding's theorem in closed form, see [`super::hyperbolic`]) — and, for the
//! pseudosphere, the rigid motion that best matches the move at the panel's
//! centre ([`rigid_at_centre`]), so the moved panel can be placed back next
//! to its design panel in world coordinates.
//!
//! Each panel's centre goes to the piece's centre and its long axis (the
//! longer of its grid's two middle lines, in the tangent plane there) along
//! one common direction (the parallel of the pseudosphere, `x` on the
//! sphere), first vertex to last along `+X`. The union of the footprints is
//! then about the largest panel's. On the pseudosphere a quarter-turn does
//! not keep a panel's extent in `t` and `φ` (the band's rectangle), so the
//! mold's panels all go along the meridian instead when that band is smaller.
//!
//! The pseudosphere piece is centred where `sinh t = 1`: there both
//! principal curvatures have magnitude `1/a`, the piece is the most nearly
//! symmetric saddle and a panel's sag is smallest. It is raised (dilated
//! away from the rim, an isometry too) only when some panel, with the mold
//! margin, would come closer to the rim than the milled offset surface can
//! follow ([`PieceClearance`]).

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

use super::hyperbolic::{self, ChartPoint, HalfPlane, Mobius};
use crate::error::Result;
use crate::mesh::Grid;
use crate::Vec3;

/// The angle of a panel's long axis: of the grid's two middle lines (along
/// the middle row, along the middle column, first vertex to last), the
/// longer, in tangent-plane coordinates `at(i, j)`. Aligning grid lines
/// rather than principal axes of the vertices keeps nearly square panels
/// square to each other (their principal axes are ill-defined), and the
/// direction first → last fixes the sign.
fn grid_axis(at: impl Fn(usize, usize) -> [f64; 2], rows: usize, cols: usize) -> f64 {
    let (mr, mc) = (rows / 2, cols / 2);
    let d = |a: [f64; 2], b: [f64; 2]| [b[0] - a[0], b[1] - a[1]];
    let along_row = d(at(mr, 0), at(mr, cols - 1));
    let along_col = d(at(0, mc), at(rows - 1, mc));
    let len = |v: [f64; 2]| v[0].hypot(v[1]);
    let u = if len(along_row) >= len(along_col) {
        along_row
    } else {
        along_col
    };
    u[1].atan2(u[0])
}

/// Per sphere panel (canonical coordinates, sphere about the origin) the
/// rotation about the centre that takes its mean direction to the pole `+z`
/// and its long axis along `+x`.
pub fn sphere_moves(panels: &[Grid]) -> Vec<UnitQuaternion<f64>> {
    panels
        .iter()
        .map(|g| {
            let c = g.pts.iter().sum::<Vec3>();
            let c = if c.norm() > 0.0 {
                c.normalize()
            } else {
                Vec3::z()
            };
            let to_pole = UnitQuaternion::rotation_between(&c, &Vec3::z()).unwrap_or_else(|| {
                // c = −z: any half-turn about a horizontal axis.
                UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
            });
            let xy = |p: &Vec3| {
                let q = to_pole * p;
                [q.x, q.y]
            };
            let psi = grid_axis(|i, j| xy(&g.at(i, j)), g.rows, g.cols);
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -psi) * to_pole
        })
        .collect()
}

/// The centre of the default pseudosphere piece: `φ = 0`, `sinh t = 1`
/// (`cosh t = √2`).
pub fn default_piece_centre() -> HalfPlane {
    HalfPlane::new(0.0, std::f64::consts::SQRT_2)
}

/// How close to the rim a moved panel may come: its lowest vertex must have
/// `cosh t ≥ min_y`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PieceClearance {
    pub min_y: f64,
}

impl PieceClearance {
    /// For the mold solid built from the piece: the margin (arc length
    /// `margin` below the lowest vertex, model units, on the meridian of arc
    /// length `a ln cosh t` from the rim) must end above `t_floor`, where the
    /// milled offset surface still exists.
    pub fn for_solid(scale: f64, margin: f64, t_floor: f64) -> Self {
        PieceClearance {
            min_y: t_floor.cosh() * (margin / scale).exp(),
        }
    }
}

/// The moves of one pseudosphere mold's panels onto its common piece.
#[derive(Clone, Debug)]
pub struct PseudosphereMoves {
    /// The piece's centre (after any raise).
    pub centre: HalfPlane,
    /// The dilation applied to clear the rim (1: the default centre).
    pub raised_by: f64,
    /// Per panel: the branch of `φ` its chart coordinates use, and its move.
    pub x_refs: Vec<f64>,
    pub moves: Vec<Mobius>,
}

/// Chart coordinates of a grid on the upper nappe, on the branch of `φ`
/// nearest its centre's.
fn chart_of(scale: f64, g: &Grid) -> (f64, Vec<ChartPoint>) {
    let x_ref = hyperbolic::to_chart(scale, &g.centre(), 0.0).z.x;
    let pts = g
        .pts
        .iter()
        .map(|q| hyperbolic::to_chart(scale, q, x_ref))
        .collect();
    (x_ref, pts)
}

/// Per pseudosphere panel (canonical coordinates of the upper nappe; turn
/// lower-nappe panels by the half-turn `(x,y,z) ↦ (x,−y,−z)` first) its move
/// onto the common piece: centre to [`default_piece_centre`], long axis
/// along the parallel (see module docs) — or all along the meridian when
/// that band is smaller — then all raised together if a panel would come
/// within `clearance` of the rim. Refuses a piece that wraps around the axis.
pub fn pseudosphere_moves(
    scale: f64,
    panels: &[Grid],
    clearance: PieceClearance,
) -> Result<PseudosphereMoves> {
    let centre = default_piece_centre();
    let charts: Vec<(f64, Vec<ChartPoint>)> = panels.iter().map(|g| chart_of(scale, g)).collect();
    // Per panel: the move of its centre to the piece's centre and its long
    // axis's angle there.
    let aligned: Vec<(Mobius, f64)> = panels
        .iter()
        .zip(&charts)
        .map(|(g, (x_ref, chart))| {
            let c = hyperbolic::to_chart(scale, &g.centre(), *x_ref).z;
            let to_centre = Mobius::moving(c, centre);
            // Tangent-plane coordinates at the centre (the chart is
            // conformal, scaled by a/Y there).
            let local: Vec<[f64; 2]> = chart
                .iter()
                .map(|p| {
                    let w = to_centre.apply(p.z);
                    [(w.x - centre.x) / centre.y, (w.y - centre.y) / centre.y]
                })
                .collect();
            (
                to_centre,
                grid_axis(|i, j| local[g.idx(i, j)], g.rows, g.cols),
            )
        })
        .collect();
    // Long axes along the parallel, or all along the meridian: whichever
    // band is smaller (the hyperbolic quarter-turn does not keep a panel's
    // extent in t and φ, so elongated panels can differ; square ones do not).
    let along = |turn: f64| -> (Vec<Mobius>, f64) {
        let moves: Vec<Mobius> = aligned
            .iter()
            .map(|(to_centre, psi)| Mobius::rotation(centre, turn - psi).then_after(to_centre))
            .collect();
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for (m, (_, chart)) in moves.iter().zip(&charts) {
            for p in chart {
                let w = m.apply(p.z);
                x0 = x0.min(w.x);
                x1 = x1.max(w.x);
                y0 = y0.min(w.y);
                y1 = y1.max(w.y);
            }
        }
        // Meridian arc a·ln(Y1/Y0) times the widest parallel arc a·ΔX/Y0.
        (moves, (y1 / y0).ln() * (x1 - x0) / y0)
    };
    let (parallel, area_p) = along(0.0);
    let (meridian, area_m) = along(std::f64::consts::FRAC_PI_2);
    let mut moves = if area_m < area_p { meridian } else { parallel };
    let mut ymin = f64::INFINITY;
    for (m, (_, chart)) in moves.iter().zip(&charts) {
        for p in chart {
            ymin = ymin.min(m.apply(p.z).y);
        }
    }
    let raised_by = if ymin.is_finite() && ymin < clearance.min_y {
        clearance.min_y / ymin
    } else {
        1.0
    };
    if raised_by != 1.0 {
        let up = Mobius::dilation(raised_by);
        for m in &mut moves {
            *m = up.then_after(m);
        }
    }
    // The union must not wrap around the axis.
    let mut all = Vec::new();
    for (m, (_, chart)) in moves.iter().zip(&charts) {
        all.extend(chart.iter().map(|c| ChartPoint {
            z: m.apply(c.z),
            offset: c.offset,
        }));
    }
    hyperbolic::check_image(&all)?;
    Ok(PseudosphereMoves {
        centre: HalfPlane::new(centre.x * raised_by, centre.y * raised_by),
        raised_by,
        x_refs: charts.iter().map(|(x, _)| *x).collect(),
        moves,
    })
}

/// The rigid motion that agrees with the surface isometry of `m` at the
/// point `p` (canonical, upper nappe): it takes `p` to its image and the
/// tangent frame there to the moved frame (the differential of an isometry
/// is a rotation of the tangent planes). Near `p` it approximates the move to
/// first order.
pub fn rigid_at_centre(scale: f64, m: &Mobius, p: &Vec3, x_ref: f64) -> Isometry3<f64> {
    let c = hyperbolic::to_chart(scale, p, x_ref);
    let z2 = m.apply(c.z);
    let frame = |u: Vec3, v: Vec3| {
        let (u, v) = (u.normalize(), v.normalize());
        Matrix3::from_columns(&[u, v, u.cross(&v).normalize()])
    };
    let (tx, ty) = hyperbolic::tangents(scale, c.z);
    let f1 = frame(tx, ty);
    let (re, im) = m.derivative(c.z);
    let (qx, qy) = hyperbolic::tangents(scale, z2);
    let f2 = frame(qx * re + qy * im, qx * (-im) + qy * re);
    let r = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
        f2 * f1.transpose(),
    ));
    let p2 = hyperbolic::from_chart(
        scale,
        &ChartPoint {
            z: z2,
            offset: c.offset,
        },
    );
    Isometry3::from_parts(Translation3::from(p2 - r * p), r)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::molds::pseudosphere;

    fn piece(a: f64, t0: f64, t1: f64, phi0: f64, w: f64, n: usize) -> Grid {
        Grid::from_fn(
            n,
            n,
            (t0, t1),
            (phi0 - 0.5 * w, phi0 + 0.5 * w),
            |t, phi| pseudosphere::point(a, t, phi),
        )
    }

    #[test]
    fn panels_land_on_one_piece_centred_at_sinh_t_one() {
        let a = 8.0;
        let panels = [
            piece(a, 0.5, 0.7, 0.3, 0.3, 9),
            piece(a, 1.5, 1.9, -2.0, 0.8, 9),
        ];
        let mv = pseudosphere_moves(a, &panels, PieceClearance { min_y: 1.0 }).unwrap();
        assert_eq!(mv.raised_by, 1.0);
        for ((g, m), &x_ref) in panels.iter().zip(&mv.moves).zip(&mv.x_refs) {
            let c = hyperbolic::to_chart(a, &g.centre(), x_ref).z;
            let w = m.apply(c);
            assert!(w.x.abs() < 1e-12 && (w.y - std::f64::consts::SQRT_2).abs() < 1e-12);
            // The rigid match is exact at the centre.
            let h = rigid_at_centre(a, m, &g.centre(), x_ref);
            let moved = hyperbolic::move_points(a, &[g.centre()], m, x_ref).unwrap()[0];
            assert!(
                (h * nalgebra::Point3::from(g.centre()))
                    .coords
                    .metric_distance(&moved)
                    < 1e-12
            );
        }
        // A high clearance raises the piece.
        let mv = pseudosphere_moves(a, &panels, PieceClearance { min_y: 2.0 }).unwrap();
        assert!(mv.raised_by > 1.0 && mv.centre.y > std::f64::consts::SQRT_2);
    }
}
