//! Reading design surfaces (OBJ via tobj, STL via stl_io, PLY in
//! [`crate::mesh::ply`]) and writing OBJ grids, with input validation.
//!
//! In: a path. Out: a [`PolyMesh`] (OBJ: polygons, groups and `vt` texture
//! coordinates, connectivity recovered; STL and PLY: one `default` group), a
//! [`TriMesh`] (any mesh triangulated), or a [`Grid`]. [`read_surface`]
//! chooses the reader by extension and says what it found ([`SurfaceFile`]).
//! Every refusal is an [`Error::Input`] naming the file, the element (vertex,
//! face or triangle number, 1-based as in the file, and the line for OBJ) and
//! what to fix: missing, empty or non-OBJ/STL files, no faces, faces of
//! fewer than 3 corners, non-finite coordinates or ones beyond
//! [`MAX_COORDINATE`], degenerate faces (a repeated corner or zero area),
//! face indices out of range.
//!
//! tobj starts a new model at every `g`/`o` and stores vertices per model, so a
//! vertex shared by two groups arrives twice: we weld by exact position, which
//! also joins objects a modeller exported separately.

use crate::mesh::fmt::fmt_sig;
use crate::mesh::{layout, Grid, PolyMesh, TriMesh};
use crate::{Error, Result, Vec3};
use std::collections::HashMap;
use std::io::Write;
use std::path::Path;

pub(crate) fn read_bytes(path: &Path, what: &str) -> Result<Vec<u8>> {
    match std::fs::read(path) {
        Ok(b) => Ok(b),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Err(Error::input(
            path,
            format!("{what} file not found; check the path (paths in a project config are relative to the config file)"),
        )),
        Err(e) => Err(Error::input(path, format!("cannot read the {what} file: {e}"))),
    }
}

/// What a first pass over the OBJ text finds: the vertices with their
/// lines, and the line of every polygon face, so messages can point there.
struct ObjScan {
    vertices: Vec<Vec3>,
    face_lines: Vec<usize>,
    /// Every `vt` record (u, v) in file order.
    texcoords: Vec<[f64; 2]>,
    /// Per face (file order), per corner: the 0-based `vt` index, if given.
    face_vt: Vec<Vec<Option<usize>>>,
}

