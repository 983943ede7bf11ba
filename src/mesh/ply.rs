//! PLY output with per-vertex colours, for pictures of the analysis (the
//! paper's Fig. 1: panels coloured by Gaussian curvature or by mold kind).
//!
//! In: vertices, polygon faces, one RGB colour per vertex. Out: a binary
//! little-endian PLY (`float` x, y, z; `uchar` red, green, blue; faces as
//! `list uchar int`), readable by MeshLab, Blender and ParaView. Also the
//! blue–white–red diverging colour map for signed quantities such as K.

use crate::mesh::io::write_atomic;
use crate::mesh::Grid;
use crate::{Error, Result, Vec3};
use std::path::Path;

/// Write a coloured polygon mesh as binary PLY (atomically: no partial file on failure).
pub fn write_ply_colored(
    path: &Path,
    vertices: &[Vec3],
    faces: &[Vec<usize>],
    colors: &[[u8; 3]],
) -> Result<()> {
    if colors.len() != vertices.len() {
        return Err(Error::Numerical(format!(
            "PLY {}: {} colours for {} vertices",
            path.display(),
            colors.len(),
            vertices.len()
        )));
    }
    if let Some(f) = faces
        .iter()
        .find(|f| f.len() > 255 || f.iter().any(|&v| v >= vertices.len()))
    {
        return Err(Error::Numerical(format!(
            "PLY {}: face {f:?} does not fit the {} vertices",
            path.display(),
            vertices.len()
        )));
    }
    write_atomic(path, |w| {
        write!(
            w,
            "ply\nformat binary_little_endian 1.0\ncomment written by isopanel\n\
             element vertex {}\nproperty float x\nproperty float y\nproperty float z\n\
             property uchar red\nproperty uchar green\nproperty uchar blue\n\
             element face {}\nproperty list uchar int vertex_indices\nend_header\n",
            vertices.len(),
            faces.len()
        )?;
        let mut buf = Vec::with_capacity(15 * vertices.len() + 17 * faces.len());
        for (p, c) in vertices.iter().zip(colors) {
            for x in [p.x, p.y, p.z] {
                buf.extend_from_slice(&(x as f32).to_le_bytes());
            }
            buf.extend_from_slice(c);
        }
        for f in faces {
            buf.push(f.len() as u8);
            for &v in f {
                buf.extend_from_slice(&(v as i32).to_le_bytes());
            }
        }
        w.write_all(&buf)
    })
}

/// Several grids (e.g. all resampled panels) as one polygon mesh: vertices
/// concatenated in order, quads renumbered.
pub fn grids_to_polygons<'a>(
    grids: impl IntoIterator<Item = &'a Grid>,
) -> (Vec<Vec3>, Vec<Vec<usize>>) {
    let mut vertices = Vec::new();
    let mut faces = Vec::new();
    for g in grids {
        let o = vertices.len();
        vertices.extend_from_slice(&g.pts);
        faces.extend(
            g.faces()
                .into_iter()
                .map(|f| f.iter().map(|v| v + o).collect()),
        );
    }
    (vertices, faces)
}

/// Diverging colour map: `-max_abs` → blue, 0 → white, `+max_abs` → red
/// (ColorBrewer RdBu end colours), clamped beyond. NaN and a non-positive
/// `max_abs` give white.
pub fn colormap_diverging(value: f64, max_abs: f64) -> [u8; 3] {
    const WHITE: [f64; 3] = [247.0, 247.0, 247.0];
    const RED: [f64; 3] = [178.0, 24.0, 43.0];
    const BLUE: [f64; 3] = [33.0, 102.0, 172.0];
    if max_abs.is_nan() || max_abs <= 0.0 || value.is_nan() {
        return WHITE.map(|c| c as u8);
    }
    let t = (value / max_abs).clamp(-1.0, 1.0);
    let end = if t >= 0.0 { RED } else { BLUE };
    let s = t.abs();
    let mut out = [0u8; 3];
    for k in 0..3 {
        out[k] = (WHITE[k] + (end[k] - WHITE[k]) * s).round() as u8;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn diverging_ends_and_middle() {
        assert_eq!(colormap_diverging(0.0, 1.0), [247, 247, 247]);
        assert_eq!(colormap_diverging(1.0, 1.0), [178, 24, 43]);
        assert_eq!(colormap_diverging(-5.0, 1.0), [33, 102, 172]);
        assert_eq!(colormap_diverging(f64::NAN, 1.0), [247, 247, 247]);
        assert_eq!(colormap_diverging(1.0, 0.0), [247, 247, 247]);
        let half = colormap_diverging(0.5, 1.0);
        assert_eq!(half, [213, 136, 145]);
    }

    #[test]
    fn ply_layout() {
        let g = Grid::from_fn(3, 2, (0.0, 1.0), (0.0, 1.0), |u, v| Vec3::new(u, v, 0.0));
        let (v, f) = grids_to_polygons([&g, &g]);
        assert_eq!((v.len(), f.len()), (12, 4));
        assert_eq!(f[2], vec![6, 8, 9, 7]);
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.ply");
        write_ply_colored(&p, &v, &f, &[[1, 2, 3]; 12]).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        let text = String::from_utf8_lossy(&bytes);
        let header_end = text.find("end_header\n").unwrap() + "end_header\n".len();
        assert!(text.starts_with("ply\nformat binary_little_endian 1.0\n"));
        assert_eq!(bytes.len(), header_end + 12 * 15 + 4 * 17);
        // first vertex: (0,0,0) then colour 1,2,3
        assert_eq!(&bytes[header_end + 12..header_end + 15], &[1, 2, 3]);
    }
}
