//! The design-surface readers: OBJ texture coordinates (complete, seams,
//! missing), STL (ASCII and binary) and PLY (ASCII, binary little- and
//! big-endian; triangles, quads, mixed; extra properties and elements) all
//! give the same `PolyMesh` as the equivalent OBJ.

use std::fs;
use std::path::{Path, PathBuf};

use isopanel::mesh::io::{read_obj, read_surface, UvStatus};
use isopanel::mesh::PolyMesh;
use isopanel::Vec3;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn write(dir: &Path, name: &str, bytes: impl AsRef<[u8]>) -> PathBuf {
    let p = dir.join(name);
    fs::write(&p, bytes).unwrap();
    p
}

/// A 3 × 3 vertex quad grid with `vt` (u, v) = (j/2, i/2) per vertex.
fn uv_grid_obj() -> String {
    let mut s = String::new();
    for i in 0..3 {
        for j in 0..3 {
            s += &format!("v {j} {i} {}\n", 0.1 * (i * j) as f64);
        }
    }
    for i in 0..3 {
        for j in 0..3 {
            s += &format!("vt {} {}\n", j as f64 / 2.0, i as f64 / 2.0);
        }
    }
    for i in 0..2 {
        for j in 0..2 {
            let a = i * 3 + j + 1;
            let f = [a, a + 1, a + 4, a + 3];
            s += &format!(
                "f {}\n",
                f.map(|v| format!("{v}/{v}/1")).join(" ") // vn index ignored
            );
        }
    }
    s
}

#[test]
fn obj_vt_fills_uv_when_every_vertex_has_one() {
    let d = tempfile::tempdir().unwrap();
    let p = write(d.path(), "uv.obj", uv_grid_obj());
    let f = read_surface(&p).unwrap();
    assert_eq!(f.format, "OBJ");
    assert_eq!(f.uv, UvStatus::Complete);
    let uv = f.mesh.uv.unwrap();
    assert_eq!(uv.len(), 9);
    for i in 0..3 {
        for j in 0..3 {
            assert_eq!(uv[i * 3 + j], [j as f64 / 2.0, i as f64 / 2.0]);
        }
    }
    // `f v/vt` without normals, and negative (relative) vt indices
    let rel = uv_grid_obj()
        .replace("/1 ", " ")
        .replace("/1\n", "\n")
        .replacen("f 1/1 2/2 5/5 4/4", "f 1/-9 2/-8 5/-5 4/-6", 1);
    assert!(rel.contains("f 1/-9 2/-8 5/-5 4/-6"), "{rel}");
    let p = write(d.path(), "rel.obj", rel);
    let f2 = read_surface(&p).unwrap();
    assert_eq!(f2.uv, UvStatus::Complete);
    assert_eq!(f2.mesh.uv.unwrap(), uv);
    // read_obj (used by every command) carries them too
    assert!(read_obj(&p).unwrap().uv.is_some());
}

