//! Built-in analytic design surfaces as structured quad grids, in metres.
//!
//! In: a sample name. Out: its parametrization on `[0,1]²` ([`ParamSurface`],
//! with the exact Gaussian curvature for tests) and the quad grid that is
//! committed as `samples/<name>.obj`. Architectural size (10–60 m); the curved
//! ones cover the three mold kinds of the paper (§5.1.1): K>0 (dome, sphere
//! piece), K<0 (hypar, pseudosphere piece), K=0 (vault), and a freeform
//! "wave roof" with all three, like the skins of the paper's Fig. 1 and 9.
//!
//! Every parametrization orients `∂u × ∂v` to the outside (up, or away from the
//! axis), which is also the normal of the grid's faces.

use crate::mesh::Grid;
use crate::Vec3;

/// A smooth surface patch parametrized over `(u, v) ∈ [0,1]²`.
pub trait ParamSurface: Send + Sync {
    fn eval(&self, u: f64, v: f64) -> Vec3;
    /// The exact Gaussian curvature at `(u, v)`, where known.
    fn gaussian_curvature(&self, _u: f64, _v: f64) -> Option<f64> {
        None
    }
}

/// Name and one-line description of a built-in sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SampleInfo {
    pub name: &'static str,
    pub description: &'static str,
}

const SAMPLES: [SampleInfo; 7] = [
    SampleInfo {
        name: "dome",
        description: "elliptic paraboloid dome, 30 x 24 m plan, rise 6 m; K > 0, varying (curvature radii 22.5-40 m at the crown)",
    },
    SampleInfo {
        name: "hypar",
        description: "hyperbolic paraboloid saddle roof z = (x^2 - y^2)/40 over 24 x 24 m; K < 0",
    },
    SampleInfo {
        name: "vault",
        description: "cylinder barrel vault, radius 12 m, 120 degree arc (span 20.8 m, rise 6 m), 30 m long; K = 0",
    },
    SampleInfo {
        name: "sphere-piece",
        description: "piece of a sphere of radius 20 m, about 20 x 20 m; constant K = 1/400 m^-2",
    },
    SampleInfo {
        name: "pseudosphere-piece",
        description: "piece of a pseudosphere of scale a = 8 m (tractrix parameter 0.4..1.8, 137 degrees around the axis); constant K = -1/64 m^-2",
    },
    SampleInfo {
        name: "helicoid-catenoid",
        description: "a screw-shaped shell of the helicoid-catenoid family (theta = 45 degrees, scale 8 m), about 9 x 8 m, its parameter lines turned 20 degrees off the screw motion; isometric to a catenoid (K = -1/(64 cosh^4 v) m^-2), for molds.family = \"revolution\"",
    },
    SampleInfo {
        name: "wave-roof",
        description: "freeform roof, 40 x 40 m: a barrel of radius 40 m, developable (K = 0) for x < 10 m, then a wave across it (crest K > 0, trough K < 0) with a bump and a dip; curvature radii >= 15 m",
    },
];

/// The built-in samples, in a fixed order.
pub fn list() -> Vec<SampleInfo> {
    SAMPLES.to_vec()
}

/// The names of the built-in samples.
pub fn names() -> Vec<&'static str> {
    SAMPLES.iter().map(|s| s.name).collect()
}

/// The analytic parametrization of a sample.
pub fn surface(name: &str) -> Option<Box<dyn ParamSurface>> {
    Some(match name {
        "dome" => Box::new(Dome::default()),
        "hypar" => Box::new(Hypar::default()),
        "vault" => Box::new(Vault::default()),
        "sphere-piece" => Box::new(SpherePiece::default()),
        "pseudosphere-piece" => Box::new(PseudospherePiece::default()),
        "wave-roof" => Box::new(WaveRoof::default()),
        "helicoid-catenoid" => Box::new(HelicoidCatenoid::default()),
        _ => return None,
    })
}

/// Vertex counts `(rows, cols)` of a sample's grid: about 0.25 m spacing
/// (the wave roof: 8 grid quads per side of each 2 m panel of a 20 × 20 split).
pub fn grid_size(name: &str) -> Option<(usize, usize)> {
    Some(match name {
        "dome" => (121, 97),
        "hypar" => (97, 97),
        "vault" => (121, 101),
        "sphere-piece" => (97, 97),
        "pseudosphere-piece" => (121, 81),
        "wave-roof" => (161, 161),
        "helicoid-catenoid" => (97, 97),
        _ => return None,
    })
}

