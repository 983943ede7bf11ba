//! Step 4 of §5.1.2: the surface of revolution Ψ (paper Fig. 10d), built
//! strip by strip in closed form from the strip targets of step 3.
//!
//! In: the shared invariants `(S0, S1, G)` of each strip ([`StripTargets`]),
//! the parallel to start from, its mean edge length (or, with
//! [`construct_from_radius`], its radius), and the angle step `α` between
//! Ψ's meridians. Out: [`Psi`], one radius `r_i`, height `h_i` and
//! twist `β_i` per parallel; Ψ's node `(i, j)` is
//! `v″_ij = R_z(jα+β_i)(r_i, 0, h_i)`, a grid whose strip `i` quads have the
//! invariants of strip `i`, so `M'` of step 3 and this grid are isometric in
//! the sense of the paper's (1). The paper leaves the construction to Wang
//! et al. 2019; the formulas are derived below (docs/rotational.md, step 4).
//!
//! **The family, ω.** Where the metric is `ds² = dσ² + ρ(σ)²dφ²` (the
//! Killing field `∂_φ` has length `ρ`), every surface of revolution
//! `r = ρ/ω`, `dz/dσ = √(1 − (ρ′/ω)²)` is isometric to it, the field
//! becoming the rotation with angular speed ω: a φ-step `h` of the aligned
//! grid is an angle step `α = ω·h` ([`alpha_for_omega`]). It is real only
//! where `ω ≥ |dρ/dσ|`; past that the construction has no real
//! continuation ([`Breakdown`]) and a larger ω is needed.
//!
//! **One strip.** With `p = (r,0,h)` on parallel `i`, `q = (r′,0,h′)` on
//! `i+1` and `δ = β_{i+1} − β_i`, the face `(i, 0)` is
//! `(p, R_δ q, R_{α+δ} q, R_α p)` in [`Grid`]'s order `(v0, v1, v2, v3)`, so
//! `S0 = |v0−v2|² = r²+r′²−2rr′cos(α+δ)+Δh²`, `S1` the same with `α−δ`, and
//! `G = (v0−v2)·(v1−v3) = 2rr′cos δ − (r²+r′²)cos α − Δh²`. **Sign:** that
//! is the negative of the usual `G` (checked numerically in the tests on a
//! catenoid grid), so the solve uses `Ĝ = −G`. Then, with
//! `(x, y) = r′(cos δ, sin δ)`:
//! `A = ((S0+S1)/2 − Ĝ)/(1−cos α) = (r+x)² + y²`,
//! `B = (S0−S1)/(4 sin α) = r·y`, so `y = B/r`, `x = −r + √(A−y²)`, and
//! `Δh² = [(S0+S1)/2 + Ĝ − (1+cos α)(r²+r′²−2rx)]/2`.
//! Going down a strip (parallel `i+1` known) is the same solve on the grid
//! with its rows reversed, which swaps `S0` and `S1` and keeps `G`.
//!
//! **The start.** Given `α`, the strip targets fix Ψ up to one number, the
//! start radius `r₀`. Each strip gives `r′ ≈ √A − r`, so a start off by `e`
//! comes back as `±e` on alternate parallels; and the discrete targets are
//! not exactly those of the continuous family, so even the exact
//! `r₀ = ρ/ω` leaves such a period-2 error. [`construct`] therefore starts
//! from the edge-based value `2 r₀ sin(α/2) = start_edge` and moves `r₀`
//! (secant search, safeguarded, `smooth_start`) until the radii have no
//! alternating component: the smoothest meridian of the family. A smooth
//! exact input (a catenoid grid) is left as it is, to ~1e-12. Measured on
//! the associate family θ = π/4, n = 32, ω = 1: `max|r − cosh v|` 9.5e-5
//! from the edge-based start, 7.7e-5 from `r₀ = cosh v_mid`, 4.3e-5
//! smoothest.
//!
//! **What is left** is smooth and O(h²). With `α = ω·h` the radii are
//! `chord/(2 sin(α/2))`, which on a catenoid-like parallel is
//! `ρ/ω · (1 + (ω²−1)h²/24)`: 2.1e-4 above `cosh v/3` at ω = 3, n = 32,
//! whatever the start. [`alpha_for_omega_chord`] (`2 sin(α/2) =
//! ω·2 sin(h/2)`) removes that term (ω = 3: 1.4e-5), at the price of
//! `α/h = ω` only to a relative `(ω²−1)h²/24`. Earlier figures (≤ 1.2e-4
//! for the ω family) came from fixing `r₀ = ρ_mid/ω` and solving the edge
//! relation for α, which is the same trade.

