//! The fewest molds that meet the tolerances (`clustering.method =
//! "fewest"`, the default; `docs/design.md`, "Fewest molds"), end to end
//! through the binary: sphere pieces of three radii, a tolerance sweep on
//! the dome, the samples against the smallest passing k-means, a cap that
//! cannot be met, a panel no mold serves, `analyze` choosing as `run` does,
//! and the same bytes whatever the thread count. The greedy
//! cover against brute force is a unit test of `cluster::cover`.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

const BIN: &str = env!("CARGO_BIN_EXE_isopanel");

/// `isopanel CMD CFG -o OUT --quiet` (with `threads` rayon threads):
/// exit status and stderr.
fn isopanel(cmd: &str, cfg: &Path, out: &Path, threads: Option<usize>) -> (Option<i32>, String) {
    let mut c = Command::new(BIN);
    c.arg(cmd).arg(cfg).arg("-o").arg(out).arg("--quiet");
    if let Some(t) = threads {
        c.env("RAYON_NUM_THREADS", t.to_string());
    }
    let o = c.output().unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn run(cfg: &Path, out: &Path, threads: Option<usize>) -> (Option<i32>, String) {
    isopanel("run", cfg, out, threads)
}

/// The shipped wave roof cut `rows × cols` at `resolution`, defaults otherwise.
fn wave_roof_cut(dir: &Path, rows: usize, cols: usize, resolution: usize) -> PathBuf {
    let surface = Path::new(env!("CARGO_MANIFEST_DIR")).join("samples/wave-roof.obj");
    let cfg = dir.join("roof.toml");
    fs::write(
        &cfg,
        format!(
            "[project]\nunits = \"m\"\n[surface]\npath = {:?}\n[layout]\nrows = {rows}\ncols = {cols}\nresolution = {resolution}\n",
            surface.to_str().unwrap()
        ),
    )
    .unwrap();
    cfg
}

fn report(out: &Path) -> Value {
    serde_json::from_slice(&fs::read(out.join("report.json")).unwrap()).unwrap()
}

/// A shipped config with sample paths made absolute and `extra` appended.
fn shipped_with(name: &str, dir: &Path, extra: &str) -> PathBuf {
    let root = env!("CARGO_MANIFEST_DIR");
    let text = fs::read_to_string(Path::new(root).join(format!("configs/{name}.toml")))
        .unwrap()
        .replace("../samples/", &format!("{root}/samples/"));
    let cfg = dir.join(format!("{name}.toml"));
    fs::write(&cfg, format!("{text}\n{extra}")).unwrap();
    cfg
}

/// Six square pieces, 3 m a side, two on each of spheres of radius 10, 12
/// and 60 m, one OBJ group each.
fn three_radii(dir: &Path) -> PathBuf {
    let n = 12;
    let mut obj = String::new();
    let mut base = 1;
    for (g, (r, ox)) in [
        (10.0, 0.0),
        (10.0, 5.0),
        (12.0, 10.0),
        (12.0, 15.0),
        (60.0, 20.0),
        (60.0, 25.0),
    ]
    .iter()
    .enumerate()
    {
        let a = 3.0 / (2.0 * r);
        obj += &format!("g p{}\n", g + 1);
        for i in 0..n {
            for j in 0..n {
                let (u, v) = (
                    -a + 2.0 * a * i as f64 / (n - 1) as f64,
                    -a + 2.0 * a * j as f64 / (n - 1) as f64,
                );
                let d = [f64::tan(u), f64::tan(v), 1.0];
                let l = (d[0] * d[0] + d[1] * d[1] + 1.0f64).sqrt();
                obj += &format!(
                    "v {} {} {}\n",
                    ox + r * d[0] / l,
                    r * d[1] / l,
                    -r + r * d[2] / l
                );
            }
        }
        for i in 0..n - 1 {
            for j in 0..n - 1 {
                let k = base + i * n + j;
                obj += &format!("f {} {} {} {}\n", k, k + n, k + n + 1, k + 1);
            }
        }
        base += n * n;
    }
    fs::write(dir.join("spheres.obj"), obj).unwrap();
    dir.join("spheres.obj")
}

fn spheres_config(dir: &Path, tolerance: &str) -> PathBuf {
    let cfg = dir.join("spheres.toml");
    fs::write(
        &cfg,
        format!(
            "[project]\nunits = \"m\"\n[surface]\npath = \"spheres.obj\"\n[layout]\nmode = \"groups\"\n\
             resolution = 12\n[clustering]\nflat_threshold = 1e-4\n[tolerance]\n{tolerance}"
        ),
    )
    .unwrap();
    cfg
}

/// `(mold id, curvature)` of the panels' molds, in panel order.
fn molds_of(r: &Value) -> Vec<(String, f64)> {
    r["panels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            (
                p["mold"].as_str().unwrap().to_string(),
                p["mold_k"].as_f64().unwrap(),
            )
        })
        .collect()
}

