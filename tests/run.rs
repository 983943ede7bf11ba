//! `isopanel run` end to end through the real binary on the shipped
//! configs (`docs/design.md`, "The pipeline"): every sample runs and writes every output; the dome
//! gets spheres only; the vault flat molds only, with cut outlines that are
//! exact unrollings; the wave roof all three kinds and the acceptance
//! numbers; the bytes do not depend on the thread count; failing panels
//! give exit 1 with everything written; a failed or interrupted run leaves
//! the previous outputs alone; and independent clients (ezdxf, trimesh,
//! headless Chromium) accept the files of real runs.
//!
//! Each shipped sample is run once per test binary and shared by the tests.

use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;
use std::time::Duration;

use isopanel::config::Config;
use isopanel::mesh::io::read_obj_grid;
use isopanel::mesh::Grid;
use isopanel::pipeline::analyze::analyze;
use serde_json::{json, Value};

mod common;
mod print;
use common::{PANEL_KEYS, SUMMARY_KEYS};

const BIN: &str = env!("CARGO_BIN_EXE_isopanel");
const SAMPLES: [&str; 6] = [
    "dome",
    "hypar",
    "vault",
    "sphere-piece",
    "pseudosphere-piece",
    "wave-roof",
];

/// The shipped config of `name` with the k-means clustering these tests
/// were written against pinned (`common::kmeans_config`).
fn config(name: &str) -> PathBuf {
    common::kmeans_config(name)
}

/// A finished `isopanel run`.
struct Run {
    _dir: tempfile::TempDir,
    out: PathBuf,
    code: Option<i32>,
    stdout: String,
    stderr: String,
}

impl Run {
    fn report(&self) -> Value {
        serde_json::from_slice(&fs::read(self.out.join("report.json")).unwrap()).unwrap()
    }
    fn manifest(&self) -> Value {
        serde_json::from_slice(&fs::read(self.out.join("manifest.json")).unwrap()).unwrap()
    }
    fn path(&self, rel: &str) -> PathBuf {
        self.out.join(rel)
    }
}

fn isopanel(cfg: &Path, out: &Path, threads: Option<usize>, quiet: bool) -> std::process::Output {
    let mut cmd = Command::new(BIN);
    cmd.arg("run").arg(cfg).arg("--out").arg(out);
    if quiet {
        cmd.arg("--quiet");
    }
    if let Some(t) = threads {
        cmd.env("RAYON_NUM_THREADS", t.to_string());
    }
    cmd.output().unwrap()
}

fn run_config(cfg: &Path, threads: Option<usize>, quiet: bool) -> Run {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = isopanel(cfg, &out, threads, quiet);
    Run {
        _dir: dir,
        out,
        code: o.status.code(),
        stdout: String::from_utf8_lossy(&o.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&o.stderr).into_owned(),
    }
}

/// The run of shipped sample `name` (once per test binary).
fn sample(name: &str) -> &'static Run {
    static RUNS: [OnceLock<Run>; 6] = [const { OnceLock::new() }; 6];
    let k = SAMPLES.iter().position(|s| *s == name).expect("a sample");
    RUNS[k].get_or_init(|| {
        let r = run_config(&config(name), None, false);
        eprintln!("{name}: exit {:?}\n{}{}", r.code, r.stdout, r.stderr);
        r
    })
}

fn num(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("`{key}` missing or not a number in {v}"))
}

fn arr<'a>(v: &'a Value, key: &str) -> &'a Vec<Value> {
    v[key].as_array().unwrap()
}

fn kinds(report: &Value) -> BTreeSet<String> {
    arr(report, "molds")
        .iter()
        .map(|m| m["kind"].as_str().unwrap().to_string())
        .collect()
}

/// Every file under `dir`, relative, `/`-separated, sorted.
fn files(dir: &Path) -> BTreeSet<String> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeSet<String>) {
        for e in fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                let rel: Vec<String> = p
                    .strip_prefix(root)
                    .unwrap()
                    .components()
                    .map(|c| c.as_os_str().to_string_lossy().into_owned())
                    .collect();
                out.insert(rel.join("/"));
            }
        }
    }
    let mut s = BTreeSet::new();
    walk(dir, dir, &mut s);
    s
}

