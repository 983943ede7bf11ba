//! Bad input through the real binary: every case exits with status 2, prints
//! one clear message on stderr naming the file (and the config key with its
//! line and column where TOML gives them), and leaves no output behind.

use std::collections::BTreeSet;
use std::fs;
use std::path::PathBuf;
use std::process::Command;

mod common;

const BIN: &str = env!("CARGO_BIN_EXE_isopanel");

/// A job directory: `job.toml` plus input files, output `out/job`.
struct Job {
    dir: tempfile::TempDir,
}

impl Job {
    fn new() -> Job {
        Job {
            dir: tempfile::tempdir().unwrap(),
        }
    }

    fn path(&self, rel: &str) -> PathBuf {
        self.dir.path().join(rel)
    }

    fn write(&self, rel: &str, contents: impl AsRef<[u8]>) -> PathBuf {
        let p = self.path(rel);
        fs::write(&p, contents).unwrap();
        p
    }

    /// A config reading `surface` (relative), grid mode rows × cols.
    fn config(&self, surface: &str, rows: usize, cols: usize, extra: &str) -> PathBuf {
        self.write(
            "job.toml",
            format!(
                "[project]\nunits = \"m\"\noutput = \"out/job\"\n\n[surface]\npath = \"{surface}\"\n{extra}\n\
                 [layout]\nrows = {rows}\ncols = {cols}\nresolution = 8\n"
            ),
        )
    }

    fn files(&self) -> BTreeSet<String> {
        common::tree(self.dir.path())
    }

    /// Run `isopanel analyze job.toml`; assert status 2, a single message
    /// containing every `needles`, and nothing written. Returns the message.
    fn refuses(&self, needles: &[&str]) -> String {
        let before = self.files();
        let out = Command::new(BIN)
            .arg("analyze")
            .arg(self.path("job.toml"))
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
        assert_eq!(out.status.code(), Some(2), "stderr: {stderr}");
        assert!(
            out.stdout.is_empty(),
            "stdout: {}",
            String::from_utf8_lossy(&out.stdout)
        );
        let lines: Vec<&str> = stderr.trim_end().lines().collect();
        assert_eq!(lines.len(), 1, "one message, got:\n{stderr}");
        assert!(lines[0].starts_with("isopanel: "), "{stderr}");
        for n in needles {
            assert!(stderr.contains(n), "`{n}` not in: {stderr}");
        }
        assert!(!self.path("out").exists(), "output left behind: {stderr}");
        assert_eq!(self.files(), before, "files changed: {stderr}");
        stderr
    }
}

/// An `n × m` vertex quad grid of the saddle `z = 0.1·x·y` as OBJ text.
fn grid_obj(n: usize, m: usize) -> String {
    let mut s = String::new();
    for i in 0..n {
        for j in 0..m {
            let (x, y) = (i as f64, j as f64);
            s += &format!("v {x} {y} {}\n", 0.1 * x * y);
        }
    }
    for i in 0..n - 1 {
        for j in 0..m - 1 {
            let v = |a: usize, b: usize| a * m + b + 1;
            s += &format!(
                "f {} {} {} {}\n",
                v(i, j),
                v(i + 1, j),
                v(i + 1, j + 1),
                v(i, j + 1)
            );
        }
    }
    s
}

#[test]
fn good_input_passes_this_harness() {
    // The same set-up with valid input must succeed, so the refusals below
    // are about the bad input and nothing else.
    let job = Job::new();
    job.write("roof.obj", grid_obj(9, 9));
    job.config("roof.obj", 2, 2, "");
    let out = Command::new(BIN)
        .arg("analyze")
        .arg(job.path("job.toml"))
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(job.path("out/job/analysis.json").is_file());
}

#[test]
fn missing_surface_file() {
    let job = Job::new();
    job.config("nowhere.obj", 2, 2, "");
    job.refuses(&[
        "job.toml",
        "surface.path",
        "line 6, column 1",
        "nowhere.obj",
    ]);
}