fn interval(p: &Value) -> [f64; 2] {
    let iv = p["k_interval"].as_array().unwrap();
    [iv[0].as_f64().unwrap(), iv[1].as_f64().unwrap()]
}

#[test]
fn three_separated_radii_give_three_molds_and_looser_tolerances_two() {
    let dir = tempfile::tempdir().unwrap();
    three_radii(dir.path());
    let out = dir.path().join("out");
    let (code, err) = run(&spheres_config(dir.path(), ""), &out, None);
    assert_eq!(code, Some(0), "{err}");
    let r = report(&out);
    let m = molds_of(&r);
    assert_eq!(r["summary"]["molds"], 3, "{m:?}");
    // Each pair of pieces shares its mold, and it is within 0.5% of 1/R².
    for (pair, radius) in [(0, 10.0), (2, 12.0), (4, 60.0)] {
        assert_eq!(m[pair].0, m[pair + 1].0);
        let want = 1.0 / (radius * radius);
        assert!((m[pair].1 / want - 1.0).abs() < 0.05, "{m:?}");
        for p in &r["panels"].as_array().unwrap()[pair..pair + 2] {
            let [lo, hi] = interval(p);
            let k_star = p["k_star"].as_f64().unwrap();
            assert!((k_star / want - 1.0).abs() < 0.005, "K* {k_star} vs {want}");
            assert!(lo <= m[pair].1 && m[pair].1 <= hi, "{p}");
        }
    }
    // Disjoint intervals: R = 10 m ends above where R = 12 m starts.
    let ps = r["panels"].as_array().unwrap();
    assert!(interval(&ps[0])[0] > interval(&ps[2])[1]);

    // Twice the tolerances: the 10 m and 12 m intervals overlap, 2 molds.
    let loose = "delta_mold_max_mm = 1.0\nl_err_max = 2e-3\ndelta_panel_max_mm = 20.0\n";
    let out2 = dir.path().join("out2");
    let (code, err) = run(&spheres_config(dir.path(), loose), &out2, None);
    assert_eq!(code, Some(0), "{err}");
    let r2 = report(&out2);
    let m2 = molds_of(&r2);
    assert_eq!(r2["summary"]["molds"], 2, "{m2:?}");
    assert!(m2[0].0 == m2[2].0 && m2[4].0 != m2[0].0, "{m2:?}");
    let ps2 = r2["panels"].as_array().unwrap();
    assert!(interval(&ps2[0])[0] <= interval(&ps2[2])[1]);
    assert_eq!(r2["summary"]["failed"], 0);
}

#[test]
fn a_mold_cap_that_cannot_be_met_is_refused_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    three_radii(dir.path());
    let cfg = spheres_config(dir.path(), "");
    let text = fs::read_to_string(&cfg)
        .unwrap()
        .replace("[clustering]\n", "[clustering]\nmax_molds = 2\n");
    fs::write(&cfg, text).unwrap();
    let out = dir.path().join("out");
    let (code, err) = run(&cfg, &out, None);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("clustering.max_molds") && err.contains("at least 3"),
        "{err}"
    );
    assert!(!out.exists(), "nothing written");
}

/// The dome over tighter and looser tolerances (all three scaled by
/// 0.15–2): every panel passes and the count never rises as they loosen.
#[test]
fn the_dome_never_needs_more_molds_as_the_tolerances_loosen() {
    let dir = tempfile::tempdir().unwrap();
    let mut counts = Vec::new();
    for s in [0.15, 0.2, 0.5, 1.0, 2.0] {
        let extra = format!(
            "[tolerance]\ndelta_panel_max_mm = {}\ndelta_mold_max_mm = {}\nl_err_max = {}\n",
            10.0 * s,
            0.5 * s,
            1e-3 * s
        );
        let cfg = shipped_with("dome", dir.path(), &extra);
        let out = dir.path().join(format!("out-{s}"));
        let (code, err) = run(&cfg, &out, None);
        assert_eq!(code, Some(0), "scale {s}: {err}");
        let r = report(&out);
        assert_eq!(r["summary"]["failed"], 0, "scale {s}");
        counts.push(r["summary"]["molds"].as_u64().unwrap());
    }
    // Measured: 4, 1, 1, 1, 1 (46 at 0.1, 82 at 0.05).
    assert!(counts.windows(2).all(|w| w[1] <= w[0]), "{counts:?}");
    assert!(
        counts[0] >= 2,
        "the tightest tolerance needs more than one mold: {counts:?}"
    );
}

