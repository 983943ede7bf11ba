//! Synthetic stand-ins for real design skins that used to fail badly: a
//! pillow cut 3 × 3, a conical mesh cut 15 × 15 and a pseudosphere neck whose
//! panel spans more than a whole turn; a mold faceted too finely; a joint
//! wider than a quarter of an edge. Each run must finish (exit 0 or 1, never
//! 2 or 3), write its report, and give every failing panel a cause.

use isopanel::mesh::io::{write_obj_groups, ObjWriteOptions};
use isopanel::mesh::Grid;
use isopanel::Vec3;
use serde_json::Value;
use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

const CAUSES: [&str; 5] = [
    "curvature_range",
    "too_large_for_mold",
    "not_converged",
    "mold_unmillable",
    "tolerance",
];

/// A quad-grid OBJ of `n × m` vertices `f(u, v)`, `u, v ∈ [0, 1]`.
fn write_grid_obj(path: &Path, n: usize, m: usize, f: impl Fn(f64, f64) -> [f64; 3]) {
    let mut s = String::new();
    for i in 0..n {
        for j in 0..m {
            let p = f(i as f64 / (n - 1) as f64, j as f64 / (m - 1) as f64);
            let _ = writeln!(s, "v {:.9} {:.9} {:.9}", p[0], p[1], p[2]);
        }
    }
    for i in 0..n - 1 {
        for j in 0..m - 1 {
            let a = i * m + j + 1;
            let _ = writeln!(s, "f {} {} {} {}", a, a + 1, a + m + 1, a + m);
        }
    }
    fs::write(path, s).unwrap();
}

struct Run {
    code: Option<i32>,
    stdout: String,
    stderr: String,
    out: PathBuf,
}

impl Run {
    fn report(&self) -> Value {
        let text = fs::read_to_string(self.out.join("report.json"))
            .unwrap_or_else(|e| panic!("report.json not written ({e}); stderr: {}", self.stderr));
        serde_json::from_str(&text).unwrap()
    }
}

/// `isopanel run` of `dir/job.toml` into `dir/out`.
fn run(dir: &Path, toml: &str) -> Run {
    let cfg = dir.join("job.toml");
    fs::write(&cfg, toml).unwrap();
    let out = dir.join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_isopanel"))
        .args(["run", "--quiet"])
        .arg(&cfg)
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    Run {
        code: o.status.code(),
        stdout: String::from_utf8_lossy(&o.stdout).into(),
        stderr: String::from_utf8_lossy(&o.stderr).into(),
        out,
    }
}

/// The report's panels (the place to add per-panel assertions, e.g. merit).
fn panels(report: &Value) -> &Vec<Value> {
    report["panels"].as_array().expect("panels[]")
}

/// The run finished, wrote its report, and every failing panel names a
/// cause (passing ones none); returns the number of panels per cause.
fn finished_with_causes(r: &Run) -> Vec<(String, usize)> {
    assert!(
        matches!(r.code, Some(0) | Some(1)),
        "exit {:?}: {}",
        r.code,
        r.stderr
    );
    let rep = r.report();
    let mut counts: Vec<(String, usize)> = Vec::new();
    let mut failing = 0;
    for p in panels(&rep) {
        let id = p["id"].as_str().unwrap();
        // Merit (`docs/design.md`, "Registration"): a fit failing at its
        // first settled iterate never ends worse than there; one within all
        // tolerances there stays within them (isometry first may then spend
        // δ budget for a more isometric fit, so its merit may rise to ≤ 1).
        if let (Some(m), Some(first)) = (p["merit"].as_f64(), p["merit_first_settled"].as_f64()) {
            if first > 1.0 {
                assert!(
                    m <= first * (1.0 + 1e-9),
                    "{id}: merit {m} > first settled {first}"
                );
            } else {
                assert!(m <= 1.0, "{id}: merit {m} from a settled {first}");
            }
        } else {
            assert!(
                !p["pass"].as_bool().unwrap(),
                "{id} passes without a merit: {p}"
            );
        }
        if p["pass"].as_bool().unwrap() {
            assert!(p.get("cause").is_none(), "passing {id} has a cause: {p}");
            continue;
        }
        failing += 1;
        let cause = p["cause"]
            .as_str()
            .unwrap_or_else(|| panic!("failing {id} has no cause: {p}"));
        assert!(CAUSES.contains(&cause), "{id}: cause {cause}");
        assert!(p["cause_detail"].as_str().is_some_and(|d| !d.is_empty()));
        // A split comes with its suggestion text.
        if let Some(s) = p.get("split").and_then(Value::as_u64) {
            let text = p["suggestion"].as_str().unwrap();
            assert!(text.starts_with(&format!("split {s}×{s}")), "{text}");
        }
        match counts.iter_mut().find(|(c, _)| c == cause) {
            Some((_, k)) => *k += 1,
            None => counts.push((cause.to_string(), 1)),
        }
    }
    assert_eq!(r.code, Some(if failing == 0 { 0 } else { 1 }));
    assert_eq!(rep["summary"]["failed"].as_u64(), Some(failing));
    let any_split = panels(&rep).iter().any(|p| p.get("split").is_some());
    assert_eq!(rep["summary"].get("suggestion").is_some(), any_split);
    // No mold file of an unreasonable size (the 4 M-vertex faceting wrote 375 MB).
    for f in walk(&r.out.join("molds")) {
        let len = fs::metadata(&f).unwrap().len();
        assert!(len < 110_000_000, "{}: {len} bytes", f.display());
    }
    counts.sort();
    counts
}