use crate::mesh::Grid;
use crate::rotational::strips::StripTargets;
use crate::Vec3;

/// Ψ, one entry per parallel: radius, height, twist; `alpha` is the angle
/// between consecutive meridians of the grid on Ψ.
#[derive(Clone, Debug, PartialEq)]
pub struct Psi {
    pub r: Vec<f64>,
    pub h: Vec<f64>,
    pub beta: Vec<f64>,
    pub alpha: f64,
}

impl Psi {
    /// Number of parallels.
    fn len(&self) -> usize {
        self.r.len().min(self.h.len()).min(self.beta.len())
    }

    /// Node `(i, j)`: `R_z(jα+β_i)(r_i, 0, h_i)`. Any `j` (Ψ is closed); an
    /// `i` past the last parallel gives the last one (NaN for an empty Ψ).
    pub fn node(&self, i: usize, j: usize) -> Vec3 {
        let n = self.len();
        if n == 0 {
            return Vec3::repeat(f64::NAN);
        }
        let i = i.min(n - 1);
        let phi = j as f64 * self.alpha + self.beta[i];
        Vec3::new(self.r[i] * phi.cos(), self.r[i] * phi.sin(), self.h[i])
    }

    /// Ψ's grid: every parallel, `cols` meridians from `j = 0` (at least 2,
    /// the least a grid has).
    pub fn grid(&self, cols: usize) -> Grid {
        let cols = cols.max(2);
        let rows = self.len();
        let pts = (0..rows)
            .flat_map(|i| (0..cols).map(move |j| (i, j)))
            .map(|(i, j)| self.node(i, j))
            .collect();
        Grid { rows, cols, pts }
    }

    /// The meridian: `(r_i, h_i)` per parallel.
    pub fn profile(&self) -> Vec<[f64; 2]> {
        (0..self.len()).map(|i| [self.r[i], self.h[i]]).collect()
    }
}

/// No real continuation of Ψ across strip `strip` (or unusable inputs,
/// reported at the start parallel). The caller should suggest a larger ω.
#[derive(Clone, Debug, PartialEq)]
pub struct Breakdown {
    pub strip: usize,
    pub what: String,
}

impl std::fmt::Display for Breakdown {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "strip {}: {}", self.strip, self.what)
    }
}

impl std::error::Error for Breakdown {}

/// One strip: from radius `r` on the known parallel and the strip's
/// invariants (grid convention `g`), the radius `r′`, twist `δ` and `Δh ≥ 0`
/// of the next parallel (see the module docs).
fn step(
    strip: usize,
    r: f64,
    s0: f64,
    s1: f64,
    g: f64,
    alpha: f64,
) -> Result<(f64, f64, f64), Breakdown> {
    let fail = |what: String| Breakdown { strip, what };
    let gh = -g; // Ĝ = −G (see the module docs on the sign)
    let mean = 0.5 * (s0 + s1);
    let one_minus_cos = 2.0 * (0.5 * alpha).sin().powi(2);
    let a = (mean - gh) / one_minus_cos;
    let b = (s0 - s1) / (4.0 * alpha.sin());
    let y = b / r;
    let disc = a - y * y;
    if disc.is_nan() || disc < 0.0 {
        return Err(fail(format!(
            "no real continuation (A − y² = {disc:.3e} < 0): the parallels' \
             radius changes too fast for this ω; choose a larger ω \
             (a real Ψ needs ω ≥ |dρ/dσ|)"
        )));
    }
    let x = -r + disc.sqrt();
    let rp = x.hypot(y);
    if !(rp > 0.0 && rp.is_finite()) {
        return Err(fail(format!(
            "Ψ's parallel radius reaches the axis (r′ = {rp:.3e})"
        )));
    }
    let delta = y.atan2(x);
    let mut dh2 = 0.5 * (mean + gh - (1.0 + alpha.cos()) * (r * r + rp * rp - 2.0 * r * x));
    // Rounding of a meridian that is momentarily horizontal.
    if dh2 < 0.0 && dh2 > -1e-12 * mean.abs() {
        dh2 = 0.0;
    }
    if dh2.is_nan() || dh2 < 0.0 {
        return Err(fail(format!(
            "no real continuation (Δh² = {dh2:.3e} < 0): Ψ's meridian would \
             need slope beyond vertical; choose a larger ω \
             (a real Ψ needs ω ≥ |dρ/dσ|)"
        )));
    }
    Ok((rp, delta, dh2.sqrt()))
}