/// The quad grid of a sample (what `isopanel sample NAME` writes).
pub fn sample_grid(name: &str) -> Option<Grid> {
    let s = surface(name)?;
    let (r, c) = grid_size(name)?;
    Some(Grid::from_fn(r, c, (0.0, 1.0), (0.0, 1.0), |u, v| {
        s.eval(u, v)
    }))
}

/// A graph `z = f(x, y)` with exact derivatives up to second order.
trait HeightField {
    /// `[f, f_x, f_y, f_xx, f_xy, f_yy]`
    fn jet(&self, x: f64, y: f64) -> [f64; 6];
}

fn graph_curvature(j: [f64; 6]) -> f64 {
    let [_, fx, fy, fxx, fxy, fyy] = j;
    let w = 1.0 + fx * fx + fy * fy;
    (fxx * fyy - fxy * fxy) / (w * w)
}

fn lerp(a: f64, b: f64, t: f64) -> f64 {
    a + (b - a) * t
}

/// `z = rise − x²/(2 r_x) − y²/(2 r_y)` over `[−half_x, half_x] × [−half_y, half_y]`.
#[derive(Clone, Debug)]
pub struct Dome {
    pub half_x: f64,
    pub half_y: f64,
    pub rise: f64,
    pub r_x: f64,
    pub r_y: f64,
}

impl Default for Dome {
    fn default() -> Self {
        Dome {
            half_x: 15.0,
            half_y: 12.0,
            rise: 6.0,
            r_x: 40.0,
            r_y: 22.5,
        }
    }
}

impl Dome {
    fn xy(&self, u: f64, v: f64) -> (f64, f64) {
        (
            lerp(-self.half_x, self.half_x, u),
            lerp(-self.half_y, self.half_y, v),
        )
    }
}

impl HeightField for Dome {
    fn jet(&self, x: f64, y: f64) -> [f64; 6] {
        [
            self.rise - x * x / (2.0 * self.r_x) - y * y / (2.0 * self.r_y),
            -x / self.r_x,
            -y / self.r_y,
            -1.0 / self.r_x,
            0.0,
            -1.0 / self.r_y,
        ]
    }
}

impl ParamSurface for Dome {
    fn eval(&self, u: f64, v: f64) -> Vec3 {
        let (x, y) = self.xy(u, v);
        Vec3::new(x, y, self.jet(x, y)[0])
    }
    fn gaussian_curvature(&self, u: f64, v: f64) -> Option<f64> {
        let (x, y) = self.xy(u, v);
        Some(graph_curvature(self.jet(x, y)))
    }
}

/// `z = base + (x² − y²)/c` over `[−half, half]²`.
#[derive(Clone, Debug)]
pub struct Hypar {
    pub half: f64,
    pub c: f64,
    pub base: f64,
}

impl Default for Hypar {
    fn default() -> Self {
        Hypar {
            half: 12.0,
            c: 40.0,
            base: 4.0,
        }
    }
}

impl HeightField for Hypar {
    fn jet(&self, x: f64, y: f64) -> [f64; 6] {
        let c = self.c;
        [
            self.base + (x * x - y * y) / c,
            2.0 * x / c,
            -2.0 * y / c,
            2.0 / c,
            0.0,
            -2.0 / c,
        ]
    }
}

impl Hypar {
    fn xy(&self, u: f64, v: f64) -> (f64, f64) {
        (
            lerp(-self.half, self.half, u),
            lerp(-self.half, self.half, v),
        )
    }
}

impl ParamSurface for Hypar {
    fn eval(&self, u: f64, v: f64) -> Vec3 {
        let (x, y) = self.xy(u, v);
        Vec3::new(x, y, self.jet(x, y)[0])
    }
    fn gaussian_curvature(&self, u: f64, v: f64) -> Option<f64> {
        let (x, y) = self.xy(u, v);
        Some(graph_curvature(self.jet(x, y)))
    }
}

/// Barrel vault: a cylinder of `radius` about the x axis, `u` along the axis
/// (`0..length`), `v` over the arc `−half_angle..half_angle` from the crown;
/// springing lines at z = 0.
#[derive(Clone, Debug)]
pub struct Vault {
    pub length: f64,
    pub radius: f64,
    pub half_angle: f64,
}