fn sha256_hex(path: &Path) -> String {
    use sha2::{Digest, Sha256};
    Sha256::digest(fs::read(path).unwrap())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The report's documented fields, a file for every panel and mold, and a
/// manifest that hashes every other output correctly.
fn check_outputs(name: &str, r: &Run) {
    check_outputs_of(name, &config(name), r)
}

/// [`check_outputs`] of a run of the config `cfg`.
fn check_outputs_of(name: &str, cfg: &Path, r: &Run) {
    let rep = r.report();
    // The machine the config names: every block must fit it (turned 90° if need be).
    let envelope = Config::load(cfg).unwrap().machine.envelope_mm;
    let bed = (envelope[0].min(envelope[1]), envelope[0].max(envelope[1]));
    let s = &rep["summary"];
    for key in SUMMARY_KEYS {
        assert!(!s[key].is_null(), "{name}: summary.{key} missing");
    }
    let panels = arr(&rep, "panels");
    let molds = arr(&rep, "molds");
    assert_eq!(s["panels"].as_u64(), Some(panels.len() as u64), "{name}");
    assert_eq!(s["molds"].as_u64(), Some(molds.len() as u64), "{name}");
    let have = files(&r.out);
    let mut want: BTreeSet<String> = [
        "report.json",
        "report.csv",
        "report.html",
        "manifest.json",
        "paneled.ply",
        "deviation.ply",
        "analysis.json",
        "analysis-curvature.ply",
        "analysis-molds.ply",
        "molds.csv",
        ".isopanel-output",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for p in panels {
        for key in PANEL_KEYS {
            assert!(!p[key].is_null(), "{name}: panel.{key} missing in {p}");
        }
        let id = p["id"].as_str().unwrap();
        assert_eq!(p["dxf"].as_str().unwrap(), format!("cut/{id}.dxf"));
        want.insert(format!("cut/{id}.dxf"));
        want.insert(format!("panels/{id}-placed.obj"));
        want.insert(format!("panels/{id}-on-mold.obj"));
    }
    for m in molds {
        let id = m["id"].as_str().unwrap();
        if m["kind"] == "plane" {
            assert!(
                m["stl"].is_null() && m["radius_mm"].is_null(),
                "{name}: {m}"
            );
        } else if m["error"].is_string() {
            // A mold that cannot be milled: no block, every panel failing.
            assert!(
                m["stl"].is_null() && arr(m, "blocks").is_empty(),
                "{name}: {m}"
            );
            assert_eq!(m["failed"], json!(arr(m, "panels").len()), "{name}: {m}");
            // Its blanks are still cut (flat pattern and cut file). A mold that
            // was built but cannot be milled on this machine keeps its pins
            // and setup sheets (a larger machine mills it): all or none.
            let pinned = have.contains(&format!("molds/{id}/holes.csv"));
            if pinned {
                want.insert(format!("molds/{id}/holes.csv"));
            }
            for p in arr(m, "panels") {
                let p = p.as_str().unwrap();
                want.insert(format!("panels/{p}-flat.obj"));
                if pinned {
                    want.insert(format!("molds/{id}/setup/{p}.dxf"));
                }
            }
        } else {
            assert_eq!(m["stl"].as_str().unwrap(), format!("molds/{id}/"));
            assert!(num(m, "radius_mm") > 0.0, "{name}: {m}");
            let blocks = arr(m, "blocks");
            assert!(!blocks.is_empty(), "{name}: {m}");
            let mut stock = 0.0;
            for (k, b) in blocks.iter().enumerate() {
                assert_eq!(b["id"], format!("B{}", k + 1), "{name}: {m}");
                let stl = format!("molds/{id}/{id}-B{}.stl", k + 1);
                assert_eq!(b["stl"].as_str().unwrap(), stl);
                want.insert(stl);
                let size: Vec<f64> = arr(b, "size_mm")
                    .iter()
                    .map(|v| v.as_f64().unwrap())
                    .collect();
                let plan = (size[0].min(size[1]), size[0].max(size[1]));
                assert!(
                    plan.0 <= bed.0 && plan.1 <= bed.1 && size[2] <= envelope[2],
                    "{name}: block {b} does not fit the machine {envelope:?}"
                );
                let v = size[0] * size[1] * size[2] * 1e-9;
                assert!((num(b, "stock_m3") - v).abs() <= 1e-12 * v, "{name}: {b}");
                stock += v;
                // Every panel a block carries is on its mold.
                for p in arr(b, "panels") {
                    assert!(arr(m, "panels").contains(p), "{name}: {b}");
                }
            }
            assert!(
                (num(m, "stock_m3") - stock).abs() <= 1e-9 * stock,
                "{name}: {m}"
            );
            want.insert(format!("molds/{id}/assembly.dxf"));
            want.insert(format!("molds/{id}/holes.csv"));
            for p in arr(m, "panels") {
                let p = p.as_str().unwrap();
                want.insert(format!("molds/{id}/setup/{p}.dxf"));
                want.insert(format!("panels/{p}-flat.obj"));
            }
        }
    }
    // With [stock]: the nested sheets, every placed part on one of them,
    // and no panel failing fits_sheet (every shipped config's blanks fit).
    if Config::load(cfg).unwrap().stock.is_some() {
        let n = &rep["nesting"];
        let sheets = n["sheets"]
            .as_u64()
            .unwrap_or_else(|| panic!("{name}: {n}"));
        assert!(sheets >= 1, "{name}: {n}");
        for k in 1..=sheets {
            want.insert(format!("sheets/sheet-{k:03}.dxf"));
        }
        want.insert("sheets/nesting.json".into());
        let nesting: Value =
            serde_json::from_str(&fs::read_to_string(r.path("sheets/nesting.json")).unwrap())
                .unwrap();
        assert_eq!(nesting["sheets"], json!(sheets), "{name}");
        assert_eq!(
            arr(&nesting, "parts").len() as u64,
            n["parts_placed"].as_u64().unwrap(),
            "{name}"
        );
    } else {
        assert!(rep["nesting"].is_null(), "{name}: nesting without [stock]");
    }
    assert!(
        have == want,
        "{name}: output files: unexpected {:?}, missing {:?}",
        have.difference(&want).collect::<Vec<_>>(),
        want.difference(&have).collect::<Vec<_>>()
    );
    // report.csv: `#` identification lines, a header and one row per panel.
    let csv = fs::read_to_string(r.path("report.csv")).unwrap();
    let table = csv.lines().filter(|l| !l.starts_with('#'));
    assert_eq!(table.count(), panels.len() + 1, "{name}");
    // molds.csv: a header, a row per block, a total per split mold and one for all.
    let csv = fs::read_to_string(r.path("molds.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().filter(|l| !l.starts_with('#')).collect();
    assert_eq!(
        rows[0], "mold,block,size_x_mm,size_y_mm,size_z_mm,stock_m3,panels,stl",
        "{name}"
    );
    let split: Vec<&Value> = molds
        .iter()
        .filter(|m| !arr(m, "blocks").is_empty())
        .collect();
    let n_blocks: usize = split.iter().map(|m| arr(m, "blocks").len()).sum();
    assert_eq!(rows.len(), 1 + n_blocks + split.len() + 1, "{name}");
    assert!(
        rows.last()
            .unwrap()
            .starts_with(&format!("total,{n_blocks} blocks,")),
        "{name}"
    );
    // The manifest hashes every other output (the marker aside) correctly.
    let man = r.manifest();
    assert_eq!(man["tool"], "isopanel");
    assert!(man["version"].is_string() && man["config"].is_object());
    assert!(!arr(&man, "timings").is_empty());
    let inputs = arr(&man, "inputs");
    assert!(inputs.len() >= 2, "{name}: config and surface hashed");
    for f in inputs {
        let p = Path::new(f["path"].as_str().unwrap());
        assert_eq!(f["sha256"].as_str().unwrap(), sha256_hex(p), "{name}: {f}");
    }
    let listed: BTreeSet<String> = arr(&man, "outputs")
        .iter()
        .map(|f| {
            let rel = f["path"].as_str().unwrap();
            assert_eq!(
                f["sha256"].as_str().unwrap(),
                sha256_hex(&r.path(rel)),
                "{name}: {rel}"
            );
            rel.to_string()
        })
        .collect();
    let mut expect = want.clone();
    expect.remove("manifest.json");
    expect.remove(".isopanel-output");
    assert_eq!(listed, expect, "{name}: manifest lists every output");
    // The OBJ panels are grids of the configured resolution.
    let cfg = Config::load(cfg).unwrap();
    let id = panels[0]["id"].as_str().unwrap();
    for which in ["placed", "on-mold"] {
        let g = read_obj_grid(&r.path(&format!("panels/{id}-{which}.obj"))).unwrap();
        assert_eq!(
            (g.rows, g.cols),
            (cfg.layout.resolution, cfg.layout.resolution)
        );
    }
}

/// Regression bounds of the shipped samples: `(name, L-err, δ_mold,avg,
/// δ_panel,max (both normalized), kink °)`, each 1.5–2× the figure measured
/// (in the comment: on 2026-12-17, the dome, hypar, vault and sphere piece on
/// 2026-12-18 after their layouts were split for 5000 × 2500 mm sheets;
/// δ_mold,avg and the flat samples' figures are at round-off level and get 2×). A result beyond its bound is a change
/// of the numerics to look at, not noise: the runs are deterministic.
const SAMPLE_BOUNDS: [(&str, f64, f64, f64, f64); 6] = [
    // measured (7 × 12 panels of 20 × 20): L-err 4.349e-6, δ_mold,avg 6.245e-11,
    // δ_panel,max 4.831e-5, kink 0.325°
    ("dome", 6.6e-6, 1.3e-10, 7.3e-5, 0.49),
    // measured (8 × 12 of 20 × 20): 8.021e-6, 1.961e-10, 1.270e-4, 0.567°
    ("hypar", 1.2e-5, 4e-10, 1.9e-4, 0.86),
    // measured (7 × 11 of 20 × 20): 4.521e-14, 5.180e-17, 3.682e-15, 0.574°
    // (flat molds: exact unrollings)
    ("vault", 9.1e-14, 1.1e-16, 7.4e-15, 0.87),
    // measured (5 × 11 of 20 × 20): 3.568e-6, 1.144e-12, 6.988e-7, 0.713°
    // (δ_panel,max is now the OBJ facets' chord error: the panels' vertices
    // no longer fall on the sample's)
    ("sphere-piece", 5.4e-6, 2.3e-12, 1.1e-6, 1.07),
    // measured: 8.808e-6, 3.562e-12, 5.240e-7, 1.049° (on the common piece;
    // 7.633e-6, 2.070e-12 on each panel's own placement); on 2026-12-18
    // (same layout): L-err 3.192e-6, δ_mold,avg 3.133e-12, the rest the same
    ("pseudosphere-piece", 4.8e-6, 4.2e-12, 7.9e-7, 1.58),
    // measured: 5.665e-6, 5.597e-12, 2.820e-5, 0.234° (on the common pieces)
    ("wave-roof", 8.5e-6, 1.2e-11, 4.3e-5, 0.35),
];

#[test]
fn every_shipped_sample_runs_end_to_end() {
    for (name, (bound_name, l_err, dm, dp, kink)) in SAMPLES.into_iter().zip(SAMPLE_BOUNDS) {
        assert_eq!(name, bound_name);
        let r = sample(name);
        assert_eq!(r.code, Some(0), "{name}: {}{}", r.stdout, r.stderr);
        check_outputs(name, r);
        let s = &r.report()["summary"];
        assert_eq!(s["pass"], true, "{name}");
        assert_eq!(s["failed"], 0, "{name}");
        // Progress on stderr as plain lines (not a terminal), no warnings.
        assert!(r.stderr.contains("registration: "), "{name}: {}", r.stderr);
        assert!(!r.stderr.contains("warning"), "{name}: {}", r.stderr);
        assert!(r.stdout.contains("pass, 0 fail"), "{name}: {}", r.stdout);
        eprintln!(
            "{name}: {} panels, {} molds ({:?}), δ_mold,avg {:.2e} (rel), δ_panel,max {:.3} mm, L-err {:.2e}, kink {:.3}°",
            s["panels"],
            s["molds"],
            kinds(&r.report()),
            num(s, "delta_mold_avg_rel"),
            num(s, "delta_panel_max"),
            num(s, "l_err"),
            num(s, "kink_max_deg")
        );
        for (key, bound) in [
            ("l_err", l_err),
            ("delta_mold_avg_rel", dm),
            ("delta_panel_max_rel", dp),
            ("kink_max_deg", kink),
        ] {
            assert!(
                num(s, key) <= bound,
                "{name}: {key} {:.4e} > its regression bound {bound:e}",
                num(s, key)
            );
        }
    }
}

/// The bounding box of a mold's blocks together (mm), from their STL files.
fn blocks_box(r: &Run, blocks: &[Value]) -> [f64; 3] {
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for b in blocks {
        let mut f = std::fs::File::open(r.path(b["stl"].as_str().unwrap())).unwrap();
        let mesh = stl_io::read_stl(&mut f).unwrap();
        for v in &mesh.vertices {
            for d in 0..3 {
                lo[d] = lo[d].min(v[d] as f64);
                hi[d] = hi[d].max(v[d] as f64);
            }
        }
    }
    [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]]
}

/// Every panel of a mold sits on one compact piece of it
/// (`docs/design.md`, "Molds"): on the wave roof each pseudosphere mold's
/// stock (the sum of its blocks' bounding boxes) is at most 1.5× the
/// largest sphere mold's. Before the common pieces N1 was a 63.8 m band (a 4,610 m³ box).
#[test]
fn wave_roof_molds_are_compact_pieces() {
    let r = sample("wave-roof");
    let rep = r.report();
    let mut stock: Vec<(String, String, [f64; 3], f64)> = Vec::new();
    for m in arr(&rep, "molds") {
        if m["kind"] == "plane" {
            continue;
        }
        let id = m["id"].as_str().unwrap().to_string();
        let size = blocks_box(&r, arr(m, "blocks"));
        let m3 = num(m, "stock_m3");
        eprintln!(
            "{id}: {:.0} × {:.0} × {:.0} mm, {m3:.3} m³",
            size[0], size[1], size[2]
        );
        stock.push((id, m["kind"].as_str().unwrap().to_string(), size, m3));
    }
    let sphere_max = stock
        .iter()
        .filter(|s| s.1 == "sphere")
        .map(|s| s.3)
        .fold(0.0f64, f64::max);
    assert!(sphere_max > 0.0);
    let mut negative = 0;
    for (id, kind, size, m3) in &stock {
        if kind == "pseudosphere" {
            negative += 1;
            assert!(
                *m3 <= 1.5 * sphere_max,
                "{id}: {m3:.3} m³ > 1.5 × {sphere_max:.3} m³ (largest sphere mold)"
            );
        }
        // Panels are ~2 × 2 m in plan: no piece much longer (measured ≤ 2.6 m).
        assert!(size[0].max(size[1]) < 3000.0, "{id}: {size:?} mm");
    }
    assert_eq!(negative, 5);
    let s = &rep["summary"];
    assert_eq!(s["failed"], 0);
    assert!(num(s, "l_err") <= 1.2e-5, "{s}");
    assert!(num(s, "delta_mold_avg_rel") <= 1e-9, "{s}");
}

#[test]
fn dome_gets_sphere_molds_only() {
    let rep = sample("dome").report();
    assert_eq!(kinds(&rep), BTreeSet::from(["sphere".to_string()]));
    let s = &rep["summary"];
    assert_eq!(s["positive"], s["panels"]);
    assert_eq!(
        (s["flat"].as_u64(), s["negative"].as_u64()),
        (Some(0), Some(0))
    );
}

/// `(closed, points)` of the LWPOLYLINEs on `layer` of a DXF file.
fn dxf_outlines(path: &Path, layer: &str) -> Vec<(bool, Vec<[f64; 2]>)> {
    let d = dxf::Drawing::load_file(path).unwrap();
    d.entities()
        .filter(|e| e.common.layer == layer)
        .filter_map(|e| match &e.specific {
            dxf::entities::EntityType::LwPolyline(p) => Some((
                p.is_closed(),
                p.vertices.iter().map(|v| [v.x, v.y]).collect(),
            )),
            _ => None,
        })
        .collect()
}

/// Boundary edge lengths of a 3-D grid in `boundary_loop` order, closing edge last.
fn boundary_edge_lengths(g: &Grid) -> Vec<f64> {
    let b = g.boundary_loop();
    (0..b.len())
        .map(|k| (g.pts[b[k]] - g.pts[b[(k + 1) % b.len()]]).norm())
        .collect()
}

#[test]
fn vault_is_flat_only_and_its_cut_outlines_are_exact_unrollings() {
    let r = sample("vault");
    let rep = r.report();
    assert_eq!(kinds(&rep), BTreeSet::from(["plane".to_string()]));
    assert!(!r.path("molds").exists(), "the flat mold is virtual");
    // The design panels at full precision (their boundary stays fixed).
    let cfg = Config::load(&config("vault")).unwrap();
    let a = analyze(&cfg).unwrap();
    let mm = cfg.mm_per_unit();
    let mut worst = 0.0f64;
    for (p, row) in a.panels.iter().zip(arr(&rep, "panels")) {
        assert_eq!(row["id"].as_str(), Some(p.id.as_str()));
        let cut = dxf_outlines(&r.path(&format!("cut/{}.dxf", p.id)), "CUT");
        assert_eq!(cut.len(), 1, "{}: one CUT outline", p.id);
        let (closed, pts) = &cut[0];
        assert!(closed, "{}: closed outline", p.id);
        let want: Vec<f64> = boundary_edge_lengths(&p.grid)
            .iter()
            .map(|l| l * mm)
            .collect();
        assert_eq!(pts.len(), want.len(), "{}", p.id);
        let n = pts.len();
        // Counter-clockwise (the part's rule), from the boundary's first
        // vertex: the boundary's edges forwards, or backwards when the
        // unrolling turned clockwise.
        let area2: f64 = (0..n)
            .map(|k| pts[k][0] * pts[(k + 1) % n][1] - pts[(k + 1) % n][0] * pts[k][1])
            .sum();
        assert!(area2 > 0.0, "{}: CUT runs clockwise", p.id);
        let mut got: Vec<f64> = (0..n)
            .map(|k| {
                let (a, b) = (pts[k], pts[(k + 1) % n]);
                ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
            })
            .collect();
        let off = |g: &[f64]| -> f64 { g.iter().zip(&want).map(|(g, w)| (g - w).powi(2)).sum() };
        let back: Vec<f64> = got.iter().rev().copied().collect();
        if off(&back) < off(&got) {
            got = back;
        }
        let num2: f64 = got.iter().zip(&want).map(|(g, w)| (g - w).powi(2)).sum();
        let den2: f64 = want.iter().map(|w| w * w).sum();
        let rel = (num2 / den2).sqrt();
        let l_err = num(row, "l_err");
        worst = worst.max(rel);
        assert!(
            rel <= l_err + 1e-12,
            "{}: outline edge lengths off by {rel:.3e} > the panel's L-err {l_err:.3e}",
            p.id
        );
        // And the unrolling is exact to round-off (measured: every panel
        // 4.49e-14 to 4.56e-14).
        assert!(l_err < 9.2e-14, "{}: L-err {l_err:.3e}", p.id);
    }
    eprintln!("vault: worst outline edge-length error {worst:.3e}");
}

/// With a `[stock]` material every part's label block names it with the
/// panel thickness; the edge labels name the grid neighbours.
#[test]
fn cut_file_labels_name_material_thickness_and_neighbours() {
    let work = tempfile::tempdir().unwrap();
    let cfg = shipped_with(
        "vault",
        work.path(),
        "[fabrication]\npanel_thickness_mm = 6.5\n",
    );
    // The shipped vault has a [stock]; name another material in it.
    let text = fs::read_to_string(&cfg).unwrap();
    assert!(text.contains("material = \"aluminium 4 mm\""), "{text}");
    fs::write(
        &cfg,
        text.replace("material = \"aluminium 4 mm\"", "material = \"birch ply\""),
    )
    .unwrap();
    let r = run_config(&cfg, None, true);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let rep = r.report();
    let ids: BTreeSet<String> = arr(&rep, "panels")
        .iter()
        .map(|p| p["id"].as_str().unwrap().to_string())
        .collect();
    let mut edge_labels = 0;
    for id in &ids {
        let d = dxf::Drawing::load_file(r.path(&format!("cut/{id}.dxf"))).unwrap();
        let texts: Vec<String> = d
            .entities()
            .filter(|e| e.common.layer == "LABEL")
            .filter_map(|e| match &e.specific {
                dxf::entities::EntityType::Text(t) => Some(t.value.clone()),
                _ => None,
            })
            .collect();
        assert_eq!(
            texts[..3],
            [
                format!("{id} / F"),
                "birch ply, 6.5 mm".to_string(),
                "THIS SIDE UP".to_string()
            ],
            "{id}"
        );
        // R##C##: the neighbours one row or one column away.
        let (row, col): (i32, i32) = (id[1..3].parse().unwrap(), id[4..6].parse().unwrap());
        let want: BTreeSet<String> = [(1, 0), (-1, 0), (0, 1), (0, -1)]
            .iter()
            .map(|(dr, dc)| format!("R{:02}C{:02}", row + dr, col + dc))
            .filter(|n| ids.contains(n))
            .collect();
        let got: BTreeSet<String> = texts[3..].iter().cloned().collect();
        assert_eq!((got.len(), &got), (texts.len() - 3, &want), "{id}");
        edge_labels += got.len();
    }
    // 7 × 11 panels: 2 · (6 · 11 + 7 · 10) seam sides.
    assert_eq!(edge_labels, 272);
}

#[test]
fn wave_roof_meets_the_acceptance_numbers() {
    let r = sample("wave-roof");
    let rep = r.report();
    assert_eq!(
        kinds(&rep),
        BTreeSet::from(["plane".into(), "sphere".into(), "pseudosphere".into()])
    );
    let s = &rep["summary"];
    let panels = arr(&rep, "panels");
    assert!(panels.len() >= 380, "~400 panels, got {}", panels.len());
    let (dm, le) = (num(s, "delta_mold_avg_rel"), num(s, "l_err"));
    eprintln!(
        "wave roof: {} panels, δ_mold,avg {dm:.3e}, δ_mold,max {:.3e}, δ_panel,avg {:.3e}, δ_panel,max {:.3e} (normalized), L-err {le:.3e}, kink {:.3}°, gap {:.3} mm; paper: δ_mold,avg 2.4e-4, L-err 7.4e-4",
        panels.len(),
        num(s, "delta_mold_max_rel"),
        num(s, "delta_panel_avg_rel"),
        num(s, "delta_panel_max_rel"),
        num(s, "kink_max_deg"),
        num(s, "gap_max_mm"),
    );
    // The paper's figures (δ_mold,avg 2.4e-4, L-err 7.4e-4) are met by far;
    // the bounds are 1.5–2× what this code measured on 2026-12-17 (in the
    // comments), so that a regression shows.
    let bounds = [
        ("delta_mold_avg_rel", 1.2e-11), // measured 5.913e-12
        ("delta_mold_max_rel", 4.9e-10), // measured 2.449e-10
        ("delta_panel_avg_rel", 8.2e-7), // measured 5.452e-7
        ("delta_panel_max_rel", 4.3e-5), // measured 2.820e-5
        ("delta_panel_max", 0.125),      // mm; measured 0.0832
        ("delta_mold_max", 1.1e-6),      // mm; measured 7.225e-7
        ("l_err", 8.5e-6),               // measured 5.665e-6
        ("kink_max_deg", 0.35),          // measured 0.2335°
        ("gap_max_mm", 1e-12),           // measured 4.44e-13 (round-off)
    ];
    for (key, bound) in bounds {
        assert!(
            num(s, key) <= bound,
            "wave roof: {key} {:.4e} > {bound:e}",
            num(s, key)
        );
    }
    for p in panels {
        assert_eq!(p["converged"], true, "{} did not converge", p["id"]);
        // measured: worst panel L-err 2.512e-5
        assert!(num(p, "l_err") <= 3.8e-5, "{p}");
    }
    assert_eq!(r.code, Some(0));
}

/// A config on the wave roof with bigger, coarser panels (all three mold
/// kinds, quick to run).
fn small_wave_roof(dir: &Path) -> PathBuf {
    let path = dir.join("small-wave.toml");
    let surface = Path::new(env!("CARGO_MANIFEST_DIR")).join("samples/wave-roof.obj");
    fs::write(
        &path,
        format!(
            "[project]\nunits = \"m\"\n[surface]\npath = {:?}\n[layout]\nrows = 10\ncols = 10\nresolution = 16\n",
            surface.to_str().unwrap()
        ),
    )
    .unwrap();
    path
}

#[test]
fn thread_count_does_not_change_a_byte() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = small_wave_roof(dir.path());
    let one = run_config(&cfg, Some(1), true);
    let two = run_config(&cfg, Some(2), true);
    assert_eq!(one.code, two.code, "{}{}", one.stderr, two.stderr);
    assert!(one.code == Some(0) || one.code == Some(1), "{}", one.stderr);
    assert_eq!(
        kinds(&one.report()).len(),
        3,
        "the check should cover all three mold kinds"
    );
    let names = files(&one.out);
    assert_eq!(names, files(&two.out));
    let mut compared = 0;
    for f in &names {
        if f == "manifest.json" {
            continue;
        }
        assert!(
            fs::read(one.path(f)).unwrap() == fs::read(two.path(f)).unwrap(),
            "{f} differs between RAYON_NUM_THREADS=1 and =2"
        );
        compared += 1;
    }
    assert!(names.iter().any(|f| f.ends_with(".stl")));
    assert!(names.iter().any(|f| f.ends_with("/holes.csv")));
    assert!(names.iter().any(|f| f.contains("/setup/")));
    assert!(names.iter().filter(|f| f.ends_with(".dxf")).count() > 100);
    // The manifests differ only in timings and the thread count.
    let (m1, m2) = (one.manifest(), two.manifest());
    assert_eq!(m1["threads"], 1);
    assert_eq!(m2["threads"], 2);
    assert_eq!(m1["outputs"], m2["outputs"]);
    eprintln!("{compared} files byte-identical with 1 and 2 threads");
}

#[test]
fn failing_tolerances_exit_1_with_every_output_written() {
    let dir = tempfile::tempdir().unwrap();
    let text = fs::read_to_string(config("vault")).unwrap().replace(
        "../samples/",
        &format!("{}/samples/", env!("CARGO_MANIFEST_DIR")),
    );
    let cfg = dir.path().join("strict.toml");
    // The vault's seams turn by ~0.5° from face to face.
    fs::write(&cfg, format!("{text}\n[tolerance]\nkink_max_deg = 0.1\n")).unwrap();
    let r = run_config(&cfg, None, true);
    assert_eq!(r.code, Some(1), "{}", r.stderr);
    assert!(
        r.stdout.is_empty() && r.stderr.is_empty(),
        "--quiet: {}{}",
        r.stdout,
        r.stderr
    );
    check_outputs("vault", &r);
    let rep = r.report();
    let s = &rep["summary"];
    assert_eq!(s["pass"], false);
    assert_eq!(s["failed"], s["panels"], "every vault panel has a seam");
    let failing: Vec<&Value> = arr(&rep, "panels")
        .iter()
        .filter(|p| p["pass"] == false)
        .collect();
    assert_eq!(failing.len() as u64, s["failed"].as_u64().unwrap());
    for p in failing {
        let why: Vec<&str> = arr(p, "failures")
            .iter()
            .map(|f| f.as_str().unwrap())
            .collect();
        assert_eq!(why, ["kink_max_deg"], "{p}");
    }
    let html = fs::read_to_string(r.path("report.html")).unwrap();
    assert!(html.contains("R01C01") && html.contains("kink_max_deg"));
}

#[test]
fn a_failed_or_interrupted_run_leaves_the_previous_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = dir.path().join("out");
    let ok = isopanel(&config("vault"), &out, None, true);
    assert_eq!(ok.status.code(), Some(0));
    let before = files(&out);
    let report = fs::read(out.join("report.json")).unwrap();

    // A bad config: exit 2, one message, nothing touched.
    let bad = dir.path().join("bad.toml");
    let text = fs::read_to_string(config("vault"))
        .unwrap()
        .replace("../samples/", &format!("{}/samples/", root.display()));
    fs::write(&bad, format!("{text}\n[tolerance]\nl_err_max = -1\n")).unwrap();
    let o = isopanel(&bad, &out, None, false);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("tolerance.l_err_max"), "{err}");
    assert_eq!(files(&out), before);
    assert_eq!(fs::read(out.join("report.json")).unwrap(), report);

    // An interrupted run (killed mid-way): the previous outputs stay.
    let mut child = Command::new(BIN)
        .arg("run")
        .arg(config("wave-roof"))
        .arg("--out")
        .arg(&out)
        .arg("--quiet")
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    let still_running = child.try_wait().unwrap().is_none();
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(
        still_running,
        "the wave roof finished within 1.5 s; use a longer job"
    );
    assert_eq!(files(&out), before);
    assert_eq!(fs::read(out.join("report.json")).unwrap(), report);
}

