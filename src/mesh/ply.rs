//! PLY files: design surfaces in, and pictures of the analysis out (the
//! paper's Fig. 1: panels coloured by Gaussian curvature or by mold kind).
//!
//! Reading ([`read_ply`]) — in: an ASCII or binary (little- or big-endian)
//! PLY; out: a [`SurfaceFile`] with a [`PolyMesh`] of its `vertex` (`x`, `y`,
//! `z`, optional `u`/`v`, `s`/`t` or `texture_u`/`texture_v`) and `face`
//! (`vertex_indices` or `vertex_index` lists of any length, optional
//! per-corner `texcoord` lists) elements; other properties and elements are
//! skipped. Coincident vertices are welded by exact position as the OBJ
//! reader does ([`crate::mesh::io`]). Every count the header announces is
//! checked against the bytes that follow before anything is allocated, so
//! a hostile header cannot exhaust memory or make the reader spin.
//!
//! Writing — in: vertices, polygon faces, one RGB colour per vertex. Out: a
//! binary little-endian PLY (`float` x, y, z; `uchar` red, green, blue;
//! faces as `list uchar int`), readable by MeshLab, Blender and ParaView.
//! Also the blue–white–red diverging colour map for signed quantities such
//! as K.

use crate::mesh::io::{
    check_polygon, coordinate_problem, position_key, read_bytes, uv_per_vertex, write_atomic,
    SurfaceFile,
};
use crate::mesh::{Grid, PolyMesh};
use crate::{Error, Result, Vec3};
use std::collections::HashMap;
use std::path::Path;

/// A scalar type of a PLY property.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(name: &str) -> Option<Scalar> {
        Some(match name {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }

    fn integral(self) -> bool {
        !matches!(self, Scalar::F32 | Scalar::F64)
    }
}

#[derive(Clone, Debug)]
enum Property {
    Scalar(Scalar, String),
    /// count type, item type, name
    List(Scalar, Scalar, String),
}

impl Property {
    fn name(&self) -> &str {
        match self {
            Property::Scalar(_, n) | Property::List(_, _, n) => n,
        }
    }
}

#[derive(Clone, Debug)]
struct Element {
    name: String,
    count: u64,
    properties: Vec<Property>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Encoding {
    Ascii,
    Little,
    Big,
}

/// The body after the header, read value by value.
struct Body<'a> {
    bytes: &'a [u8],
    at: usize,
    encoding: Encoding,
}

impl Body<'_> {
    fn remaining(&self) -> usize {
        self.bytes.len() - self.at
    }

    /// The next value as f64 (integers exactly), or None at the end of the
    /// data or on a word that is not a number of that type.
    fn value(&mut self, t: Scalar) -> Option<f64> {
        match self.encoding {
            Encoding::Ascii => {
                while self.at < self.bytes.len() && self.bytes[self.at].is_ascii_whitespace() {
                    self.at += 1;
                }
                let start = self.at;
                while self.at < self.bytes.len() && !self.bytes[self.at].is_ascii_whitespace() {
                    self.at += 1;
                }
                let word = std::str::from_utf8(&self.bytes[start..self.at]).ok()?;
                if word.is_empty() {
                    return None;
                }
                if t.integral() {
                    word.parse::<i64>().ok().map(|i| i as f64)
                } else {
                    word.parse::<f64>().ok()
                }
            }
            Encoding::Little | Encoding::Big => {
                let n = t.size();
                let raw = self.bytes.get(self.at..self.at + n)?;
                self.at += n;
                let mut b = [0u8; 8];
                b[..n].copy_from_slice(raw);
                if self.encoding == Encoding::Big {
                    b[..n].reverse();
                }
                Some(match t {
                    Scalar::I8 => b[0] as i8 as f64,
                    Scalar::U8 => b[0] as f64,
                    Scalar::I16 => i16::from_le_bytes([b[0], b[1]]) as f64,
                    Scalar::U16 => u16::from_le_bytes([b[0], b[1]]) as f64,
                    Scalar::I32 => i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
                    Scalar::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
                    Scalar::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
                    Scalar::F64 => f64::from_le_bytes(b),
                })
            }
        }
    }
}