fn scan_obj(path: &Path, text: &str) -> Result<ObjScan> {
    let mut vertices = Vec::new();
    let mut face_lines = Vec::new();
    let mut texcoords: Vec<[f64; 2]> = Vec::new();
    let mut face_vt: Vec<Vec<Option<usize>>> = Vec::new();
    // a `vt` index that is 0 or refers before the first record (line, face, token)
    let mut bad_vt: Option<(usize, usize, String)> = None;
    // (face number, line, index as written, resolved 0-based index or None)
    let mut out_of_range: Option<(usize, usize, String)> = None;
    let mut faces_seen = 0usize;
    let mut first_content: Option<(usize, String)> = None;
    for (ln0, line) in text.lines().enumerate() {
        let ln = ln0 + 1;
        let mut words = line.split_whitespace();
        let Some(key) = words.next() else { continue };
        if key.starts_with('#') {
            continue;
        }
        if first_content.is_none() {
            first_content = Some((ln, snippet(line)));
        }
        match key {
            "v" => {
                let n = vertices.len() + 1;
                let vals: Vec<&str> = words.collect();
                let bad = || {
                    Error::input(
                        path,
                        format!("line {ln}: vertex {n} cannot be read: `{}`; a vertex is `v x y z` with three numbers", snippet(line)),
                    )
                };
                if vals.len() < 3 {
                    return Err(bad());
                }
                let mut c = [0.0f64; 3];
                for k in 0..3 {
                    c[k] = vals[k].parse().map_err(|_| bad())?;
                }
                if vals.len() == 4 {
                    // homogeneous `w`, as tobj reads it
                    let w: f64 = vals[3].parse().map_err(|_| bad())?;
                    for x in &mut c {
                        *x /= w;
                    }
                }
                if let Some(what) = coordinate_problem(&c) {
                    return Err(Error::input(
                        path,
                        format!("line {ln}: vertex {n} has {what}, or remove this vertex"),
                    ));
                }
                vertices.push(Vec3::new(c[0], c[1], c[2]));
            }
            "vt" => {
                let n = texcoords.len() + 1;
                let vals: Vec<&str> = words.collect();
                let bad = || {
                    Error::input(
                        path,
                        format!("line {ln}: texture coordinate {n} cannot be read: `{}`; it is `vt u v` with two finite numbers", snippet(line)),
                    )
                };
                if vals.is_empty() {
                    return Err(bad());
                }
                let u: f64 = vals[0].parse().map_err(|_| bad())?;
                let v: f64 = match vals.get(1) {
                    Some(t) => t.parse().map_err(|_| bad())?,
                    None => 0.0,
                };
                if !(u.is_finite() && v.is_finite())
                    || u.abs() > MAX_COORDINATE
                    || v.abs() > MAX_COORDINATE
                {
                    return Err(bad());
                }
                texcoords.push([u, v]);
            }
            "f" => {
                let toks: Vec<&str> = words.collect();
                faces_seen += 1;
                if toks.len() < 3 {
                    return Err(Error::input(
                        path,
                        format!(
                            "line {ln}: face {faces_seen} has {} corner{}: `{}`; a face needs at least 3 vertices (`f i j k ...`) — remove the line or repair the export",
                            toks.len(),
                            if toks.len() == 1 { "" } else { "s" },
                            snippet(line)
                        ),
                    ));
                }
                face_lines.push(ln);
                let mut corner_vt = Vec::with_capacity(toks.len());
                for t in &toks {
                    // `v`, `v/vt`, `v/vt/vn` or `v//vn`
                    let vt = t.split('/').nth(1).filter(|s| !s.is_empty());
                    corner_vt.push(match vt.map(str::parse::<i64>) {
                        None => None,
                        Some(Ok(i)) if i > 0 => Some(i as usize - 1),
                        Some(Ok(i)) if i < 0 && texcoords.len() as i64 + i >= 0 => {
                            Some((texcoords.len() as i64 + i) as usize)
                        }
                        Some(_) => {
                            if bad_vt.is_none() {
                                bad_vt = Some((ln, faces_seen, t.to_string()));
                            }
                            None
                        }
                    });
                    let first = t.split('/').next().unwrap_or("");
                    let Ok(i) = first.parse::<i64>() else {
                        return Err(Error::input(
                            path,
                            format!("line {ln}: face {faces_seen} cannot be read: `{t}` is not a vertex index; a face is `f i j k ...` with 1-based vertex numbers"),
                        ));
                    };
                    let resolved = if i > 0 {
                        Some(i - 1)
                    } else if i < 0 {
                        Some(vertices.len() as i64 + i).filter(|&r| r >= 0)
                    } else {
                        None
                    };
                    if out_of_range.is_none() {
                        match resolved {
                            None => {
                                out_of_range = Some((faces_seen, ln, t.to_string()));
                            }
                            // positive indices may refer to vertices defined later: checked below
                            Some(r) if i < 0 && r as usize >= vertices.len() => {
                                out_of_range = Some((faces_seen, ln, t.to_string()));
                            }
                            _ => {}
                        }
                    }
                }
                face_vt.push(corner_vt);
            }
            _ => {}
        }
    }
    if bad_vt.is_none() {
        // positive `vt` indices may refer to records defined later
        'faces: for (f, corners) in face_vt.iter().enumerate() {
            for (k, t) in corners.iter().enumerate() {
                if t.is_some_and(|t| t >= texcoords.len()) {
                    let ln = face_lines[f];
                    let tok = text
                        .lines()
                        .nth(ln - 1)
                        .and_then(|l| l.split_whitespace().nth(k + 1))
                        .unwrap_or("")
                        .to_string();
                    bad_vt = Some((ln, f + 1, tok));
                    break 'faces;
                }
            }
        }
    }
    if let Some((ln, f, t)) = bad_vt {
        return Err(Error::input(
            path,
            format!(
                "line {ln}: face {f} refers to texture coordinate `{t}`, but the file defines texture coordinates (`vt`) 1..{} only; \
                 the file is truncated or its indices are wrong",
                texcoords.len()
            ),
        ));
    }
    if first_content.is_none() {
        return Err(Error::input(
            path,
            "the OBJ file is empty; export the design surface as an OBJ mesh of quads",
        ));
    }
    if vertices.is_empty() && face_lines.is_empty() {
        let (ln, head) = first_content.unwrap_or_default();
        return Err(Error::input(
            path,
            format!("not an OBJ file: no vertex (`v`) or face (`f`) records (line {ln} reads `{head}`); export the design surface as Wavefront OBJ"),
        ));
    }
    if face_lines.is_empty() {
        return Err(Error::input(
            path,
            format!(
                "the OBJ file has {} vertices but no faces (`f` records); export the surface as a mesh, not as points or curves",
                vertices.len()
            ),
        ));
    }
    // Second look at absolute indices, now that the vertex count is known.
    if out_of_range.is_none() {
        let mut k = 0usize;
        'lines: for (ln0, line) in text.lines().enumerate() {
            let mut words = line.split_whitespace();
            if words.next() != Some("f") {
                continue;
            }
            let toks: Vec<&str> = words.collect();
            k += 1;
            for t in toks {
                let i: i64 = t.split('/').next().unwrap_or("").parse().unwrap_or(0);
                if i > vertices.len() as i64 {
                    out_of_range = Some((k, ln0 + 1, t.to_string()));
                    break 'lines;
                }
            }
        }
    }
    if let Some((f, ln, t)) = out_of_range {
        return Err(Error::input(
            path,
            format!(
                "line {ln}: face {f} refers to vertex `{t}`, but the file defines vertices 1..{} only; the file is truncated or its indices are wrong",
                vertices.len()
            ),
        ));
    }
    Ok(ObjScan {
        vertices,
        face_lines,
        texcoords,
        face_vt,
    })
}