#[test]
fn obj_uv_seams_and_missing_vt_give_no_uv() {
    let d = tempfile::tempdir().unwrap();
    // vertex 5 (the centre) gets a second, different vt in its last face: a seam
    let seam = uv_grid_obj() + "vt 0.9 0.9\n";
    let seam = seam.replacen("f 5/5/1 6/6/1 9/9/1 8/8/1", "f 5/10/1 6/6/1 9/9/1 8/8/1", 1);
    assert!(seam.contains("5/10/1"));
    let p = write(d.path(), "seam.obj", seam);
    let f = read_surface(&p).unwrap();
    assert_eq!(f.mesh.uv, None);
    assert_eq!(
        f.uv,
        UvStatus::Seam {
            vertex: 4,
            vertices: 1
        }
    );
    assert!(f.uv.describe().contains("UV seam, the first at vertex 5"));

    // a duplicate vt record with the same value is not a seam
    let same = uv_grid_obj() + "vt 0.5 0.5\n";
    let same = same.replacen("f 5/5/1 6/6/1 9/9/1 8/8/1", "f 5/10/1 6/6/1 9/9/1 8/8/1", 1);
    let p = write(d.path(), "same.obj", same);
    assert_eq!(read_surface(&p).unwrap().uv, UvStatus::Complete);

    // one face without vt: 4 corners have none, the first at vertex 2
    let missing = uv_grid_obj().replacen("f 2/2/1 3/3/1 6/6/1 5/5/1", "f 2 3 6 5", 1);
    assert!(missing.contains("f 2 3 6 5"));
    let p = write(d.path(), "missing.obj", missing);
    let f = read_surface(&p).unwrap();
    assert_eq!(f.mesh.uv, None);
    assert_eq!(
        f.uv,
        UvStatus::Missing {
            vertex: 1,
            corners: 4
        }
    );

    // welded vertices: the same position written twice with different vt is a seam too
    let mut welded =
        String::from("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nv 2 1 0\nv 1 0 0\nv 1 1 0\n");
    welded += "vt 0 0\nvt 0.5 0\nvt 0.5 1\nvt 0 1\nvt 1 0\nvt 1 1\nvt 0.6 0\nvt 0.6 1\n";
    welded += "f 1/1 2/2 3/3 4/4\nf 7/7 5/5 6/6 8/8\n";
    let p = write(d.path(), "welded.obj", welded);
    let f = read_surface(&p).unwrap();
    assert_eq!(f.mesh.faces, vec![vec![0, 1, 2, 3], vec![1, 4, 5, 2]]);
    assert_eq!(
        f.uv,
        UvStatus::Seam {
            vertex: 1,
            vertices: 2
        }
    );
    // no vt at all
    let p = write(
        d.path(),
        "plain.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    );
    assert_eq!(read_surface(&p).unwrap().uv, UvStatus::Absent);
}

/// The wave roof's vertices rounded to f32 (what STL stores), as a
/// triangulated OBJ (quads split along v0–v2) and the same triangles.
fn wave_roof_f32() -> (Vec<Vec3>, Vec<[usize; 3]>) {
    let m = read_obj(&root().join("samples/wave-roof.obj")).unwrap();
    let t = m.triangulated();
    let v = t
        .vertices
        .iter()
        .map(|p| p.map(|x| x as f32 as f64))
        .collect();
    (v, t.triangles)
}

/// A mesh renumbered in order of first use by its faces (as STL gives it).
fn by_first_use(m: &PolyMesh) -> PolyMesh {
    let mut new_of = vec![usize::MAX; m.vertices.len()];
    let mut vertices = Vec::new();
    let faces = m
        .faces
        .iter()
        .map(|f| {
            f.iter()
                .map(|&v| {
                    if new_of[v] == usize::MAX {
                        new_of[v] = vertices.len();
                        vertices.push(m.vertices[v]);
                    }
                    new_of[v]
                })
                .collect()
        })
        .collect();
    PolyMesh {
        vertices,
        faces,
        groups: m.groups.clone(),
        uv: m.uv.clone(),
    }
}

#[test]
fn stl_ascii_and_binary_read_as_the_triangulated_obj() {
    let d = tempfile::tempdir().unwrap();
    let (v, tris) = wave_roof_f32();
    assert_eq!((v.len(), tris.len()), (161 * 161, 2 * 160 * 160));
    let mut obj = String::new();
    for p in &v {
        obj += &format!("v {:?} {:?} {:?}\n", p.x, p.y, p.z);
    }
    for t in &tris {
        obj += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    let obj = read_surface(&write(d.path(), "tri.obj", obj)).unwrap().mesh;
    let want = by_first_use(&obj);
    assert_eq!(want.vertices.len(), 25921);

    let triangles: Vec<stl_io::Triangle> = tris
        .iter()
        .map(|t| stl_io::Triangle {
            normal: stl_io::Normal::new([0.0, 0.0, 1.0]),
            vertices: t.map(|k| stl_io::Vertex::new([v[k].x as f32, v[k].y as f32, v[k].z as f32])),
        })
        .collect();
    let mut binary = Vec::new();
    stl_io::write_stl(&mut binary, triangles.iter()).unwrap();
    let mut ascii = String::from("solid wave\n");
    for t in &triangles {
        ascii += "facet normal 0 0 1\nouter loop\n";
        for c in &t.vertices {
            ascii += &format!("vertex {:?} {:?} {:?}\n", c[0], c[1], c[2]);
        }
        ascii += "endloop\nendfacet\n";
    }
    ascii += "endsolid wave\n";
    for (name, bytes, format) in [
        ("wave.stl", binary, "STL (binary)"),
        ("wave-ascii.stl", ascii.into_bytes(), "STL (ASCII)"),
    ] {
        let f = read_surface(&write(d.path(), name, bytes)).unwrap();
        assert_eq!(f.format, format);
        assert_eq!(f.uv, UvStatus::Absent);
        assert_eq!(f.mesh, want, "{name}");
    }
}

/// A PLY of `vertices` and `faces` with extra properties (normals, a colour)
/// and an extra element, in `format` ("ascii", "binary_little_endian" or
/// "binary_big_endian"), coordinates as `double`, faces as `list uchar int`.
fn ply(format: &str, vertices: &[Vec3], faces: &[Vec<usize>], uv: Option<&[[f64; 2]]>) -> Vec<u8> {
    let mut h = format!(
        "ply\nformat {format} 1.0\ncomment made by the readers test\nelement vertex {}\n\
         property double x\nproperty double y\nproperty double z\nproperty float nx\nproperty float ny\nproperty float nz\n",
        vertices.len()
    );
    if uv.is_some() {
        h += "property float s\nproperty float t\n";
    }
    h += &format!(
        "property uchar red\nelement face {}\nproperty list uchar int vertex_indices\nproperty short flags\n\
         element material 1\nproperty float shine\nend_header\n",
        faces.len()
    );
    let mut out = h.into_bytes();
    let big = format == "binary_big_endian";
    let put = |out: &mut Vec<u8>, le: &[u8]| {
        let mut b = le.to_vec();
        if big {
            b.reverse();
        }
        out.extend_from_slice(&b);
    };
    if format == "ascii" {
        let mut s = String::new();
        for (k, p) in vertices.iter().enumerate() {
            s += &format!("{:?} {:?} {:?} 0 0 1", p.x, p.y, p.z);
            if let Some(uv) = uv {
                s += &format!(" {} {}", uv[k][0] as f32, uv[k][1] as f32);
            }
            s += " 200\n";
        }
        for f in faces {
            s += &format!(
                "{} {} 7\n",
                f.len(),
                f.iter()
                    .map(|v| v.to_string())
                    .collect::<Vec<_>>()
                    .join(" ")
            );
        }
        s += "0.5\n";
        out.extend_from_slice(s.as_bytes());
        return out;
    }
    for (k, p) in vertices.iter().enumerate() {
        for x in [p.x, p.y, p.z] {
            put(&mut out, &x.to_le_bytes());
        }
        for n in [0.0f32, 0.0, 1.0] {
            put(&mut out, &n.to_le_bytes());
        }
        if let Some(uv) = uv {
            for x in uv[k] {
                put(&mut out, &(x as f32).to_le_bytes());
            }
        }
        out.push(200);
    }
    for f in faces {
        out.push(f.len() as u8);
        for &v in f {
            put(&mut out, &(v as i32).to_le_bytes());
        }
        put(&mut out, &7i16.to_le_bytes());
    }
    put(&mut out, &0.5f32.to_le_bytes());
    out
}

const FORMATS: [(&str, &str); 3] = [
    ("ascii", "PLY (ASCII)"),
    ("binary_little_endian", "PLY (binary, little-endian)"),
    ("binary_big_endian", "PLY (binary, big-endian)"),
];

#[test]
fn ply_of_the_wave_roof_reads_as_its_obj() {
    let d = tempfile::tempdir().unwrap();
    let obj = read_obj(&root().join("samples/wave-roof.obj")).unwrap();
    assert_eq!(obj.faces.len(), 25600);
    for (format, name) in FORMATS {
        let f = read_surface(&write(
            d.path(),
            "wave.ply",
            ply(format, &obj.vertices, &obj.faces, None),
        ))
        .unwrap();
        assert_eq!(f.format, name);
        assert_eq!(f.uv, UvStatus::Absent);
        assert_eq!(f.mesh, obj, "{format}");
    }
}

#[test]
fn ply_triangles_quads_and_mixed_with_uv() {
    let d = tempfile::tempdir().unwrap();
    // a 3 × 2 strip: a quad, two triangles, and a pentagon on top
    let vertices: Vec<Vec3> = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [2.0, 0.0, 0.1],
        [0.0, 1.0, 0.0],
        [1.0, 1.0, 0.2],
        [2.0, 1.0, 0.0],
        [1.0, 2.0, 0.0],
    ]
    .iter()
    .map(|p| Vec3::new(p[0], p[1], p[2]))
    .collect();
    let uv: Vec<[f64; 2]> = vertices.iter().map(|p| [p.x / 2.0, p.y / 2.0]).collect();
    let cases: [(&str, Vec<Vec<usize>>); 3] = [
        (
            "tri",
            vec![vec![0, 1, 4], vec![0, 4, 3], vec![1, 2, 5], vec![1, 5, 4]],
        ),
        ("quad", vec![vec![0, 1, 4, 3], vec![1, 2, 5, 4]]),
        (
            "mixed",
            vec![
                vec![0, 1, 4, 3],
                vec![1, 2, 5],
                vec![1, 5, 4],
                vec![3, 4, 5, 6],
            ],
        ),
    ];
    for (format, name) in FORMATS {
        for (kind, faces) in &cases {
            let f = read_surface(&write(
                d.path(),
                "m.ply",
                ply(format, &vertices, faces, Some(&uv)),
            ))
            .unwrap();
            assert_eq!(f.format, name);
            assert_eq!(f.mesh.vertices, vertices, "{format} {kind}");
            assert_eq!(&f.mesh.faces, faces, "{format} {kind}");
            assert_eq!(
                f.mesh.groups,
                vec![("default".to_string(), (0..faces.len()).collect())]
            );
            // vertex 6 is unused by the first two: its (u, v) is (0, 0)
            let used: Vec<bool> = (0..7)
                .map(|v| faces.iter().any(|f| f.contains(&v)))
                .collect();
            let want: Vec<[f64; 2]> = (0..7)
                .map(|v| if used[v] { uv[v] } else { [0.0, 0.0] })
                .collect();
            assert_eq!(f.uv, UvStatus::Complete, "{format} {kind}");
            assert_eq!(f.mesh.uv, Some(want), "{format} {kind}");
        }
    }
}

#[test]
fn ply_duplicated_vertices_are_welded_and_their_uv_seams_found() {
    let d = tempfile::tempdir().unwrap();
    // two quads whose shared edge is written twice (vertices 4, 5 = 1, 2) with other (s, t)
    let vertices: Vec<Vec3> = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [2.0, 0.0, 0.0],
        [2.0, 1.0, 0.0],
    ]
    .iter()
    .map(|p| Vec3::new(p[0], p[1], p[2]))
    .collect();
    let faces = vec![vec![0, 1, 2, 3], vec![4, 6, 7, 5]];
    let mut uv: Vec<[f64; 2]> = vertices.iter().map(|p| [p.x / 2.0, p.y]).collect();
    let f = read_surface(&write(
        d.path(),
        "w.ply",
        ply("ascii", &vertices, &faces, Some(&uv)),
    ))
    .unwrap();
    assert_eq!(f.mesh.faces, vec![vec![0, 1, 2, 3], vec![1, 6, 7, 2]]);
    assert_eq!(f.uv, UvStatus::Complete);
    // the unused duplicates 4 and 5 carry the (u, v) of the vertices they were welded to
    let got = f.mesh.uv.unwrap();
    assert_eq!((got[4], got[5]), (uv[1], uv[2]));
    uv[4][0] = 0.75;
    let f = read_surface(&write(
        d.path(),
        "w.ply",
        ply("ascii", &vertices, &faces, Some(&uv)),
    ))
    .unwrap();
    assert_eq!(f.mesh.uv, None);
    assert_eq!(
        f.uv,
        UvStatus::Seam {
            vertex: 1,
            vertices: 1
        }
    );
}

