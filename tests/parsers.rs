//! Property tests of the input parsers (proptest; `docs/testing.md`): the
//! OBJ, STL and TOML config readers never panic on arbitrary or
//! near-valid input, what they accept is sound (finite coordinates, face
//! indices in range, every config number finite), and what the writers
//! produce reads back as written.
//! `PROPTEST_CASES=N` changes the number of cases per property.

use std::collections::BTreeMap;
use std::fs;
use std::path::Path;

use isopanel::config::Config;
use isopanel::fabricate::mold_stl::Solid;
use isopanel::mesh::io::{read_obj, read_obj_grid, read_stl, write_obj_grid};
use isopanel::mesh::Grid;
use isopanel::Vec3;
use proptest::prelude::*;

/// Numbers as they appear in files: ordinary, huge, tiny, negative, NaN,
/// infinite, and integers past `u32`/`u64`.
fn number() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => (-10.0f64..10.0).prop_map(|x| format!("{x}")),
        2 => (0u64..100).prop_map(|n| n.to_string()),
        3 => prop::sample::select(vec![
            "1e308", "-1e308", "1e300", "1e200", "1e40", "1e30", "-1", "0", "-0", "1e-320",
            "nan", "NaN", "inf", "-inf", "18446744073709551616", "4294967297", "999999999",
        ])
        .prop_map(String::from),
    ]
}

/// One OBJ record, mostly well-formed.
fn obj_line() -> impl Strategy<Value = String> {
    prop_oneof![
        6 => (number(), number(), number()).prop_map(|(x, y, z)| format!("v {x} {y} {z}")),
        4 => prop::collection::vec(
            prop_oneof![
                (1i64..12).prop_map(|i| i.to_string()),
                (-12i64..0).prop_map(|i| i.to_string()),
                (1i64..12, 1i64..12).prop_map(|(a, b)| format!("{a}/{b}")),
                (1i64..12, 1i64..12).prop_map(|(a, b)| format!("{a}//{b}")),
                number(),
            ],
            0..6
        )
        .prop_map(|idx| format!("f {}", idx.join(" ")).trim_end().to_string()),
        1 => "[a-z]{1,8}".prop_map(|n| format!("g {n}")),
        1 => (number(), number()).prop_map(|(u, v)| format!("vt {u} {v}")),
        1 => (number(), number(), number()).prop_map(|(x, y, z)| format!("vn {x} {y} {z}")),
        1 => "[ -~]{0,20}",
    ]
}

fn write_tmp(dir: &Path, name: &str, bytes: &[u8]) -> std::path::PathBuf {
    let p = dir.join(name);
    fs::write(&p, bytes).unwrap();
    p
}

/// A quad grid near the plane: a regular `rows × cols` lattice of spacing
/// `h`, moved in-plane by less than `h/4` and lifted by `z`.
fn grid() -> impl Strategy<Value = Grid> {
    (2usize..7, 2usize..7, 0.01f64..100.0).prop_flat_map(|(rows, cols, h)| {
        let n = rows * cols;
        (
            prop::collection::vec((-0.24f64..0.24, -0.24f64..0.24, -1.0f64..1.0), n),
            Just((rows, cols, h)),
        )
            .prop_map(|(jitter, (rows, cols, h))| {
                let mut g = Grid::from_fn(rows, cols, (0.0, 1.0), (0.0, 1.0), |_, _| Vec3::zeros());
                for i in 0..rows {
                    for j in 0..cols {
                        let (dx, dy, z) = jitter[i * cols + j];
                        g.pts[i * cols + j] =
                            Vec3::new((i as f64 + dx) * h, (j as f64 + dy) * h, z * h);
                    }
                }
                g
            })
    })
}