/// Largest coordinate magnitude a mesh file may hold (in its own units):
/// far beyond any building in any unit, small enough that squared lengths
/// and products of coordinates stay finite and precise.
pub const MAX_COORDINATE: f64 = 1e12;

/// What makes the coordinates `c` unusable, if anything: a non-finite value,
/// or one beyond [`MAX_COORDINATE`]. Said as the rest of a sentence ending in
/// what to do.
pub(crate) fn coordinate_problem(c: &[f64]) -> Option<String> {
    const AXES: [&str; 3] = ["x", "y", "z"];
    if let Some(k) = c.iter().position(|x| !x.is_finite()) {
        return Some(format!(
            "a non-finite coordinate ({} = {}): every coordinate must be a finite number; repair it in the modelling tool",
            AXES[k], c[k]
        ));
    }
    c.iter().position(|x| x.abs() > MAX_COORDINATE).map(|k| {
        format!(
            "{} = {:e}, beyond ±{MAX_COORDINATE:e}: no surface is that large in any unit; check the export (units, scale)",
            AXES[k], c[k]
        )
    })
}

/// The start of a line, as messages echo it.
fn snippet(line: &str) -> String {
    let t = line.trim();
    let mut s: String = t.chars().take(60).collect();
    if t.chars().count() > 60 {
        s.push('…');
    }
    s
}

pub(crate) fn position_key(p: &Vec3) -> [u64; 3] {
    // +0.0 and -0.0 are the same point
    [p.x + 0.0, p.y + 0.0, p.z + 0.0].map(f64::to_bits)
}

/// What a surface file holds, as [`read_surface`] found it.
#[derive(Clone, Debug, PartialEq)]
pub struct SurfaceFile {
    pub mesh: PolyMesh,
    /// "OBJ", "STL (ASCII)", "STL (binary)", "PLY (ASCII)", "PLY (binary, little-endian)", …
    pub format: String,
    /// Whether `mesh.uv` is set, and why not.
    pub uv: UvStatus,
}

/// What the texture coordinates of a surface file give ([`PolyMesh::uv`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UvStatus {
    /// The file has none.
    Absent,
    /// Every vertex used by a face has exactly one: `uv` is set.
    Complete,
    /// `corners` face corners have none, the first at `vertex` (0-based): `uv` is not set.
    Missing { vertex: usize, corners: usize },
    /// `vertices` vertices carry several different ones (a UV seam), the
    /// first `vertex` (0-based): `uv` is not set.
    Seam { vertex: usize, vertices: usize },
}

