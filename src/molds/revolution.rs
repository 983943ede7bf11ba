//! A mold of rotational symmetry: the surface of revolution Ψ of paper
//! §5.1.2 (Fig. 10), about the `z` axis, given by its meridian samples.
//!
//! In: the meridian knots `(r_i, h_i)`, one per parallel of Ψ
//! ([`crate::rotational::profile`]), radius `r > 0` from the axis and height
//! `h` along it. Out: closest point, unit normal and signed distance (the
//! `y*`, `n*` of the paper's tangent-plane distance (8)), as for the other
//! molds.
//!
//! - The meridian is the cubic Hermite curve through the knots over the
//!   knot index `t`, with tangents from fourth-order differences (one-sided
//!   at the ends): C¹, and exact to O(Δt⁴) between knots, so panels whose
//!   vertices sit on the knots' parallels sit on the mold. Beyond the end
//!   knots it continues along its end tangents, so a mold margin past the
//!   last parallel is a short cone, not a wild cubic.
//! - Closest point: by rotational symmetry the foot lies in the meridian
//!   half-plane of the query, so the 3-D problem is the 2-D one of the
//!   closest point on the meridian to `(ρ, z) = (√(x²+y²), z)`, as for the
//!   pseudosphere. The nearest knot (a k-d tree) brackets it; each nearby
//!   segment is minimized by safeguarded Newton on `½|c(t) − q|²`, and the
//!   best wins.
//! - Normal: `(h', −r')` turned into 3-D, signed so that it points away
//!   from the axis on average over the knots (the side the panels face
//!   when Ψ is built from a design whose normals point outwards).

use kiddo::{ImmutableKdTree, SquaredEuclidean};

use super::MoldFoot;
use crate::{Error, Result, Vec3};

/// Knots searched either side of the nearest one.
const REACH: usize = 2;

/// The surface of revolution of a meridian about the `z` axis.
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(try_from = "Profile", into = "Profile")]
pub struct Revolution {
    knots: Vec<[f64; 2]>,
    tangents: Vec<[f64; 2]>,
    /// `±1`: the normal is `side · (h', −r')/|·|` in the meridian half-plane.
    side: f64,
    tree: ImmutableKdTree<f64, 2>,
    /// The mold's piece about the axis, `[from, to]` radians from the `x`
    /// axis, when known (a band: where its panels lie). The surface itself
    /// is the whole revolution; closest points ignore it.
    angle_range: Option<[f64; 2]>,
}

/// The meridian as data: what report.json carries (`profile`: the list of
/// `[r, h]`).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Profile {
    pub profile: Vec<[f64; 2]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub angle_range: Option<[f64; 2]>,
}

impl From<Revolution> for Profile {
    fn from(r: Revolution) -> Profile {
        Profile {
            profile: r.knots,
            angle_range: r.angle_range,
        }
    }
}

impl TryFrom<Profile> for Revolution {
    type Error = Error;
    fn try_from(p: Profile) -> Result<Revolution> {
        Ok(Revolution::new(p.profile)?.with_angle_range(p.angle_range))
    }
}

impl Clone for Revolution {
    fn clone(&self) -> Revolution {
        // The k-d tree is not Clone; it is rebuilt from the same knots.
        let tree = ImmutableKdTree::new_from_slice(&self.knots)
            .expect("the knots were a valid k-d tree source when first built");
        Revolution {
            knots: self.knots.clone(),
            tangents: self.tangents.clone(),
            side: self.side,
            tree,
            angle_range: self.angle_range,
        }
    }
}

impl std::fmt::Debug for Revolution {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Revolution")
            .field("knots", &self.knots.len())
            .field("first", &self.knots.first())
            .field("last", &self.knots.last())
            .finish()
    }
}

impl PartialEq for Revolution {
    fn eq(&self, o: &Revolution) -> bool {
        self.knots == o.knots && self.angle_range == o.angle_range
    }
}