impl Default for Vault {
    fn default() -> Self {
        Vault {
            length: 30.0,
            radius: 12.0,
            half_angle: 60f64.to_radians(),
        }
    }
}

impl ParamSurface for Vault {
    fn eval(&self, u: f64, v: f64) -> Vec3 {
        let th = lerp(-self.half_angle, self.half_angle, v);
        let r = self.radius;
        Vec3::new(
            u * self.length,
            r * th.sin(),
            r * th.cos() - r * self.half_angle.cos(),
        )
    }
    fn gaussian_curvature(&self, _u: f64, _v: f64) -> Option<f64> {
        Some(0.0)
    }
}

/// Sphere piece: the square `[−half_width, half_width]²` in the plane
/// tangent at the top, projected radially onto the sphere.
#[derive(Clone, Debug)]
pub struct SpherePiece {
    pub radius: f64,
    pub half_width: f64,
    pub center: Vec3,
}

impl Default for SpherePiece {
    fn default() -> Self {
        SpherePiece {
            radius: 20.0,
            half_width: 12.0,
            center: Vec3::new(0.0, 0.0, -14.0),
        }
    }
}

impl ParamSurface for SpherePiece {
    fn eval(&self, u: f64, v: f64) -> Vec3 {
        let x = lerp(-self.half_width, self.half_width, u);
        let y = lerp(-self.half_width, self.half_width, v);
        self.center + Vec3::new(x, y, self.radius).normalize() * self.radius
    }
    fn gaussian_curvature(&self, _u: f64, _v: f64) -> Option<f64> {
        Some(1.0 / (self.radius * self.radius))
    }
}

/// Pseudosphere piece of scale `a`: the tractrix meridian `r(t) = a sech t`,
/// `y(t) = a (t − tanh t)` rotated about the y axis (`x = r sin θ, z = r cos θ`);
/// `u` runs over `θ ∈ [−half_angle, half_angle]`, `v` over the meridian by arc
/// length between `t0` and `t1` (away from the rim t = 0 and the cusp).
#[derive(Clone, Debug)]
pub struct PseudospherePiece {
    pub a: f64,
    pub t0: f64,
    pub t1: f64,
    pub half_angle: f64,
}

impl Default for PseudospherePiece {
    fn default() -> Self {
        PseudospherePiece {
            a: 8.0,
            t0: 0.4,
            t1: 1.8,
            half_angle: 1.2,
        }
    }
}

impl PseudospherePiece {
    /// The tractrix parameter at meridian fraction `v` (uniform in arc length
    /// `s = a ln cosh t`).
    pub fn t_at(&self, v: f64) -> f64 {
        let s0 = self.t0.cosh().ln();
        let s1 = self.t1.cosh().ln();
        lerp(s0, s1, v).exp().acosh()
    }
}

impl ParamSurface for PseudospherePiece {
    fn eval(&self, u: f64, v: f64) -> Vec3 {
        let th = lerp(-self.half_angle, self.half_angle, u);
        let t = self.t_at(v);
        let r = self.a / t.cosh();
        Vec3::new(r * th.sin(), self.a * (t - t.tanh()), r * th.cos())
    }
    fn gaussian_curvature(&self, _u: f64, _v: f64) -> Option<f64> {
        Some(-1.0 / (self.a * self.a))
    }
}

/// A compactly supported bump `amplitude · (1 − d²/ρ²)⁴` (C³ at its rim).
#[derive(Clone, Debug)]
pub struct Bump {
    pub x: f64,
    pub y: f64,
    pub radius: f64,
    pub amplitude: f64,
}

impl Bump {
    fn jet(&self, x: f64, y: f64) -> [f64; 6] {
        let r2 = self.radius * self.radius;
        let (dx, dy) = (x - self.x, y - self.y);
        let s = (dx * dx + dy * dy) / r2;
        if s >= 1.0 {
            return [0.0; 6];
        }
        let a = self.amplitude;
        let w = 1.0 - s;
        let (p, p1, p2) = (w.powi(4), -4.0 * w.powi(3), 12.0 * w * w);
        let (sx, sy, sxx) = (2.0 * dx / r2, 2.0 * dy / r2, 2.0 / r2);
        [
            a * p,
            a * p1 * sx,
            a * p1 * sy,
            a * (p2 * sx * sx + p1 * sxx),
            a * p2 * sx * sy,
            a * (p2 * sy * sy + p1 * sxx),
        ]
    }
}