impl UvStatus {
    /// One phrase for `check`.
    pub fn describe(&self) -> String {
        match *self {
            UvStatus::Absent => "none".into(),
            UvStatus::Complete => "one (u, v) per vertex".into(),
            UvStatus::Missing { vertex, corners } => format!(
                "incomplete, not used: {corners} face corner{} have none (the first at vertex {})",
                if corners == 1 { "" } else { "s" },
                vertex + 1
            ),
            UvStatus::Seam { vertex, vertices } => format!(
                "not used: {vertices} vertex{} carry several different ones (a UV seam, the first at vertex {}); \
                 a single (u, v) chart of the whole surface is needed",
                if vertices == 1 { "" } else { "es" },
                vertex + 1
            ),
        }
    }
}

/// Texture coordinates per vertex from those per face corner (`corner_uv(face,
/// corner)`), when every vertex used by a face gets exactly one value. A
/// vertex no face uses gets that of the vertex it was welded to
/// (`welded_to[v]`, the first at its position), else (0, 0). `any`: whether
/// the file has any at all.
pub(crate) fn uv_per_vertex(
    welded_to: &[usize],
    faces: &[Vec<usize>],
    any: bool,
    corner_uv: impl Fn(usize, usize) -> Option<[f64; 2]>,
) -> (Option<Vec<[f64; 2]>>, UvStatus) {
    if !any {
        return (None, UvStatus::Absent);
    }
    let vertex_count = welded_to.len();
    let mut uv: Vec<Option<[f64; 2]>> = vec![None; vertex_count];
    let mut seam = vec![false; vertex_count];
    let mut missing: Option<(usize, usize)> = None;
    for (f, face) in faces.iter().enumerate() {
        for (k, &v) in face.iter().enumerate() {
            match corner_uv(f, k) {
                None => {
                    let m = missing.get_or_insert((v, 0));
                    m.1 += 1;
                }
                Some(t) => {
                    // +0.0: -0 and 0 are the same coordinate
                    let t = [t[0] + 0.0, t[1] + 0.0];
                    match uv[v] {
                        None => uv[v] = Some(t),
                        Some(s) if s != t => seam[v] = true,
                        Some(_) => {}
                    }
                }
            }
        }
    }
    if let Some((vertex, corners)) = missing {
        return (None, UvStatus::Missing { vertex, corners });
    }
    if let Some(vertex) = seam.iter().position(|&s| s) {
        let vertices = seam.iter().filter(|&&s| s).count();
        return (None, UvStatus::Seam { vertex, vertices });
    }
    let of = |v: usize| uv[v].or(uv[welded_to[v]]).unwrap_or([0.0, 0.0]);
    (
        Some((0..vertex_count).map(of).collect()),
        UvStatus::Complete,
    )
}

/// Read an OBJ file: polygons (not triangulated), groups, vertices welded by
/// exact position, `vt` texture coordinates when they give one per vertex.
/// Refuses bad input with [`Error::Input`] (see module doc).
pub fn read_obj(path: &Path) -> Result<PolyMesh> {
    read_obj_file(path).map(|f| f.mesh)
}