/// Build Ψ from the strip targets (the module docs have the formulas),
/// starting from the smoothest meridian (see "The start" in the module
/// docs).
///
/// `start` is the parallel integrated from (the middle one, where the
/// errors of both directions are smallest); its height and twist are 0.
/// Its radius starts at the edge-based value `2 r₀ sin(α/2) = start_edge`
/// and is then refined (`smooth_start`) so that the meridian has no
/// alternating (period-2) component; with fewer than 6 parallels, or if
/// the refinement finds nothing better, the edge-based value is kept. Ψ is
/// built upwards strip by strip and downwards with `S0`, `S1` swapped; `Δh`
/// keeps one sign (heights grow with the row index). `alpha` in `(0, π)`,
/// usually [`alpha_for_omega`] or [`default_alpha`]. A breakdown from the
/// edge-based start is reported as it is.
pub fn construct(
    t: &StripTargets,
    start: usize,
    start_edge: f64,
    alpha: f64,
) -> std::result::Result<Psi, Breakdown> {
    check(t, start, alpha)?;
    if !(start_edge > 0.0 && start_edge.is_finite()) {
        return Err(Breakdown {
            strip: start,
            what: "the start parallel's edge length must be positive".into(),
        });
    }
    let r0 = start_edge / (2.0 * (0.5 * alpha).sin());
    let first = integrate(t, start, r0, alpha)?;
    Ok(smooth_start(t, start, alpha, first))
}

/// Build Ψ from the strip targets with the start radius `r0` given as it
/// is (no refinement): a `--radius` override, and the building
/// block of [`construct`].
pub fn construct_from_radius(
    t: &StripTargets,
    start: usize,
    r0: f64,
    alpha: f64,
) -> std::result::Result<Psi, Breakdown> {
    check(t, start, alpha)?;
    if !(r0 > 0.0 && r0.is_finite()) {
        return Err(Breakdown {
            strip: start,
            what: "the start parallel's radius must be positive".into(),
        });
    }
    integrate(t, start, r0, alpha)
}

/// The inputs [`construct`] and [`construct_from_radius`] share.
fn check(t: &StripTargets, start: usize, alpha: f64) -> Result<(), Breakdown> {
    let m = t.s0.len();
    let fail = |what: &str| Breakdown {
        strip: start,
        what: what.to_string(),
    };
    if m == 0 || t.s1.len() != m || t.g.len() != m {
        return Err(fail("needs at least one strip, with S0, S1 and G each"));
    }
    if start > m {
        return Err(fail("the start parallel is past the last one"));
    }
    if !(alpha > 0.0 && alpha < std::f64::consts::PI) {
        return Err(fail("the angle step α must lie in (0, π)"));
    }
    for i in 0..m {
        if !(t.s0[i].is_finite() && t.s1[i].is_finite() && t.g[i].is_finite()) {
            return Err(Breakdown {
                strip: i,
                what: "non-finite strip targets".into(),
            });
        }
    }
    Ok(())
}

/// Strip by strip, both ways from parallel `start` of radius `r0`.
fn integrate(t: &StripTargets, start: usize, r0: f64, alpha: f64) -> Result<Psi, Breakdown> {
    let m = t.s0.len();
    let n = m + 1;
    let mut r = vec![0.0; n];
    let mut h = vec![0.0; n];
    let mut beta = vec![0.0; n];
    r[start] = r0;
    for i in start..m {
        let (rp, d, dh) = step(i, r[i], t.s0[i], t.s1[i], t.g[i], alpha)?;
        r[i + 1] = rp;
        beta[i + 1] = beta[i] + d;
        h[i + 1] = h[i] + dh;
    }
    for i in (0..start).rev() {
        // Rows reversed: S0 ↔ S1, G kept; δ is then β_i − β_{i+1}.
        let (rp, d, dh) = step(i, r[i + 1], t.s1[i], t.s0[i], t.g[i], alpha)?;
        r[i] = rp;
        beta[i] = beta[i + 1] + d;
        h[i] = h[i + 1] - dh;
    }
    Ok(Psi { r, h, beta, alpha })
}