#[test]
fn missing_config_file() {
    let job = Job::new();
    let before = job.files();
    let out = Command::new(BIN)
        .arg("analyze")
        .arg(job.path("absent.toml"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
    assert!(stderr.contains("absent.toml"), "{stderr}");
    assert_eq!(job.files(), before);
}

#[test]
fn empty_obj() {
    let job = Job::new();
    job.write("roof.obj", "");
    job.config("roof.obj", 2, 2, "");
    job.refuses(&["roof.obj"]);
}

#[test]
fn garbage_obj() {
    let job = Job::new();
    job.write(
        "roof.obj",
        "this is not an OBJ file\n\u{1}\u{2}\u{3} v v v\nf a b c\n",
    );
    job.config("roof.obj", 2, 2, "");
    job.refuses(&["roof.obj"]);
}

#[test]
fn garbage_stl_reference() {
    let job = Job::new();
    job.write("roof.obj", grid_obj(9, 9));
    job.write(
        "fine.stl",
        b"\x00\x01garbage that is neither ASCII nor binary STL\xff\xfe",
    );
    job.config("roof.obj", 2, 2, "reference = \"fine.stl\"");
    job.refuses(&["fine.stl"]);
}

#[test]
fn nan_coordinates() {
    let job = Job::new();
    job.write(
        "roof.obj",
        grid_obj(5, 5).replacen("v 0 0 0", "v 0 nan 0", 1),
    );
    job.config("roof.obj", 2, 2, "");
    job.refuses(&["roof.obj"]);
}

#[test]
fn infinite_coordinates() {
    let job = Job::new();
    job.write(
        "roof.obj",
        grid_obj(5, 5).replacen("v 0 0 0", "v inf 0 0", 1),
    );
    job.config("roof.obj", 2, 2, "");
    job.refuses(&["roof.obj"]);
}

#[test]
fn degenerate_faces() {
    let job = Job::new();
    // A quad using one vertex twice.
    let obj = grid_obj(5, 5).replacen("f 1 6 7 2", "f 1 6 6 2", 1);
    assert!(obj.contains("f 1 6 6 2"));
    job.write("roof.obj", obj);
    job.config("roof.obj", 2, 2, "");
    job.refuses(&["roof.obj"]);
}

#[test]
fn non_grid_mesh_in_grid_mode() {
    let job = Job::new();
    // A triangle fan: a valid mesh, but not a structured quad grid.
    let mut obj = String::from("v 0 0 0\n");
    for k in 0..6 {
        let a = k as f64 * std::f64::consts::PI / 3.0;
        obj += &format!("v {} {} 0\n", a.cos(), a.sin());
    }
    for k in 0..6 {
        obj += &format!("f 1 {} {}\n", k + 2, (k + 1) % 6 + 2);
    }
    job.write("roof.obj", obj);
    // A disk like this one is mapped harmonically by default; `param = "grid"`
    // asks for the structured grid, which it is not.
    job.write(
        "job.toml",
        "[project]\nunits = \"m\"\noutput = \"out/job\"\n\n[surface]\npath = \"roof.obj\"\n\n\
         [layout]\nparam = \"grid\"\nrows = 2\ncols = 2\nresolution = 8\n",
    );
    job.refuses(&["roof.obj", "face 1 has 3 corners"]);
}

#[test]
fn more_rows_than_quads() {
    let job = Job::new();
    job.write("roof.obj", grid_obj(4, 6)); // 3 × 5 quads
    job.config("roof.obj", 4, 2, "");
    job.refuses(&[
        "job.toml",
        "layout.rows",
        "line 9, column 1",
        "roof.obj",
        "at most 3",
    ]);
}

#[test]
fn more_cols_than_quads() {
    let job = Job::new();
    job.write("roof.obj", grid_obj(4, 6)); // 3 × 5 quads
    job.config("roof.obj", 2, 6, "");
    job.refuses(&[
        "job.toml",
        "layout.cols",
        "line 10, column 1",
        "roof.obj",
        "at most 5",
    ]);
}

#[test]
fn unknown_key() {
    let job = Job::new();
    job.write("roof.obj", grid_obj(5, 5));
    job.config("roof.obj", 2, 2, "colour = \"red\"");
    job.refuses(&[
        "job.toml",
        "surface.colour",
        "line 7, column 1",
        "unknown field",
    ]);
}

#[test]
fn mistyped_key() {
    let job = Job::new();
    job.write("roof.obj", grid_obj(5, 5));
    job.config("roof.obj", 2, 2, "refrence = \"fine.stl\"");
    job.refuses(&[
        "job.toml",
        "surface.refrence",
        "line 7, column 1",
        "did you mean `reference`?",
    ]);
}

#[test]
fn wrong_type() {
    let job = Job::new();
    job.write("roof.obj", grid_obj(5, 5));
    job.config("roof.obj", 2, 2, "");
    let text = fs::read_to_string(job.path("job.toml")).unwrap();
    job.write(
        "job.toml",
        text.replace("resolution = 8", "resolution = \"fine\""),
    );
    job.refuses(&[
        "job.toml",
        "layout.resolution",
        "line 11, column 14",
        "invalid type",
    ]);
}

#[test]
fn bad_value() {
    let job = Job::new();
    job.write("roof.obj", grid_obj(5, 5));
    job.config("roof.obj", 0, 2, "");
    job.refuses(&["job.toml", "layout.rows", "line 9, column 1", "[1, 1000]"]);
}

#[test]
fn previous_outputs_survive_a_failed_run() {
    let job = Job::new();
    job.write("roof.obj", grid_obj(9, 9));
    job.config("roof.obj", 2, 2, "");
    let ok = Command::new(BIN)
        .arg("analyze")
        .arg(job.path("job.toml"))
        .output()
        .unwrap();
    assert_eq!(ok.status.code(), Some(0));
    let before = fs::read(job.path("out/job/analysis.json")).unwrap();
    // Now the surface turns bad: the old outputs must stay as they were.
    job.write(
        "roof.obj",
        grid_obj(9, 9).replacen("v 0 0 0", "v nan 0 0", 1),
    );
    let files = job.files();
    let bad = Command::new(BIN)
        .arg("analyze")
        .arg(job.path("job.toml"))
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    assert_eq!(fs::read(job.path("out/job/analysis.json")).unwrap(), before);
    assert_eq!(job.files(), files);
}

/// The saddle grid of [`grid_obj`] as ASCII STL, coordinates times `scale`.
fn grid_stl(n: usize, m: usize, scale: f64) -> String {
    let p = |i: usize, j: usize| {
        let (x, y) = (i as f64, j as f64);
        format!("vertex {} {} {}", scale * x, scale * y, scale * 0.1 * x * y)
    };
    let mut s = String::from("solid design\n");
    for i in 0..n - 1 {
        for j in 0..m - 1 {
            for t in [
                [(i, j), (i + 1, j), (i + 1, j + 1)],
                [(i, j), (i + 1, j + 1), (i, j + 1)],
            ] {
                s += "facet normal 0 0 1\nouter loop\n";
                for (a, b) in t {
                    s += &format!("{}\n", p(a, b));
                }
                s += "endloop\nendfacet\n";
            }
        }
    }
    s + "endsolid design\n"
}

#[test]
fn reference_in_other_units() {
    // A good reference passes ...
    let job = Job::new();
    job.write("roof.obj", grid_obj(9, 9));
    job.write("fine.stl", grid_stl(9, 9, 1.0));
    job.config("roof.obj", 2, 2, "reference = \"fine.stl\"");
    let out = Command::new(BIN)
        .arg("analyze")
        .arg(job.path("job.toml"))
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );

    // ... the same one exported in millimetres is refused.
    let job = Job::new();
    job.write("roof.obj", grid_obj(9, 9));
    job.write("fine.stl", grid_stl(9, 9, 1000.0));
    job.config("roof.obj", 2, 2, "reference = \"fine.stl\"");
    job.refuses(&["fine.stl", "same units"]);
}