fn read_obj_file(path: &Path) -> Result<SurfaceFile> {
    let bytes = read_bytes(path, "OBJ")?;
    let text = std::str::from_utf8(&bytes).map_err(|e| {
        Error::input(
            path,
            format!(
                "not a text OBJ file (byte {} is not UTF-8 text); is it a binary file? export the design surface as Wavefront OBJ",
                e.valid_up_to()
            ),
        )
    })?;
    let scan = scan_obj(path, text)?;

    // polygons stay polygons; points and lines are not surface
    let opts = tobj::LoadOptions {
        single_index: false,
        triangulate: false,
        ignore_points: true,
        ignore_lines: true,
    };
    let (models, _materials) = tobj::load_obj_buf(&mut text.as_bytes(), &opts, |_| {
        Err(tobj::LoadError::OpenFileFailed)
    })
    .map_err(|e| Error::input(path, format!("cannot read as OBJ: {e}")))?;

    // Weld: each position maps to the first file vertex there.
    let mut first_at: HashMap<[u64; 3], usize> = HashMap::with_capacity(scan.vertices.len());
    for (k, p) in scan.vertices.iter().enumerate() {
        first_at.entry(position_key(p)).or_insert(k);
    }
    let mut vertices = scan.vertices;
    let mut faces: Vec<Vec<usize>> = Vec::new();
    let mut groups: Vec<(String, Vec<usize>)> = Vec::new();
    for m in models {
        let mesh = &m.mesh;
        if mesh.indices.is_empty() {
            continue;
        }
        let name = if m.name == "unnamed_object" {
            "default".to_string()
        } else {
            m.name.clone()
        };
        let gi = match groups.iter().position(|(n, _)| *n == name) {
            Some(i) => i,
            None => {
                groups.push((name, Vec::new()));
                groups.len() - 1
            }
        };
        let arities: Vec<usize> = if mesh.face_arities.is_empty() {
            vec![3; mesh.indices.len() / 3]
        } else {
            mesh.face_arities.iter().map(|&a| a as usize).collect()
        };
        let mut at = 0usize;
        for a in arities {
            let face = mesh.indices[at..at + a]
                .iter()
                .map(|&i| {
                    let i = i as usize;
                    let p = Vec3::new(
                        mesh.positions[3 * i],
                        mesh.positions[3 * i + 1],
                        mesh.positions[3 * i + 2],
                    );
                    *first_at.entry(position_key(&p)).or_insert_with(|| {
                        vertices.push(p);
                        vertices.len() - 1
                    })
                })
                .collect();
            at += a;
            groups[gi].1.push(faces.len());
            faces.push(face);
        }
    }
    let line_of = |f: usize| {
        scan.face_lines
            .get(f)
            .map(|l| format!("line {l}: "))
            .unwrap_or_default()
    };
    for (f, face) in faces.iter().enumerate() {
        check_polygon(&vertices, face).map_err(|what| {
            Error::input(
                path,
                format!(
                    "{}face {} is degenerate: {what}; remove or repair it (e.g. merge its collapsed edge) in the modelling tool",
                    line_of(f),
                    f + 1
                ),
            )
        })?;
    }
    // tobj keeps faces in file order (models in order, faces within each),
    // so face f is the f-th `f` record
    let aligned = scan.face_vt.len() == faces.len();
    let any = aligned && scan.face_vt.iter().flatten().any(Option::is_some);
    let welded_to: Vec<usize> = vertices
        .iter()
        .enumerate()
        .map(|(k, p)| first_at.get(&position_key(p)).copied().unwrap_or(k))
        .collect();
    let (uv, uv_status) = uv_per_vertex(&welded_to, &faces, any, |f, k| {
        scan.face_vt[f][k].map(|t| scan.texcoords[t])
    });
    Ok(SurfaceFile {
        mesh: PolyMesh {
            vertices,
            faces,
            groups,
            uv,
        },
        format: "OBJ".into(),
        uv: uv_status,
    })
}

/// Why a polygon is degenerate: a repeated corner or zero area (relative to
/// its longest edge, so scale does not matter).
pub(crate) fn check_polygon(vertices: &[Vec3], face: &[usize]) -> std::result::Result<(), String> {
    for a in 0..face.len() {
        for b in a + 1..face.len() {
            if face[a] == face[b] {
                return Err(format!(
                    "corners {} and {} are the same point (vertex {} at {})",
                    a + 1,
                    b + 1,
                    face[a] + 1,
                    fmt_point(&vertices[face[a]])
                ));
            }
        }
    }
    let n = face.len();
    let mut area = Vec3::zeros();
    let mut longest = 0.0f64;
    for k in 0..n {
        let p = vertices[face[k]];
        let q = vertices[face[(k + 1) % n]];
        area += p.cross(&q);
        longest = longest.max((q - p).norm());
    }
    if 0.5 * area.norm() <= 1e-12 * longest * longest {
        return Err(format!(
            "zero area (its {n} corners are collinear, starting at vertex {} at {})",
            face[0] + 1,
            fmt_point(&vertices[face[0]])
        ));
    }
    Ok(())
}

pub(crate) fn fmt_point(p: &Vec3) -> String {
    format!(
        "({}, {}, {})",
        fmt_sig(p.x, 9),
        fmt_sig(p.y, 9),
        fmt_sig(p.z, 9)
    )
}

/// Read an STL file (ASCII or binary; stl_io merges duplicate vertices).
pub fn read_stl(path: &Path) -> Result<TriMesh> {
    read_stl_ascii(path).map(|(m, _)| m)
}