#[test]
fn analyze_of_the_wave_roof_as_ply_equals_the_obj_run() {
    let d = tempfile::tempdir().unwrap();
    let obj = read_obj(&root().join("samples/wave-roof.obj")).unwrap();
    write(
        d.path(),
        "wave.ply",
        ply("binary_little_endian", &obj.vertices, &obj.faces, None),
    );
    fs::copy(
        root().join("samples/wave-roof.obj"),
        d.path().join("wave.obj"),
    )
    .unwrap();
    let bin = env!("CARGO_BIN_EXE_isopanel");
    let mut json = Vec::new();
    for surface in ["wave.obj", "wave.ply"] {
        let cfg = write(
            d.path(),
            "job.toml",
            format!(
                "[project]\nunits = \"m\"\n[surface]\npath = \"{surface}\"\n[layout]\nrows = 4\ncols = 4\nresolution = 8\n"
            ),
        );
        let out = d.path().join(format!("out-{surface}"));
        let o = std::process::Command::new(bin)
            .args([
                "analyze",
                cfg.to_str().unwrap(),
                "-o",
                out.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        assert_eq!(
            o.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        json.push(fs::read_to_string(out.join("analysis.json")).unwrap());
        let c = std::process::Command::new(bin)
            .args(["check", cfg.to_str().unwrap()])
            .output()
            .unwrap();
        let text = String::from_utf8(c.stdout).unwrap();
        let format = if surface.ends_with("ply") {
            "PLY (binary, little-endian)"
        } else {
            "OBJ"
        };
        assert!(text.contains(&format!("{surface} ({format})")), "{text}");
        assert!(
            text.contains("# structured quad grid: yes, 161 × 161 vertices"),
            "{text}"
        );
        assert!(
            text.contains(
                "# layout: 4 × 4 = 16 panels of about 10.4 × 10.1 m, 8 × 8 vertices each"
            ),
            "{text}"
        );
    }
    assert_eq!(json[0], json[1]);
    assert!(json[0].matches("\"id\": \"R").count() == 16, "{}", json[0]);
}

#[test]
fn obj_vt_stay_with_their_faces_across_reopened_groups() {
    let d = tempfile::tempdir().unwrap();
    let mut text = String::new();
    for k in 0..4 {
        text += &format!("v {k} 0 0\nv {k} 1 0\n");
    }
    for k in 0..4 {
        text += &format!("vt {} 0\nvt {} 1\n", k as f64 / 10.0, k as f64 / 10.0);
    }
    // vertex 2k+1 at (k, 0), 2k+2 at (k, 1); group a is opened twice
    text +=
        "g a\nf 1/1 3/3 4/4 2/2\ng b\nusemtl steel\nf 3/3 5/5 6/6 4/4\ng a\nf 5/5 7/7 8/8 6/6\n";
    let f = read_surface(&write(d.path(), "g.obj", text)).unwrap();
    assert_eq!(
        f.mesh.groups,
        vec![("a".to_string(), vec![0, 2]), ("b".to_string(), vec![1])]
    );
    assert_eq!(f.mesh.faces[2], vec![4, 6, 7, 5]);
    assert_eq!(f.uv, UvStatus::Complete);
    let uv = f.mesh.uv.unwrap();
    for k in 0..4 {
        assert_eq!(uv[2 * k], [k as f64 / 10.0, 0.0]);
        assert_eq!(uv[2 * k + 1], [k as f64 / 10.0, 1.0]);
    }
}