/// Fewest parallels for which the start is refined.
const SMOOTH_MIN_PARALLELS: usize = 6;
/// Highest polynomial degree of the smooth part in [`alternation`].
const SMOOTH_DEGREE: usize = 8;
/// Secant iterations of [`smooth_start`].
const SMOOTH_ITERATIONS: usize = 30;
/// How far (relative) [`smooth_start`] may move the start radius.
const SMOOTH_RANGE: f64 = 0.05;

/// The amplitude `a` of the alternating component of `r`: the least-squares
/// fit `r_i ≈ Σ_k c_k T_k(x_i) + a (−1)^i`, with Chebyshev polynomials `T_k`
/// of degree up to `min(8, n−2)` on `x_i = 2i/(n−1) − 1` (with `n−2` the
/// fit interpolates, and `a` is the `(n−1)`-th difference of `r` over
/// `±2^(n−1)`). About `h^(deg+1)` for a smooth sequence such as a
/// catenoid's radii (1e-12 at n = 32); `None` for fewer than
/// [`SMOOTH_MIN_PARALLELS`] values or a failed solve.
fn alternation(r: &[f64]) -> Option<f64> {
    let n = r.len();
    if n < SMOOTH_MIN_PARALLELS || r.iter().any(|x| !x.is_finite()) {
        return None;
    }
    let deg = SMOOTH_DEGREE.min(n - 2);
    let cols = deg + 2;
    let mut a = nalgebra::DMatrix::<f64>::zeros(n, cols);
    for i in 0..n {
        let x = 2.0 * i as f64 / (n - 1) as f64 - 1.0;
        let (mut t0, mut t1) = (1.0, x);
        for k in 0..=deg {
            let tk = match k {
                0 => 1.0,
                1 => x,
                _ => {
                    let t2 = 2.0 * x * t1 - t0;
                    t0 = t1;
                    t1 = t2;
                    t2
                }
            };
            a[(i, k)] = tk;
        }
        a[(i, cols - 1)] = if i % 2 == 0 { 1.0 } else { -1.0 };
    }
    let b = nalgebra::DVector::from_column_slice(r);
    let c = a.svd(true, true).solve(&b, 1e-13).ok()?;
    let amp = c[cols - 1];
    amp.is_finite().then_some(amp)
}

/// Refine the start radius of `first` (built from the edge-based value) so
/// that Ψ's radii have no alternating component ([`alternation`]).
///
/// The strip targets fix Ψ up to its start radius, and a start off the
/// family comes back as `±e` on alternate parallels (each strip gives
/// `r′ ≈ √A − r`), so the alternating amplitude is nearly linear in `r₀`:
/// a secant search from the edge-based value finds its zero in a few
/// steps. Safeguards: trials stay within ±5 % of the edge-based value,
/// a trial that breaks down halves the step, and the Ψ with the smallest
/// amplitude seen is returned (the edge-based one if none is smaller).
/// Deterministic.
fn smooth_start(t: &StripTargets, start: usize, alpha: f64, first: Psi) -> Psi {
    let r_edge = first.r[start];
    let amp = |psi: &Psi| alternation(&psi.r);
    let Some(a_first) = amp(&first) else {
        return first;
    };
    let (lo, hi) = (r_edge * (1.0 - SMOOTH_RANGE), r_edge * (1.0 + SMOOTH_RANGE));
    let mut best = (a_first.abs(), first);
    let (mut x0, mut f0) = (r_edge, a_first);
    let mut x1 = r_edge * (1.0 + 1e-6);
    for _ in 0..SMOOTH_ITERATIONS {
        let trial = integrate(t, start, x1, alpha)
            .ok()
            .and_then(|psi| amp(&psi).map(|a| (a, psi)));
        let Some((f1, psi)) = trial else {
            // Broke down (or no amplitude): back off halfway.
            x1 = 0.5 * (x0 + x1);
            if (x1 - x0).abs() <= 1e-15 * x0 {
                break;
            }
            continue;
        };
        if f1.abs() < best.0 {
            best = (f1.abs(), psi);
        }
        if f1 == 0.0 || f1 == f0 {
            break;
        }
        let x2 = (x1 - f1 * (x1 - x0) / (f1 - f0)).clamp(lo, hi);
        if !x2.is_finite() || (x2 - x1).abs() <= 1e-15 * x1 {
            break;
        }
        (x0, f0, x1) = (x1, f1, x2);
    }
    best.1
}