/// [`read_stl`] and whether the file was ASCII.
fn read_stl_ascii(path: &Path) -> Result<(TriMesh, bool)> {
    let bytes = read_bytes(path, "STL")?;
    let mut ascii = false;
    if bytes.iter().all(|b| b.is_ascii_whitespace()) {
        return Err(Error::input(
            path,
            "the STL file is empty; export the surface as STL (ASCII or binary)",
        ));
    }
    let binary_size_ok = |b: &[u8]| {
        b.len() >= 84 && {
            let n = u32::from_le_bytes([b[80], b[81], b[82], b[83]]) as usize;
            b.len() >= 84 + 50 * n
        }
    };
    let parsed = if bytes.starts_with(b"solid ") {
        match stl_io::read_stl(&mut std::io::Cursor::new(&bytes)) {
            Ok(m) => {
                ascii = true;
                Ok(m)
            }
            // Some exporters start binary files with "solid" too.
            Err(e) if binary_size_ok(&bytes) => {
                let mut b = bytes.clone();
                b[..5].copy_from_slice(b"SOLID");
                stl_io::read_stl(&mut std::io::Cursor::new(&b)).map_err(|_| e)
            }
            Err(e) => Err(e),
        }
    } else if !binary_size_ok(&bytes) {
        return Err(Error::input(
            path,
            format!(
                "not an STL file: it does not start with `solid ` (ASCII STL) and its {} bytes do not hold the triangles a binary STL header announces; export the surface as STL",
                bytes.len()
            ),
        ));
    } else {
        stl_io::read_stl(&mut std::io::Cursor::new(&bytes))
    };
    let m = parsed.map_err(|e| {
        Error::input(
            path,
            format!("not a readable STL file ({e}); export the surface as STL (ASCII or binary)"),
        )
    })?;
    if m.faces.is_empty() {
        return Err(Error::input(path, "the STL file contains no triangles"));
    }
    let vertices: Vec<Vec3> = m
        .vertices
        .iter()
        .map(|v| Vec3::new(v.0[0] as f64, v.0[1] as f64, v.0[2] as f64))
        .collect();
    let triangles: Vec<[usize; 3]> = m.faces.iter().map(|f| f.vertices).collect();
    for (t, tri) in triangles.iter().enumerate() {
        if let Some((v, what)) = tri
            .iter()
            .find_map(|&v| coordinate_problem(vertices[v].as_slice()).map(|w| (v, w)))
        {
            return Err(Error::input(
                path,
                format!(
                    "triangle {} has a corner at {} with {what}",
                    t + 1,
                    fmt_point(&vertices[v])
                ),
            ));
        }
        check_polygon(&vertices, tri).map_err(|what| {
            Error::input(
                path,
                format!(
                    "triangle {} is degenerate: {what}; remove zero-area triangles (e.g. MeshLab: Remove Zero Area Faces) and export again",
                    t + 1
                ),
            )
        })?;
    }
    Ok((
        TriMesh {
            vertices,
            triangles,
        },
        ascii,
    ))
}

/// Read an STL file as a polygon mesh: its triangles, coincident corners
/// welded by exact position (vertices in order of first use), one
/// `default` group.
pub fn read_stl_poly(path: &Path) -> Result<SurfaceFile> {
    let (m, ascii) = read_stl_ascii(path)?;
    // stl_io welds by bit pattern; weld -0 and +0 too
    let mut at: HashMap<[u64; 3], usize> = HashMap::with_capacity(m.vertices.len());
    let mut vertices = Vec::with_capacity(m.vertices.len());
    let new_of: Vec<usize> = m
        .vertices
        .iter()
        .map(|p| {
            *at.entry(position_key(p)).or_insert_with(|| {
                vertices.push(*p);
                vertices.len() - 1
            })
        })
        .collect();
    let faces: Vec<Vec<usize>> = m
        .triangles
        .iter()
        .map(|t| t.iter().map(|&v| new_of[v]).collect())
        .collect();
    Ok(SurfaceFile {
        mesh: PolyMesh {
            vertices,
            groups: vec![("default".into(), (0..faces.len()).collect())],
            faces,
            uv: None,
        },
        format: if ascii { "STL (ASCII)" } else { "STL (binary)" }.into(),
        uv: UvStatus::Absent,
    })
}

/// The surface formats [`read_surface`] reads, by extension.
pub const SURFACE_EXTENSIONS: [&str; 3] = ["obj", "stl", "ply"];