/// Dome, hypar and wave roof at their default tolerances: every panel
/// passes, and the count is at most that of the smallest k-means that
/// passes (`clustering.compare`). Every panel's mold curvature lies in its
/// interval.
#[test]
fn the_samples_need_no_more_molds_than_the_smallest_passing_kmeans() {
    let dir = tempfile::tempdir().unwrap();
    for (name, want) in [("dome", 1), ("hypar", 1), ("wave-roof", 3)] {
        let cfg = shipped_with(name, dir.path(), "");
        let text = fs::read_to_string(&cfg).unwrap();
        let text = if text.contains("\n[clustering]") {
            text.replacen("\n[clustering]", "\n[clustering]\ncompare = true", 1)
        } else {
            format!("{text}\n[clustering]\ncompare = true\n")
        };
        fs::write(&cfg, text).unwrap();
        let out = dir.path().join(name);
        let (code, err) = run(&cfg, &out, None);
        assert_eq!(code, Some(0), "{name}: {err}");
        let r = report(&out);
        assert_eq!(r["summary"]["failed"], 0, "{name}");
        let c = &r["clustering"];
        assert_eq!(c["method"], "fewest");
        let ours = r["summary"]["molds"].as_u64().unwrap();
        let kmeans = c["kmeans_molds"].as_u64().expect("a passing k-means");
        assert!(ours <= kmeans, "{name}: {ours} molds, k-means {kmeans}");
        assert_eq!(ours, want, "{name}: measured mold count");
        for p in r["panels"].as_array().unwrap() {
            if p["kind"] == "plane" {
                assert!(p.get("k_interval").is_none());
                continue;
            }
            let [lo, hi] = interval(p);
            let k = p["mold_k"].as_f64().unwrap();
            assert!(lo <= k && k <= hi, "{name}: {p}");
            // The registration's diagonals too: not only the edges.
            assert!(p["diag_err"].as_f64().unwrap() <= 1e-3, "{name}: {p}");
        }
    }
}

#[test]
fn fewest_molds_give_the_same_bytes_whatever_the_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = wave_roof_cut(dir.path(), 8, 8, 12);
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    assert_eq!(run(&cfg, &a, Some(1)).0, Some(0));
    assert_eq!(run(&cfg, &b, Some(2)).0, Some(0));
    for f in ["report.json", "report.csv", "analysis.json"] {
        assert!(
            fs::read(a.join(f)).unwrap() == fs::read(b.join(f)).unwrap(),
            "{f}"
        );
    }
    let r = report(&a);
    assert!(r["panels"]
        .as_array()
        .unwrap()
        .iter()
        .any(|p| p.get("k_interval").is_some()));
}

/// The wave roof cut 2 × 2: each 20 m panel spans crests and troughs, so
/// no mold of its kind serves it at any curvature. Its interval is `K*`
/// within the search's resolution, and its cause says why.
#[test]
fn a_panel_no_mold_serves_gets_its_best_curvature_and_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = wave_roof_cut(dir.path(), 2, 2, 16);
    let out = dir.path().join("out");
    let (code, err) = run(&cfg, &out, None);
    assert_eq!(code, Some(1), "{err}");
    let r = report(&out);
    for p in r["panels"].as_array().unwrap() {
        let [lo, hi] = interval(p);
        let k_star = p["k_star"].as_f64().unwrap();
        // K* within the search's 2% resolution either way.
        assert!(lo < k_star && k_star < hi, "{p}");
        assert!(
            ((hi / lo).ln().abs() - 2.0 * 1.02f64.ln()).abs() < 1e-9,
            "{p}"
        );
        let k = p["mold_k"].as_f64().unwrap();
        assert!(lo <= k && k <= hi, "{p}");
        let kind = p["kind"].as_str().unwrap();
        let detail = p["cause_detail"].as_str().unwrap();
        assert!(
            detail.starts_with(&format!("no {kind} mold serves it")),
            "{detail}"
        );
    }
}

/// `isopanel analyze` chooses the fewest molds as `run` does.
#[test]
fn analyze_chooses_the_molds_run_chooses() {
    let dir = tempfile::tempdir().unwrap();
    three_radii(dir.path());
    let cfg = spheres_config(dir.path(), "");
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let (code, err) = isopanel("analyze", &cfg, &a, None);
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(run(&cfg, &b, None).0, Some(0));
    let analysis: Value =
        serde_json::from_slice(&fs::read(a.join("analysis.json")).unwrap()).unwrap();
    let r = report(&b);
    let molds = analysis["molds"].as_array().unwrap();
    assert_eq!(molds.len(), 3);
    for (m, n) in molds.iter().zip(r["molds"].as_array().unwrap()) {
        assert_eq!((&m["id"], &m["curvature"]), (&n["id"], &n["curvature"]));
    }
    for (p, q) in analysis["panels"]
        .as_array()
        .unwrap()
        .iter()
        .zip(r["panels"].as_array().unwrap())
    {
        assert_eq!(p["k_interval"], q["k_interval"]);
        assert_eq!(p["mold_k"], q["mold_k"]);
    }
}