/// The mean turning angle of parallel `start` of `g` (the angle between
/// consecutive edges, averaged over its interior nodes): the `α` that makes
/// Ψ's parallels curve like the design's. 0 when it is undefined (fewer
/// than 3 columns, `start` past the last row, degenerate edges), which
/// [`construct`] rejects.
pub fn default_alpha(g: &Grid, start: usize) -> f64 {
    if start >= g.rows || g.cols < 3 || g.pts.len() != g.rows * g.cols {
        return 0.0;
    }
    let mut sum = 0.0;
    for j in 1..g.cols - 1 {
        let a = g.at(start, j) - g.at(start, j - 1);
        let b = g.at(start, j + 1) - g.at(start, j);
        sum += a.cross(&b).norm().atan2(a.dot(&b));
    }
    let mean = sum / (g.cols - 2) as f64;
    if mean.is_finite() {
        mean
    } else {
        0.0
    }
}

/// The angle step of Ψ for the family member ω: a φ-step `step` of the
/// aligned grid (Killing coordinates) becomes `α = ω·step`. This is what ω
/// means. Note that Ψ's discrete radii are then `r = chord/(2 sin(α/2))`,
/// which on a catenoid-like parallel (chord `2ρ sin(step/2)`) is
/// `ρ/ω · (1 + (ω²−1)step²/24 + …)`: the family `r = ρ/ω` holds to O(h²)
/// only. [`alpha_for_omega_chord`] removes that term.
pub fn alpha_for_omega(omega: f64, step: f64) -> f64 {
    omega * step
}