/// The joint seam step ran (it is on by default in grid mode), no panel
/// fails its kink tolerance, and the largest jet kink did not rise; returns
/// the jet kink (max, mean) before and after.
fn seams_pass(report: &Value) -> [(f64, f64); 2] {
    let j = &report["joint_seams"];
    let s = &report["summary"];
    let f = |v: &Value, k: &str| v[k].as_f64().unwrap_or_else(|| panic!("{k} in {v}"));
    let before = (
        f(&j["before"], "kink_jet_max_deg"),
        f(&j["before"], "kink_jet_mean_deg"),
    );
    let after = (f(s, "kink_jet_max_deg"), f(s, "kink_jet_mean_deg"));
    for p in panels(report) {
        let failures = p["failures"].as_array().unwrap();
        assert!(!failures.iter().any(|x| x == "kink_max_deg"), "{p}");
    }
    assert!(
        after.0 <= before.0,
        "jet kink max {} → {}",
        before.0,
        after.0
    );
    [before, after]
}

fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let Ok(rd) = fs::read_dir(dir) else {
        return out;
    };
    for e in rd {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else {
            out.push(p);
        }
    }
    out
}

fn job(name: &str, obj: &str, rows: usize, cols: usize, extra: &str) -> String {
    format!(
        "[project]\nname = \"{name}\"\nunits = \"m\"\n[surface]\npath = \"{obj}\"\n\
         [layout]\nmode = \"grid\"\nrows = {rows}\ncols = {cols}\nresolution = 24\n{extra}"
    )
}

