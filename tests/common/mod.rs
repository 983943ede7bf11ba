//! Helpers shared by the integration tests that call independent clients:
//! Python with ezdxf and trimesh running `tests/external/check_{dxf,stl}.py`,
//! headless Chromium screenshots decoded to RGB pixels, and `pdftotext`.
//! The tests install nothing: `.ci/run` provides the tools (see
//! `docs/testing.md`), and a missing one fails the test with the command
//! that installs it.
#![allow(dead_code)]

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// The report.json summary keys (`docs/design.md`, "The report"), in struct order.
pub const SUMMARY_KEYS: [&str; 18] = [
    "panels",
    "molds",
    "flat",
    "positive",
    "negative",
    "delta_panel_max",
    "delta_panel_avg",
    "delta_mold_max",
    "delta_mold_avg",
    "delta_panel_max_rel",
    "delta_panel_avg_rel",
    "delta_mold_max_rel",
    "delta_mold_avg_rel",
    "l_err",
    "kink_max_deg",
    "gap_max_mm",
    "failed",
    "pass",
];
pub const MOLD_KEYS: [&str; 6] = ["id", "kind", "curvature", "radius_mm", "panels", "stl"];
pub const PANEL_KEYS: [&str; 19] = [
    "id",
    "mold",
    "kind",
    "k_mean",
    "delta_panel_max",
    "delta_panel_avg",
    "delta_mold_max",
    "delta_mold_avg",
    "delta_panel_max_rel",
    "delta_panel_avg_rel",
    "delta_mold_max_rel",
    "delta_mold_avg_rel",
    "l_err",
    "kink_max_deg",
    "gap_max_mm",
    "iterations",
    "converged",
    "pass",
    "dxf",
];

const MANIFEST_DIR: &str = env!("CARGO_MANIFEST_DIR");

/// How to make the Python venv the external checks use (what `.ci/run` does).
pub const VENV_INSTALL: &str =
    "python3 -m venv .venv && .venv/bin/pip install -r tests/external/requirements.txt";
/// How to install the Debian packages the rendering and print tests use.
pub const APT_INSTALL: &str = "apt-get install -y chromium poppler-utils";

/// The Python interpreter of the external checks: `$ISOPANEL_PYTHON` if set,
/// else `<repo>/.venv/bin/python`. The tests install nothing: a missing
/// interpreter, or one that lacks the checkers' modules, fails the test with
/// the command that provides it.
pub fn python() -> PathBuf {
    static PYTHON: OnceLock<PathBuf> = OnceLock::new();
    PYTHON
        .get_or_init(|| {
            let py = std::env::var_os("ISOPANEL_PYTHON")
                .map(PathBuf::from)
                .unwrap_or_else(|| Path::new(MANIFEST_DIR).join(".venv/bin/python"));
            let help = format!(
                "the external checks need a Python with tests/external/requirements.txt; \
                 in {MANIFEST_DIR} run `{VENV_INSTALL}` (or set ISOPANEL_PYTHON to such an interpreter)"
            );
            let out = Command::new(&py)
                .args(["-c", "import ezdxf, trimesh, numpy, shapely"])
                .output();
            match out {
                Ok(o) if o.status.success() => py,
                Ok(o) => panic!(
                    "{} cannot import the checkers' modules: {}; {help}",
                    py.display(),
                    String::from_utf8_lossy(&o.stderr).trim()
                ),
                Err(e) => panic!("cannot run {}: {e}; {help}", py.display()),
            }
        })
        .clone()
}

/// A command-line tool: `$var` if set, else `name` (found on PATH). Fails
/// the test with `install` when it cannot be run.
fn tool(var: &str, name: &str, probe: &str, install: &str) -> PathBuf {
    let bin = std::env::var_os(var)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(name));
    match Command::new(&bin).arg(probe).output() {
        Ok(_) => bin,
        Err(e) => panic!(
            "cannot run {} ({e}): install it with `{install}` (Debian, as root), or set {var} to its path",
            bin.display()
        ),
    }
}

/// Headless Chromium: `$ISOPANEL_CHROMIUM`, else `chromium` on PATH.
pub fn chromium() -> PathBuf {
    static BIN: OnceLock<PathBuf> = OnceLock::new();
    BIN.get_or_init(|| tool("ISOPANEL_CHROMIUM", "chromium", "--version", APT_INSTALL))
        .clone()
}