impl Revolution {
    /// The mold of meridian knots `(r, h)`: at least 2, finite, `r > 0`,
    /// consecutive knots distinct.
    pub fn new(knots: Vec<[f64; 2]>) -> Result<Revolution> {
        let n = knots.len();
        if n < 2 {
            return Err(Error::Numerical(format!(
                "a surface of revolution needs at least 2 meridian knots, got {n}"
            )));
        }
        if let Some(i) = knots
            .iter()
            .position(|k| !(k[0].is_finite() && k[1].is_finite() && k[0] > 0.0))
        {
            return Err(Error::Numerical(format!(
                "meridian knot {i} ({:?}) is not a finite point off the axis",
                knots[i]
            )));
        }
        if let Some(i) = knots.windows(2).position(|w| w[0] == w[1]) {
            return Err(Error::Numerical(format!(
                "meridian knots {i} and {} coincide",
                i + 1
            )));
        }
        let tangents = tangents(&knots);
        let outward: f64 = tangents.iter().map(|t| t[1]).sum();
        let side = if outward >= 0.0 { 1.0 } else { -1.0 };
        let tree = ImmutableKdTree::new_from_slice(&knots)
            .map_err(|e| Error::Numerical(format!("k-d tree of a meridian: {e:?}")))?;
        Ok(Revolution {
            knots,
            tangents,
            side,
            tree,
            angle_range: None,
        })
    }

    /// The same surface with its piece's angle range about the axis.
    pub fn with_angle_range(mut self, range: Option<[f64; 2]>) -> Revolution {
        self.angle_range = range;
        self
    }

    /// The meridian knots `(r, h)`.
    pub fn knots(&self) -> &[[f64; 2]] {
        &self.knots
    }

    /// The piece's angles about the axis, `[from, to]` radians, if known.
    pub fn angle_range(&self) -> Option<[f64; 2]> {
        self.angle_range
    }

    /// The meridian point `(r, h)` and its derivatives in `t` (first and
    /// second) at knot parameter `t` (any real: beyond the ends, the end
    /// tangent lines).
    pub fn meridian(&self, t: f64) -> ([f64; 2], [f64; 2], [f64; 2]) {
        let last = (self.knots.len() - 1) as f64;
        if t <= 0.0 || t >= last {
            let (k, d) = if t <= 0.0 {
                (0, t)
            } else {
                (self.knots.len() - 1, t - last)
            };
            let (p, v) = (self.knots[k], self.tangents[k]);
            return ([p[0] + d * v[0], p[1] + d * v[1]], v, [0.0; 2]);
        }
        let i = (t.floor() as usize).min(self.knots.len() - 2);
        let s = t - i as f64;
        let (p0, p1) = (self.knots[i], self.knots[i + 1]);
        let (m0, m1) = (self.tangents[i], self.tangents[i + 1]);
        // Hermite basis and its derivatives at s.
        let (s2, s3) = (s * s, s * s * s);
        let b = [
            2.0 * s3 - 3.0 * s2 + 1.0,
            s3 - 2.0 * s2 + s,
            -2.0 * s3 + 3.0 * s2,
            s3 - s2,
        ];
        let db = [
            6.0 * s2 - 6.0 * s,
            3.0 * s2 - 4.0 * s + 1.0,
            -6.0 * s2 + 6.0 * s,
            3.0 * s2 - 2.0 * s,
        ];
        let ddb = [
            12.0 * s - 6.0,
            6.0 * s - 4.0,
            -12.0 * s + 6.0,
            6.0 * s - 2.0,
        ];
        let comb = |w: &[f64; 4]| {
            [0, 1].map(|c| w[0] * p0[c] + w[1] * m0[c] + w[2] * p1[c] + w[3] * m1[c])
        };
        (comb(&b), comb(&db), comb(&ddb))
    }

    /// The surface point at knot parameter `t` and angle `phi` about `z`.
    pub fn point(&self, t: f64, phi: f64) -> Vec3 {
        let ([r, h], _, _) = self.meridian(t);
        Vec3::new(r * phi.cos(), r * phi.sin(), h)
    }

    /// The unit normal at `(t, phi)` (the mold's orientation).
    pub fn normal(&self, t: f64, phi: f64) -> Vec3 {
        let (_, d, _) = self.meridian(t);
        let (nr, nz) = self.meridian_normal(d);
        Vec3::new(nr * phi.cos(), nr * phi.sin(), nz)
    }