/// The largest header a PLY file may have (comments included).
const MAX_HEADER_BYTES: usize = 1 << 20;

/// Read a PLY design surface (see the module doc). Refuses bad input with
/// [`Error::Input`] naming the file, the element (vertex or face number,
/// 1-based) and what to fix.
pub fn read_ply(path: &Path) -> Result<SurfaceFile> {
    let bytes = read_bytes(path, "PLY")?;
    let err = |msg: String| Error::input(path, msg);
    let export = "export the surface again as PLY (ASCII or binary)";
    if !(bytes.starts_with(b"ply\n") || bytes.starts_with(b"ply\r\n")) {
        return Err(err(format!(
            "not a PLY file: it does not start with the line `ply`; {export}"
        )));
    }
    // the header: text lines up to `end_header`
    let head = &bytes[..bytes.len().min(MAX_HEADER_BYTES)];
    let Some(end) = head
        .windows(11)
        .position(|w| w == b"end_header\n")
        .map(|p| p + 11)
        .or_else(|| {
            head.windows(12)
                .position(|w| w == b"end_header\r\n")
                .map(|p| p + 12)
        })
    else {
        return Err(err(format!(
            "the PLY header has no `end_header` line within its first {} bytes; the file is truncated or not PLY; {export}",
            head.len()
        )));
    };
    let header = String::from_utf8_lossy(&bytes[..end]);
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    for (ln0, line) in header.lines().enumerate().skip(1) {
        let ln = ln0 + 1;
        let words: Vec<&str> = line.split_whitespace().collect();
        let bad = || {
            err(format!(
                "header line {ln} cannot be read: `{}`; {export}",
                line.trim()
            ))
        };
        match words.first().copied() {
            None | Some("comment") | Some("obj_info") | Some("end_header") => {}
            Some("format") => {
                encoding = Some(match words.get(1).copied() {
                    Some("ascii") => Encoding::Ascii,
                    Some("binary_little_endian") => Encoding::Little,
                    Some("binary_big_endian") => Encoding::Big,
                    _ => return Err(bad()),
                });
            }
            Some("element") => {
                let (Some(name), Some(count), None) = (words.get(1), words.get(2), words.get(3))
                else {
                    return Err(bad());
                };
                let count: u64 = count.parse().map_err(|_| bad())?;
                elements.push(Element {
                    name: name.to_string(),
                    count,
                    properties: Vec::new(),
                });
            }
            Some("property") => {
                let Some(e) = elements.last_mut() else {
                    return Err(bad());
                };
                let p = match words[1..] {
                    ["list", c, t, name] => Property::List(
                        Scalar::parse(c).filter(|c| c.integral()).ok_or_else(bad)?,
                        Scalar::parse(t).ok_or_else(bad)?,
                        name.to_string(),
                    ),
                    [t, name] => {
                        Property::Scalar(Scalar::parse(t).ok_or_else(bad)?, name.to_string())
                    }
                    _ => return Err(bad()),
                };
                e.properties.push(p);
            }
            Some(_) => return Err(bad()),
        }
    }
    let Some(encoding) = encoding else {
        return Err(err(format!(
            "the PLY header has no `format` line; {export}"
        )));
    };
    let format = match encoding {
        Encoding::Ascii => "PLY (ASCII)",
        Encoding::Little => "PLY (binary, little-endian)",
        Encoding::Big => "PLY (binary, big-endian)",
    };
    let Some(ve) = elements.iter().position(|e| e.name == "vertex") else {
        return Err(err(format!(
            "the PLY file has no `vertex` element; {export}"
        )));
    };
    let Some(fe) = elements.iter().position(|e| e.name == "face") else {
        return Err(err(
            "the PLY file has no `face` element (points only?); export the surface as a mesh, not as a point cloud".into(),
        ));
    };
    let prop = |e: usize, name: &str| elements[e].properties.iter().position(|p| p.name() == name);
    let mut xyz = [0usize; 3];
    for (k, axis) in ["x", "y", "z"].into_iter().enumerate() {
        xyz[k] = match prop(ve, axis) {
            Some(i) if matches!(elements[ve].properties[i], Property::Scalar(..)) => i,
            _ => {
                return Err(err(format!(
                    "the PLY vertex element has no scalar property `{axis}`; {export}"
                )))
            }
        };
    }
    let vertex_uv = [
        ("u", "v"),
        ("s", "t"),
        ("texture_u", "texture_v"),
        ("texture_s", "texture_t"),
    ]
    .into_iter()
    .find_map(|(a, b)| Some([prop(ve, a)?, prop(ve, b)?]))
    .filter(|ab| {
        ab.iter()
            .all(|&i| matches!(elements[ve].properties[i], Property::Scalar(..)))
    });
    let Some(fi) = prop(fe, "vertex_indices").or_else(|| prop(fe, "vertex_index")) else {
        return Err(err(format!(
            "the PLY face element has no `vertex_indices` list; {export}"
        )));
    };
    if !matches!(elements[fe].properties[fi], Property::List(_, t, _) if t.integral()) {
        return Err(err(format!(
            "the PLY face property `{}` is not a list of integers; {export}",
            elements[fe].properties[fi].name()
        )));
    }
    let face_tc =
        prop(fe, "texcoord").filter(|&i| matches!(elements[fe].properties[i], Property::List(..)));

    let mut body = Body {
        bytes: &bytes,
        at: end,
        encoding,
    };
    let mut vertices: Vec<Vec3> = Vec::new();
    let mut vuv: Vec<[f64; 2]> = Vec::new();
    let mut faces: Vec<Vec<usize>> = Vec::new();
    let mut corner_tc: Vec<Option<Vec<[f64; 2]>>> = Vec::new();
    let mut read_vertices = false;
    for (ei, e) in elements.iter().enumerate() {
        if read_vertices && !faces.is_empty() && ei > fe.max(ve) {
            break; // nothing after the vertices and faces is needed
        }
        if e.count == 0 || e.properties.is_empty() {
            continue;
        }
        // every instance takes at least this many bytes: check the count
        // against the rest of the file before allocating or looping
        let least = match encoding {
            Encoding::Ascii => 2 * e.properties.len() as u128 - 1,
            _ => e
                .properties
                .iter()
                .map(|p| match p {
                    Property::Scalar(t, _) | Property::List(t, _, _) => t.size() as u128,
                })
                .sum(),
        };
        let room = body.remaining() as u128;
        if e.count as u128 * least > room + 1 {
            return Err(err(format!(
                "the PLY header announces {} `{}` elements, but the {room} bytes after the header cannot hold them; \
                 the file is truncated or its header is wrong; {export}",
                e.count, e.name
            )));
        }
        let n = e.count as usize;
        let what = match e.name.as_str() {
            "vertex" => "vertex",
            "face" => "face",
            _ => "element",
        };
        let truncated = |k: usize| {
            err(format!(
                "the data ends or cannot be read in {what} {} of {n} (`{}` element): the file is truncated or damaged; {export}",
                k + 1,
                e.name
            ))
        };
        if ei == ve {
            vertices.reserve_exact(n);
            if vertex_uv.is_some() {
                vuv.reserve_exact(n);
            }
        }
        if ei == fe {
            faces.reserve_exact(n);
        }
        let mut scalars = vec![0.0f64; e.properties.len()];
        for k in 0..n {
            let mut face: Vec<usize> = Vec::new();
            let mut tc: Option<Vec<f64>> = None;
            for (pi, p) in e.properties.iter().enumerate() {
                match p {
                    Property::Scalar(t, _) => {
                        scalars[pi] = body.value(*t).ok_or_else(|| truncated(k))?;
                    }
                    Property::List(ct, it, _) => {
                        let c = body.value(*ct).ok_or_else(|| truncated(k))?;
                        if c < 0.0 || c as u128 > body.remaining() as u128 {
                            return Err(truncated(k));
                        }
                        let c = c as usize;
                        let keep_face = ei == fe && pi == fi;
                        let keep_tc = ei == fe && Some(pi) == face_tc;
                        if keep_tc {
                            tc = Some(Vec::with_capacity(c.min(64)));
                        }
                        for _ in 0..c {
                            let x = body.value(*it).ok_or_else(|| truncated(k))?;
                            if keep_face {
                                if !(x >= 0.0 && x < u32::MAX as f64) {
                                    return Err(err(format!(
                                        "face {} refers to vertex index {x} (PLY indices are 0-based); the file is damaged; {export}",
                                        k + 1
                                    )));
                                }
                                face.push(x as usize);
                            } else if let Some(tc) = tc.as_mut().filter(|_| keep_tc) {
                                tc.push(x);
                            }
                        }
                    }
                }
            }
            if ei == ve {
                let c = [scalars[xyz[0]], scalars[xyz[1]], scalars[xyz[2]]];
                if let Some(what) = coordinate_problem(&c) {
                    return Err(err(format!(
                        "vertex {} has {what}, or remove this vertex",
                        k + 1
                    )));
                }
                vertices.push(Vec3::new(c[0], c[1], c[2]));
                if let Some([a, b]) = vertex_uv {
                    vuv.push([scalars[a], scalars[b]]);
                }
            } else if ei == fe {
                if face.len() < 3 {
                    return Err(err(format!(
                        "face {} has {} corner{}; a face needs at least 3 vertices — remove it or repair the export",
                        k + 1,
                        face.len(),
                        if face.len() == 1 { "" } else { "s" }
                    )));
                }
                let tc = tc
                    .filter(|t| t.len() == 2 * face.len() && t.iter().all(|x| x.is_finite()))
                    .map(|t| t.chunks(2).map(|c| [c[0], c[1]]).collect());
                corner_tc.push(tc);
                faces.push(face);
            }
        }
        if ei == ve {
            read_vertices = true;
        }
    }
    if faces.is_empty() {
        return Err(err(format!(
            "the PLY file has {} vertices but no faces; export the surface as a mesh, not as a point cloud",
            vertices.len()
        )));
    }
    for (f, face) in faces.iter().enumerate() {
        if let Some(&v) = face.iter().find(|&&v| v >= vertices.len()) {
            return Err(err(format!(
                "face {} refers to vertex index {v}, but the file has {} vertices (indices 0..{}); \
                 the file is truncated or its indices are wrong",
                f + 1,
                vertices.len(),
                vertices.len().saturating_sub(1)
            )));
        }
    }
    if let Some(t) = vuv
        .iter()
        .position(|t| !(t[0].is_finite() && t[1].is_finite()))
    {
        return Err(err(format!(
            "vertex {} has a non-finite texture coordinate ({}, {}); repair it or export without texture coordinates",
            t + 1,
            vuv[t][0],
            vuv[t][1]
        )));
    }
    // weld: each index to the first vertex at that position
    let mut first_at: HashMap<[u64; 3], usize> = HashMap::with_capacity(vertices.len());
    let rep: Vec<usize> = vertices
        .iter()
        .enumerate()
        .map(|(k, p)| *first_at.entry(position_key(p)).or_insert(k))
        .collect();
    let file_faces = faces.clone();
    for face in &mut faces {
        for v in face.iter_mut() {
            *v = rep[*v];
        }
    }
    for (f, face) in faces.iter().enumerate() {
        check_polygon(&vertices, face).map_err(|what| {
            err(format!(
                "face {} is degenerate: {what}; remove or repair it (e.g. merge its collapsed edge) in the modelling tool",
                f + 1
            ))
        })?;
    }
    let any_tc = corner_tc.iter().any(Option::is_some);
    let (uv, status) = if any_tc {
        uv_per_vertex(&rep, &faces, true, |f, k| {
            corner_tc[f].as_ref().map(|t| t[k])
        })
    } else {
        uv_per_vertex(&rep, &faces, !vuv.is_empty(), |f, k| {
            Some(vuv[file_faces[f][k]])
        })
    };
    Ok(SurfaceFile {
        mesh: PolyMesh {
            vertices,
            groups: vec![("default".into(), (0..faces.len()).collect())],
            faces,
            uv,
        },
        format: format.into(),
        uv: status,
    })
}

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