/// `pdftotext` from poppler-utils: `$ISOPANEL_PDFTOTEXT`, else on PATH.
pub fn pdftotext() -> PathBuf {
    static BIN: OnceLock<PathBuf> = OnceLock::new();
    BIN.get_or_init(|| tool("ISOPANEL_PDFTOTEXT", "pdftotext", "-v", APT_INSTALL))
        .clone()
}

/// Run one checker script on a manifest; returns (exit ok, stdout + stderr).
pub fn check(script: &str, manifest: &serde_json::Value, dir: &Path, name: &str) -> (bool, String) {
    let path = dir.join(name);
    fs::write(&path, serde_json::to_vec_pretty(manifest).unwrap()).unwrap();
    let script = Path::new(MANIFEST_DIR).join("tests/external").join(script);
    let out = Command::new(python())
        .arg(&script)
        .arg(&path)
        .output()
        .expect("run checker");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    println!("{text}");
    (out.status.success(), text)
}

/// Files the checker passed.
pub fn oks(out: &str) -> usize {
    out.lines().filter(|l| l.starts_with("ok ")).count()
}

/// Screenshot `page` (a local HTML file) in headless Chromium, offline, at
/// `width × height`; returns the PNG's path inside `dir`.
pub fn screenshot(page: &Path, dir: &Path, width: u32, height: u32) -> PathBuf {
    let bin = chromium();
    let shot = dir.join("screenshot.png");
    let profile = tempfile::tempdir().unwrap();
    let out = Command::new("timeout")
        .arg("120")
        .arg(&bin)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--hide-scrollbars",
        ])
        .arg(format!("--window-size={width},{height}"))
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .arg(format!("--screenshot={}", shot.display()))
        .arg(format!("file://{}", page.display()))
        .output()
        .expect("run chromium");
    assert!(
        shot.exists(),
        "chromium wrote no screenshot (status {:?}): {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    shot
}

/// Decode a PNG to `(width, height, RGB pixels)`.
pub fn decode_rgb(path: &Path) -> (usize, usize, Vec<[u8; 3]>) {
    let file = std::fs::File::open(path).expect("screenshot written");
    let mut dec = png::Decoder::new(std::io::BufReader::new(file));
    dec.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let mut reader = dec.read_info().expect("a PNG");
    let mut buf = vec![0; reader.output_buffer_size().expect("size")];
    let info = reader.next_frame(&mut buf).expect("a frame");
    let ch = info.color_type.samples();
    assert!(
        ch >= 3,
        "colour screenshot expected, got {:?}",
        info.color_type
    );
    let px = buf[..info.buffer_size()]
        .chunks(ch)
        .map(|p| [p[0], p[1], p[2]])
        .collect();
    (info.width as usize, info.height as usize, px)
}

/// Every file and directory under `dir`, as paths relative to it: what a
/// failed command must leave unchanged.
pub fn tree(dir: &Path) -> std::collections::BTreeSet<String> {
    fn walk(root: &Path, dir: &Path, out: &mut std::collections::BTreeSet<String>) {
        for e in fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            out.insert(p.strip_prefix(root).unwrap().display().to_string());
            if p.is_dir() {
                walk(root, &p, out);
            }
        }
    }
    let mut s = std::collections::BTreeSet::new();
    walk(dir, dir, &mut s);
    s
}

/// The shipped config `configs/NAME.toml` with `clustering.method =
/// "kmeans"` pinned (sample paths made absolute), written once per test
/// binary: the tests written against the paper's k-means clustering keep
/// testing it; the default (`fewest`) has its own tests (tests/fewest.rs).
pub fn kmeans_config(name: &str) -> PathBuf {
    static DIR: OnceLock<tempfile::TempDir> = OnceLock::new();
    let dir = DIR.get_or_init(|| tempfile::tempdir().unwrap());
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let path = dir.path().join(format!("{name}.toml"));
    if !path.exists() {
        let text = fs::read_to_string(root.join(format!("configs/{name}.toml")))
            .unwrap()
            .replace("../samples/", &format!("{}/samples/", root.display()));
        let text = if text.contains("\n[clustering]") {
            text.replacen("\n[clustering]", "\n[clustering]\nmethod = \"kmeans\"", 1)
        } else {
            format!("{text}\n[clustering]\nmethod = \"kmeans\"\n")
        };
        // Written beside, then renamed: tests of one binary run in parallel.
        let tmp = dir
            .path()
            .join(format!("{name}.toml.{:?}", std::thread::current().id()));
        fs::write(&tmp, text).unwrap();
        fs::rename(&tmp, &path).unwrap();
    }
    path
}