    fn meridian_normal(&self, d: [f64; 2]) -> (f64, f64) {
        let l = d[0].hypot(d[1]);
        if l > 0.0 {
            (self.side * d[1] / l, -self.side * d[0] / l)
        } else {
            (self.side, 0.0)
        }
    }

    /// Closest point in canonical coordinates (module docs). Points on the
    /// axis are sent to the half-plane `phi = 0`.
    pub fn closest(&self, q: &Vec3) -> MoldFoot {
        let rho = q.x.hypot(q.y);
        let e = if rho > 0.0 {
            Vec3::new(q.x / rho, q.y / rho, 0.0)
        } else {
            Vec3::x()
        };
        let t = self.meridian_foot([rho, q.z]);
        let ([r, h], d, _) = self.meridian(t);
        let (nr, nz) = self.meridian_normal(d);
        let point = e * r + Vec3::z() * h;
        let normal = e * nr + Vec3::z() * nz;
        MoldFoot {
            point,
            normal,
            signed_distance: (q - point).dot(&normal),
        }
    }

    /// Knot parameter of the meridian point closest to `q = (ρ, z)`.
    pub fn meridian_foot(&self, q: [f64; 2]) -> f64 {
        let n = self.knots.len();
        if !(q[0].is_finite() && q[1].is_finite()) {
            return 0.0;
        }
        let one = std::num::NonZeroUsize::MIN;
        let k = self
            .tree
            .query(&q)
            .nearest_n::<SquaredEuclidean<f64>>(one)
            .execute()
            .first()
            .map_or(0, |f| (f.item as usize).min(n - 1));
        let lo = k.saturating_sub(REACH);
        let hi = (k + REACH).min(n - 1);
        let mut best = (f64::INFINITY, k as f64);
        // The segments around the nearest knot, and the end tangent lines
        // when the search reaches an end.
        let mut consider = |a: f64, b: f64| {
            let t = self.segment_foot(q, a, b);
            let d = self.dist2(q, t);
            if d < best.0 {
                best = (d, t);
            }
        };
        if lo == 0 {
            consider(f64::NEG_INFINITY, 0.0);
        }
        for i in lo..hi {
            consider(i as f64, (i + 1) as f64);
        }
        if hi == n - 1 {
            consider((n - 1) as f64, f64::INFINITY);
        }
        best.1
    }

    fn dist2(&self, q: [f64; 2], t: f64) -> f64 {
        let (c, _, _) = self.meridian(t);
        (c[0] - q[0]).powi(2) + (c[1] - q[1]).powi(2)
    }

    /// The minimizer of `½|c(t) − q|²` over `t ∈ [a, b]` (an end may be
    /// infinite: a tangent line, solved exactly).
    fn segment_foot(&self, q: [f64; 2], a: f64, b: f64) -> f64 {
        if !a.is_finite() || !b.is_finite() {
            // c(t) = p + (t − e) v: the projection, clamped to the ray.
            let e = if a.is_finite() { a } else { b };
            let (p, v, _) = self.meridian(e);
            let vv = v[0] * v[0] + v[1] * v[1];
            if vv == 0.0 {
                return e;
            }
            let s = ((q[0] - p[0]) * v[0] + (q[1] - p[1]) * v[1]) / vv;
            return e + if a.is_finite() {
                s.max(0.0)
            } else {
                s.min(0.0)
            };
        }
        // f'(t) = (c − q)·c', f'' = |c'|² + (c − q)·c''; Newton inside the
        // bracket, bisection where f' has a sign change but Newton leaves it.
        let fp = |t: f64| {
            let (c, d, dd) = self.meridian(t);
            let r = [c[0] - q[0], c[1] - q[1]];
            (
                r[0] * d[0] + r[1] * d[1],
                d[0] * d[0] + d[1] * d[1] + r[0] * dd[0] + r[1] * dd[1],
            )
        };
        let (ga, gb) = (fp(a).0, fp(b).0);
        if ga >= 0.0 && gb <= 0.0 {
            // A maximum inside (or flat): the better end.
            return if self.dist2(q, a) <= self.dist2(q, b) {
                a
            } else {
                b
            };
        }
        if ga >= 0.0 {
            return a;
        }
        if gb <= 0.0 {
            return b;
        }
        let (mut lo, mut hi) = (a, b);
        let mut t = 0.5 * (a + b);
        for _ in 0..60 {
            let (g, dg) = fp(t);
            if g == 0.0 {
                break;
            }
            if g < 0.0 {
                lo = t;
            } else {
                hi = t;
            }
            let newton = t - g / dg;
            let next = if dg > 0.0 && newton > lo && newton < hi {
                newton
            } else {
                0.5 * (lo + hi)
            };
            if (next - t).abs() <= 1e-15 * (1.0 + t.abs()) {
                t = next;
                break;
            }
            t = next;
        }
        t
    }

