//! Stock sheets end to end through the real binary (`docs/design.md`,
//! "Fabrication outputs" and "The report"): with a `[stock]` section every
//! blank is nested onto `sheets/sheet-NNN.dxf` with `sheets/nesting.json`,
//! checked by an independent client (ezdxf and shapely,
//! `tests/external/check_sheets.py`: no overlap, the spacing, the edge
//! margin, labels inside their parts and clear of the holes, every panel
//! once, each part congruent to its `cut/` file under nesting.json's
//! motion); the sheets are byte-identical for 1 and 2 threads and across
//! reruns; a part larger than the sheet fails `fits_sheet` (exit 1, both
//! sizes in the message) while the rest are written; and a config without
//! `[stock]` writes no `sheets/` and has no `fits_sheet` check.

use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use serde_json::{json, Value};

mod common;

const BIN: &str = env!("CARGO_BIN_EXE_isopanel");

/// A finished `isopanel run`.
struct Run {
    _dir: tempfile::TempDir,
    out: PathBuf,
    code: Option<i32>,
    stdout: String,
    stderr: String,
}

impl Run {
    fn json(&self, rel: &str) -> Value {
        serde_json::from_slice(&fs::read(self.out.join(rel)).unwrap()).unwrap()
    }
}

fn run_config(cfg: &Path, threads: Option<usize>, quiet: bool) -> Run {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let mut cmd = Command::new(BIN);
    cmd.arg("run").arg(cfg).arg("--out").arg(&out);
    if quiet {
        cmd.arg("--quiet");
    }
    if let Some(t) = threads {
        cmd.env("RAYON_NUM_THREADS", t.to_string());
    }
    let o = cmd.output().unwrap();
    Run {
        _dir: dir,
        out,
        code: o.status.code(),
        stdout: String::from_utf8_lossy(&o.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&o.stderr).into_owned(),
    }
}

/// The wave roof in 12 × 12 coarse panels (all three mold kinds, blanks
/// about 3.5 × 3.4 m), with `stock` TOML appended.
fn small_wave_roof(dir: &Path, name: &str, stock: &str) -> PathBuf {
    let path = dir.join(format!("{name}.toml"));
    let surface = Path::new(env!("CARGO_MANIFEST_DIR")).join("samples/wave-roof.obj");
    fs::write(
        &path,
        format!(
            "[project]\nunits = \"m\"\n[surface]\npath = {:?}\n[layout]\nrows = 12\ncols = 12\nresolution = 12\n{stock}",
            surface.to_str().unwrap()
        ),
    )
    .unwrap();
    path
}

/// The stock of the checked project: several blanks to a sheet.
const STOCK: &str = "[stock]\nsheet_mm = [12000, 8000]\nmaterial = \"birch plywood 18 mm\"\nkerf_mm = 0.5\nspacing_mm = 8\nedge_margin_mm = 15\n";
const SHEET: [f64; 2] = [12000.0, 8000.0];
const GAP: f64 = 8.5;
const MARGIN: f64 = 15.0;

fn files(dir: &Path) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    if let Ok(rd) = fs::read_dir(dir) {
        for e in rd {
            out.insert(e.unwrap().file_name().to_string_lossy().into_owned());
        }
    }
    out
}

/// The checked project's run (once per test binary), with two threads.
fn nested() -> &'static (tempfile::TempDir, PathBuf, Run) {
    static RUN: OnceLock<(tempfile::TempDir, PathBuf, Run)> = OnceLock::new();
    RUN.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let cfg = small_wave_roof(dir.path(), "stocked", STOCK);
        let r = run_config(&cfg, Some(2), false);
        eprintln!("exit {:?}\n{}{}", r.code, r.stdout, r.stderr);
        (dir, cfg, r)
    })
}

