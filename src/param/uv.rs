//! The `uv` parametrization: the mesh's own texture coordinates, normalized
//! to the unit square (`docs/design.md`, "The pipeline").
//!
//! In: `(u, v)` per vertex (an OBJ's `vt`; Rhino writes a NURBS surface's
//! parameters there) and the triangles. Out: the coordinates scaled so that
//! their bounding box is `[0,1]²`, or a message naming `file` when they are
//! no parametrization of the square: a triangle folded over (signed area of
//! the other sign than the rest, or zero), or triangles that do not fill
//! their bounding box (a trimmed or seamed texture). Coordinates that wind
//! clockwise (mirrored with respect to the faces) are transposed, which keeps
//! `(0,0)` and makes `S_u × S_v` follow the faces' normals.

use std::path::Path;

use crate::param::harmonic::signed_area2;
use crate::{Error, Result};

/// Normalized texture coordinates (see the module docs).
pub fn uv_param(uv: &[[f64; 2]], tris: &[[usize; 3]], file: &Path) -> Result<Vec<[f64; 2]>> {
    let suggest = "set layout.param = \"harmonic\" to map the surface onto the square instead";
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for t in tris {
        for &v in t {
            for d in 0..2 {
                lo[d] = lo[d].min(uv[v][d]);
                hi[d] = hi[d].max(uv[v][d]);
            }
        }
    }
    let span = [hi[0] - lo[0], hi[1] - lo[1]];
    if !(span[0] > 0.0 && span[1] > 0.0 && span[0].is_finite() && span[1].is_finite()) {
        return Err(Error::input(
            file,
            format!("the texture coordinates (vt) span no area; {suggest}"),
        ));
    }
    let mut out: Vec<[f64; 2]> = uv
        .iter()
        .map(|p| [(p[0] - lo[0]) / span[0], (p[1] - lo[1]) / span[1]])
        .collect();
    let areas: Vec<f64> = tris.iter().map(|t| signed_area2(&out, t)).collect();
    let pos = areas.iter().filter(|&&a| a > 0.0).count();
    let sign = if 2 * pos >= areas.len() { 1.0 } else { -1.0 };
    if let Some(k) = areas.iter().position(|&a| !(a * sign > 0.0)) {
        let t = tris[k];
        return Err(Error::input(
            file,
            format!(
                "the texture coordinates (vt) fold over: the triangle of vertices {}, {}, {} is {} in (u, v) \
                 ({} of {} triangles wind the other way); they are no one-to-one map of the surface; {suggest}",
                t[0] + 1,
                t[1] + 1,
                t[2] + 1,
                if areas[k] == 0.0 { "degenerate" } else { "flipped" },
                if sign > 0.0 { areas.len() - pos } else { pos },
                areas.len()
            ),
        ));
    }
    let covered: f64 = areas.iter().map(|a| 0.5 * a.abs()).sum();
    if (covered - 1.0).abs() > 1e-3 {
        return Err(Error::input(
            file,
            format!(
                "the texture coordinates (vt) cover {:.1}% of their bounding rectangle; grid mode cuts that \
                 rectangle into panels, so it must be covered once (a trimmed surface or a texture atlas is not); {suggest}",
                100.0 * covered
            ),
        ));
    }
    if sign < 0.0 {
        for p in &mut out {
            p.swap(0, 1);
        }
    }
    Ok(out)
}