    /// Principal curvatures `(k_meridian, k_parallel)` at `t` for the
    /// mold's normal; their product is the Gaussian curvature there.
    pub fn principal_curvatures(&self, t: f64) -> (f64, f64) {
        let ([r, _], d, dd) = self.meridian(t);
        let l2 = d[0] * d[0] + d[1] * d[1];
        if l2 == 0.0 {
            return (0.0, 0.0);
        }
        // Signed curvature of the meridian (r(t), h(t)) and the parallel's
        // normal curvature −n_r / r, both against the normal (n_r, n_z).
        let (nr, nz) = self.meridian_normal(d);
        let k_m = (dd[0] * nr + dd[1] * nz) / l2;
        let k_p = -nr / r;
        (k_m, k_p)
    }

    /// Gaussian curvature at knot parameter `t`.
    pub fn gaussian_curvature(&self, t: f64) -> f64 {
        let (a, b) = self.principal_curvatures(t);
        a * b
    }

    /// This meridian scaled by `s` about the origin.
    pub fn scaled(&self, s: f64) -> Result<Revolution> {
        Ok(
            Revolution::new(self.knots.iter().map(|k| [k[0] * s, k[1] * s]).collect())?
                .with_angle_range(self.angle_range),
        )
    }
}

/// Knot tangents `dc/dt` by fourth-order differences (five-point stencils,
/// one-sided near the ends); fewer knots, lower orders.
fn tangents(k: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let n = k.len();
    let comb = |w: &[(usize, f64)]| [0, 1].map(|c| w.iter().map(|&(i, a)| a * k[i][c]).sum());
    (0..n)
        .map(|i| match n {
            2 => comb(&[(0, -1.0), (1, 1.0)]),
            3 | 4 => match i {
                0 => comb(&[(0, -1.5), (1, 2.0), (2, -0.5)]),
                _ if i == n - 1 => comb(&[(n - 3, 0.5), (n - 2, -2.0), (n - 1, 1.5)]),
                _ => comb(&[(i - 1, -0.5), (i + 1, 0.5)]),
            },
            _ => {
                let c = 1.0 / 12.0;
                if i >= 2 && i + 2 < n {
                    comb(&[(i - 2, c), (i - 1, -8.0 * c), (i + 1, 8.0 * c), (i + 2, -c)])
                } else if i < 2 {
                    // Forward stencils of order 4 at offsets 0 and 1.
                    let s = i;
                    let w: [f64; 5] = if s == 0 {
                        [-25.0, 48.0, -36.0, 16.0, -3.0]
                    } else {
                        [-3.0, -10.0, 18.0, -6.0, 1.0]
                    };
                    comb(&(0..5).map(|j| (j, w[j] * c)).collect::<Vec<_>>())
                } else {
                    let s = n - 1 - i;
                    let w: [f64; 5] = if s == 0 {
                        [-25.0, 48.0, -36.0, 16.0, -3.0]
                    } else {
                        [-3.0, -10.0, 18.0, -6.0, 1.0]
                    };
                    comb(&(0..5).map(|j| (n - 1 - j, -w[j] * c)).collect::<Vec<_>>())
                }
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The catenoid `r = cosh z` sampled at `z_i = −1 + i/10`.
    fn catenoid(n: usize, dz: f64) -> Revolution {
        let z0 = -0.5 * dz * (n - 1) as f64;
        Revolution::new(
            (0..n)
                .map(|i| {
                    let z = z0 + dz * i as f64;
                    [z.cosh(), z]
                })
                .collect(),
        )
        .unwrap()
    }

    #[test]
    fn knots_and_surface_points_are_their_own_feet() {
        let m = catenoid(21, 0.1);
        for i in 0..21 {
            for &phi in &[0.0, 1.0, -2.5] {
                let p = m.point(i as f64, phi);
                let f = m.closest(&p);
                assert!((f.point - p).norm() < 1e-12, "knot {i}");
                assert!(f.signed_distance.abs() < 1e-12);
            }
            let t = i as f64 + 0.37;
            let p = m.point(t, 0.4);
            assert!((m.closest(&p).point - p).norm() < 1e-10);
        }
    }

    #[test]
    fn the_interpolant_is_the_catenoid_to_fourth_order() {
        // Between knots the meridian stays within O(Δz⁴) of r = cosh z.
        let errs: Vec<f64> = [0.1, 0.05]
            .iter()
            .map(|&dz| {
                let n = (2.0 / dz) as usize + 1;
                let m = catenoid(n, dz);
                (0..(n - 1) * 10)
                    .map(|k| {
                        let ([r, z], _, _) = m.meridian(k as f64 / 10.0);
                        (r - z.cosh()).abs()
                    })
                    .fold(0.0, f64::max)
            })
            .collect();
        assert!(errs[0] < 1e-5, "{errs:?}");
        assert!(errs[0] / errs[1] > 10.0, "{errs:?}");
    }

    #[test]
    fn normals_point_away_from_the_axis_and_distances_are_signed() {
        let m = catenoid(21, 0.1);
        let p = m.point(10.0, 0.3);
        let f = m.closest(&(p * 1.01));
        assert!(f.normal.dot(&Vec3::new(0.3f64.cos(), 0.3f64.sin(), 0.0)) > 0.99);
        assert!(f.signed_distance > 0.0);
        let g = m.closest(&(p * 0.99));
        assert!(g.signed_distance < 0.0);
        // The distance is the offset along the normal.
        let q = p + f.normal * 0.02;
        assert!((m.closest(&q).signed_distance - 0.02).abs() < 1e-4);
    }

    #[test]
    fn the_catenoid_is_minimal() {
        // K = −1/cosh⁴ z, principal curvatures opposite; the Hermite
        // second derivative at a knot is second order: 2e-4 relative measured.
        let m = catenoid(41, 0.05);
        for i in [5usize, 20, 33] {
            let z = -1.0 + 0.05 * i as f64;
            let (a, b) = m.principal_curvatures(i as f64);
            assert!((a + b).abs() < 5e-4 * a.abs(), "{a} {b}");
            let k = m.gaussian_curvature(i as f64);
            let exact = -1.0 / z.cosh().powi(4);
            assert!((k / exact - 1.0).abs() < 5e-4, "{k} {exact}");
        }
    }

    #[test]
    fn beyond_the_ends_the_meridian_is_its_end_tangent() {
        let m = catenoid(11, 0.1);
        let ([r, z], d, _) = m.meridian(12.0);
        let ([r1, z1], d1, _) = m.meridian(10.0);
        assert!((r - (r1 + 2.0 * d1[0])).abs() < 1e-12 && (z - (z1 + 2.0 * d1[1])).abs() < 1e-12);
        assert_eq!(d, d1);
        let p = m.point(12.5, 0.0);
        assert!((m.closest(&p).point - p).norm() < 1e-12);
    }

    #[test]
    fn bad_knots_are_refused() {
        assert!(Revolution::new(vec![[1.0, 0.0]]).is_err());
        assert!(Revolution::new(vec![[1.0, 0.0], [0.0, 1.0]]).is_err());
        assert!(Revolution::new(vec![[1.0, 0.0], [f64::NAN, 1.0]]).is_err());
        assert!(Revolution::new(vec![[1.0, 0.0], [1.0, 0.0]]).is_err());
        let m = catenoid(5, 0.1);
        let f = m.closest(&Vec3::new(f64::NAN, 0.0, 0.0));
        let _ = f; // no panic
    }

    #[test]
    fn profiles_round_trip_through_json() {
        let m = catenoid(7, 0.1).with_angle_range(Some([-0.2, 0.3]));
        let s = serde_json::to_string(&m).unwrap();
        assert!(s.contains("\"angle_range\":[-0.2,0.3]"), "{s}");
        let back: Revolution = serde_json::from_str(&s).unwrap();
        assert_eq!(back, m);
    }
}
