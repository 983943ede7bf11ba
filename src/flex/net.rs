//! Step 3b of flexible planar-quad meshes (paper §5.2.1, Fig. 11;
//! `docs/flex.md`): the net M on Φ and M′ on Φ′ at the same parameters,
//! following the two families of conjugate directions.
//!
//! In: Φ and Φ′ (one grid, two states), the two families per vertex in the
//! parameter plane `[du, dv]` (`u = i/(rows−1)`, `v = j/(cols−1)`; as
//! `crate::flex::smooth` makes them), and the number of quads wanted along
//! the net's longer side. Out: a [`ConjugateNet`].
//!
//! - **Input already aligned** — at every vertex one family within 0.01°
//!   (3-D angle) of `x_u` and the other of `x_v`, the same way round
//!   everywhere: the net *is* the input grid, `m = phi` and `m2 = phi2`
//!   exactly (so a rotational grid stays exactly rotational), subsampled by
//!   the largest integer stride that keeps at least `quads` quads along the
//!   longer side (rows and columns `0, s, 2s, …`: the last is kept only if
//!   it lands on the stride). `from_input = true`.
//! - **Otherwise** (docs/flex.md, step 3): `t₁` and `t₂` by
//!   [`direction_coord`] (`ε = 1e-3`) on Φ's triangles, the level sets of
//!   `t_k` following family `k`; the net by [`coord_grid`] at square steps
//!   of `(t₁, t₂)` with `quads` quads along the longer side of the
//!   inscribed rectangle; Φ and Φ′ evaluated at each node's `(u, v)`
//!   through their splines ([`GridSurface`]), so the nodes of `m` and `m2`
//!   are exact spline points at the same parameters. Columns of the net
//!   are level sets of `t₁`, so its edges `(i, j)–(i+1, j)` follow family 1
//!   and `(i, j)–(i, j+1)` family 2. `t₂` is negated if need be so that the
//!   net's face normals `(v2−v0)×(v3−v1)` are on Φ's side (`coord_grid`'s
//!   orientation rule).
//!
//! Normals are unit `x_u × x_v` of each spline at the nodes' parameters,
//! oriented like the grid's own.
//!
//! Refusals (`Error::Input` naming `file`): grids of other sizes or
//! non-finite points, families of the wrong length or that vanish
//! (`du x_u + dv x_v = 0`), a flipped or degenerate `(t₁, t₂)` image
//! (families parallel somewhere, or a fold), a net of fewer than 2 × 2
//! quads.

use std::path::Path;

use crate::flex::smooth::consistent_signs;
use crate::mesh::layout::GridSurface;
use crate::mesh::{Grid, ParamSurface};
use crate::param::coord_grid::CoordImage;
use crate::param::direction_coords::direction_coord;
use crate::param::harmonic::signed_area2;
use crate::{Error, Result, Vec3};

/// The net on both surfaces (module docs).
#[derive(Clone, Debug)]
pub struct ConjugateNet {
    /// The net on Φ.
    pub m: Grid,
    /// The net on Φ′, node for node at the same parameters.
    pub m2: Grid,
    /// `(u, v)` per node, row-major.
    pub params: Vec<[f64; 2]>,
    /// Unit normals of Φ and of Φ′ at the nodes, oriented as `x_u × x_v`.
    pub normals: Vec<Vec3>,
    pub normals2: Vec<Vec3>,
    /// True when the net is the input grid (or a subsampling of it).
    pub from_input: bool,
}

/// Largest angle (radians) between a family and a grid axis for the input
/// to count as aligned: 0.01°.
const ALIGNED: f64 = 0.01 * std::f64::consts::PI / 180.0;

/// `ε` of [`direction_coord`] (docs/flex.md, step 3).
const EPS: f64 = 1e-3;

