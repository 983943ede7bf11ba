//! `molds.family = "revolution"` end to end (paper §5.1.2): the shipped
//! helicoid–catenoid skin (building size, its grid lines 20° off the field)
//! through the real binary, and the stage itself through the library.
//!
//! - every panel passes; the molds are bands of one Ψ, no more than the
//!   panel rows and exactly the greedy count; every STL block fits the
//!   machine; `molds[]` carry `profile_mm` and their panels;
//! - ω scales Ψ (`r = ρ/ω`); a too-small ω is refused naming the key;
//! - a freeform without a near-Killing field and a constant-curvature piece
//!   are refused with exit 2, nothing written;
//! - the bytes do not depend on the thread count.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

use isopanel::config::Config;
use isopanel::pipeline::analyze::{read_design, with_param_surface};
use isopanel::pipeline::design_surface::DesignQuery;
use isopanel::pipeline::progress::Progress;
use isopanel::pipeline::rotational::{band_fits, panel_rows, run};
use isopanel::rotational::bands::greedy_bands;
use serde_json::Value;

const BIN: &str = env!("CARGO_BIN_EXE_isopanel");

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The shipped config with absolute paths, output into `dir`, plus `extra`
/// TOML lines appended (to its last section, `[molds]`).
fn config(dir: &Path, extra: &str, surface: &str) -> PathBuf {
    let text = fs::read_to_string(root().join("configs/helicoid-catenoid.toml"))
        .unwrap()
        .replace(
            "../samples/helicoid-catenoid.obj",
            &root().join("samples").join(surface).display().to_string(),
        )
        .replace(
            "../out/helicoid-catenoid",
            &dir.join("out").display().to_string(),
        );
    // `extra` goes into `[molds]`, before `[stock]`.
    let (head, stock) = text.split_at(text.find("\n# The shop's sheets").unwrap());
    assert!(head.trim_end().ends_with("family = \"revolution\""));
    let path = dir.join("job.toml");
    fs::write(&path, format!("{head}\n{extra}\n{stock}")).unwrap();
    path
}

fn isopanel(cfg: &Path, threads: Option<usize>) -> std::process::Output {
    let mut c = Command::new(BIN);
    c.args(["run", "--quiet"]).arg(cfg);
    if let Some(t) = threads {
        c.env("RAYON_NUM_THREADS", t.to_string());
    }
    c.output().unwrap()
}

fn report(dir: &Path) -> Value {
    serde_json::from_slice(&fs::read(dir.join("out/report.json")).unwrap()).unwrap()
}

/// Bounding box of a binary STL (mm) and its triangle count.
fn stl_bbox(path: &Path) -> ([f32; 3], [f32; 3], usize) {
    let b = fs::read(path).unwrap();
    let n = u32::from_le_bytes(b[80..84].try_into().unwrap()) as usize;
    assert_eq!(b.len(), 84 + 50 * n, "{}", path.display());
    let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    for t in 0..n {
        for v in 0..3 {
            for c in 0..3 {
                let o = 84 + 50 * t + 12 + 12 * v + 4 * c;
                let x = f32::from_le_bytes(b[o..o + 4].try_into().unwrap());
                assert!(x.is_finite());
                lo[c] = lo[c].min(x);
                hi[c] = hi[c].max(x);
            }
        }
    }
    (lo, hi, n)
}