/// A 6 × 6 m pillow, `z = h(1−x²)(1−y²)`, h = 1.5 m: K > 0 in the middle,
/// K < 0 towards the corners, cut 3 × 3.
#[test]
fn pillow_3x3_finishes_and_names_why_panels_fail() {
    let dir = tempfile::tempdir().unwrap();
    let (l, h) = (3.0, 1.5);
    write_grid_obj(&dir.path().join("pillow.obj"), 61, 61, |u, v| {
        let (x, y) = (2.0 * u - 1.0, 2.0 * v - 1.0);
        [l * x, l * y, h * (1.0 - x * x) * (1.0 - y * y)]
    });
    // The fewest molds (the default): every panel passes, on 2 spheres
    // and 1 pseudosphere (the corner panels at their δ_panel bound).
    let fewest = run(dir.path(), &job("pillow", "pillow.obj", 3, 3, ""));
    assert_eq!(fewest.code, Some(0), "{}", fewest.stderr);
    let molds: Vec<String> = fewest.report()["molds"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["id"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(molds, ["S1", "S2", "N1"]);
    let [b, a] = seams_pass(&fewest.report());
    eprintln!(
        "pillow 3×3 joint seams: jet kink max {:.3}° → {:.3}°, mean {:.4}° → {:.4}°",
        b.0, a.0, b.1, a.1
    );
    // The paper's k-means, five per kind, puts the corners on a mold too
    // tall to mill: the causes are named.
    let kmeans = "[clustering]\nmethod = \"kmeans\"\n";
    let r = run(dir.path(), &job("pillow", "pillow.obj", 3, 3, kmeans));
    let counts = finished_with_causes(&r);
    let rep = r.report();
    // Panels whose K range is far wider than a mold tolerates say so, with
    // their K range against the tolerated one.
    for p in panels(&rep) {
        if p["cause"] == "curvature_range" {
            let k = p["k_range"].as_array().unwrap();
            let t = p["k_tolerated"].as_array().unwrap();
            let (k0, k1) = (k[0].as_f64().unwrap(), k[1].as_f64().unwrap());
            let (t0, t1) = (t[0].as_f64().unwrap(), t[1].as_f64().unwrap());
            assert!(k0 < t0 || k1 > t1, "{p}");
            assert!(p["split"].as_u64().unwrap() >= 2, "{p}");
        }
    }
    // Measured: with isometry first the five middle and edge panels pass
    // (merit 0.71–0.94, the design side spending its δ_panel budget); the
    // four corner panels' pseudosphere mold is 548 mm tall, over the 500 mm
    // Z clearance. (Before, 10 iterations without it: 5 curvature_range.)
    assert_eq!(counts, [("mold_unmillable".to_string(), 4)]);
    // The printed report names the causes and the layout to try.
    if r.code == Some(1) {
        let s = rep["summary"]["suggestion"].as_str().unwrap();
        assert!(s.starts_with("layout.rows = "), "{s}");
    }
    eprintln!("pillow 3×3: {counts:?}");
}

/// A conical piece (half-angle 30°, r from 2 to 8 m, a quarter turn, its
/// rulings twisted along the grid) with a 0.4 m bump of mixed sign, so it is
/// no longer developable, cut 15 × 15.
#[test]
fn conical_15x15_finishes_and_names_why_panels_fail() {
    let dir = tempfile::tempdir().unwrap();
    let (s, c) = (30f64.to_radians().sin(), 30f64.to_radians().cos());
    write_grid_obj(&dir.path().join("cone.obj"), 91, 91, |u, v| {
        let r = 2.0 + 6.0 * u;
        let th = std::f64::consts::FRAC_PI_2 * (v - 0.5) + 0.15 * u;
        let bump = 0.4 * (std::f64::consts::PI * u).sin() * (std::f64::consts::TAU * v).sin();
        [r * s * th.cos(), r * s * th.sin(), -r * c + bump]
    });
    let r = run(dir.path(), &job("conical", "cone.obj", 15, 15, ""));
    let counts = finished_with_causes(&r);
    let rep = r.report();
    assert_eq!(panels(&rep).len(), 225);
    // Measured: 11 molds (flat, sphere and pseudosphere), every panel passes.
    let kinds: std::collections::BTreeSet<&str> = rep["molds"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["kind"].as_str().unwrap())
        .collect();
    assert_eq!(kinds.len(), 3, "{kinds:?}");
    assert_eq!(r.code, Some(0), "{counts:?}");
    let [b, a] = seams_pass(&rep);
    eprintln!(
        "conical 15×15: {counts:?}; joint seams: jet kink max {:.3}° → {:.3}°, mean {:.4}° → {:.4}°",
        b.0, a.0, b.1, a.1
    );
}

/// A band around a pseudosphere's neck (a = 3 m) of 356° as one panel,
/// from close to the rim (`t ≥ 0.1`, so no isometry of the pseudosphere
/// can narrow it): with the mold margin it needs more than a whole turn.
#[test]
fn pseudosphere_band_of_more_than_a_turn_fails_its_panel_not_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let a = 3.0;
    let turn = 0.99 * std::f64::consts::TAU;
    write_grid_obj(&dir.path().join("neck.obj"), 41, 121, |u, v| {
        let t = 0.1 + 1.1 * u;
        let phi = turn * (v - 0.5);
        let r = a / t.cosh();
        [r * phi.cos(), a * (t - t.tanh()), r * phi.sin()]
    });
    let r = run(dir.path(), &job("neck", "neck.obj", 1, 1, ""));
    let counts = finished_with_causes(&r);
    assert_eq!(r.code, Some(1), "{}", r.stderr);
    // Measured: the fit leaves a band narrower than a turn, but its mold is
    // 1 257 mm tall, over the 500 mm Z clearance (with a 5 m machine the
    // panel fails on L-err 6.1e-3 instead). No common piece exists either:
    // that says so without calling itself a bug.
    assert_eq!(counts, [("mold_unmillable".to_string(), 1)]);
    assert!(!r.stderr.contains("bug"), "{}", r.stderr);
    let rep = r.report();
    let p = &panels(&rep)[0];
    let detail = p["cause_detail"].as_str().unwrap();
    assert!(detail.contains("machine.envelope_mm[2]"), "{detail}");
    assert!(p["split"].as_u64().unwrap() >= 2, "{p}");
    assert!(p["failures"]
        .as_array()
        .unwrap()
        .iter()
        .any(|f| f == "mold"));
    // Its mold is not written; the rest is.
    assert!(!r.out.join("molds/N1").exists());
    assert!(r.out.join("report.html").is_file());
    assert!(r.out.join("cut/R01C01.dxf").is_file());
    let html = fs::read_to_string(r.out.join("report.html")).unwrap();
    assert!(html.contains("Why panels fail") && html.contains("mold_unmillable"));
}

/// A faceting tolerance too fine for a sane STL refuses that mold, naming
/// the key and a tolerance that would do; the run finishes.
#[test]
fn too_fine_faceting_fails_the_mold_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let r = run(
        dir.path(),
        "[project]\nname = \"fine\"\nunits = \"m\"\n[surface]\nsample = \"pseudosphere-piece\"\n\
         [layout]\nmode = \"grid\"\nrows = 2\ncols = 2\nresolution = 16\n\
         [machine]\nenvelope_mm = [3000.0, 3000.0, 2000.0]\n\
         [fabrication]\nfaceting_tolerance_mm = 0.0001\n",
    );
    let counts = finished_with_causes(&r);
    assert_eq!(
        counts,
        [("too_large_for_mold".to_string(), 4)],
        "{}",
        r.stderr
    );
    let rep = r.report();
    let err = rep["molds"][0]["error"].as_str().unwrap();
    assert!(
        err.contains("fabrication.faceting_tolerance_mm = 0.0001 mm")
            && err.contains("raise fabrication.faceting_tolerance_mm to"),
        "{err}"
    );
    assert!(r.stdout.is_empty() || !r.stdout.contains("panic"));
}