fn ids(report: &Value) -> Vec<String> {
    report["panels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["id"].as_str().unwrap().to_string())
        .collect()
}

#[test]
fn nested_sheets_pass_the_independent_checks() {
    let (_, _, r) = nested();
    // Coarse panels: some fail other checks (their molds exceed the
    // machine); none may fail fits_sheet.
    assert!(
        r.code == Some(0) || r.code == Some(1),
        "{}{}",
        r.stdout,
        r.stderr
    );
    let report = r.json("report.json");
    let panels = ids(&report);
    assert_eq!(panels.len(), 144);
    let n = &report["nesting"];
    let sheets = n["sheets"].as_u64().unwrap() as usize;
    // Several blanks to a sheet: at least 3 on average.
    assert!(
        sheets >= 2 && sheets * 3 <= panels.len(),
        "{sheets} sheets for {} parts",
        panels.len()
    );
    assert_eq!(n["parts_placed"], 144);
    assert_eq!(n["unfit"], json!([]));
    assert_eq!(n["sheet_mm"], json!(SHEET));
    assert_eq!(n["usable_mm"], json!([11970.0, 7970.0]));
    assert_eq!(n["material"], "birch plywood 18 mm");
    let per: Vec<f64> = n["sheet_utilisation"]
        .as_array()
        .unwrap()
        .iter()
        .map(|u| u.as_f64().unwrap())
        .collect();
    assert_eq!(per.len(), sheets);
    let u = n["utilisation"].as_f64().unwrap();
    let mean = per.iter().sum::<f64>() / sheets as f64;
    assert!((u - mean).abs() < 1e-9, "{u} vs {mean}");
    assert!(u > 0.3 && u <= 1.0, "utilisation {u}");
    for p in report["panels"].as_array().unwrap() {
        assert!(
            !p["failures"]
                .as_array()
                .unwrap()
                .iter()
                .any(|f| f == "fits_sheet"),
            "{p}"
        );
    }
    // The terminal summary and the stage's timing.
    let line = format!("nesting: {sheets} sheets of 12000 × 8000 mm, utilisation");
    assert!(r.stdout.contains(&line), "{}", r.stdout);
    let m = r.json("manifest.json");
    assert!(
        m["timings"]
            .as_array()
            .unwrap()
            .iter()
            .any(|t| t["stage"] == "nesting"),
        "{}",
        m["timings"]
    );
    // report.html: a thumbnail per sheet, offline.
    let html = fs::read_to_string(r.out.join("report.html")).unwrap();
    assert!(html.contains("<h2>Stock sheets</h2>"));
    for k in 1..=sheets {
        assert!(
            html.contains(&format!("aria-label=\"sheet-{k:03}\"")),
            "sheet {k}"
        );
    }
    assert!(
        !html.contains("src=\"http"),
        "report.html must work offline"
    );

    let work = tempfile::tempdir().unwrap();
    let (ok, out) = common::check(
        "check_sheets.py",
        &json!({
            "out": r.out,
            "sheet_mm": SHEET,
            "edge_margin_mm": MARGIN,
            "gap_mm": GAP,
            "rotation": "90",
            "allow_mirror": false,
            "panels": panels,
        }),
        work.path(),
        "sheets.json",
    );
    assert!(ok, "the independent sheet check failed:\n{out}");
    assert_eq!(common::oks(&out), sheets, "{out}");
    // The checker is not blind: a part moved by 0.05 mm in nesting.json
    // is no longer congruent to its cut file.
    let copy = work.path().join("tampered");
    for sub in ["cut", "sheets"] {
        fs::create_dir_all(copy.join(sub)).unwrap();
        for f in files(&r.out.join(sub)) {
            fs::copy(r.out.join(sub).join(&f), copy.join(sub).join(&f)).unwrap();
        }
    }
    let mut nest = r.json("sheets/nesting.json");
    let moved = nest["parts"][0]["panel"].as_str().unwrap().to_string();
    let x = nest["parts"][0]["translate_mm"][0].as_f64().unwrap();
    nest["parts"][0]["translate_mm"][0] = json!(x + 0.05);
    fs::write(
        copy.join("sheets/nesting.json"),
        serde_json::to_vec(&nest).unwrap(),
    )
    .unwrap();
    let (ok, out) = common::check(
        "check_sheets.py",
        &json!({
            "out": copy,
            "sheet_mm": SHEET,
            "edge_margin_mm": MARGIN,
            "gap_mm": GAP,
            "rotation": "90",
            "allow_mirror": false,
            "panels": ids(&report),
        }),
        work.path(),
        "tampered.json",
    );
    assert!(
        !ok && out.contains(&format!(
            "{moved}: its cut/ outline moved by nesting.json matches no CUT outline"
        )),
        "{out}"
    );
}

#[test]
fn sheets_are_byte_identical_for_1_and_2_threads_and_reruns() {
    let (_, cfg, two) = nested();
    let one = run_config(cfg, Some(1), true);
    let again = run_config(cfg, Some(2), true);
    // --quiet: no progress bar, no summary, no warning.
    assert!(
        one.stdout.is_empty() && one.stderr.is_empty(),
        "{}{}",
        one.stdout,
        one.stderr
    );
    let names = files(&two.out.join("sheets"));
    assert!(names.contains("nesting.json") && names.contains("sheet-001.dxf"));
    for other in [&one, &again] {
        assert_eq!(other.code, two.code, "{}", other.stderr);
        assert_eq!(files(&other.out.join("sheets")), names);
        for f in &names {
            let rel = format!("sheets/{f}");
            assert!(
                fs::read(two.out.join(&rel)).unwrap() == fs::read(other.out.join(&rel)).unwrap(),
                "{rel} differs between runs (1 / 2 threads, or a rerun)"
            );
        }
        assert_eq!(other.json("report.json"), two.json("report.json"));
    }
}

#[test]
fn a_part_larger_than_the_sheet_fails_fits_sheet_and_the_rest_is_written() {
    let dir = tempfile::tempdir().unwrap();
    // 3600 × 3600 mm: the usable 3560 mm square takes some of the roof's
    // 12 × 12 blanks, not all.
    let stock = "[stock]\nsheet_mm = [3600, 3600]\nedge_margin_mm = 20\n";
    let cfg = small_wave_roof(dir.path(), "oversize", stock);
    let r = run_config(&cfg, None, false);
    assert_eq!(r.code, Some(1), "{}{}", r.stdout, r.stderr);
    let report = r.json("report.json");
    let n = &report["nesting"];
    let unfit = n["unfit"].as_array().unwrap();
    let placed = n["parts_placed"].as_u64().unwrap() as usize;
    assert!(!unfit.is_empty(), "no blank is larger than 3560 mm: {n}");
    assert!(placed > 0, "every blank is larger than 3560 mm: {n}");
    assert_eq!(placed + unfit.len(), 144);
    let unfit_ids: Vec<String> = unfit
        .iter()
        .map(|u| u["panel"].as_str().unwrap().to_string())
        .collect();
    for p in report["panels"].as_array().unwrap() {
        let id = p["id"].as_str().unwrap().to_string();
        let fails = p["failures"]
            .as_array()
            .unwrap()
            .iter()
            .any(|f| f == "fits_sheet");
        assert_eq!(fails, unfit_ids.contains(&id), "{p}");
        if fails {
            assert_eq!(p["pass"], false);
        }
    }
    assert_eq!(
        report["summary"]["failed"].as_u64().unwrap() as usize,
        report["panels"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|p| p["pass"] == false)
            .count()
    );
    // The message: the part's size, the sheet's, and what to change.
    for u in unfit {
        let size: Vec<f64> = u["size_mm"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        let msg = u["message"].as_str().unwrap();
        // Too long for the usable square, or (turns by 90° only) too long
        // in its cut/ frame, which the message then names.
        assert!(size[0] >= size[1], "{u}");
        assert!(
            size[0] > 3560.0 - 1e-6 || msg.contains("in its cut/ frame"),
            "{u}"
        );
        let id = u["panel"].as_str().unwrap();
        let part = format!("{} × {} mm", fmt_mm(size[0]), fmt_mm(size[1]));
        for want in [
            id,
            "fits_sheet",
            &part,
            "3600 × 3600 mm",
            "3560 × 3560 mm",
            "stock.sheet_mm",
            "layout.rows/cols",
        ] {
            assert!(msg.contains(want), "{want:?} not in {msg:?}");
        }
        assert!(r.stderr.contains(msg), "warning missing: {}", r.stderr);
    }
    assert!(r.stdout.contains("FAIL") && r.stdout.contains("fits_sheet"));
    // The rest are written; the failing ones are on no sheet.
    let nest = r.json("sheets/nesting.json");
    let on: Vec<&str> = nest["parts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["panel"].as_str().unwrap())
        .collect();
    assert_eq!(on.len(), placed);
    let work = tempfile::tempdir().unwrap();
    let fitting: Vec<String> = ids(&report)
        .into_iter()
        .filter(|i| !unfit_ids.contains(i))
        .collect();
    let (ok, out) = common::check(
        "check_sheets.py",
        &json!({
            "out": r.out,
            "sheet_mm": [3600.0, 3600.0],
            "edge_margin_mm": 20.0,
            "gap_mm": 5.2,
            "rotation": "90",
            "allow_mirror": false,
            "panels": fitting,
            "unfit": unfit_ids,
        }),
        work.path(),
        "sheets.json",
    );
    assert!(ok, "{out}");
    let html = fs::read_to_string(r.out.join("report.html")).unwrap();
    assert!(html.contains("fit no sheet") && html.contains(unfit[0]["message"].as_str().unwrap()));
}

/// A length as the message writes it (whole mm, else one decimal).
fn fmt_mm(x: f64) -> String {
    if (x - x.round()).abs() < 1e-9 {
        format!("{}", x.round())
    } else {
        format!("{x:.1}")
    }
}

#[test]
fn without_stock_there_are_no_sheets_and_no_fits_sheet_check() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = small_wave_roof(dir.path(), "plain", "");
    let r = run_config(&cfg, None, false);
    assert!(r.code == Some(0) || r.code == Some(1), "{}", r.stderr);
    assert!(!r.out.join("sheets").exists());
    let report = r.json("report.json");
    assert!(report.get("nesting").is_none(), "{}", report["nesting"]);
    assert!(!fs::read_to_string(r.out.join("report.json"))
        .unwrap()
        .contains("fits_sheet"));
    assert!(!r.stdout.contains("nesting:"), "{}", r.stdout);
    let html = fs::read_to_string(r.out.join("report.html")).unwrap();
    assert!(!html.contains("Stock sheets"));
    let m = r.json("manifest.json");
    assert!(!m["timings"]
        .as_array()
        .unwrap()
        .iter()
        .any(|t| t["stage"] == "nesting"));
}
