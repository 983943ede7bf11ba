//! Helpers shared by the integration tests that call independent clients:
//! a Python venv with ezdxf and trimesh (provisioned on first use) running
//! `tests/external/check_{dxf,stl}.py`, and headless Chromium screenshots
//! decoded to RGB pixels.
#![allow(dead_code)]

use std::fs::{self, File};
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

static PYTHON: OnceLock<Result<PathBuf, String>> = OnceLock::new();

/// The venv's interpreter, provisioned once per test binary; a file lock
/// keeps concurrent test binaries from installing into the same venv at once.
pub fn python() -> PathBuf {
    match PYTHON.get_or_init(provision) {
        Ok(p) => p.clone(),
        Err(msg) => panic!("{msg}"),
    }
}

fn run(cmd: &mut Command) -> Result<std::process::Output, String> {
    cmd.output().map_err(|e| format!("cannot run {cmd:?}: {e}"))
}

fn provision() -> Result<PathBuf, String> {
    const HELP: &str = "the external checks need Python 3 with the venv module and pip, and \
         network access to PyPI (Debian: `apt-get install python3 python3-venv python3-pip`; \
         or set ISOPANEL_PYTHON to a Python 3 interpreter)";
    let target = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .parent()
        .expect("target dir")
        .to_path_buf();
    fs::create_dir_all(&target).map_err(|e| format!("{}: {e}", target.display()))?;
    let lock_path = target.join("test-venv.lock");
    let lock = File::create(&lock_path).map_err(|e| format!("{}: {e}", lock_path.display()))?;
    lock.lock()
        .map_err(|e| format!("cannot lock {}: {e}", lock_path.display()))?;

    let req_path = Path::new(MANIFEST_DIR).join("tests/external/requirements.txt");
    let req = fs::read_to_string(&req_path).map_err(|e| format!("{}: {e}", req_path.display()))?;
    let venv = target.join("test-venv");
    let py = venv.join("bin").join("python");
    let stamp = venv.join(".isopanel-requirements");
    if py.exists() && fs::read_to_string(&stamp).ok().as_deref() == Some(req.as_str()) {
        return Ok(py);
    }

    let base = std::env::var("ISOPANEL_PYTHON").unwrap_or_else(|_| "python3".into());
    let v = run(Command::new(&base).arg("--version")).map_err(|e| format!("{e}; {HELP}"))?;
    if !v.status.success() {
        return Err(format!("`{base} --version` failed; {HELP}"));
    }
    if venv.exists() {
        fs::remove_dir_all(&venv).map_err(|e| format!("{}: {e}", venv.display()))?;
    }
    let out = run(Command::new(&base).args(["-m", "venv"]).arg(&venv))?;
    if !out.status.success() {
        return Err(format!(
            "`{base} -m venv {}` failed: {}; {HELP}",
            venv.display(),
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    let out = run(Command::new(&py)
        .args([
            "-m",
            "pip",
            "install",
            "--quiet",
            "--disable-pip-version-check",
            "-r",
        ])
        .arg(&req_path))?;
    if !out.status.success() {
        return Err(format!(
            "pip could not install {} into {}: {}; {HELP}",
            req_path.display(),
            venv.display(),
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    let out = run(Command::new(&py).args(["-c", "import ezdxf, trimesh, numpy"]))?;
    if !out.status.success() {
        return Err(format!(
            "the venv cannot import ezdxf/trimesh/numpy: {}; {HELP}",
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    fs::write(&stamp, &req).map_err(|e| format!("{}: {e}", stamp.display()))?;
    Ok(py)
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

const CHROMIUM: &str = "/usr/bin/chromium";

fn is_root() -> bool {
    Command::new("id")
        .arg("-u")
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim() == "0")
        .unwrap_or(false)
}

/// The Chromium binary; installed with apt when missing and we are root.
pub fn chromium() -> PathBuf {
    let bin = std::env::var_os("CHROMIUM")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(CHROMIUM));
    if bin.exists() {
        return bin;
    }
    if is_root() {
        let ok = Command::new("sh")
            .args([
                "-c",
                "apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y chromium",
            ])
            .status()
            .map(|s| s.success())
            .unwrap_or(false);
        if ok && bin.exists() {
            return bin;
        }
    }
    panic!(
        "headless Chromium not found at {}: install the Debian package `chromium` \
         (as root: apt-get update && apt-get install -y chromium), or set CHROMIUM=/path/to/chromium",
        bin.display()
    );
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