/// The conjugate net of `phi` and `phi2` along `families` with `quads`
/// quads along the longer side (module docs); messages name `file`.
pub fn conjugate_net(
    phi: &Grid,
    phi2: &Grid,
    families: [&[[f64; 2]]; 2],
    quads: usize,
    file: &Path,
) -> Result<ConjugateNet> {
    let n = phi.pts.len();
    let (r, c) = (phi.rows, phi.cols);
    if r < 2 || c < 2 || n != r * c {
        return Err(Error::input(
            file,
            format!(
                "a grid of {r} × {c} vertices holding {n} points; give a grid of at least 2 × 2"
            ),
        ));
    }
    if (phi2.rows, phi2.cols) != (r, c) || phi2.pts.len() != n {
        return Err(Error::input(
            file,
            format!(
                "the two states are grids of {r} × {c} and {} × {} vertices; give the same grid \
                 in both states",
                phi2.rows, phi2.cols
            ),
        ));
    }
    if phi
        .pts
        .iter()
        .chain(&phi2.pts)
        .any(|p| !p.iter().all(|x| x.is_finite()))
    {
        return Err(Error::input(
            file,
            "non-finite vertex coordinates; fix the export",
        ));
    }
    if let Some(k) = (0..2).find(|&k| families[k].len() != n) {
        return Err(Error::input(
            file,
            format!(
                "family {} has {} directions for a grid of {n} vertices; give one per vertex",
                k + 1,
                families[k].len()
            ),
        ));
    }
    if quads < 2 {
        return Err(Error::input(
            file,
            format!("a net of {quads} quads along its longer side: ask for at least 2"),
        ));
    }
    let surf = GridSurface::new(phi.clone());
    let surf2 = GridSurface::new(phi2.clone());
    let uv_of = |i: usize, j: usize| [i as f64 / (r - 1) as f64, j as f64 / (c - 1) as f64];
    // spline tangents at the vertices
    let tan: Vec<[Vec3; 2]> = (0..n)
        .map(|k| {
            let [u, v] = uv_of(k / c, k % c);
            let d = surf.eval_derivatives(u, v);
            [d[1], d[2]]
        })
        .collect();

    // 3-D directions; a family that vanishes is refused
    let mut angle = [[0.0f64; 2]; 2]; // largest angle of family k to axis a
    for (k, fam) in families.iter().enumerate() {
        for (v, d) in fam.iter().enumerate() {
            let x = d[0] * tan[v][0] + d[1] * tan[v][1];
            let scale = d[0].abs() * tan[v][0].norm() + d[1].abs() * tan[v][1].norm();
            if !(x.norm() > 1e-12 * scale && x.norm().is_finite()) {
                return Err(Error::input(
                    file,
                    format!(
                        "family {} vanishes at vertex (row {}, column {}) (direction [{}, {}]); \
                         give a nonzero finite direction at every vertex",
                        k + 1,
                        v / c + 1,
                        v % c + 1,
                        d[0],
                        d[1]
                    ),
                ));
            }
            for a in 0..2 {
                let t = tan[v][a];
                let ang = x.cross(&t).norm().atan2(x.dot(&t).abs());
                angle[k][a] = angle[k][a].max(ang);
            }
        }
    }
    let along_uv = angle[0][0] <= ALIGNED && angle[1][1] <= ALIGNED;
    let along_vu = angle[0][1] <= ALIGNED && angle[1][0] <= ALIGNED;
    if along_uv || along_vu {
        return subsampled(phi, phi2, &surf, &surf2, quads, file);
    }

    // the general case: coordinates along the families
    let tris = phi.triangles();
    let mut t = [Vec::new(), Vec::new()];
    for k in 0..2 {
        let signed = consistent_signs(phi, families[k], file)?;
        let dirs: Vec<Vec3> = signed
            .iter()
            .zip(&tan)
            .map(|(d, t)| d[0] * t[0] + d[1] * t[1])
            .collect();
        t[k] = direction_coord(&phi.pts, &tris, &dirs, EPS, file)?;
    }
    let mut coords: Vec<[f64; 2]> = t[0].iter().zip(&t[1]).map(|(&a, &b)| [a, b]).collect();
    // negatively oriented about Φ's normal (module docs)
    let total: f64 = tris.iter().map(|tr| signed_area2(&coords, tr)).sum();
    if total > 0.0 {
        coords.iter_mut().for_each(|x| x[1] = -x[1]);
    }
    let bad: Vec<usize> = (0..tris.len())
        .filter(|&k| {
            let a = signed_area2(&coords, &tris[k]);
            a >= 0.0 || a.is_nan()
        })
        .collect();
    if let Some(&k) = bad.first() {
        return Err(Error::input(
            file,
            format!(
                "the coordinates along the two families fold over: {} of {} triangles have a \
                 flipped or degenerate image (first: vertices {}, {}, {}); the families are \
                 parallel there or turn too fast; smooth them more, or use a piece where they \
                 stay apart",
                bad.len(),
                tris.len(),
                tris[k][0] + 1,
                tris[k][1] + 1,
                tris[k][2] + 1
            ),
        ));
    }
    let image = CoordImage::new(phi, &tris, &coords, file)?;
    let [ea, eb] = image.extent();
    let cg = image.grid(if ea >= eb { [0, quads] } else { [quads, 0] })?;
    if cg.rows < 3 || cg.cols < 3 {
        return Err(too_small(cg.rows, cg.cols, file));
    }
    let params: Vec<[f64; 2]> = cg
        .params
        .iter()
        .map(|p| {
            [
                (p[0] / (r - 1) as f64).clamp(0.0, 1.0),
                (p[1] / (c - 1) as f64).clamp(0.0, 1.0),
            ]
        })
        .collect();
    let m = Grid {
        rows: cg.rows,
        cols: cg.cols,
        pts: params.iter().map(|p| surf.eval(p[0], p[1])).collect(),
    };
    let m2 = Grid {
        rows: cg.rows,
        cols: cg.cols,
        pts: params.iter().map(|p| surf2.eval(p[0], p[1])).collect(),
    };
    Ok(ConjugateNet {
        normals: normals_at(&surf, &params, file)?,
        normals2: normals_at(&surf2, &params, file)?,
        m,
        m2,
        params,
        from_input: false,
    })
}

