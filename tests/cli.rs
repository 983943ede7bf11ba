//! The CLI end to end on every shipped sample (`isopanel analyze
//! configs/NAME.toml`), checking the clustering against the samples'
//! analytic definitions, plus `sample --list` and `check`.

use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

use isopanel::mesh::samples::{self, PseudospherePiece, SpherePiece};
use isopanel::mesh::trimesh::TriMesh;
use serde_json::Value;

mod common;

const BIN: &str = env!("CARGO_BIN_EXE_isopanel");

fn config(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("configs/{name}.toml"))
}

fn isopanel(args: &[&str], threads: Option<usize>) -> std::process::Output {
    let mut cmd = Command::new(BIN);
    cmd.args(args);
    if let Some(t) = threads {
        cmd.env("RAYON_NUM_THREADS", t.to_string());
    }
    cmd.output().unwrap()
}

/// `isopanel analyze configs/NAME.toml --out DIR` with the k-means
/// clustering these tests check pinned (`common::kmeans_config`),
/// asserting success.
fn analyze_into(name: &str, out: &Path, threads: Option<usize>) {
    let o = isopanel(
        &[
            "analyze",
            common::kmeans_config(name).to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        threads,
    );
    assert_eq!(
        o.status.code(),
        Some(0),
        "{name}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        o.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

struct Result {
    json: Value,
    dir: tempfile::TempDir,
}

impl Result {
    fn molds(&self) -> &Vec<Value> {
        self.json["molds"].as_array().unwrap()
    }
    fn panels(&self) -> &Vec<Value> {
        self.json["panels"].as_array().unwrap()
    }
    fn kinds(&self) -> BTreeSet<String> {
        self.molds()
            .iter()
            .map(|m| m["kind"].as_str().unwrap().to_string())
            .collect()
    }
    fn out(&self) -> PathBuf {
        self.dir.path().join("out")
    }
}

fn analyze(name: &str) -> Result {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    analyze_into(name, &out, None);
    let json: Value =
        serde_json::from_slice(&fs::read(out.join("analysis.json")).unwrap()).unwrap();
    let r = Result { json, dir };
    check_consistent(name, &r);
    r
}

/// The JSON has exactly the documented fields, every panel is in exactly
/// the mold it names, ids follow the conventions.
fn check_consistent(name: &str, r: &Result) {
    let obj = r.json.as_object().unwrap();
    assert_eq!(
        obj.keys().collect::<Vec<_>>(),
        ["molds", "panels"],
        "{name}"
    );
    let mut seen = BTreeSet::new();
    for m in r.molds() {
        let keys: BTreeSet<&str> = m.as_object().unwrap().keys().map(|k| k.as_str()).collect();
        assert_eq!(
            keys,
            BTreeSet::from(["id", "kind", "curvature", "panels"]),
            "{name}"
        );
        let id = m["id"].as_str().unwrap();
        let kind = m["kind"].as_str().unwrap();
        let k = m["curvature"].as_f64().unwrap();
        match kind {
            "plane" => assert!(id == "F" && k == 0.0, "{name}: {m}"),
            "sphere" => assert!(id.starts_with('S') && k > 0.0, "{name}: {m}"),
            "pseudosphere" => assert!(id.starts_with('N') && k < 0.0, "{name}: {m}"),
            _ => panic!("{name}: unknown kind {kind}"),
        }
        for p in m["panels"].as_array().unwrap() {
            let pid = p.as_str().unwrap();
            assert!(seen.insert(pid.to_string()), "{name}: {pid} in two molds");
            let panel = r.panels().iter().find(|q| q["id"] == *p).unwrap();
            assert_eq!(panel["mold"].as_str(), Some(id), "{name}: {pid}");
            assert_eq!(panel["kind"].as_str(), Some(kind), "{name}: {pid}");
            assert_eq!(panel["mold_k"].as_f64(), Some(k), "{name}: {pid}");
        }
    }
    assert_eq!(
        seen.len(),
        r.panels().len(),
        "{name}: every panel has a mold"
    );
    for p in r.panels() {
        let keys: BTreeSet<&str> = p.as_object().unwrap().keys().map(|k| k.as_str()).collect();
        assert_eq!(
            keys,
            BTreeSet::from(["id", "mold", "kind", "k_mean", "k1", "k2", "area", "mold_k"]),
            "{name}"
        );
        let (k1, k2) = (p["k1"].as_f64().unwrap(), p["k2"].as_f64().unwrap());
        assert!(k1 >= k2, "{name}: {p}");
        assert!(p["area"].as_f64().unwrap() > 0.0, "{name}: {p}");
    }
}

/// Grid-mode panel ids R01C01.. in row-major order.
fn assert_grid_ids(r: &Result, rows: usize, cols: usize) {
    let ids: Vec<&str> = r
        .panels()
        .iter()
        .map(|p| p["id"].as_str().unwrap())
        .collect();
    let want: Vec<String> = (1..=rows)
        .flat_map(|i| (1..=cols).map(move |j| format!("R{i:02}C{j:02}")))
        .collect();
    assert_eq!(ids, want);
}

/// The panels tile the sample: their areas add up to the sample's area.
fn assert_area_covers(name: &str, r: &Result) {
    let total: f64 = r.panels().iter().map(|p| p["area"].as_f64().unwrap()).sum();
    let surface = TriMesh::from_grid(&samples::sample_grid(name).unwrap()).area();
    let rel = (total - surface).abs() / surface;
    assert!(
        rel < 1e-3,
        "{name}: panel areas {total} vs surface {surface} ({rel:.2e})"
    );
}

/// Vertex colours of a binary PLY written by isopanel.
fn ply_colors(path: &Path) -> (usize, usize, Vec<[u8; 3]>) {
    let bytes = fs::read(path).unwrap();
    let end = b"end_header\n";
    let h = bytes.windows(end.len()).position(|w| w == end).unwrap() + end.len();
    let header = std::str::from_utf8(&bytes[..h]).unwrap();
    let count = |el: &str| -> usize {
        header
            .lines()
            .find_map(|l| l.strip_prefix(&format!("element {el} ")))
            .unwrap()
            .parse()
            .unwrap()
    };
    let (nv, nf) = (count("vertex"), count("face"));
    let colors = (0..nv)
        .map(|i| {
            let o = h + 15 * i + 12;
            [bytes[o], bytes[o + 1], bytes[o + 2]]
        })
        .collect();
    (nv, nf, colors)
}

#[test]
fn dome_gets_only_sphere_molds() {
    let r = analyze("dome");
    assert_grid_ids(&r, 7, 12);
    assert_eq!(r.kinds(), BTreeSet::from(["sphere".to_string()]));
    assert!(r.molds().len() <= 5);
    assert_area_covers("dome", &r);
}

#[test]
fn hypar_gets_no_sphere_molds() {
    let r = analyze("hypar");
    assert!(r.kinds().contains("pseudosphere"));
    assert!(!r.kinds().contains("sphere"), "{:?}", r.kinds());
    for p in r.panels() {
        assert!(p["k_mean"].as_f64().unwrap() < 0.0, "{p}");
    }
    assert_area_covers("hypar", &r);
}

#[test]
fn vault_gets_only_the_flat_mold() {
    let r = analyze("vault");
    assert_grid_ids(&r, 7, 11);
    assert_eq!(r.molds().len(), 1);
    assert_eq!(r.molds()[0]["id"], "F");
    assert_eq!(r.molds()[0]["panels"].as_array().unwrap().len(), 77);
    // Cylinder of radius 12 m: K = 0, so |K|·R² is the estimation error.
    let worst = r
        .panels()
        .iter()
        .map(|p| p["k_mean"].as_f64().unwrap().abs() * 144.0)
        .fold(0.0, f64::max);
    assert!(worst < 1e-3, "|K|·R² = {worst:.2e}");
    assert_area_covers("vault", &r);
}

#[test]
fn pseudosphere_piece_gets_one_pseudosphere_mold_of_its_curvature() {
    let a = PseudospherePiece::default().a;
    let want = -1.0 / (a * a);
    let r = analyze("pseudosphere-piece");
    assert_eq!(r.molds().len(), 1, "{:?}", r.molds());
    let m = &r.molds()[0];
    assert_eq!(m["id"], "N1");
    assert_eq!(m["panels"].as_array().unwrap().len(), 16);
    let k = m["curvature"].as_f64().unwrap();
    let rel = (k - want).abs() / want.abs();
    assert!(rel < 0.01, "K = {k}, −1/a² = {want}, rel {rel:.2e}");
    assert_area_covers("pseudosphere-piece", &r);
}

#[test]
fn sphere_piece_gets_one_sphere_mold_of_its_curvature() {
    let radius = SpherePiece::default().radius;
    let want = 1.0 / (radius * radius);
    let r = analyze("sphere-piece");
    assert_eq!(r.molds().len(), 1, "{:?}", r.molds());
    let m = &r.molds()[0];
    assert_eq!(m["id"], "S1");
    let k = m["curvature"].as_f64().unwrap();
    let rel = (k - want).abs() / want;
    assert!(rel < 0.005, "K = {k}, 1/R² = {want}, rel {rel:.2e}");
    for p in r.panels() {
        let kp = p["k_mean"].as_f64().unwrap();
        assert!((kp - want).abs() / want < 0.005, "{p}");
    }
    assert_area_covers("sphere-piece", &r);
}

#[test]
fn wave_roof_gets_all_three_kinds_and_pictures() {
    let r = analyze("wave-roof");
    assert_grid_ids(&r, 20, 20);
    let kinds = r.kinds();
    assert_eq!(
        kinds,
        BTreeSet::from(["plane", "sphere", "pseudosphere"].map(String::from))
    );
    let spheres = r.molds().iter().filter(|m| m["kind"] == "sphere").count();
    let pseudo = r
        .molds()
        .iter()
        .filter(|m| m["kind"] == "pseudosphere")
        .count();
    assert!((1..=5).contains(&spheres) && (1..=5).contains(&pseudo));
    assert_area_covers("wave-roof", &r);

    // Both pictures: 400 panels of 32 × 32 vertices.
    let (nv, nf, curv) = ply_colors(&r.out().join("analysis-curvature.ply"));
    assert_eq!((nv, nf), (400 * 32 * 32, 400 * 31 * 31));
    let (nv2, _, molds) = ply_colors(&r.out().join("analysis-molds.ply"));
    assert_eq!(nv2, nv);
    // Mold picture: every panel in its kind's colour (Fig. 1).
    for (i, p) in r.panels().iter().enumerate() {
        let want = match p["kind"].as_str().unwrap() {
            "sphere" => [220, 40, 40],
            "pseudosphere" => [40, 90, 220],
            _ => [255, 255, 255],
        };
        assert!(
            molds[i * 1024..(i + 1) * 1024].iter().all(|c| *c == want),
            "{p}"
        );
    }
    // Curvature picture: reddish where K > 0, bluish where K < 0.
    let panel_of = |kind: &str| r.panels().iter().position(|p| p["kind"] == kind).unwrap();
    let centre = |i: usize| curv[i * 1024 + 16 * 32 + 16];
    let (s, n) = (centre(panel_of("sphere")), centre(panel_of("pseudosphere")));
    assert!(s[0] > s[2], "sphere panel colour {s:?}");
    assert!(n[2] > n[0], "pseudosphere panel colour {n:?}");
}

#[test]
fn same_config_twice_gives_identical_bytes_whatever_the_threads() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    analyze_into("wave-roof", &a, Some(1));
    analyze_into("wave-roof", &b, Some(2));
    for f in [
        "analysis.json",
        "analysis-curvature.ply",
        "analysis-molds.ply",
    ] {
        let (x, y) = (fs::read(a.join(f)).unwrap(), fs::read(b.join(f)).unwrap());
        assert!(x == y, "{f} differs between runs");
    }
    // And again into the same directory, replacing it.
    let before = fs::read(a.join("analysis.json")).unwrap();
    analyze_into("wave-roof", &a, None);
    assert_eq!(fs::read(a.join("analysis.json")).unwrap(), before);
    let left: Vec<_> = fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect::<BTreeSet<_>>()
        .into_iter()
        .collect();
    assert_eq!(left, ["a", "b"], "no temporary directories left");
}

#[test]
fn sample_list_names_every_shipped_sample() {
    let o = isopanel(&["sample", "--list"], None);
    assert_eq!(o.status.code(), Some(0));
    let out = String::from_utf8(o.stdout).unwrap();
    for name in [
        "dome",
        "hypar",
        "vault",
        "sphere-piece",
        "pseudosphere-piece",
        "wave-roof",
        "helicoid-catenoid",
    ] {
        assert!(
            out.lines()
                .any(|l| l.split_whitespace().next() == Some(name)),
            "{name} missing:\n{out}"
        );
        assert!(config(name).is_file(), "configs/{name}.toml");
        let obj = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("samples/{name}.obj"));
        assert!(obj.is_file(), "samples/{name}.obj");
    }
}

#[test]
fn check_prints_the_resolved_config() {
    let o = isopanel(&["check", config("wave-roof").to_str().unwrap()], None);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let text = String::from_utf8(o.stdout).unwrap();
    let v: toml::Table = toml::from_str(&text).unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = v["project"]["output"].as_str().unwrap();
    assert_eq!(Path::new(out), root.join("out/wave-roof"));
    let path = v["surface"]["path"].as_str().unwrap();
    assert_eq!(Path::new(path), root.join("samples/wave-roof.obj"));
    assert_eq!(v["layout"]["rows"].as_integer(), Some(20));
    // Defaults not written in the file are filled in.
    assert_eq!(v["registration"]["iterations"].as_integer(), Some(30));
    assert_eq!(v["registration"]["lambda_iso"].as_float(), Some(1.0));
    assert!(v["tolerance"]["l_err_max"].as_float().is_some());
    // The printed config is itself a valid config that resolves the same.
    let dir = tempfile::tempdir().unwrap();
    let again = dir.path().join("resolved.toml");
    fs::write(&again, &text).unwrap();
    let o2 = isopanel(&["check", again.to_str().unwrap()], None);
    assert_eq!(
        o2.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o2.stderr)
    );
    assert_eq!(String::from_utf8(o2.stdout).unwrap(), text);
    // After the config, what the surface is and what the layout makes of it.
    let report: Vec<&str> = text.lines().filter(|l| l.starts_with("# ")).collect();
    let surface = format!(
        "# surface: {} (OBJ)",
        root.join("samples/wave-roof.obj").display()
    );
    for want in [
        surface.as_str(),
        "# mesh: 25921 vertices, 25600 faces (0 triangles, 25600 quads, 0 larger polygons)",
        "# irregular vertices: 0 (interior vertices not on 4 quads or 6 triangles)",
        "# topology: disk: 25921 vertices, 51520 edges, 25600 faces, 1 boundary loop",
        "# structured quad grid: yes, 161 × 161 vertices",
        "# texture coordinates: none",
        "# parametrization: grid (layout.param unset: a structured quad grid keeps its own indices)",
        "# corners: the grid's four corners",
        "# size: 40 × 40 × 7.84 m (bounding box; diagonal 57.1 m)",
        "# layout: 20 × 20 = 400 panels of about 2.08 × 2.02 m, 32 × 32 vertices each",
    ] {
        assert!(report.contains(&want), "`{want}` not in:\n{}", report.join("\n"));
    }
    assert!(
        o.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// A job folder: `surface.obj` holding `obj`, `job.toml` in `units` with
/// `layout` lines.
fn check_job(obj: &str, units: &str, layout: &str) -> (tempfile::TempDir, std::process::Output) {
    let d = tempfile::tempdir().unwrap();
    fs::write(d.path().join("surface.obj"), obj).unwrap();
    let cfg = d.path().join("job.toml");
    fs::write(
        &cfg,
        format!(
            "[project]\nunits = \"{units}\"\n[surface]\npath = \"surface.obj\"\n[layout]\n{layout}"
        ),
    )
    .unwrap();
    let o = isopanel(&["check", cfg.to_str().unwrap()], None);
    (d, o)
}

/// An `n × n` vertex grid over [0, 8] m², flat, each quad split into two
/// triangles along alternating diagonals (a valence-8 vertex next to a
/// valence-4 one), optionally with `vt` = (x, y) / 8.
fn triangulated_square(n: usize, vt: bool) -> String {
    let mut s = String::new();
    let h = 8.0 / (n - 1) as f64;
    for i in 0..n {
        for j in 0..n {
            s += &format!("v {} {} 0\n", j as f64 * h, i as f64 * h);
            if vt {
                s += &format!("vt {} {}\n", j as f64 * h / 8.0, i as f64 * h / 8.0);
            }
        }
    }
    let c = |v: usize| {
        if vt {
            format!("{v}/{v}")
        } else {
            v.to_string()
        }
    };
    for i in 0..n - 1 {
        for j in 0..n - 1 {
            let a = i * n + j + 1;
            let (b, cc, d) = (a + 1, a + n + 1, a + n);
            let t = if (i + j) % 2 == 0 {
                [[a, b, cc], [a, cc, d]]
            } else {
                [[a, b, d], [b, cc, d]]
            };
            for t in t {
                s += &format!("f {} {} {}\n", c(t[0]), c(t[1]), c(t[2]));
            }
        }
    }
    s
}

#[test]
fn check_reports_a_triangle_mesh_and_the_panels_it_will_make() {
    let (_d, o) = check_job(&triangulated_square(17, false), "m", "rows = 2\ncols = 2\n");
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let text = String::from_utf8(o.stdout).unwrap();
    for want in [
        "# mesh: 289 vertices, 512 faces (512 triangles, 0 quads, 0 larger polygons)",
        "# irregular vertices: 225 (interior vertices not on 4 quads or 6 triangles)",
        "# topology: disk: 289 vertices, 800 edges, 512 faces, 1 boundary loop",
        "# structured quad grid: no (face 1 has 3 corners)",
        "# texture coordinates: none",
        "# parametrization: harmonic (layout.param unset: not a structured grid, no complete texture coordinates)",
        // the square's corners, counter-clockwise from the first in the file
        "# corners: vertices 1, 17, 289, 273, found automatically (the four sharpest turns of the boundary; set layout.corners to choose others)",
        "# size: 8 × 8 × 0 m (bounding box; diagonal 11.3 m)",
        "# layout: 2 × 2 = 4 panels of about 4 × 4 m, 32 × 32 vertices each",
    ] {
        assert!(text.contains(want), "`{want}` not in:\n{text}");
    }
    // with texture coordinates `auto` picks them
    let (_d, o) = check_job(&triangulated_square(17, true), "m", "rows = 2\ncols = 2\n");
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(
        text.contains("# texture coordinates: one (u, v) per vertex"),
        "{text}"
    );
    assert!(
        text.contains(
            "# parametrization: uv (layout.param unset: every vertex has texture coordinates)"
        ),
        "{text}"
    );
    // given corners are reported, and must lie on the boundary
    let (_d, o) = check_job(
        &triangulated_square(17, false),
        "m",
        "rows = 2\ncols = 2\nparam = \"harmonic\"\ncorners = [1, 17, 289, 273]\n",
    );
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(
        text.contains("# corners: vertices 1, 17, 289, 273 (layout.corners)"),
        "{text}"
    );
    // the sides between them give the panels' size
    assert!(
        text.contains("# layout: 2 × 2 = 4 panels of about 4 × 4 m, 32 × 32 vertices each"),
        "{text}"
    );
    // corners clockwise: refused as `run` refuses them, with the order to use
    let (_d, o) = check_job(
        &triangulated_square(17, false),
        "m",
        "rows = 2\ncols = 4\ncorners = [1, 273, 289, 17]\n",
    );
    let msg = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{msg}");
    assert!(
        msg.contains("layout.corners")
            && msg.contains("counter-clockwise")
            && msg.contains("in the order 1, 17, 289, 273"),
        "{msg}"
    );
    let (_d, o) = check_job(
        &triangulated_square(17, false),
        "m",
        "rows = 2\ncols = 2\ncorners = [1, 17, 289, 20]\n",
    );
    let msg = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{msg}");
    assert!(
        msg.contains("layout.corners") && msg.contains("vertex 20 is not on the boundary"),
        "{msg}"
    );
    // "grid" and "uv" that the surface cannot give
    for (param, needle) in [
        ("grid", "needs a structured quad grid"),
        ("uv", "needs one texture coordinate per vertex, and"),
    ] {
        let (_d, o) = check_job(
            &triangulated_square(9, false),
            "m",
            &format!("rows = 2\ncols = 2\nparam = \"{param}\"\n"),
        );
        let msg = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{msg}");
        assert!(
            msg.contains("layout.param") && msg.contains(needle),
            "{msg}"
        );
    }
}

#[test]
fn check_refuses_a_closed_tube_in_grid_mode() {
    // a cylinder of radius 3 m, 24 quads around, 6 along: closed around, open at both ends
    let (n, m) = (24, 7);
    let mut obj = String::new();
    for i in 0..m {
        for k in 0..n {
            let a = k as f64 * std::f64::consts::TAU / n as f64;
            obj += &format!("v {} {} {}\n", 3.0 * a.cos(), 3.0 * a.sin(), i as f64);
        }
    }
    for i in 0..m - 1 {
        for k in 0..n {
            let v = |i: usize, k: usize| i * n + k % n + 1;
            obj += &format!(
                "f {} {} {} {}\n",
                v(i, k),
                v(i, k + 1),
                v(i + 1, k + 1),
                v(i + 1, k)
            );
        }
    }
    let (d, o) = check_job(&obj, "m", "rows = 2\ncols = 2\n");
    let msg = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{msg}");
    assert!(o.stdout.is_empty());
    assert_eq!(msg.lines().count(), 1, "{msg}");
    let file = d.path().join("surface.obj").display().to_string();
    for want in [
        file.as_str(),
        "has 2 boundary loops",
        "tube open at both ends",
        "cut a tube open along a seam",
        "layout.mode = \"groups\"",
    ] {
        assert!(msg.contains(want), "`{want}` not in {msg}");
    }
    // `run` refuses it the same way, before writing anything
    let cfg = d.path().join("job.toml");
    let r = isopanel(&["run", cfg.to_str().unwrap()], None);
    assert_eq!(r.status.code(), Some(2));
    assert_eq!(String::from_utf8_lossy(&r.stderr), msg);
    assert!(!d.path().join("out").exists());
    // in groups mode holes are fine: it reports the topology
    let (_d, o) = check_job(&obj, "m", "mode = \"groups\"\n");
    let text = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(text.contains("# topology: annulus (a disk with a hole, or an open tube): 168 vertices, 312 edges, 144 faces, 2 boundary loops"), "{text}");
    assert!(
        text.contains("# layout: 1 panel (one per OBJ group), 32 × 32 vertices each"),
        "{text}"
    );
}

/// The wave roof's OBJ with every coordinate times `scale`.
fn scaled_wave_roof(scale: f64) -> String {
    let m = isopanel::mesh::read_obj(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("samples/wave-roof.obj"),
    )
    .unwrap();
    let mut s = String::new();
    for p in &m.vertices {
        s += &format!("v {} {} {}\n", p.x * scale, p.y * scale, p.z * scale);
    }
    for f in &m.faces {
        s += &format!("f {} {} {} {}\n", f[0] + 1, f[1] + 1, f[2] + 1, f[3] + 1);
    }
    s
}

#[test]
fn check_says_which_units_an_implausible_size_was_drawn_in() {
    // in mm but declared in m: 57 km across, beyond what any job may span
    let (_d, o) = check_job(&scaled_wave_roof(1000.0), "m", "rows = 20\ncols = 20\n");
    let msg = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{msg}");
    for want in [
        "surface.obj",
        "57.11 km across",
        "is it in mm? then set project.units = \"mm\"",
    ] {
        assert!(msg.contains(want), "`{want}` not in {msg}");
    }
    // in cm but declared in m: 5.7 km, a warning naming cm
    let (_d, o) = check_job(&scaled_wave_roof(100.0), "m", "rows = 20\ncols = 20\n");
    let msg = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{msg}");
    let want = "the surface is 5710 m across, implausible for a building's skin (between 0.2 m and 2000 m): \
                is it in cm? set project.units = \"cm\"";
    assert!(
        msg.starts_with("isopanel: warning: ") && msg.contains(want),
        "{msg}"
    );
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("# warning: ") && text.contains(want),
        "{text}"
    );
    // the same file declared in cm: no warning, sizes in cm and m
    let (_d, o) = check_job(&scaled_wave_roof(100.0), "cm", "rows = 20\ncols = 20\n");
    assert!(
        o.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains(
            "# size: 4000 × 4000 × 784 cm (bounding box; diagonal 5710 cm) = 40 × 40 × 7.84 m"
        ),
        "{text}"
    );
    assert!(text.contains("panels of about 2.08 × 2.02 m"), "{text}");
}

#[test]
fn groups_mode_uses_one_panel_per_obj_group() {
    use isopanel::mesh::io::{write_obj_groups, ObjWriteOptions};
    use isopanel::mesh::samples::ParamSurface;
    use isopanel::mesh::Grid;
    // The sphere piece cut into 2 × 3 groups named like a workshop would.
    let s = SpherePiece::default();
    let mut groups = Vec::new();
    for i in 0..2 {
        for j in 0..3 {
            let u = (i as f64 / 2.0, (i + 1) as f64 / 2.0);
            let v = (j as f64 / 3.0, (j + 1) as f64 / 3.0);
            groups.push((
                format!("west-{i}-{j}"),
                Grid::from_fn(17, 13, u, v, |u, v| s.eval(u, v)),
            ));
        }
    }
    let dir = tempfile::tempdir().unwrap();
    write_obj_groups(
        &dir.path().join("roof.obj"),
        &groups,
        &ObjWriteOptions::default(),
    )
    .unwrap();
    let cfg = dir.path().join("roof.toml");
    fs::write(
        &cfg,
        "[project]\nunits = \"m\"\n[surface]\npath = \"roof.obj\"\n[layout]\nmode = \"groups\"\nresolution = 24\n",
    )
    .unwrap();
    let o = isopanel(&["analyze", cfg.to_str().unwrap(), "--quiet"], None);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(o.stdout.is_empty());
    let json: Value =
        serde_json::from_slice(&fs::read(dir.path().join("out/roof/analysis.json")).unwrap())
            .unwrap();
    let ids: Vec<&str> = json["panels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["id"].as_str().unwrap())
        .collect();
    let want: Vec<&str> = groups.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(ids, want);
    let molds = json["molds"].as_array().unwrap();
    assert_eq!(molds.len(), 1);
    let k = molds[0]["curvature"].as_f64().unwrap();
    let want_k = 1.0 / (s.radius * s.radius);
    assert!((k - want_k).abs() / want_k < 0.005, "K = {k}");
    let (nv, _, _) = ply_colors(&dir.path().join("out/roof/analysis-molds.ply"));
    assert_eq!(nv, 6 * 24 * 24);
}

#[test]
fn check_warns_on_a_tiny_surface_naming_the_unit_it_was_likely_drawn_in() {
    // a 40 m square written in m but declared in mm: 56.6 mm across; of the
    // metric units m makes it a building (cm a 0.57 m model), ft would too but
    // a metric slip is likelier
    let obj = "v 0 0 0\nv 40 0 0\nv 40 40 0\nv 0 40 0\nf 1 2 3 4\n";
    let (_d, o) = check_job(obj, "mm", "rows = 1\ncols = 1\n");
    let msg = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{msg}");
    assert!(
        msg.contains("the surface is 56.6 mm across (0.0566 m), implausible for a building's skin (between 0.2 m and 2000 m): is it in m? set project.units = \"m\""),
        "{msg}"
    );
}

#[test]
fn a_closed_pipe_ends_the_process_quietly() {
    // `isopanel sample --list | head -0`: the reader is gone before the
    // first line; the process ends by SIGPIPE, with no "internal error".
    use std::os::fd::FromRawFd;
    use std::os::unix::process::ExitStatusExt;
    let mut fds = [0; 2];
    // SAFETY: a fresh pipe; the read end is closed before the child starts,
    // the write end is owned by the Stdio from then on.
    let stdout = unsafe {
        assert_eq!(libc::pipe(fds.as_mut_ptr()), 0);
        libc::close(fds[0]);
        std::process::Stdio::from_raw_fd(fds[1])
    };
    let out = Command::new(env!("CARGO_BIN_EXE_isopanel"))
        .args(["sample", "--list"])
        .stdout(stdout)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.is_empty(), "stderr: {err}");
    assert_eq!(out.status.signal(), Some(libc::SIGPIPE), "{:?}", out.status);
}