/// Four flat 1 m panels as groups, shrunk apart so every joint is 30% of a
/// boundary edge wide: the gap is measured (boundary to nearest boundary)
/// and fails `gap_max_mm`; touching panels have no gap.
#[test]
fn a_joint_wider_than_a_quarter_edge_is_a_gap() {
    let n = 17;
    let edge = 1.0 / (n - 1) as f64;
    for (shrink, want_gap) in [(0.0, 0.0), (0.15 * edge, 0.3 * edge)] {
        let mut groups = Vec::new();
        for i in 0..2 {
            for j in 0..2 {
                let (x0, y0) = (i as f64, j as f64);
                groups.push((
                    format!("bay-{i}-{j}"),
                    Grid::from_fn(
                        n,
                        n,
                        (x0 + shrink, x0 + 1.0 - shrink),
                        (y0 + shrink, y0 + 1.0 - shrink),
                        |u, v| Vec3::new(u, v, 0.0),
                    ),
                ));
            }
        }
        let dir = tempfile::tempdir().unwrap();
        write_obj_groups(
            &dir.path().join("bays.obj"),
            &groups,
            &ObjWriteOptions::default(),
        )
        .unwrap();
        let r = run(
            dir.path(),
            "[project]\nname = \"bays\"\nunits = \"m\"\n[surface]\npath = \"bays.obj\"\n\
             [layout]\nmode = \"groups\"\nresolution = 17\n",
        );
        let counts = finished_with_causes(&r);
        let rep = r.report();
        for p in panels(&rep) {
            let gap = p["gap_max_mm"].as_f64().unwrap();
            assert!(
                (gap - want_gap * 1000.0).abs() < 0.01 * want_gap * 1000.0 + 1e-6,
                "shrunk {shrink}: gap {gap} mm, want {} mm",
                want_gap * 1000.0
            );
        }
        // Each bay has its two neighbours, not the diagonal one.
        assert_eq!(
            rep["seams"].as_array().unwrap().len(),
            4,
            "{}",
            rep["seams"]
        );
        if shrink > 0.0 {
            // 18.75 mm against the default 5 mm.
            assert_eq!(counts, [("tolerance".to_string(), 4)]);
            assert!(panels(&rep)
                .iter()
                .all(|p| p["failures"].as_array().unwrap() == &[Value::from("gap_max_mm")]));
        } else {
            assert_eq!(r.code, Some(0), "{}", r.stderr);
        }
    }
}
