//! The report of a real run: it names its run (project, tool version, the
//! sha256 of the config and of the surface, equal to the files' sha256
//! computed here) in report.html, report.json and report.csv; two runs give
//! the same report bytes, while the date and the absolute paths are in
//! manifest.json only; and the page prints on A3 landscape with every
//! column of the panel table (headless Chromium, `pdftotext`).

mod common;
mod print;

use serde_json::Value;
use sha2::{Digest, Sha256};
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_isopanel");

fn sha256(path: &Path) -> String {
    Sha256::digest(fs::read(path).unwrap())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// A 6 × 6-panel piece of the wave roof at resolution 8, with a kink
/// tolerance that some seams miss (so the print shows failed checks), on
/// the k-means molds its print was measured with.
fn config(dir: &Path) -> (PathBuf, PathBuf) {
    let surface = Path::new(env!("CARGO_MANIFEST_DIR")).join("samples/wave-roof.obj");
    let cfg = dir.join("wave-piece.toml");
    fs::write(
        &cfg,
        format!(
            "[project]\nname = \"wave piece\"\nunits = \"m\"\n[surface]\npath = {:?}\n[layout]\nrows = 6\ncols = 6\nresolution = 8\n[clustering]\nmethod = \"kmeans\"\n[tolerance]\nkink_max_deg = 0.6\n",
            surface.to_str().unwrap()
        ),
    )
    .unwrap();
    (cfg, surface)
}

fn run(cfg: &Path, out: &Path) -> i32 {
    let o = Command::new(BIN)
        .arg("run")
        .arg(cfg)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    let code = o.status.code().unwrap();
    assert!(
        code == 0 || code == 1,
        "exit {code}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    code
}

#[test]
fn report_names_its_run_and_is_byte_identical_between_runs() {
    let dir = tempfile::tempdir().unwrap();
    let (cfg, surface) = config(dir.path());
    let (one, two) = (dir.path().join("one"), dir.path().join("two"));
    assert_eq!(run(&cfg, &one), run(&cfg, &two));
    for f in ["report.html", "report.json", "report.csv"] {
        let (a, b) = (
            fs::read(one.join(f)).unwrap(),
            fs::read(two.join(f)).unwrap(),
        );
        assert!(a == b, "{f} differs between two runs of the same config");
        // No absolute path and no date in a report.
        let text = String::from_utf8(a).unwrap();
        let root = dir.path().to_string_lossy();
        assert!(
            !text.contains(root.as_ref()),
            "{f} holds a path under {root}"
        );
        assert!(
            !text.contains(env!("CARGO_MANIFEST_DIR")),
            "{f} holds the repository path"
        );
    }
    let (cfg_sha, obj_sha) = (sha256(&cfg), sha256(&surface));
    // report.json
    let rep: Value = serde_json::from_slice(&fs::read(one.join("report.json")).unwrap()).unwrap();
    let run_id = &rep["run"];
    assert_eq!(run_id["project"], "wave piece");
    assert_eq!(run_id["tool"], "isopanel");
    assert_eq!(run_id["version"], env!("CARGO_PKG_VERSION"));
    let inputs = run_id["inputs"].as_array().unwrap();
    assert_eq!(inputs.len(), 2, "{run_id}");
    assert_eq!(inputs[0]["role"], "config");
    assert_eq!(inputs[0]["file"], "wave-piece.toml");
    assert_eq!(inputs[0]["sha256"].as_str().unwrap(), cfg_sha);
    assert_eq!(inputs[1]["role"], "surface");
    assert_eq!(inputs[1]["file"], "wave-roof.obj");
    assert_eq!(inputs[1]["sha256"].as_str().unwrap(), obj_sha);
    // report.html: at the top, before the verdict.
    let html = fs::read_to_string(one.join("report.html")).unwrap();
    let banner = html.find("class=\"banner").unwrap();
    for needle in [
        "wave piece".to_string(),
        format!("isopanel {}", env!("CARGO_PKG_VERSION")),
        format!("wave-piece.toml <span class=\"sha\">sha256 {cfg_sha}</span>"),
        format!("wave-roof.obj <span class=\"sha\">sha256 {obj_sha}</span>"),
    ] {
        let at = html
            .find(&needle)
            .unwrap_or_else(|| panic!("{needle} not in report.html"));
        assert!(at < banner, "{needle} below the banner");
    }
    // report.csv: the `#` lines, then the table.
    let csv = fs::read_to_string(one.join("report.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines[0],
        format!(
            "# isopanel {} tolerance report; project wave piece",
            env!("CARGO_PKG_VERSION")
        )
    );
    assert_eq!(
        lines[1],
        format!("# config wave-piece.toml sha256 {cfg_sha}")
    );
    assert_eq!(
        lines[2],
        format!("# surface wave-roof.obj sha256 {obj_sha}")
    );
    assert!(lines[3].starts_with("# units: lengths mm"));
    assert!(lines[4].starts_with("id,mold,kind,k_mean_per_m2,delta_panel_max_mm,"));
    assert_eq!(lines.len(), 5 + 36);
    // manifest.json: the date and the absolute paths.
    let man: Value = serde_json::from_slice(&fs::read(one.join("manifest.json")).unwrap()).unwrap();
    let date = man["created_utc"].as_str().unwrap();
    assert!(
        date.len() == 20 && date.ends_with('Z') && date.as_bytes()[10] == b'T',
        "{date}"
    );
    let abs = |v: &Value| Path::new(v.as_str().unwrap()).is_absolute();
    assert!(abs(&man["config_file"]) && abs(&man["output_dir"]), "{man}");
    assert_eq!(
        Path::new(man["output_dir"].as_str().unwrap()),
        std::path::absolute(&one).unwrap()
    );
    for i in man["inputs"].as_array().unwrap() {
        assert!(abs(&i["path"]), "{i}");
    }
    assert_eq!(man["inputs"][0]["sha256"].as_str().unwrap(), cfg_sha);
    assert_eq!(man["inputs"][1]["sha256"].as_str().unwrap(), obj_sha);
}

#[test]
fn report_of_a_real_run_prints_every_column() {
    let dir = tempfile::tempdir().unwrap();
    let (cfg, _) = config(dir.path());
    let out = dir.path().join("out");
    assert_eq!(run(&cfg, &out), 1, "the strict kink tolerance fails panels");
    let rep: Value = serde_json::from_slice(&fs::read(out.join("report.json")).unwrap()).unwrap();
    let pages = print::assert_prints_every_row(&out.join("report.html"), dir.path(), &rep);
    // 7 pages since the joint seam step's jet-kink maps (before and after)
    // joined the seam maps; 6 before.
    assert!((3..=7).contains(&pages), "{pages} pages");
    let failing = rep["panels"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|p| p["pass"] == false);
    assert!(failing.count() > 0);
}