/// Read a design surface by its extension: `.obj` ([`read_obj`]), `.stl`
/// ([`read_stl_poly`]) or `.ply` ([`crate::mesh::ply::read_ply`]).
pub fn read_surface(path: &Path) -> Result<SurfaceFile> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    match ext.as_deref() {
        Some("obj") => read_obj_file(path),
        Some("stl") => read_stl_poly(path),
        Some("ply") => crate::mesh::ply::read_ply(path),
        _ => Err(Error::input(
            path,
            "unsupported mesh format: give an `.obj`, `.stl` or `.ply` file",
        )),
    }
}

/// Read an OBJ, STL or PLY file (by extension) as a triangle mesh.
pub fn read_mesh(path: &Path) -> Result<TriMesh> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    match ext.as_deref() {
        // stl_io's welding as before
        Some("stl") => read_stl(path),
        _ => Ok(read_surface(path)?.mesh.triangulated()),
    }
}

/// Read an OBJ file that is one structured quad grid ([`layout::detect_grid`]).
pub fn read_obj_grid(path: &Path) -> Result<Grid> {
    let mesh = read_obj(path)?;
    layout::detect_grid(&mesh, path)
}

/// Options for OBJ output.
#[derive(Clone, Debug)]
pub struct ObjWriteOptions {
    /// Significant digits of coordinates (17 reads back bit-exactly).
    pub digits: usize,
    /// Comment lines written at the top (without `#`).
    pub header: Vec<String>,
}

impl Default for ObjWriteOptions {
    fn default() -> Self {
        ObjWriteOptions {
            digits: 9,
            header: Vec::new(),
        }
    }
}

/// Write an OBJ atomically: to a temporary file beside `path`, then renamed,
/// so a failure leaves no partial file.
pub(crate) fn write_atomic(
    path: &Path,
    body: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    let out_err = |source| Error::Output {
        path: path.to_path_buf(),
        source,
    };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    let mut builder = tempfile::Builder::new();
    builder.prefix(".isopanel-").suffix(".tmp");
    // a normal file (0666 less the umask), not the temporary file's private 0600
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let mut tmp = builder.tempfile_in(&dir).map_err(out_err)?;
    {
        let mut w = std::io::BufWriter::new(tmp.as_file_mut());
        body(&mut w).map_err(out_err)?;
        w.flush().map_err(out_err)?;
    }
    tmp.persist(path).map_err(|e| out_err(e.error))?;
    Ok(())
}

fn write_grid_body(
    w: &mut dyn Write,
    g: &Grid,
    digits: usize,
    first_vertex: usize,
) -> std::io::Result<()> {
    for p in &g.pts {
        writeln!(
            w,
            "v {} {} {}",
            fmt_sig(p.x, digits),
            fmt_sig(p.y, digits),
            fmt_sig(p.z, digits)
        )?;
    }
    for f in g.faces() {
        let o = first_vertex + 1;
        writeln!(w, "f {} {} {} {}", f[0] + o, f[1] + o, f[2] + o, f[3] + o)?;
    }
    Ok(())
}

/// Write a grid as an OBJ of quads (1-based, row-major vertices, faces in
/// [`Grid::faces`] order) with 9 significant digits.
pub fn write_obj_grid(path: &Path, g: &Grid) -> Result<()> {
    write_obj_grid_with(path, g, &ObjWriteOptions::default())
}

/// [`write_obj_grid`] with explicit options.
pub fn write_obj_grid_with(path: &Path, g: &Grid, o: &ObjWriteOptions) -> Result<()> {
    write_atomic(path, |w| {
        for h in &o.header {
            writeln!(w, "# {h}")?;
        }
        writeln!(
            w,
            "# structured quad grid: {} rows x {} columns of vertices",
            g.rows, g.cols
        )?;
        write_grid_body(w, g, o.digits, 0)
    })
}

/// Write several grids as OBJ groups (`g NAME`), each with its own vertices
/// (seams are welded again on reading).
pub fn write_obj_groups(path: &Path, groups: &[(String, Grid)], o: &ObjWriteOptions) -> Result<()> {
    write_atomic(path, |w| {
        for h in &o.header {
            writeln!(w, "# {h}")?;
        }
        let mut first = 0;
        for (name, g) in groups {
            writeln!(w, "g {name}")?;
            write_grid_body(w, g, o.digits, first)?;
            first += g.pts.len();
        }
        Ok(())
    })
}
