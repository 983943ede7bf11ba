//! Checkerboard isometry, paper §2.2.1, equations (1),(2), and isometry up to
//! scale, §4.
//!
//! In: the face list of a quad grid, the reference mesh `M` (fixed quantities
//! or variables) and the variable mesh `M'`. Out: per face the three
//! residuals of (1),
//! `c0 = |v0−v2|² − |v0'−v2'|²`, `c1 = |v1−v3|² − |v1'−v3'|²`,
//! `c2 = ⟨v0−v2, v1−v3⟩ − ⟨v0'−v2', v1'−v3'⟩`,
//! i.e. the inscribed parallelograms of `M` and `M'` are isometric when all
//! vanish. [`IsoScaleTerm`] multiplies the `M` side by the variable `κ²`.

use crate::lsq::{Rows, Term};
use crate::mesh::Grid;
use crate::Vec3;

/// Face list of a `rows × cols` grid (same order as `Grid::faces`).
fn grid_faces(rows: usize, cols: usize) -> Vec<[usize; 4]> {
    let mut f = Vec::with_capacity((rows - 1) * (cols - 1));
    for i in 0..rows - 1 {
        for j in 0..cols - 1 {
            let v = |a: usize, b: usize| a * cols + b;
            f.push([v(i, j), v(i + 1, j), v(i + 1, j + 1), v(i, j + 1)]);
        }
    }
    f
}

/// The three invariants `(|a|², |b|², ⟨a,b⟩)` of a face's inscribed parallelogram.
fn invariants(a: &Vec3, b: &Vec3) -> [f64; 3] {
    [a.norm_squared(), b.norm_squared(), a.dot(b)]
}

#[inline]
fn pt(x: &[f64], offset: usize, v: usize) -> Vec3 {
    let k = offset + 3 * v;
    Vec3::new(x[k], x[k + 1], x[k + 2])
}

/// The Jacobian rows of one face's three residuals, in fixed storage: at
/// most 24 entries a row (both sides variable), no allocation per face.
struct FaceRows {
    e: [[(usize, f64); 24]; 3],
    len: [usize; 3],
}

impl FaceRows {
    fn new() -> Self {
        FaceRows {
            e: [[(0, 0.0); 24]; 3],
            len: [0; 3],
        }
    }

    #[inline]
    fn clear(&mut self) {
        self.len = [0; 3];
    }

    #[inline]
    fn push(&mut self, k: usize, entry: (usize, f64)) {
        self.e[k][self.len[k]] = entry;
        self.len[k] += 1;
    }

    fn row(&self, k: usize) -> &[(usize, f64)] {
        &self.e[k][..self.len[k]]
    }
}

/// Append the Jacobian of `−q(M')` (the `M'` side of (1)) for face `f` with
/// diagonals `a' = v0'−v2'`, `b' = v1'−v3'` at variable offset `off`.
/// `sign` is −1 for the `M'` side and +1 for a variable `M` side.
#[inline]
fn side_entries(f: &[usize; 4], off: usize, a: &Vec3, b: &Vec3, sign: f64, e: &mut FaceRows) {
    let c = |v: usize, d: usize| off + 3 * f[v] + d;
    for d in 0..3 {
        // c0 = |a|²: ∂/∂v0 = 2a, ∂/∂v2 = −2a
        e.push(0, (c(0, d), sign * 2.0 * a[d]));
        e.push(0, (c(2, d), -sign * 2.0 * a[d]));
        e.push(1, (c(1, d), sign * 2.0 * b[d]));
        e.push(1, (c(3, d), -sign * 2.0 * b[d]));
        // c2 = ⟨a,b⟩: ∂/∂v0 = b, v2 = −b, v1 = a, v3 = −a
        e.push(2, (c(0, d), sign * b[d]));
        e.push(2, (c(2, d), -sign * b[d]));
        e.push(2, (c(1, d), sign * a[d]));
        e.push(2, (c(3, d), -sign * a[d]));
    }
}

/// How the reference side `M` of an isometry term is given.
#[derive(Clone, Debug)]
enum RefSide {
    /// `M` fixed: its invariants per face.
    Fixed(Vec<[f64; 3]>),
    /// `M` variable at this offset.
    Variable(usize),
}

/// `E_iso` of (2) between a reference `M` and a variable `M'`.
#[derive(Clone, Debug)]
pub struct IsoTerm {
    faces: Vec<[usize; 4]>,
    reference: RefSide,
    offset_mp: usize,
}

impl IsoTerm {
    /// `M` fixed (`reference`), `M'` the variables `x[offset .. offset + 3n]`.
    pub fn to_reference(reference: &Grid, offset: usize) -> Self {
        let faces = reference.faces();
        let p = &reference.pts;
        let q = faces
            .iter()
            .map(|f| invariants(&(p[f[0]] - p[f[2]]), &(p[f[1]] - p[f[3]])))
            .collect();
        IsoTerm {
            faces,
            reference: RefSide::Fixed(q),
            offset_mp: offset,
        }
    }