/// The input grids themselves, every `s`-th row and column (module docs).
fn subsampled(
    phi: &Grid,
    phi2: &Grid,
    surf: &GridSurface,
    surf2: &GridSurface,
    quads: usize,
    file: &Path,
) -> Result<ConjugateNet> {
    let (r, c) = (phi.rows, phi.cols);
    let longer = (r - 1).max(c - 1);
    let s = (longer / quads).max(1);
    let ri: Vec<usize> = (0..r).step_by(s).collect();
    let ci: Vec<usize> = (0..c).step_by(s).collect();
    if ri.len() < 3 || ci.len() < 3 {
        return Err(too_small(ri.len(), ci.len(), file));
    }
    let pick = |g: &Grid| Grid {
        rows: ri.len(),
        cols: ci.len(),
        pts: ri
            .iter()
            .flat_map(|&i| ci.iter().map(move |&j| g.at(i, j)))
            .collect(),
    };
    let params: Vec<[f64; 2]> = ri
        .iter()
        .flat_map(|&i| {
            ci.iter()
                .map(move |&j| [i as f64 / (r - 1) as f64, j as f64 / (c - 1) as f64])
        })
        .collect();
    Ok(ConjugateNet {
        m: pick(phi),
        m2: pick(phi2),
        normals: normals_at(surf, &params, file)?,
        normals2: normals_at(surf2, &params, file)?,
        params,
        from_input: true,
    })
}

/// Unit `x_u × x_v` of `s` at each `(u, v)`.
fn normals_at(s: &GridSurface, params: &[[f64; 2]], file: &Path) -> Result<Vec<Vec3>> {
    params
        .iter()
        .map(|p| {
            let d = s.eval_derivatives(p[0], p[1]);
            let nrm = d[1].cross(&d[2]);
            let l = nrm.norm();
            if l > 0.0 && l.is_finite() {
                Ok(nrm / l)
            } else {
                Err(Error::input(
                    file,
                    format!(
                        "the surface has no normal at (u, v) = ({:.4}, {:.4}) (repeated points or \
                         a crease in the grid); remove duplicate rows or columns",
                        p[0], p[1]
                    ),
                ))
            }
        })
        .collect()
}

fn too_small(rows: usize, cols: usize, file: &Path) -> Error {
    Error::input(
        file,
        format!(
            "the net would have {} × {} quads, fewer than 2 × 2; ask for more quads, or use a \
             larger piece",
            rows.saturating_sub(1),
            cols.saturating_sub(1)
        ),
    )
}