#[test]
fn groups_layout_runs_with_distances_to_the_mesh() {
    use isopanel::mesh::io::{write_obj_groups, ObjWriteOptions};
    use isopanel::mesh::samples::{ParamSurface, SpherePiece};
    let s = SpherePiece::default();
    let mut groups = Vec::new();
    for i in 0..2 {
        for j in 0..2 {
            let u = (i as f64 / 2.0, (i + 1) as f64 / 2.0);
            let v = (j as f64 / 2.0, (j + 1) as f64 / 2.0);
            groups.push((
                format!("bay-{i}-{j}"),
                Grid::from_fn(17, 17, u, v, |u, v| s.eval(u, v)),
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
        // Four large bays on one sphere: their common cap is taller than the
        // default machine's 500 mm of Z, so the config names a taller one.
        "[project]\nunits = \"m\"\n[surface]\npath = \"roof.obj\"\n[layout]\nmode = \"groups\"\nresolution = 32\n[machine]\nenvelope_mm = [3000, 1500, 2000]\n",
    )
    .unwrap();
    let r = run_config(&cfg, None, true);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let rep = r.report();
    let ids: Vec<&str> = arr(&rep, "panels")
        .iter()
        .map(|p| p["id"].as_str().unwrap())
        .collect();
    assert_eq!(ids, ["bay-0-0", "bay-0-1", "bay-1-0", "bay-1-1"]);
    assert!(r.path("cut/bay-1-1.dxf").is_file());
    assert!(r.manifest()["design_distance"]
        .as_str()
        .unwrap()
        .contains("each group"));
    // One sphere of the piece's radius; panels fit it and the design.
    let m = &arr(&rep, "molds")[0];
    assert_eq!(m["kind"], "sphere");
    let s_radius = s.radius;
    let r_mm = s.radius * 1000.0;
    assert!((num(m, "radius_mm") - r_mm).abs() / r_mm < 0.01, "{m}");
    assert!(num(&rep["summary"], "delta_mold_avg_rel") < 1e-6);
    assert!(num(&rep["summary"], "l_err") < 1e-4);

    // With a finer reference mesh every design distance is measured to it.
    let fine = Grid::from_fn(121, 121, (0.0, 1.0), (0.0, 1.0), |u, v| s.eval(u, v));
    let tris = isopanel::fabricate::mold_stl::Solid {
        vertices: fine.pts.clone(),
        triangles: fine.triangles(),
    };
    fs::write(dir.path().join("fine.stl"), tris.stl_bytes()).unwrap();
    let text = fs::read_to_string(&cfg).unwrap();
    fs::write(
        &cfg,
        text.replace(
            "path = \"roof.obj\"",
            "path = \"roof.obj\"\nreference = \"fine.stl\"",
        ),
    )
    .unwrap();
    let r = run_config(&cfg, None, true);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(r.manifest()["design_distance"]
        .as_str()
        .unwrap()
        .contains("triangle mesh"));
    let s = &r.report()["summary"];
    // The design side now lies within twice the reference's facets' sag
    // (h²/8R for edges of length h) of them: one sag from the facets, about
    // one more from the registration, which moves the design side by about
    // 0.24 mm to make the fit isometric (isometry first: L-err 1.3e-6, 5.6e-6
    // when it moved half as far; the group meshes' own sag is 14× the
    // reference's).
    let h = fine
        .edges()
        .iter()
        .map(|&(a, b)| (fine.pts[a] - fine.pts[b]).norm())
        .fold(0.0f64, f64::max);
    let sag_mm = h * h / (8.0 * s_radius) * 1000.0;
    assert!(
        num(s, "delta_panel_max") <= 2.0 * sag_mm,
        "sag {sag_mm} mm: {s}"
    );
    assert!(num(s, "l_err") < 1e-4, "{s}");
}

/// The rows of `molds/<mold>/holes.csv` (after its exact header) whose
/// panels include `panel`: their hole ids.
fn holes_of(r: &Run, mold: &str, panel: &str) -> Vec<String> {
    let csv = fs::read_to_string(r.path(&format!("molds/{mold}/holes.csv"))).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some("hole,x_mm,y_mm,z_mm,diameter_mm,depth_mm,panels")
    );
    lines
        .map(|l| l.split(',').collect::<Vec<_>>())
        .inspect(|f| assert_eq!(f.len(), 7, "{mold}: {f:?}"))
        .filter(|f| f[6].split(';').any(|p| p == panel))
        .map(|f| f[0].to_string())
        .collect()
}

/// Mold kinds whose panels share one region of their mold, so that the pin
/// acceptance holds: sphere caps (pseudosphere molds join once their panels
/// share one compact piece).
const PINNED_KINDS: [&str; 2] = ["sphere", "pseudosphere"];

/// Locating pins, from the output files alone (tests/external/check_pins.py):
/// every blank hole carried through an independently rebuilt flattening →
/// on-mold map lands within 0.5 mm of a mold hole listing its panel; at most
/// 2 + ⌈n/4⌉ holes per mold; no hole touches a panel's trim outline on the
/// blank or under any panel of the mold.
#[test]
fn locating_pins_land_on_their_mold_holes() {
    let work = tempfile::tempdir().unwrap();
    let mut runs = Vec::new();
    for name in ["sphere-piece", "dome", "wave-roof"] {
        let r = sample(name);
        let cfg = Config::load(&config(name)).unwrap();
        let rep = r.report();
        let molds: Vec<Value> = arr(&rep, "molds")
            .iter()
            .filter(|m| PINNED_KINDS.contains(&m["kind"].as_str().unwrap()))
            .map(|m| json!({ "id": m["id"], "panels": m["panels"] }))
            .collect();
        assert!(!molds.is_empty(), "{name}");
        runs.push(json!({
            "dir": r.out.to_str().unwrap(),
            "pin_diameter": cfg.fabrication.pin_diameter_mm,
            "half_thickness": 0.5 * cfg.fabrication.panel_thickness_mm,
            "tol": 0.5,
            "molds": molds,
        }));
    }
    let (ok, out) = common::check(
        "check_pins.py",
        &json!({ "runs": runs }),
        work.path(),
        "pins.json",
    );
    assert!(ok, "locating pins:\n{out}");
    assert_eq!(common::oks(&out), 3, "{out}");
    // The wave roof's sphere caps: two holes each serve all their panels.
    for l in out.lines().filter(|l| l.starts_with("mold S")) {
        assert!(l.contains(": 2 holes for"), "{l}");
    }
    // Negative control: a mold hole moved by 1 mm, and a renamed column.
    let copy = work.path().join("moved");
    copy_dir(&sample("sphere-piece").out, &copy);
    let csv_path = copy.join("molds/S1/holes.csv");
    let csv = fs::read_to_string(&csv_path).unwrap();
    let mut lines: Vec<String> = csv.lines().map(str::to_string).collect();
    let mut f: Vec<String> = lines[1].split(',').map(str::to_string).collect();
    f[1] = format!("{:.3}", f[1].parse::<f64>().unwrap() + 1.0);
    lines[1] = f.join(",");
    fs::write(&csv_path, lines.join("\n") + "\n").unwrap();
    let mut bad = runs[0].clone();
    bad["dir"] = json!(copy.to_str().unwrap());
    let (ok, out) = common::check(
        "check_pins.py",
        &json!({ "runs": [bad.clone()] }),
        work.path(),
        "bad.json",
    );
    assert!(!ok && out.contains("from mold hole H1"), "{out}");
    fs::write(&csv_path, csv.replace("z_mm", "z")).unwrap();
    let (ok, out) = common::check(
        "check_pins.py",
        &json!({ "runs": [bad] }),
        work.path(),
        "bad.json",
    );
    assert!(!ok && out.contains("holes.csv header"), "{out}");
}

fn copy_dir(from: &Path, to: &Path) {
    for rel in files(from) {
        let dst = to.join(&rel);
        fs::create_dir_all(dst.parent().unwrap()).unwrap();
        fs::copy(from.join(&rel), &dst).unwrap();
    }
}

#[test]
fn independent_clients_accept_every_dxf_and_stl() {
    let work = tempfile::tempdir().unwrap();
    let mut dxf_entries = Vec::new();
    let mut stl_entries = Vec::new();
    let mut cut_files = 0;
    for name in SAMPLES {
        let r = sample(name);
        let rep = r.report();
        for p in arr(&rep, "panels") {
            let id = p["id"].as_str().unwrap();
            let mold = p["mold"].as_str().unwrap();
            // A cut file: the part's layers only, every check of "part",
            // its labels apart; curved parts carry the trim line and the
            // side-up mark (a circle and its dot) on MARK.
            let side = if p["kind"] == "plane" {
                "THIS SIDE UP"
            } else {
                "UP - MOLD SIDE DOWN"
            };
            let mut e = json!({
                "path": r.path(&format!("cut/{id}.dxf")),
                "cut": 1,
                "part": true,
                "marks": 2,
                "labels": [format!("{id} / {mold}"), side],
            });
            cut_files += 1;
            if p["kind"] != "plane" {
                let holes = holes_of(r, mold, id);
                e["marks"] = json!(3);
                e["drill"] = json!(holes.len());
                // Its setup sheet: one trim outline seen from above, the
                // trim line on the mold in 3-D, the mold outline, the holes
                // it uses, labels apart.
                let mut labels = vec![format!("{id} / {mold}")];
                labels.extend(holes.iter().cloned());
                dxf_entries.push(json!({
                    "path": r.path(&format!("molds/{mold}/setup/{id}.dxf")),
                    "cut": 0, "trim": 1, "trim_3d": 1, "outline": 1, "drill": holes.len(),
                    "labels": labels, "labels_apart": true,
                }));
            }
            dxf_entries.push(e);
        }
        for m in arr(&rep, "molds") {
            if m["kind"] == "plane" {
                continue;
            }
            let id = m["id"].as_str().unwrap();
            if m["error"].is_string() {
                // Cannot be milled: no files (every_shipped_sample_runs_end_to_end
                // requires every sample's molds to be millable).
                continue;
            }
            let blocks = arr(m, "blocks");
            // Blocks: each its own closed solid (cut faces and dowel holes
            // are not on the mold surface, so no radius check here; the
            // unsplit sphere's is in tests/external_checks.rs).
            for b in blocks {
                stl_entries.push(json!({ "path": r.path(b["stl"].as_str().unwrap()) }));
            }
            let labels: Vec<String> = (1..=blocks.len()).map(|k| format!("B{k}")).collect();
            dxf_entries.push(json!({
                "path": r.path(&format!("molds/{id}/assembly.dxf")),
                "cut": 0,
                "labels": labels,
            }));
        }
    }
    let (ok, out) = common::check(
        "check_dxf.py",
        &json!({ "dxf": dxf_entries }),
        work.path(),
        "dxf.json",
    );
    assert!(ok, "ezdxf rejected DXF files of real runs:\n{out}");
    assert_eq!(common::oks(&out), dxf_entries.len());
    // Every cut file went through the part checks.
    let summary = out
        .lines()
        .find(|l| l.starts_with("cut files "))
        .unwrap_or_else(|| panic!("no cut-file summary:\n{out}"));
    eprintln!("{summary}");
    assert!(
        summary.starts_with(&format!("cut files {cut_files}: max outside bbox 0 mm")),
        "{summary}"
    );
    let (ok, out) = common::check(
        "check_stl.py",
        &json!({ "stl": stl_entries }),
        work.path(),
        "stl.json",
    );
    assert!(ok, "trimesh rejected STL files of real runs:\n{out}");
    assert_eq!(common::oks(&out), stl_entries.len());
}

/// A shipped config with `extra` TOML appended (sample paths made absolute).
fn shipped_with(name: &str, dir: &Path, extra: &str) -> PathBuf {
    let text = fs::read_to_string(config(name)).unwrap().replace(
        "../samples/",
        &format!("{}/samples/", env!("CARGO_MANIFEST_DIR")),
    );
    let cfg = dir.join(format!("{name}-variant.toml"));
    fs::write(&cfg, format!("{text}\n{extra}")).unwrap();
    cfg
}

/// The sphere piece in 10 × 10 panels of 16 × 16 on a 600 × 400 × 300 mm machine.
fn small_machine(dir: &Path) -> PathBuf {
    let cfg = shipped_with(
        "sphere-piece",
        dir,
        "[machine]\nenvelope_mm = [600, 400, 300]\n",
    );
    let text = fs::read_to_string(&cfg).unwrap();
    let text = text
        .replace("rows = 5\n", "rows = 10\n")
        .replace("cols = 11\n", "cols = 10\n")
        .replace("resolution = 20\n", "resolution = 16\n");
    assert!(
        text.contains("rows = 10\ncols = 10\nresolution = 16\n"),
        "{text}"
    );
    fs::write(&cfg, text).unwrap();
    cfg
}

#[test]
fn molds_split_into_blocks_that_fit_a_small_machine() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = small_machine(dir.path());
    let one = run_config(&cfg, Some(1), true);
    assert_eq!(one.code, Some(0), "{}{}", one.stdout, one.stderr);
    check_outputs_of("sphere piece on a small machine", &cfg, &one);
    let rep = one.report();
    let mold = &arr(&rep, "molds")[0];
    let blocks = arr(mold, "blocks");
    // measured: 35 blocks on the common piece (48 on the cap before it).
    assert!((30..=40).contains(&blocks.len()), "{} blocks", blocks.len());
    let mut stl = Vec::new();
    for b in blocks {
        let s: Vec<f64> = arr(b, "size_mm")
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        let (lo, hi) = (s[0].min(s[1]), s[0].max(s[1]));
        assert!(lo <= 400.0 && hi <= 600.0 && s[2] <= 300.0, "{b}");
        stl.push(json!({ "path": one.path(b["stl"].as_str().unwrap()) }));
    }
    let html = fs::read_to_string(one.path("report.html")).unwrap();
    assert!(
        html.contains("<h2>Bill of materials</h2>")
            && html.contains(&format!("{} blocks", blocks.len())),
        "report.html lacks the bill of materials"
    );
    // Every panel sits on the blocks at the cap's pole.
    let carried: BTreeSet<&str> = blocks
        .iter()
        .flat_map(|b| arr(b, "panels"))
        .map(|p| p.as_str().unwrap())
        .collect();
    assert_eq!(carried.len(), arr(mold, "panels").len());
    let work = tempfile::tempdir().unwrap();
    let (ok, out) = common::check(
        "check_stl.py",
        &json!({ "stl": stl }),
        work.path(),
        "stl.json",
    );
    assert!(ok, "trimesh rejected blocks:\n{out}");
    assert_eq!(common::oks(&out), blocks.len(), "{out}");
    let labels: Vec<String> = (1..=blocks.len()).map(|k| format!("B{k}")).collect();
    let dxf = json!({ "dxf": [{
        "path": one.path("molds/S1/assembly.dxf"), "cut": 0, "labels": labels,
    }]});
    let (ok, out) = common::check("check_dxf.py", &dxf, work.path(), "dxf.json");
    assert!(ok, "ezdxf rejected the assembly drawing:\n{out}");
    // The same bytes with two threads.
    let two = run_config(&cfg, Some(2), true);
    let names = files(&one.out);
    assert_eq!(names, files(&two.out));
    for f in names
        .iter()
        .filter(|f| f.starts_with("molds/") || *f == "molds.csv")
    {
        assert!(
            fs::read(one.path(f)).unwrap() == fs::read(two.path(f)).unwrap(),
            "{f} differs between RAYON_NUM_THREADS=1 and =2"
        );
    }
}

#[test]
fn a_mold_the_machine_cannot_hold_fails_its_panels_and_the_rest_is_written() {
    let dir = tempfile::tempdir().unwrap();
    // The hypar's molds are 129–135 mm tall: N2 alone exceeds 133 mm of Z
    // (measured: N2 134.5 mm, the next N5 131.5 mm).
    let cfg = shipped_with(
        "hypar",
        dir.path(),
        "[machine]\nenvelope_mm = [3000, 1500, 133]\n",
    );
    let r = run_config(&cfg, None, false);
    assert_eq!(r.code, Some(1), "{}{}", r.stdout, r.stderr);
    check_outputs_of("hypar on a low machine", &cfg, &r);
    let rep = r.report();
    let mut failed_molds = Vec::new();
    for m in arr(&rep, "molds") {
        let id = m["id"].as_str().unwrap();
        match m["error"].as_str() {
            Some(why) => {
                assert!(
                    why.contains(&format!("mold {id}"))
                        && why.contains("machine.envelope_mm[2] = 133 mm"),
                    "{why}"
                );
                assert!(r.stderr.contains(why), "{}", r.stderr);
                failed_molds.push(id.to_string());
            }
            None => assert!(r.path(&format!("molds/{id}/{id}-B1.stl")).is_file(), "{id}"),
        }
    }
    assert_eq!(failed_molds, ["N2"]);
    for p in arr(&rep, "panels") {
        let why: Vec<&str> = arr(p, "failures")
            .iter()
            .map(|f| f.as_str().unwrap())
            .collect();
        if p["mold"] == "N2" {
            assert_eq!(why, ["mold"], "{p}");
            assert!(r.path(p["dxf"].as_str().unwrap()).is_file(), "{p}");
        } else {
            assert!(why.is_empty(), "{p}");
        }
    }
    let s = &rep["summary"];
    let n2 = arr(&rep, "molds").iter().find(|m| m["id"] == "N2").unwrap();
    assert_eq!(s["failed"], json!(arr(n2, "panels").len()));
}

#[test]
fn report_html_of_a_real_run_renders_in_headless_chromium() {
    let r = sample("wave-roof");
    let work = tempfile::tempdir().unwrap();
    let shot = common::screenshot(&r.path("report.html"), work.path(), 1280, 2000);
    let (w, h, px) = common::decode_rgb(&shot);
    assert_eq!((w, h), (1280, 2000));
    let mut colours = px.clone();
    colours.sort_unstable();
    colours.dedup();
    let lum: Vec<f64> = px
        .iter()
        .map(|p| 0.299 * p[0] as f64 + 0.587 * p[1] as f64 + 0.114 * p[2] as f64)
        .collect();
    let mean = lum.iter().sum::<f64>() / lum.len() as f64;
    let var = lum.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / lum.len() as f64;
    let near = |hex: &str| {
        let c: Vec<i32> = (0..3)
            .map(|i| i32::from_str_radix(&hex[1 + 2 * i..3 + 2 * i], 16).unwrap())
            .collect();
        px.iter()
            .filter(|p| (0..3).all(|i| (p[i] as i32 - c[i]).abs() <= 10))
            .count()
    };
    let (red, blue) = (
        near(isopanel::report::html::COLOR_SPHERE),
        near(isopanel::report::html::COLOR_PSEUDOSPHERE),
    );
    eprintln!(
        "wave-roof report.html: {} colours, luminance variance {var:.1}, sphere red {red} px, pseudosphere blue {blue} px",
        colours.len()
    );
    assert!(colours.len() > 50, "only {} colours", colours.len());
    assert!(var > 100.0, "luminance variance {var}");
    assert!(
        red > 1000 && blue > 1000,
        "map colours: red {red}, blue {blue}"
    );
}

#[test]
fn wave_roof_report_prints_every_column_on_a3_landscape() {
    let r = sample("wave-roof");
    let work = tempfile::tempdir().unwrap();
    let pages = print::assert_prints_every_row(&r.path("report.html"), work.path(), &r.report());
    // Identification and summary, the panel map, two pages of maps, molds
    // and histograms, 400 table rows on about 6 pages, the 200 stock sheets'
    // thumbnails on 3: measured 13 pages.
    assert!((12..=15).contains(&pages), "{pages} pages");
}