    /// Both `M` (at `offset_m`) and `M'` (at `offset_mp`) variable grids of
    /// `rows × cols` vertices.
    pub fn between(rows: usize, cols: usize, offset_m: usize, offset_mp: usize) -> Self {
        IsoTerm {
            faces: grid_faces(rows, cols),
            reference: RefSide::Variable(offset_m),
            offset_mp,
        }
    }

    pub fn faces(&self) -> &[[usize; 4]] {
        &self.faces
    }
}

impl Term for IsoTerm {
    fn name(&self) -> &str {
        "iso"
    }

    fn eval(&self, x: &[f64], out: &mut Rows) {
        // A residuals-only buffer needs no Jacobian entries.
        let jac = !out.no_jacobian;
        let mut e = FaceRows::new();
        for (fi, f) in self.faces.iter().enumerate() {
            let o = self.offset_mp;
            let a = pt(x, o, f[0]) - pt(x, o, f[2]);
            let b = pt(x, o, f[1]) - pt(x, o, f[3]);
            let qp = invariants(&a, &b);
            e.clear();
            let q = match &self.reference {
                RefSide::Fixed(q) => q[fi],
                RefSide::Variable(om) => {
                    let am = pt(x, *om, f[0]) - pt(x, *om, f[2]);
                    let bm = pt(x, *om, f[1]) - pt(x, *om, f[3]);
                    if jac {
                        side_entries(f, *om, &am, &bm, 1.0, &mut e);
                    }
                    invariants(&am, &bm)
                }
            };
            if jac {
                side_entries(f, o, &a, &b, -1.0, &mut e);
            }
            for k in 0..3 {
                out.push(q[k] - qp[k], e.row(k));
            }
        }
    }
}

/// `E_iso^κ` of §4: `κ²·q(M) − q(M')` with `κ²` the variable `x[kappa2_var]`.
#[derive(Clone, Debug)]
pub struct IsoScaleTerm {
    faces: Vec<[usize; 4]>,
    reference: Vec<[f64; 3]>,
    offset: usize,
    kappa2_var: usize,
}

impl IsoScaleTerm {
    /// `M` fixed (`reference`), `M'` at `offset`, `κ²` at `kappa2_var`.
    pub fn new(reference: &Grid, offset: usize, kappa2_var: usize) -> Self {
        let faces = reference.faces();
        let p = &reference.pts;
        let q = faces
            .iter()
            .map(|f| invariants(&(p[f[0]] - p[f[2]]), &(p[f[1]] - p[f[3]])))
            .collect();
        IsoScaleTerm {
            faces,
            reference: q,
            offset,
            kappa2_var,
        }
    }
}

impl Term for IsoScaleTerm {
    fn name(&self) -> &str {
        "iso_scale"
    }

    fn eval(&self, x: &[f64], out: &mut Rows) {
        let k2 = x[self.kappa2_var];
        let jac = !out.no_jacobian;
        let mut e = FaceRows::new();
        for (f, q) in self.faces.iter().zip(&self.reference) {
            let o = self.offset;
            let a = pt(x, o, f[0]) - pt(x, o, f[2]);
            let b = pt(x, o, f[1]) - pt(x, o, f[3]);
            let qp = invariants(&a, &b);
            e.clear();
            if jac {
                side_entries(f, o, &a, &b, -1.0, &mut e);
            }
            for k in 0..3 {
                if jac {
                    e.push(k, (self.kappa2_var, q[k]));
                }
                out.push(k2 * q[k] - qp[k], e.row(k));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lsq::jacobian_fd_error;

    fn wavy(rows: usize, cols: usize, s: f64) -> Grid {
        Grid::from_fn(rows, cols, (0.0, 1.0), (0.0, 1.2), |u, v| {
            Vec3::new(u + s * v * v, v, s * (3.0 * u).sin() * (2.0 * v).cos())
        })
    }

    #[test]
    fn jacobian_to_reference() {
        let m = wavy(4, 5, 0.2);
        let mp = wavy(4, 5, 0.5);
        let t = IsoTerm::to_reference(&m, 0);
        assert!(jacobian_fd_error(&t, &mp.to_flat(), 1e-6) < 1e-8);
        let mut r = Rows::new();
        t.eval(&m.to_flat(), &mut r);
        assert_eq!(r.len(), 3 * 12);
        assert!(r.energy_from(0) < 1e-28);
    }

    #[test]
    fn jacobian_between() {
        let m = wavy(3, 4, 0.2);
        let mp = wavy(3, 4, 0.6);
        let mut x = m.to_flat();
        x.extend(mp.to_flat());
        let t = IsoTerm::between(3, 4, 0, 3 * 12);
        assert!(jacobian_fd_error(&t, &x, 1e-6) < 1e-8);
    }

    #[test]
    fn jacobian_scale() {
        let m = wavy(3, 4, 0.2);
        let mut x = wavy(3, 4, 0.4).to_flat();
        x.push(0.7);
        let t = IsoScaleTerm::new(&m, 0, 36);
        assert!(jacobian_fd_error(&t, &x, 1e-6) < 1e-8);
        // A scaled copy has zero residual at κ² = scale².
        let mut y = m.map(|p| p * 0.5).to_flat();
        y.push(0.25);
        let mut r = Rows::new();
        t.eval(&y, &mut r);
        assert!(r.energy_from(0) < 1e-28);
    }
}