#[test]
fn the_screw_shell_passes_on_bands_of_one_surface_of_revolution() {
    let d = tempfile::tempdir().unwrap();
    let cfg = config(d.path(), "", "helicoid-catenoid.obj");
    let o = isopanel(&cfg, None);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let r = report(d.path());
    let s = &r["summary"];
    assert_eq!(s["panels"], 16);
    assert_eq!(s["failed"], 0, "every panel passes");
    assert_eq!(s["revolution"], 16);
    // Measured: L-err 2.9e-6, δ_mold 2.3e-7 mm, δ_panel 0.0080 mm.
    assert!(s["l_err"].as_f64().unwrap() < 6e-6, "{}", s["l_err"]);
    assert!(s["delta_mold_max"].as_f64().unwrap() < 6e-7);
    assert!(s["delta_panel_max"].as_f64().unwrap() < 0.02);

    let rot = &r["rotational"];
    // Measured 1.2e-4 on the 48² sample of the skin.
    assert!(rot["eigenvalue_ratio"].as_f64().unwrap() < 3e-4);
    // Measured 3.1e-4 → 1.3e-8.
    assert!(rot["strip_spread_after"].as_f64().unwrap() < 3e-8);
    assert!(rot["strip_spread_before"].as_f64().unwrap() > 1e-4);
    assert_eq!(rot["omega"], 1.0);

    let molds = r["molds"].as_array().unwrap();
    let bands = rot["bands"].as_array().unwrap();
    assert_eq!(molds.len(), bands.len());
    assert!(
        (1..=4).contains(&molds.len()),
        "at most one mold per panel row"
    );
    // The bands cover the panel rows in order, each once.
    let rows: Vec<u64> = bands
        .iter()
        .flat_map(|b| b["panel_rows"].as_array().unwrap().iter())
        .map(|v| v.as_u64().unwrap())
        .collect();
    assert_eq!(rows, vec![1, 2, 3, 4]);
    let envelope = [3000.0f32, 1500.0, 500.0];
    let mut panels_seen = 0;
    for m in molds {
        assert_eq!(m["kind"], "revolution");
        let prof = m["profile_mm"].as_array().unwrap();
        assert!(prof.len() >= 16);
        // Radii of building size, positive, a smooth meridian (no jumps).
        let rh: Vec<(f64, f64)> = prof
            .iter()
            .map(|p| (p[0].as_f64().unwrap(), p[1].as_f64().unwrap()))
            .collect();
        assert!(rh.iter().all(|&(r, _)| (5_000.0..30_000.0).contains(&r)));
        // The meridian steps follow |w| (parallels one Killing step apart),
        // so they change, but smoothly: neighbouring steps within 3%.
        let steps: Vec<f64> = rh
            .windows(2)
            .map(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1))
            .collect();
        let jump = steps
            .windows(2)
            .map(|w| (w[1] / w[0] - 1.0).abs())
            .fold(0.0, f64::max);
        assert!(jump < 0.03, "meridian step jumps by {jump}");
        panels_seen += m["panels"].as_array().unwrap().len();
        // Its piece about the axis: a panel's width of the parallel (about
        // 1.5 m of a 10–15 m radius), the same for all its rows.
        let a = m["angle_range_deg"].as_array().unwrap();
        let width = a[1].as_f64().unwrap() - a[0].as_f64().unwrap();
        assert!((4.0..12.0).contains(&width), "angle range {a:?}");
        assert_eq!(m["failed"], 0);
        let blocks = m["blocks"].as_array().unwrap();
        assert!(!blocks.is_empty(), "mold {} is milled", m["id"]);
        let dir = d.path().join("out").join(m["stl"].as_str().unwrap());
        let stls: Vec<PathBuf> = fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "stl"))
            .collect();
        assert_eq!(stls.len(), blocks.len(), "{}", dir.display());
        for p in stls {
            let (lo, hi, n) = stl_bbox(&p);
            assert!(n > 100);
            for c in 0..3 {
                assert!(
                    hi[c] - lo[c] <= envelope[c] + 1e-3,
                    "{}: {:?}..{:?}",
                    p.display(),
                    lo,
                    hi
                );
            }
            assert!(lo[2].abs() < 1e-3, "base on z = 0");
        }
    }
    assert_eq!(panels_seen, 16);
    // Pins per panel row: every hole serves one row, tabs stay short
    // (measured 46 mm; one pair shared by three rows needed 784 mm).
    for m in molds {
        let csv = fs::read_to_string(
            d.path()
                .join("out")
                .join(m["stl"].as_str().unwrap())
                .join("holes.csv"),
        )
        .unwrap();
        for line in csv.lines().skip(1) {
            let panels = line.rsplit(',').next().unwrap();
            let rows: std::collections::BTreeSet<&str> =
                panels.split(';').map(|p| &p[..3]).collect();
            assert_eq!(rows.len(), 1, "a hole of one panel row: {line}");
        }
    }
    let manifest: Value =
        serde_json::from_slice(&fs::read(d.path().join("out/manifest.json")).unwrap()).unwrap();
    let tab = manifest["details"]
        .as_array()
        .unwrap()
        .iter()
        .find(|d| d[0] == "pin_tab_max_mm")
        .map(|d| d[1].as_f64().unwrap())
        .unwrap();
    assert!(tab < 100.0, "pin tabs up to {tab} mm");
    // Nested like every other job's blanks: every blank on a sheet.
    let nesting = &r["nesting"];
    assert_eq!(nesting["parts_placed"], 16, "{nesting}");
    assert!(nesting["unfit"].as_array().unwrap().is_empty());
    assert!(nesting["sheets"].as_u64().unwrap() >= 1);
    assert!(d.path().join("out/sheets/sheet-001.dxf").is_file());
    let html = fs::read_to_string(d.path().join("out/report.html")).unwrap();
    assert!(html.contains("<h2>Surface of revolution Ψ</h2>"));
    assert!(html.contains("aria-label=\"meridian of the surface of revolution\""));
}