/// The angle step for which a circle's chords scale exactly by `1/ω`:
/// `2 sin(α/2) = ω · 2 sin(step/2)`, so that the discrete Ψ of a catenoid
/// grid has `r = ρ/ω` exactly (no `(ω²−1)h²/24` inflation). It equals
/// [`alpha_for_omega`] up to a relative `(ω²−1)step²/24` (3.5e-4 at ω = 3,
/// step = 1/31). NaN when `ω sin(step/2) > 1`, which [`construct`] rejects.
pub fn alpha_for_omega_chord(omega: f64, step: f64) -> f64 {
    let s = omega * (0.5 * step).sin();
    if s.is_finite() && s.abs() <= 1.0 {
        2.0 * s.asin()
    } else {
        f64::NAN
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sheared catenoid grid: rows along v, columns along u.
    fn catenoid(rows: usize, cols: usize, step: f64, shear: impl Fn(usize) -> f64) -> Grid {
        let pts = (0..rows)
            .flat_map(|i| (0..cols).map(move |j| (i, j)))
            .map(|(i, j)| {
                let (u, v) = (0.1 + j as f64 * step + shear(i), 0.2 + i as f64 * step);
                Vec3::new(v.cosh() * u.cos(), v.cosh() * u.sin(), v)
            })
            .collect();
        Grid::new(rows, cols, pts)
    }

    #[test]
    fn sign_of_g_matches_the_grid() {
        // The grid-convention G of a Ψ quad is 2rr′cosδ − (r²+r′²)cosα − Δh².
        let psi = Psi {
            r: vec![1.3, 1.1],
            h: vec![0.0, 0.4],
            beta: vec![0.2, 0.35],
            alpha: 0.3,
        };
        let t = StripTargets::of_grid(&psi.grid(3));
        let (r, rp, a, d, dh) = (1.3f64, 1.1f64, 0.3f64, 0.15f64, 0.4f64);
        let g = 2.0 * r * rp * d.cos() - (r * r + rp * rp) * a.cos() - dh * dh;
        assert!((t.g[0] - g).abs() < 1e-14);
        let back = construct(&t, 0, 2.0 * r * (0.5 * a).sin(), a).unwrap();
        assert!((back.r[1] - rp).abs() < 1e-12);
        assert!((back.beta[1] - d).abs() < 1e-12);
        assert!((back.h[1] - dh).abs() < 1e-12);
        let down = construct(&t, 1, 2.0 * rp * (0.5 * a).sin(), a).unwrap();
        assert!((down.r[0] - r).abs() < 1e-12);
        assert!((down.beta[0] + d).abs() < 1e-12);
        assert!((down.h[0] + dh).abs() < 1e-12);
    }

    #[test]
    fn catenoid_reproduces_itself() {
        let step = 0.05;
        let g = catenoid(9, 6, step, |i| 0.03 * (i as f64).sin());
        let t = StripTargets::of_grid(&g);
        let start = 4;
        let edge = (g.at(start, 1) - g.at(start, 0)).norm();
        let alpha = default_alpha(&g, start);
        assert!((alpha - step).abs() < 1e-12);
        let psi = construct(&t, start, edge, alpha).unwrap();
        for i in 0..9 {
            let v = 0.2 + i as f64 * step;
            assert!((psi.r[i] - v.cosh()).abs() < 1e-10);
            assert!((psi.h[i] - (v - 0.2 - 4.0 * step)).abs() < 1e-10);
            let tw = 0.03 * ((i as f64).sin() - 4f64.sin());
            assert!((psi.beta[i] - tw).abs() < 1e-12);
        }
    }

    #[test]
    fn smooth_start_removes_a_wrong_start() {
        let step = 0.05;
        let g = catenoid(16, 6, step, |_| 0.0);
        let t = StripTargets::of_grid(&g);
        let start = 7;
        let exact = (0.2 + start as f64 * step).cosh();
        // A start off by 1e-4 comes back as ±1e-4 on alternate parallels.
        let off = construct_from_radius(&t, start, exact + 1e-4, step).unwrap();
        let a = alternation(&off.r).unwrap();
        assert!((a.abs() - 1e-4).abs() < 2e-5, "{a}");
        // The smooth start finds the catenoid back from a wrong edge.
        let edge = 2.0 * (exact + 1e-4) * (0.5 * step).sin();
        let psi = construct(&t, start, edge, step).unwrap();
        for i in 0..16 {
            assert!((psi.r[i] - (0.2 + i as f64 * step).cosh()).abs() < 1e-10);
        }
        // Deterministic.
        assert_eq!(psi, construct(&t, start, edge, step).unwrap());
        // Too few parallels for the refinement: the edge-based start.
        assert_eq!(alternation(&[1.0; 5]), None);
        // The chord-consistent α: exact chords, NaN (rejected) past reach.
        let al = alpha_for_omega_chord(2.0, step);
        assert!(((0.5 * al).sin() - 2.0 * (0.5 * step).sin()).abs() < 1e-15);
        assert!(alpha_for_omega_chord(100.0, 0.1).is_nan());
        assert!(construct(&t, start, edge, alpha_for_omega_chord(100.0, 0.1)).is_err());
    }

    #[test]
    fn bad_inputs_break_down_without_panic() {
        let t = StripTargets {
            s0: vec![1.0],
            s1: vec![1.0],
            g: vec![0.0],
        };
        assert!(construct(&t, 2, 1.0, 0.1).is_err());
        assert!(construct(&t, 0, 1.0, 0.0).is_err());
        assert!(construct(&t, 0, -1.0, 0.1).is_err());
        assert!(construct(&t, 0, f64::NAN, 0.1).is_err());
        assert!(construct_from_radius(&t, 0, 0.0, 0.1).is_err());
        assert!(construct_from_radius(&t, 0, f64::INFINITY, 0.1).is_err());
        assert!(construct_from_radius(&t, 2, 1.0, 0.1).is_err());
        let empty = StripTargets {
            s0: vec![],
            s1: vec![],
            g: vec![],
        };
        assert!(construct(&empty, 0, 1.0, 0.1).is_err());
        let nan = StripTargets {
            s0: vec![f64::NAN],
            s1: vec![1.0],
            g: vec![0.0],
        };
        assert!(construct(&nan, 0, 1.0, 0.1).is_err());
        let e = Psi {
            r: vec![],
            h: vec![],
            beta: vec![],
            alpha: 0.1,
        };
        assert!(e.node(3, 1).x.is_nan());
        assert_eq!(e.grid(0).pts.len(), 0);
        let tiny = Grid {
            rows: 1,
            cols: 2,
            pts: vec![Vec3::zeros(); 2],
        };
        assert_eq!(default_alpha(&tiny, 0), 0.0);
    }
}
