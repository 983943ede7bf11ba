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

/// `isopanel analyze configs/NAME.toml --out DIR`, asserting success.
fn analyze_into(name: &str, out: &Path, threads: Option<usize>) {
    let o = isopanel(
        &[
            "analyze",
            config(name).to_str().unwrap(),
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
            BTreeSet::from(["id", "mold", "kind", "k_mean", "k1", "k2", "area"]),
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