/// A member of the helicoid–catenoid associate family, scaled:
/// `X_θ(u, v) = s [cos θ (sinh v sin u, −sinh v cos u, u) + sin θ (cosh v
/// cos u, cosh v sin u, v)]`, every member isometric to the catenoid
/// (metric `s² cosh² v (du² + dv²)`, `K = −1/(s² cosh⁴ v)`), with the exact
/// Killing field `∂_u X_θ` (a screw motion). The sample's parameter square
/// is a square of side `side` in `(u, v)`, centred at `(0, v_mid)` and
/// turned by `turn`, so its grid lines are not the field's.
#[derive(Clone, Debug)]
pub struct HelicoidCatenoid {
    pub theta: f64,
    pub scale: f64,
    pub v_mid: f64,
    pub side: f64,
    pub turn: f64,
}

impl Default for HelicoidCatenoid {
    fn default() -> Self {
        HelicoidCatenoid {
            theta: std::f64::consts::FRAC_PI_4,
            scale: 8.0,
            v_mid: 0.7,
            side: 0.75,
            turn: 20f64.to_radians(),
        }
    }
}

impl HelicoidCatenoid {
    /// The family parameters `(u, v)` of sample parameters `(a, b) ∈ [0,1]²`.
    pub fn uv(&self, a: f64, b: f64) -> (f64, f64) {
        let (x, y) = ((a - 0.5) * self.side, (b - 0.5) * self.side);
        let (s, c) = self.turn.sin_cos();
        (c * x - s * y, self.v_mid + s * x + c * y)
    }

    /// `X_θ(u, v)` (scaled), turned a quarter about `y`, `(x, y, z) ↦ (−z,
    /// y, x)`: the screw axis lies horizontal and the shell's outside (away
    /// from the axis) faces up, like a vault.
    pub fn point(&self, u: f64, v: f64) -> Vec3 {
        let (st, ct) = self.theta.sin_cos();
        let (su, cu) = u.sin_cos();
        let (sh, ch) = (v.sinh(), v.cosh());
        let p = (Vec3::new(sh * su, -sh * cu, u) * ct + Vec3::new(ch * cu, ch * su, v) * st)
            * self.scale;
        Vec3::new(-p.z, p.y, p.x)
    }
}

impl ParamSurface for HelicoidCatenoid {
    fn eval(&self, a: f64, b: f64) -> Vec3 {
        let (u, v) = self.uv(a, b);
        self.point(u, v)
    }
    fn gaussian_curvature(&self, a: f64, b: f64) -> Option<f64> {
        let (_, v) = self.uv(a, b);
        Some(-1.0 / (self.scale * self.scale * v.cosh().powi(4)))
    }
}

/// Freeform roof over `[0, size]²`:
/// `z = height − (y − size/2)²/(2·barrel_radius) + h(x) + bumps`, where the
/// wave `h` is linear for `x < flat_until` (so the roof is exactly a cylinder
/// there: developable, K = 0) and `h'' = −wave_curvature · sin(2π(x − flat_until)/wave_length)`
/// beyond (C² join). On the barrel (curved down across y) the crest of the wave
/// (h'' < 0) gives K > 0 and the trough (h'' > 0) K < 0; a bump on the crest
/// and a dip in the trough (which cancels the barrel's curvature there: a
/// near-flat island) make it freeform.
#[derive(Clone, Debug)]
pub struct WaveRoof {
    pub size: f64,
    pub height: f64,
    pub barrel_radius: f64,
    pub flat_until: f64,
    pub wave_curvature: f64,
    pub wave_length: f64,
    pub bumps: Vec<Bump>,
}

impl Default for WaveRoof {
    fn default() -> Self {
        WaveRoof {
            size: 40.0,
            height: 8.0,
            barrel_radius: 40.0,
            flat_until: 10.0,
            wave_curvature: 0.04,
            wave_length: 30.0,
            bumps: vec![
                Bump {
                    x: 18.0,
                    y: 14.0,
                    radius: 8.0,
                    amplitude: 0.2,
                },
                Bump {
                    x: 33.0,
                    y: 28.0,
                    radius: 8.0,
                    amplitude: -0.2,
                },
            ],
        }
    }
}