/// Every number of a TOML document, by dotted key.
fn toml_numbers(v: &toml::Value, path: String, out: &mut BTreeMap<String, f64>) {
    match v {
        toml::Value::Float(x) => {
            out.insert(path, *x);
        }
        toml::Value::Integer(i) => {
            out.insert(path, *i as f64);
        }
        toml::Value::Table(t) => t
            .iter()
            .for_each(|(k, x)| toml_numbers(x, format!("{path}.{k}"), out)),
        toml::Value::Array(a) => a
            .iter()
            .for_each(|x| toml_numbers(x, format!("{path}[]"), out)),
        _ => {}
    }
}

/// The numeric keys of a config, by section (the resolved defaults).
fn numeric_keys() -> Vec<(String, String)> {
    let dir = tempfile::tempdir().unwrap();
    fs::write(dir.path().join("s.obj"), "").unwrap();
    let cfg = Config::parse(
        "[project]\nname = \"p\"\nunits = \"m\"\n[surface]\npath = \"s.obj\"\n[layout]\nrows = 1\ncols = 1\n",
        &dir.path().join("c.toml"),
    )
    .unwrap();
    let mut nums = BTreeMap::new();
    toml_numbers(
        &toml::from_str(&cfg.to_toml()).unwrap(),
        String::new(),
        &mut nums,
    );
    nums.keys()
        .map(|k| {
            let (sec, key) = k[1..].split_once('.').unwrap();
            (sec.to_string(), key.to_string())
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn obj_reader_never_panics_and_accepts_only_sound_meshes(
        lines in prop::collection::vec(obj_line(), 0..24),
        flip in prop::option::of((any::<prop::sample::Index>(), 1u8..=255)),
        prefix in any::<bool>(),
    ) {
        // Half the files start as a valid triangle, so later records are
        // read in the context of a mesh.
        let mut text = if prefix { "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n".to_string() } else { String::new() };
        text += &lines.join("\n");
        let mut bytes = text.into_bytes();
        if let (Some((at, mask)), false) = (flip, bytes.is_empty()) {
            let i = at.index(bytes.len());
            bytes[i] ^= mask;
        }
        let dir = tempfile::tempdir().unwrap();
        let path = write_tmp(dir.path(), "s.obj", &bytes);
        if let Ok(m) = read_obj(&path) {
            prop_assert!(m.vertices.iter().all(|p| p.iter().all(|x| x.is_finite())));
            for f in &m.faces {
                prop_assert!(f.len() >= 3, "face {f:?}");
                prop_assert!(f.iter().all(|&i| i < m.vertices.len()), "face {f:?}");
            }
        }
        let _ = read_obj_grid(&path);
    }

    #[test]
    fn stl_reader_never_panics_and_accepts_only_sound_meshes(
        head in prop::sample::select(vec![&b"solid "[..], b"solid", b"", b"\x00\x00"]),
        body in prop::collection::vec(any::<u8>(), 0..400),
        count in prop::option::of(0u32..10),
    ) {
        let mut bytes = head.to_vec();
        bytes.extend(&body);
        if let Some(n) = count {
            bytes.resize(bytes.len().max(84), 0);
            bytes[80..84].copy_from_slice(&n.to_le_bytes());
        }
        let dir = tempfile::tempdir().unwrap();
        let path = write_tmp(dir.path(), "s.stl", &bytes);
        if let Ok(m) = read_stl(&path) {
            prop_assert!(!m.triangles.is_empty());
            prop_assert!(m.vertices.iter().all(|p| p.iter().all(|x| x.is_finite())));
            prop_assert!(m.triangles.iter().flatten().all(|&i| i < m.vertices.len()));
        }
    }

    #[test]
    fn ascii_stl_reader_never_panics_on_mutated_numbers(
        vals in prop::collection::vec(number(), 12),
        triangles in 0usize..3,
    ) {
        let mut text = String::from("solid s\n");
        for t in 0..triangles {
            let v = &vals[(t * 3) % 9..];
            text += &format!(
                "facet normal {} {} {}\nouter loop\nvertex {} {} {}\nvertex {} {} {}\nvertex {} {} {}\nendloop\nendfacet\n",
                vals[9], vals[10], vals[11], v[0], v[1], v[2], vals[3], vals[4], vals[5], vals[6], vals[7], vals[8]
            );
        }
        text += "endsolid s\n";
        let dir = tempfile::tempdir().unwrap();
        let path = write_tmp(dir.path(), "s.stl", text.as_bytes());
        if let Ok(m) = read_stl(&path) {
            prop_assert!(m.vertices.iter().all(|p| p.iter().all(|x| x.is_finite())));
        }
    }

    #[test]
    fn config_parser_never_panics_and_accepts_only_finite_numbers(
        edits in prop::collection::vec((any::<prop::sample::Index>(), number()), 1..4),
    ) {
        let keys = numeric_keys();
        let dir = tempfile::tempdir().unwrap();
        fs::write(dir.path().join("s.obj"), "").unwrap();
        let mut sections: BTreeMap<String, Vec<String>> = BTreeMap::new();
        sections.entry("project".into()).or_default().push("name = \"p\"\nunits = \"m\"".into());
        sections.entry("surface".into()).or_default().push("path = \"s.obj\"".into());
        let mut set = BTreeMap::new();
        set.insert(("layout".to_string(), "rows".to_string()), "1".to_string());
        set.insert(("layout".to_string(), "cols".to_string()), "1".to_string());
        for (at, value) in &edits {
            set.insert(keys[at.index(keys.len())].clone(), value.clone());
        }
        for ((sec, key), value) in &set {
            sections.entry(sec.clone()).or_default().push(format!("{key} = {value}"));
        }
        let text: String = sections
            .iter()
            .map(|(s, lines)| format!("[{s}]\n{}\n", lines.join("\n")))
            .collect();
        if let Ok(cfg) = Config::parse(&text, &dir.path().join("c.toml")) {
            let mut nums = BTreeMap::new();
            toml_numbers(&toml::from_str(&cfg.to_toml()).unwrap(), String::new(), &mut nums);
            for (k, x) in &nums {
                prop_assert!(x.is_finite(), "check accepted {k} = {x} from\n{text}");
            }
        }
    }

    #[test]
    fn config_parser_never_panics_on_arbitrary_text(text in "[\\[\\]a-z_=\"., 0-9\\n-]{0,200}") {
        let dir = tempfile::tempdir().unwrap();
        let _ = Config::parse(&text, &dir.path().join("c.toml"));
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn obj_grids_read_back_as_written(g in grid()) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("g.obj");
        write_obj_grid(&path, &g).unwrap();
        let back = read_obj_grid(&path).unwrap();
        prop_assert_eq!(back.pts.len(), g.pts.len());
        // The reader may orient the grid its own way; every point is there,
        // to the writer's 9 significant digits.
        let scale = g.pts.iter().map(|p| p.amax()).fold(0.0f64, f64::max);
        for p in &g.pts {
            let d = back.pts.iter().map(|q| (p - q).amax()).fold(f64::INFINITY, f64::min);
            prop_assert!(d <= 1e-8 * scale, "{p:?} missing: nearest at {d:e}");
        }
    }

    #[test]
    fn stl_solids_read_back_as_written(g in grid()) {
        let s = Solid { vertices: g.pts.clone(), triangles: g.triangles() };
        let dir = tempfile::tempdir().unwrap();
        let path = write_tmp(dir.path(), "s.stl", &s.stl_bytes());
        let m = read_stl(&path).unwrap();
        prop_assert_eq!(m.triangles.len(), s.triangles.len());
        for (t, u) in s.triangles.iter().zip(&m.triangles) {
            for k in 0..3 {
                let (p, q) = (s.vertices[t[k]], m.vertices[u[k]]);
                prop_assert!((p - q).amax() <= 1e-6 * p.amax().max(1.0), "{p:?} vs {q:?}");
            }
        }
    }
}
