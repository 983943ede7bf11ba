//! VTK legacy (ASCII) output of a quad grid with per-vertex vector fields,
//! the format ParaView's legacy reader opens (`.vtk`).
//!
//! In: a grid and named vector fields (one vector per vertex). Out: a
//! `POLYDATA` file — the vertices as `POINTS`, the faces as 4-gon
//! `POLYGONS` (the grid's face order and vertex order), and one
//! `VECTORS <name> double` array per field under `POINT_DATA`
//! (then `SCALARS <name> double 1` arrays, [`vtk_polydata_with_scalars`]). Numbers are
//! written in Rust's shortest round-trip form, so values survive exactly.

use crate::mesh::Grid;
use crate::{Error, Result, Vec3};
use std::fmt::Write as _;
use std::path::Path;

/// A legacy-VTK array name: no whitespace, not empty.
fn array_name(name: &str, k: usize) -> String {
    let s: String = name
        .chars()
        .map(|c| if c.is_whitespace() { '_' } else { c })
        .collect();
    if s.is_empty() {
        format!("field{k}")
    } else {
        s
    }
}

/// The file text (see module docs). Panics if a field does not have one
/// vector per vertex.
pub fn vtk_polydata(g: &Grid, title: &str, fields: &[(&str, &[Vec3])]) -> String {
    vtk_polydata_with_scalars(g, title, fields, &[])
}

/// [`vtk_polydata`] with scalar arrays too (`SCALARS <name> double 1`,
/// after the vectors). Panics if an array does not have one value per vertex.
pub fn vtk_polydata_with_scalars(
    g: &Grid,
    title: &str,
    fields: &[(&str, &[Vec3])],
    scalars: &[(&str, &[f64])],
) -> String {
    let n = g.vertex_count();
    let mut s = String::with_capacity(80 * n * (1 + fields.len()));
    // the title line may not contain a newline and is at most 256 characters
    let title: String = title
        .chars()
        .filter(|c| *c != '\n' && *c != '\r')
        .take(255)
        .collect();
    let _ = writeln!(
        s,
        "# vtk DataFile Version 3.0\n{title}\nASCII\nDATASET POLYDATA"
    );
    let _ = writeln!(s, "POINTS {n} double");
    for p in &g.pts {
        let _ = writeln!(s, "{:e} {:e} {:e}", p.x, p.y, p.z);
    }
    let faces = g.faces();
    let _ = writeln!(s, "POLYGONS {} {}", faces.len(), 5 * faces.len());
    for f in &faces {
        let _ = writeln!(s, "4 {} {} {} {}", f[0], f[1], f[2], f[3]);
    }
    if !fields.is_empty() || !scalars.is_empty() {
        let _ = writeln!(s, "POINT_DATA {n}");
    }
    for (k, (name, w)) in fields.iter().enumerate() {
        assert_eq!(w.len(), n, "field `{name}` needs one vector per vertex");
        let _ = writeln!(s, "VECTORS {} double", array_name(name, k));
        for v in w.iter() {
            let _ = writeln!(s, "{:e} {:e} {:e}", v.x, v.y, v.z);
        }
    }
    for (k, (name, w)) in scalars.iter().enumerate() {
        assert_eq!(w.len(), n, "array `{name}` needs one value per vertex");
        let _ = writeln!(
            s,
            "SCALARS {} double 1\nLOOKUP_TABLE default",
            array_name(name, fields.len() + k)
        );
        for x in w.iter() {
            let _ = writeln!(s, "{x:e}");
        }
    }
    s
}

/// Write [`vtk_polydata`] to `path`.
pub fn write_vtk_grid(
    path: &Path,
    g: &Grid,
    title: &str,
    fields: &[(&str, &[Vec3])],
) -> Result<()> {
    std::fs::write(path, vtk_polydata(g, title, fields)).map_err(|source| Error::Output {
        path: path.to_path_buf(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_and_round_trip() {
        let g = Grid::from_fn(3, 4, (0.0, 1.0), (0.0, 2.0), |u, v| {
            Vec3::new(u, v, 0.1 * u * v)
        });
        let a: Vec<Vec3> = g.pts.iter().map(|p| Vec3::new(-p.y, p.x, 1e-17)).collect();
        let b: Vec<Vec3> = g.pts.iter().map(|p| p * 3.0).collect();
        let text = vtk_polydata(&g, "test\ngrid", &[("field a", &a), ("b", &b)]);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "# vtk DataFile Version 3.0");
        assert_eq!(lines[1], "testgrid");
        assert_eq!(lines[3], "DATASET POLYDATA");
        assert_eq!(lines[4], "POINTS 12 double");
        assert_eq!(lines[5 + 12], "POLYGONS 6 30");
        assert_eq!(lines[5 + 12 + 1], "4 0 4 5 1");
        let pd = 5 + 12 + 1 + 6;
        assert_eq!(lines[pd], "POINT_DATA 12");
        assert_eq!(lines[pd + 1], "VECTORS field_a double");
        assert_eq!(lines[pd + 2 + 12], "VECTORS b double");
        assert_eq!(lines.len(), pd + 2 + 12 + 1 + 12);
        // values round-trip exactly
        let parse = |l: &str| -> Vec<f64> { l.split(' ').map(|t| t.parse().unwrap()).collect() };
        for (k, p) in g.pts.iter().enumerate() {
            assert_eq!(parse(lines[5 + k]), vec![p.x, p.y, p.z]);
            assert_eq!(parse(lines[pd + 2 + k]), vec![a[k].x, a[k].y, a[k].z]);
        }
    }
}