#[test]
fn bands_are_the_greedy_cover_and_omega_scales_psi() {
    let d = tempfile::tempdir().unwrap();
    let mut radii = Vec::new();
    for omega in [None, Some(1.5), Some(3.0)] {
        let extra = omega.map(|w| format!("omega = {w}")).unwrap_or_default();
        let cfg = Config::load(&config(d.path(), &extra, "helicoid-catenoid.obj")).unwrap();
        let design = read_design(&cfg).unwrap();
        let query = DesignQuery::of(&cfg, &design, None);
        let r = with_param_surface(&cfg, &design, |s| {
            run(&cfg, &design, s, &query, Progress::Quiet)
        })
        .unwrap();
        let q = cfg.layout.resolution - 1;
        let greedy = greedy_bands(&panel_rows(4, q), |a, b| {
            band_fits(&r.psi, (a, b), q, r.band_height)
        });
        assert_eq!(r.molds.len(), greedy.len(), "the greedy count");
        assert!(r.molds.len() <= 4);
        // Each band is as tall as fits: one more panel row would not.
        for b in &greedy {
            let next = b.rows.1 + q;
            if next <= 4 * q {
                assert!(!band_fits(&r.psi, (b.rows.0, next), q, r.band_height));
            }
        }
        assert!(r.registered.iter().all(|p| p.error.is_none()));
        radii.push(r.psi.r[r.psi.r.len() / 2]);
    }
    // r = ρ/ω: the middle parallel's radius scales as 1/ω (chords scaled
    // by exactly 1/ω).
    for (k, w) in [(1, 1.5), (2, 3.0)] {
        let ratio = radii[0] / radii[k];
        assert!((ratio / w - 1.0).abs() < 2e-3, "ω = {w}: ratio {ratio}");
    }
}

#[test]
fn a_too_small_omega_is_refused_naming_the_key() {
    let d = tempfile::tempdir().unwrap();
    let cfg = config(d.path(), "omega = 0.9", "helicoid-catenoid.obj");
    let o = isopanel(&cfg, None);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("molds.omega") && e.contains("larger"), "{e}");
    assert!(!d.path().join("out").exists(), "nothing written");
}

#[test]
fn a_too_large_omega_is_refused_naming_the_key() {
    // ω = 100: each panel would wrap about 670° around a thin Ψ.
    let d = tempfile::tempdir().unwrap();
    let o = isopanel(
        &config(d.path(), "omega = 100", "helicoid-catenoid.obj"),
        None,
    );
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("molds.omega") && e.contains("wraps"), "{e}");
    assert!(!d.path().join("out").exists(), "nothing written");
}

#[test]
fn surfaces_without_one_field_are_refused() {
    for (surface, says) in [
        ("wave-roof.obj", "no near-Killing field"),
        ("dome.obj", "ω₁/ω₂"),
        ("sphere-piece.obj", "constant Gaussian curvature"),
    ] {
        let d = tempfile::tempdir().unwrap();
        let cfg = config(d.path(), "", surface);
        let o = isopanel(&cfg, None);
        assert_eq!(o.status.code(), Some(2), "{surface}");
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(e.lines().count(), 1, "one message: {e}");
        assert!(e.contains(surface), "names the file: {e}");
        assert!(e.contains(says), "{surface}: {e}");
        assert!(e.contains("molds.family = \"constant-curvature\""), "{e}");
        assert!(!d.path().join("out").exists(), "nothing written");
    }
}

#[test]
fn config_mistakes_are_exit_2_naming_the_key() {
    let d = tempfile::tempdir().unwrap();
    let base = config(d.path(), "", "helicoid-catenoid.obj");
    let text = fs::read_to_string(&base).unwrap();
    for (edit, key) in [
        (
            fs::read_to_string(config(d.path(), "omega = 0", "helicoid-catenoid.obj")).unwrap(),
            "molds.omega",
        ),
        (
            text.replace("family = \"revolution\"", "omega = 2.0"),
            "molds.omega",
        ),
        (
            text.clone() + "\n[seams]\noptimize = true",
            "seams.optimize",
        ),
        (
            text.replace("family = \"revolution\"", "family = \"torus\""),
            "molds.family",
        ),
        // 60 × 60 panels of 32²: 3.5 M vertices in one strips solve (it
        // ran out of memory before this bound).
        (
            text.replace("rows = 4", "rows = 60")
                .replace("cols = 4", "cols = 60")
                .replace("resolution = 16", "resolution = 32"),
            "layout.resolution",
        ),
    ] {
        let p = d.path().join("bad.toml");
        fs::write(&p, edit).unwrap();
        let o = Command::new(BIN).arg("check").arg(&p).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{key}");
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(e.contains(key), "{key}: {e}");
    }
}

#[test]
fn the_bytes_do_not_depend_on_the_thread_count() {
    // One config, two output directories.
    let d = tempfile::tempdir().unwrap();
    let cfg = config(d.path(), "", "helicoid-catenoid.obj");
    for t in [1, 2] {
        let o = Command::new(BIN)
            .args(["run", "--quiet"])
            .arg(&cfg)
            .arg("--out")
            .arg(d.path().join(format!("t{t}")))
            .env("RAYON_NUM_THREADS", t.to_string())
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(0));
    }
    for f in [
        "report.json",
        "report.csv",
        "report.html",
        "molds/V1/V1-B1.stl",
    ] {
        let (x, y) = (
            fs::read(d.path().join("t1").join(f)).unwrap(),
            fs::read(d.path().join("t2").join(f)).unwrap(),
        );
        assert!(x == y, "{f} differs between 1 and 2 threads");
    }
}
