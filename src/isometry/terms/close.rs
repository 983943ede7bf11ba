//! Closeness terms, paper §4, equations (8),(9).
//!
//! [`PointTerm`]: `x_v − y_v` for prescribed target points (position
//! targets, trajectories' handles). [`PlaneTerm`]: the distance to the
//! tangent plane at a foot point, `⟨x_v − y*, n*⟩` (8), plus the optional
//! regularizer `√ε·(x_v − y*)` of (9), so that the term's energy is
//! `Σ ⟨x−y*,n*⟩² + ε Σ |x−y*|²`. Foot points come from the caller (closest
//! points on a mold or on the design surface) and are refreshed between
//! outer iterations with `set_feet`, which keeps the pattern.

use crate::lsq::{Rows, Term};
use crate::Vec3;

/// `Σ |x_v − y_v|²` over `(vertex v, target y_v)`.
#[derive(Clone, Debug)]
pub struct PointTerm {
    targets: Vec<(usize, Vec3)>,
    offset: usize,
}

impl PointTerm {
    pub fn new(targets: Vec<(usize, Vec3)>, offset: usize) -> Self {
        PointTerm { targets, offset }
    }

    /// Move the targets (the vertex list must stay the same to keep the pattern).
    pub fn set_targets(&mut self, targets: Vec<(usize, Vec3)>) {
        debug_assert!(targets.iter().zip(&self.targets).all(|(a, b)| a.0 == b.0));
        self.targets = targets;
    }

    pub fn targets(&self) -> &[(usize, Vec3)] {
        &self.targets
    }
}

impl Term for PointTerm {
    fn name(&self) -> &str {
        "close_point"
    }

    fn eval(&self, x: &[f64], out: &mut Rows) {
        for (v, y) in &self.targets {
            for d in 0..3 {
                let c = self.offset + 3 * v + d;
                out.push(x[c] - y[d], &[(c, 1.0)]);
            }
        }
    }
}

/// Tangent-plane distance (8) with the `ε` regularizer of (9).
#[derive(Clone, Debug)]
pub struct PlaneTerm {
    feet: Vec<(usize, Vec3, Vec3)>,
    offset: usize,
    sqrt_eps: f64,
    name: String,
    scale: Option<Scaling>,
}

/// The target surface scaled by the variable `s = x[var]` about `origin`;
/// the feet lie on it at `s = at`. The plane through a foot `y*` then
/// passes through `origin + (s/at)(y* − origin)`, which is exact to first
/// order in `s` (the surface point moves along `y* − origin`).
#[derive(Clone, Copy, Debug)]
struct Scaling {
    var: usize,
    origin: Vec3,
    at: f64,
}

impl PlaneTerm {
    /// `feet`: `(vertex, foot point y*, unit normal n*)`.
    pub fn new(feet: Vec<(usize, Vec3, Vec3)>, offset: usize, epsilon: f64) -> Self {
        assert!(epsilon >= 0.0, "epsilon must be non-negative");
        PlaneTerm {
            feet,
            offset,
            sqrt_eps: epsilon.sqrt(),
            scale: None,
            name: "close_plane".to_string(),
        }
    }

    /// The same term under another name in energy histories (e.g.
    /// `"close_mold"`, `"close_panel"`).
    pub fn named(mut self, name: &str) -> Self {
        self.name = name.to_string();
        self
    }

    /// Let the target surface scale about `origin` with the variable
    /// `x[var]` (registration up to scale with the mold's size as the
    /// unknown); the feet must lie on the surface scaled by `at`.
    pub fn with_scale(mut self, var: usize, origin: Vec3, at: f64) -> Self {
        self.scale = Some(Scaling { var, origin, at });
        self
    }

    /// Refresh foot points (on the surface at scale `at` if scaled) and
    /// normals (same vertices, same order).
    pub fn set_feet_at(&mut self, feet: Vec<(usize, Vec3, Vec3)>, at: f64) {
        if let Some(sc) = self.scale.as_mut() {
            sc.at = at;
        }
        self.set_feet(feet);
    }

    /// Refresh foot points and normals (same vertices, same order).
    pub fn set_feet(&mut self, feet: Vec<(usize, Vec3, Vec3)>) {
        assert_eq!(feet.len(), self.feet.len(), "feet count changed");
        debug_assert!(feet.iter().zip(&self.feet).all(|(a, b)| a.0 == b.0));
        self.feet = feet;
    }

    pub fn feet(&self) -> &[(usize, Vec3, Vec3)] {
        &self.feet
    }
}

impl Term for PlaneTerm {
    fn name(&self) -> &str {
        &self.name
    }

    fn eval(&self, x: &[f64], out: &mut Rows) {
        for (v, y, n) in &self.feet {
            let b = self.offset + 3 * v;
            let d = Vec3::new(x[b] - y.x, x[b + 1] - y.y, x[b + 2] - y.z);
            match self.scale {
                None => out.push(d.dot(n), &[(b, n.x), (b + 1, n.y), (b + 2, n.z)]),
                Some(sc) => {
                    let reach = n.dot(&(y - sc.origin)) / sc.at;
                    let v = Vec3::new(x[b], x[b + 1], x[b + 2]);
                    out.push(
                        n.dot(&(v - sc.origin)) - x[sc.var] * reach,
                        &[(b, n.x), (b + 1, n.y), (b + 2, n.z), (sc.var, -reach)],
                    );
                }
            }
            if self.sqrt_eps > 0.0 {
                for c in 0..3 {
                    out.push(self.sqrt_eps * d[c], &[(b + c, self.sqrt_eps)]);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lsq::jacobian_fd_error;

    #[test]
    fn jacobians() {
        let x = vec![0.1, 0.2, 0.3, -0.4, 0.5, 0.9, 1.0, 1.1, 1.2];
        let p = PointTerm::new(vec![(0, Vec3::new(1.0, 2.0, 3.0)), (2, Vec3::zeros())], 0);
        assert!(jacobian_fd_error(&p, &x, 1e-6) < 1e-9);
        let n = Vec3::new(1.0, 2.0, 2.0) / 3.0;
        let pl = PlaneTerm::new(vec![(1, Vec3::new(0.0, 0.0, 1.0), n)], 0, 0.01);
        assert!(jacobian_fd_error(&pl, &x, 1e-6) < 1e-9);
        let sc = PlaneTerm::new(vec![(1, Vec3::new(0.0, 0.0, 1.0), n)], 0, 0.0).with_scale(
            8,
            Vec3::new(0.5, -0.5, 0.0),
            1.1,
        );
        assert!(jacobian_fd_error(&sc, &x, 1e-6) < 1e-9);
        let mut r = Rows::new();
        sc.eval(&x, &mut r);
        // At x[8] = 1.1 = at, the scaled plane is the plane itself.
        let mut x_at = x.clone();
        x_at[8] = 1.1;
        let mut r_at = Rows::new();
        sc.eval(&x_at, &mut r_at);
        assert!((r_at.res[0] - (-0.4 + 1.0 - 0.2) / 3.0).abs() < 1e-15);
        let mut r = Rows::new();
        pl.eval(&x, &mut r);
        assert_eq!(r.len(), 4);
        // ⟨(-0.4, 0.5, -0.1), n⟩ = (-0.4 + 1.0 - 0.2)/3
        assert!((r.res[0] - 0.4 / 3.0).abs() < 1e-15);
        assert!((r.res[3] - 0.1 * -0.1).abs() < 1e-15);
    }
}