impl HeightField for WaveRoof {
    fn jet(&self, x: f64, y: f64) -> [f64; 6] {
        let c = self.size / 2.0;
        let rb = self.barrel_radius;
        let w = std::f64::consts::TAU / self.wave_length;
        let a = self.wave_curvature;
        let xi = x - self.flat_until;
        let (h, h1, h2) = if xi < 0.0 {
            (a / w * xi, a / w, 0.0)
        } else {
            let (s, co) = (w * xi).sin_cos();
            (a / (w * w) * s, a / w * co, -a * s)
        };
        let mut j = [
            self.height - (y - c) * (y - c) / (2.0 * rb) + h,
            h1,
            -(y - c) / rb,
            h2,
            0.0,
            -1.0 / rb,
        ];
        for b in &self.bumps {
            let bj = b.jet(x, y);
            for k in 0..6 {
                j[k] += bj[k];
            }
        }
        j
    }
}

impl WaveRoof {
    /// Principal curvatures `(k1 ≥ k2)` at `(u, v)` from the exact second
    /// fundamental form (for checking the curvature radii).
    pub fn principal_curvatures(&self, u: f64, v: f64) -> (f64, f64) {
        let [_, fx, fy, fxx, fxy, fyy] = self.jet(u * self.size, v * self.size);
        let w = (1.0 + fx * fx + fy * fy).sqrt();
        let (e, f, g) = (1.0 + fx * fx, fx * fy, 1.0 + fy * fy);
        let (l, m, n) = (fxx / w, fxy / w, fyy / w);
        let det = e * g - f * f;
        let k = (l * n - m * m) / det;
        let h = (e * n - 2.0 * f * m + g * l) / (2.0 * det);
        let d = (h * h - k).max(0.0).sqrt();
        (h + d, h - d)
    }
}

impl ParamSurface for WaveRoof {
    fn eval(&self, u: f64, v: f64) -> Vec3 {
        let (x, y) = (u * self.size, v * self.size);
        Vec3::new(x, y, self.jet(x, y)[0])
    }
    fn gaussian_curvature(&self, u: f64, v: f64) -> Option<f64> {
        Some(graph_curvature(self.jet(u * self.size, v * self.size)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_listed_sample_has_a_surface_and_grid() {
        for s in list() {
            assert!(surface(s.name).is_some(), "{}", s.name);
            let g = sample_grid(s.name).unwrap();
            assert_eq!((g.rows, g.cols), grid_size(s.name).unwrap());
            let d = g.bbox_diagonal();
            assert!((10.0..90.0).contains(&d), "{}: diagonal {d}", s.name);
        }
        assert!(surface("nope").is_none());
    }

    #[test]
    fn normals_point_outward() {
        for s in list() {
            let g = sample_grid(s.name).unwrap();
            let n = g.face_normal(g.face(g.rows / 2, g.cols / 2));
            assert!(n.z > 0.5, "{}: normal {n:?}", s.name);
        }
    }

    #[test]
    fn bump_derivatives_match_finite_differences() {
        let w = WaveRoof::default();
        let h = 1e-5;
        for &(x, y) in &[
            (19.0, 13.0),
            (31.0, 27.0),
            (20.0, 20.0),
            (5.0, 3.0),
            (36.0, 2.0),
        ] {
            let j = w.jet(x, y);
            let jx = w.jet(x + h, y);
            let jxm = w.jet(x - h, y);
            let jy = w.jet(x, y + h);
            let jym = w.jet(x, y - h);
            assert!(((jx[0] - jxm[0]) / (2.0 * h) - j[1]).abs() < 1e-8);
            assert!(((jy[0] - jym[0]) / (2.0 * h) - j[2]).abs() < 1e-8);
            assert!(((jx[1] - jxm[1]) / (2.0 * h) - j[3]).abs() < 1e-8);
            assert!(((jy[1] - jym[1]) / (2.0 * h) - j[4]).abs() < 1e-8);
            assert!(((jy[2] - jym[2]) / (2.0 * h) - j[5]).abs() < 1e-8);
        }
    }

    #[test]
    fn pseudosphere_meridian_is_uniform_in_arc_length() {
        let p = PseudospherePiece::default();
        let a = p.eval(0.5, 0.0);
        let b = p.eval(0.5, 0.01);
        let c = p.eval(0.5, 0.99);
        let d = p.eval(0.5, 1.0);
        let (l0, l1) = ((b - a).norm(), (d - c).norm());
        assert!((l0 / l1 - 1.0).abs() < 1e-3, "{l0} vs {l1}");
    }
}
