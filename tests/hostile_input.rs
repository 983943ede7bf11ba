//! Hostile input through the real binary: values and files that used to
//! hang, panic, exhaust memory or write non-finite numbers. Every case ends
//! with a clean status — 2 naming the file, key or element, or a finished
//! run — never 101 (panic), 134 (abort) or a hang; nothing half-written.
//! Also: interruption by SIGINT/SIGTERM, the range of every numeric key,
//! messages that name real keys, and `-o/--out` on every command.

use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

mod common;
use std::time::{Duration, Instant};

use isopanel::config::NUMERIC_RANGES;

const BIN: &str = env!("CARGO_BIN_EXE_isopanel");

/// Run isopanel with a time limit; a hang fails the test instead of
/// blocking it.
fn isopanel_in(dir: &Path, args: &[&str], limit: Duration) -> Output {
    let mut child = Command::new(BIN)
        .args(args)
        .current_dir(dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start isopanel");
    let t = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            return child.wait_with_output().unwrap();
        }
        if t.elapsed() > limit {
            let _ = child.kill();
            let out = child.wait_with_output().unwrap();
            panic!(
                "isopanel {args:?} hung for {limit:?}; stderr: {}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Assert exit status 2, one `isopanel: ` line containing every needle,
/// and no new file in `dir`.
fn assert_refused(dir: &Path, args: &[&str], needles: &[&str]) -> String {
    let before = common::tree(dir);
    let out = isopanel_in(dir, args, Duration::from_secs(120));
    let msg = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {msg}");
    let lines: Vec<&str> = msg.trim_end().lines().collect();
    assert_eq!(lines.len(), 1, "{args:?}: one message, got:\n{msg}");
    assert!(lines[0].starts_with("isopanel: "), "{msg}");
    for n in needles {
        assert!(msg.contains(n), "{args:?}: `{n}` not in: {msg}");
    }
    assert_eq!(common::tree(dir), before, "{args:?} wrote something");
    msg
}

/// An `n × n` vertex grid OBJ of a gentle wave, 0.5 units apart, every
/// coordinate times `scale`.
fn grid_obj(n: usize, scale: f64) -> String {
    let mut s = String::new();
    for i in 0..n {
        for j in 0..n {
            let (x, y) = (0.5 * i as f64, 0.5 * j as f64);
            let z = 0.1 * x.sin() * y.cos();
            s.push_str(&format!(
                "v {:e} {:e} {:e}\n",
                x * scale,
                y * scale,
                z * scale
            ));
        }
    }
    for i in 0..n - 1 {
        for j in 0..n - 1 {
            let a = i * n + j + 1;
            s.push_str(&format!("f {a} {} {} {}\n", a + n, a + n + 1, a + 1));
        }
    }
    s
}

/// A spherical dome piece of radius `r` (mm), `n × n` vertices over
/// `±half` mm, as OBJ.
fn dome_obj(n: usize, r: f64, half: f64) -> String {
    let mut s = String::new();
    for i in 0..n {
        for j in 0..n {
            let x = -half + 2.0 * half * i as f64 / (n - 1) as f64;
            let y = -half + 2.0 * half * j as f64 / (n - 1) as f64;
            let z = (r * r - x * x - y * y).sqrt() - r;
            s.push_str(&format!("v {x} {y} {z}\n"));
        }
    }
    for i in 0..n - 1 {
        for j in 0..n - 1 {
            let a = i * n + j + 1;
            s.push_str(&format!("f {a} {} {} {}\n", a + n, a + n + 1, a + 1));
        }
    }
    s
}

/// A job directory with `job.toml` reading `surface` in `units`, 2 × 2
/// panels at resolution 8, output `out/job`, plus `extra` TOML.
fn job(surface_obj: &str, units: &str, extra: &str) -> tempfile::TempDir {
    let d = tempfile::tempdir().unwrap();
    fs::write(d.path().join("surface.obj"), surface_obj).unwrap();
    fs::write(
        d.path().join("job.toml"),
        format!(
            "[project]\nunits = \"{units}\"\noutput = \"out/job\"\n\n[surface]\npath = \"surface.obj\"\n\n\
             [layout]\nrows = 2\ncols = 2\nresolution = 8\n{extra}"
        ),
    )
    .unwrap();
    d
}

// ---- 1. huge finite coordinates ----

#[test]
fn huge_coordinates_are_refused_naming_the_vertex() {
    // The whole grid scaled by 1e200: used to hang `run` in the plane fit.
    let d = job(&grid_obj(9, 1e200), "m", "");
    for cmd in ["run", "analyze"] {
        assert_refused(
            d.path(),
            &[cmd, "job.toml"],
            &["surface.obj", "line 2: vertex 2", "beyond ±1e12"],
        );
    }
    // One vertex at 1e308.
    let text = grid_obj(9, 1.0).replacen("v 0e0 0e0 0e0", "v 1e308 0e0 0e0", 1);
    assert!(text.contains("1e308"));
    let d = job(&text, "m", "");
    assert_refused(
        d.path(),
        &["run", "job.toml"],
        &["surface.obj", "line 1: vertex 1", "x = 1e308"],
    );
    // Within the reader's bound, but no building: 566 km across in metres.
    let d = job(&grid_obj(9, 1e5), "m", "");
    assert_refused(
        d.path(),
        &["analyze", "job.toml"],
        &[
            "surface.obj",
            "566 km across",
            "10 km",
            "vertex 81",
            "project.units",
        ],
    );
    // Far from the origin.
    let far = grid_obj(9, 1.0).replacen("v 0e0 0e0 0e0", "v 2e9 0e0 0e0", 1);
    let d = job(&far, "mm", "");
    assert_refused(
        d.path(),
        &["analyze", "job.toml"],
        &[
            "surface.obj",
            "vertex 1 at (2e9, 0, 0) mm",
            "1000 km from the origin",
        ],
    );
    // And far too small: 1e-6 m across.
    let d = job(&grid_obj(9, 1e-6), "m", "");
    assert_refused(
        d.path(),
        &["analyze", "job.toml"],
        &["surface.obj", "less than 1 mm", "project.units"],
    );
}

#[test]
fn plane_fit_and_pca_return_on_non_finite_points() {
    use isopanel::mesh::Grid;
    use isopanel::Vec3;
    // Used to loop forever in nalgebra's rotation fit and eigen-solver.
    let mut g = Grid::from_fn(5, 5, (0.0, 1.0), (0.0, 1.0), |x, y| Vec3::new(x, y, 0.0));
    g.pts[7] = Vec3::new(1e308, 0.0, 0.0);
    let t = Instant::now();
    let _ = isopanel::registration::global::fit_plane(&g, &Vec3::z());
    g.pts[7] = Vec3::new(f64::NAN, 0.0, 0.0);
    let _ = isopanel::registration::global::fit_plane(&g, &Vec3::z());
    let pa = isopanel::mesh::pca::principal_axes(&g.pts);
    assert_eq!(pa.axes, [Vec3::x(), Vec3::y(), Vec3::z()]);
    assert!(t.elapsed() < Duration::from_secs(10), "{:?}", t.elapsed());
}

// ---- 2. sizes derived from geometry ----

#[test]
fn mold_sizes_cannot_overflow_the_vertex_limit() {
    use isopanel::fabricate::mold_stl::{pseudosphere_mold, sphere_mold, CapSize, PanelSide};
    // A 1e40 mm sphere: the sample counts used to overflow past the limit
    // and the top surface grew to gigabytes.
    for r in [1e12, 1e30, 1e40, 1e300] {
        let e = sphere_mold(r, CapSize::HalfAngle(1.0), 2.0, true, 30.0)
            .err()
            .unwrap_or_else(|| panic!("a sphere mold of radius {r} mm was built"));
        assert_eq!(e.exit_code(), 2, "{e}");
        assert!(e.to_string().contains("the mold is too large"), "{e}");
    }
    for a in [1e12, 1e40] {
        let e = pseudosphere_mold(a, [0.5, 1.0], 1.0, 2.0, PanelSide::Outside, 30.0)
            .err()
            .unwrap_or_else(|| panic!("a pseudosphere mold of scale {a} mm was built"));
        assert!(e.to_string().contains("the mold is too large"), "{e}");
    }
    // A grid scaled by 1e40 never reaches the molds.
    let d = job(&grid_obj(9, 1e40), "m", "");
    assert_refused(
        d.path(),
        &["run", "job.toml"],
        &["surface.obj", "vertex 2", "beyond ±1e12"],
    );
}

// ---- 3. faces of fewer than three corners ----

#[test]
fn short_face_records_are_refused_by_every_reader() {
    let good = grid_obj(5, 1.0);
    for (bad, corners) in [
        ("f", "0 corners"),
        ("f 1", "1 corner:"),
        ("f 1 2", "2 corners"),
    ] {
        // After the 25 vertices and 16 faces: line 42.
        let text = format!("{good}{bad}\n");
        let d = job(&text, "m", "");
        let needles = ["surface.obj", "line 42: face 17", corners, "at least 3"];
        assert_refused(d.path(), &["analyze", "job.toml"], &needles);
        assert_refused(d.path(), &["killing", "surface.obj", "-o", "k"], &needles);
        assert_refused(
            d.path(),
            &[
                "register",
                "--panel",
                "surface.obj",
                "--mold",
                "plane",
                "-o",
                "r",
            ],
            &needles,
        );
    }
}

// ---- 4, 5, 10. every numeric key has a range ----

/// The config of the range walk: a sample, with `key = value` set.
fn range_config(key: &str, value: &str) -> String {
    let mut sections: Vec<(&str, Vec<String>)> = vec![
        (
            "project",
            vec!["units = \"m\"".into(), "output = \"out/x\"".into()],
        ),
        ("surface", vec!["sample = \"dome\"".into()]),
        (
            "layout",
            vec![
                "rows = 2".into(),
                "cols = 2".into(),
                "resolution = 8".into(),
            ],
        ),
    ];
    let (section, name) = key.split_once('.').unwrap();
    // An array element (`machine.envelope_mm[2]`): the array of defaults
    // with that element set.
    let (name, line) = match name.split_once('[') {
        Some((array, index)) => {
            let k: usize = index.trim_end_matches(']').parse().unwrap();
            let defaults: Vec<f64> = match array {
                "envelope_mm" => isopanel::config::Machine::default().envelope_mm.to_vec(),
                "sheet_mm" => isopanel::config::Stock::default().sheet_mm.to_vec(),
                other => panic!("an array key the walk does not know: {other}"),
            };
            let mut items: Vec<String> = defaults.iter().map(|v| format!("{v:?}")).collect();
            items[k] = value.to_string();
            (array, format!("{array} = [{}]", items.join(", ")))
        }
        None => (name, format!("{name} = {value}")),
    };
    match sections.iter_mut().find(|(s, _)| *s == section) {
        Some((_, lines)) => {
            lines.retain(|l| !l.starts_with(&format!("{name} =")));
            lines.push(line);
        }
        // `molds.omega` belongs to the revolution family only.
        None if section == "molds" => {
            sections.push((section, vec!["family = \"revolution\"".into(), line]))
        }
        None => sections.push((section, vec![line])),
    }
    sections
        .iter()
        .map(|(s, lines)| format!("[{s}]\n{}\n", lines.join("\n")))
        .collect::<Vec<_>>()
        .join("\n")
}

fn check(dir: &Path, text: &str) -> Output {
    fs::write(dir.join("c.toml"), text).unwrap();
    isopanel_in(dir, &["check", "c.toml"], Duration::from_secs(30))
}

#[test]
fn every_numeric_key_refuses_values_outside_its_range() {
    let d = tempfile::tempdir().unwrap();
    for r in NUMERIC_RANGES {
        let (bad, good): (Vec<String>, Vec<String>) = if r.integer {
            (
                vec![
                    format!("{}", r.min as i64 - 1),
                    format!("{}", r.max as i64 + 1),
                    "-1".into(),
                    "1e300".into(),
                    "nan".into(),
                    "inf".into(),
                ],
                vec![format!("{}", r.min as i64), format!("{}", r.max as i64)],
            )
        } else {
            let below = if r.min == 0.0 {
                -1e-9
            } else {
                r.min * (1.0 - 1e-9)
            };
            (
                [below, r.max * (1.0 + 1e-9), -1.0, 1e300, -1e300]
                    .iter()
                    .map(|v| format!("{v:e}"))
                    .chain(["nan", "inf", "-inf"].map(String::from))
                    .collect(),
                vec![format!("{:e}", r.min), format!("{:e}", r.max)],
            )
        };
        for v in &bad {
            let out = check(d.path(), &range_config(r.key, v));
            let msg = stderr(&out);
            assert_eq!(
                out.status.code(),
                Some(2),
                "{} = {v} accepted: {msg}",
                r.key
            );
            assert!(msg.contains(r.key), "{} = {v}: key not named: {msg}", r.key);
            assert!(msg.contains("c.toml"), "{msg}");
        }
        for v in &good {
            let out = check(d.path(), &range_config(r.key, v));
            assert_eq!(
                out.status.code(),
                Some(0),
                "{} = {v} (inside {}) refused: {}",
                r.key,
                r.interval(),
                stderr(&out)
            );
        }
        // The message states the range.
        let far = if r.integer {
            format!("{}", r.max as i64 * 2 + 1)
        } else {
            format!("{:e}", r.max * 2.0 + 1.0)
        };
        let out = check(d.path(), &range_config(r.key, &far));
        assert!(stderr(&out).contains(&r.interval()), "{}", stderr(&out));
    }
}

#[test]
fn every_numeric_key_has_a_range_and_a_line_in_the_config_reference() {
    let d = tempfile::tempdir().unwrap();
    let out = check(d.path(), &range_config("layout.rows", "2"));
    assert!(out.status.success(), "{}", stderr(&out));
    let resolved: toml::Table = toml::from_str(&String::from_utf8_lossy(&out.stdout)).unwrap();
    let mut numeric = Vec::new();
    for (section, v) in &resolved {
        for (k, v) in v.as_table().unwrap() {
            if v.is_integer() || v.is_float() {
                numeric.push(format!("{section}.{k}"));
            }
        }
    }
    assert!(numeric.len() >= 28, "{numeric:?}");
    for key in &numeric {
        assert!(
            NUMERIC_RANGES.iter().any(|r| r.key == key),
            "`{key}` has no range in config::NUMERIC_RANGES"
        );
    }
    let doc = fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/config.md"))
        .expect("docs/config.md");
    for r in NUMERIC_RANGES {
        let line = doc
            .lines()
            .find(|l| l.starts_with(&format!("| `{}` |", r.key)))
            .unwrap_or_else(|| panic!("docs/config.md lists no range for `{}`", r.key));
        assert!(
            line.contains(&r.interval()),
            "{line} (want {})",
            r.interval()
        );
    }
}

/// Little-endian binary STL → every coordinate.
fn stl_coordinates(bytes: &[u8]) -> Vec<f32> {
    let n = u32::from_le_bytes(bytes[80..84].try_into().unwrap()) as usize;
    assert_eq!(bytes.len(), 84 + 50 * n);
    let mut out = Vec::with_capacity(9 * n);
    for t in 0..n {
        let at = 84 + 50 * t + 12;
        for k in 0..9 {
            let b = &bytes[at + 4 * k..at + 4 * k + 4];
            out.push(f32::from_le_bytes(b.try_into().unwrap()));
        }
    }
    out
}

#[test]
fn huge_margins_and_thicknesses_are_refused_and_the_largest_allowed_stay_finite() {
    let dome = dome_obj(9, 2000.0, 400.0);
    for (key, value) in [
        ("blank_margin_mm", "1e300"),
        ("blank_margin_mm", "1e30"),
        ("base_thickness_mm", "1e300"),
        ("mold_margin_mm", "1e300"),
    ] {
        let d = job(&dome, "mm", &format!("[fabrication]\n{key} = {value}\n"));
        for cmd in ["check", "run"] {
            assert_refused(
                d.path(),
                &[cmd, "job.toml"],
                &["job.toml", &format!("fabrication.{key}"), "line 13"],
            );
        }
    }
    // The largest accepted values finish a run with finite outputs.
    let d = job(
        &dome,
        "mm",
        // A machine with the Z clearance for the 1 m base.
        "[fabrication]\nblank_margin_mm = 1000.0\nbase_thickness_mm = 1000.0\n\
         [machine]\nenvelope_mm = [3000.0, 1500.0, 2000.0]\n",
    );
    let out = isopanel_in(
        d.path(),
        &["run", "--quiet", "job.toml"],
        Duration::from_secs(120),
    );
    assert!(matches!(out.status.code(), Some(0 | 1)), "{}", stderr(&out));
    let molds = d.path().join("out/job/molds");
    let mut stls = 0;
    // Each mold's blocks are in its own folder.
    let blocks = fs::read_dir(&molds)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_dir())
        .flat_map(|d| fs::read_dir(d).unwrap().map(|e| e.unwrap().path()));
    for p in blocks {
        if p.extension().is_some_and(|x| x == "stl") {
            stls += 1;
            let c = stl_coordinates(&fs::read(&p).unwrap());
            assert!(c.iter().all(|x| x.is_finite()), "{}", p.display());
            let zmax = c.iter().skip(2).step_by(3).fold(0.0f32, |a, &z| a.max(z));
            // The base is 1000 mm; the cap over 800 mm on a 2 m sphere adds about 41 mm.
            assert!(
                (1000.0..1100.0).contains(&zmax),
                "{}: top at {zmax}",
                p.display()
            );
        }
    }
    assert!(stls >= 1, "no mold STL in {}", molds.display());
    for e in fs::read_dir(d.path().join("out/job/cut")).unwrap() {
        let p = e.unwrap().path();
        let text = fs::read_to_string(&p).unwrap();
        let non_finite = text
            .lines()
            .filter_map(|l| l.trim().parse::<f64>().ok())
            .any(|v| !v.is_finite());
        assert!(!non_finite, "{}: a non-finite number", p.display());
    }
}

// ---- 6. the total vertex count ----

#[test]
fn total_panel_vertices_are_bounded() {
    let d = tempfile::tempdir().unwrap();
    let text = range_config("layout.rows", "1000")
        .replace("cols = 2", "cols = 1000")
        .replace("resolution = 8", "resolution = 256");
    fs::write(d.path().join("c.toml"), &text).unwrap();
    for cmd in ["check", "analyze"] {
        assert_refused(
            d.path(),
            &[cmd, "c.toml"],
            &[
                "c.toml",
                "layout.resolution",
                "layout.rows × layout.cols × layout.resolution² = 1000 × 1000 × 256²",
                "16000000",
            ],
        );
    }
    // At the bound: 250 × 250 panels of 16² vertices is 16 M; one column more is not.
    let inside = range_config("layout.rows", "250")
        .replace("cols = 2", "cols = 250")
        .replace("resolution = 8", "resolution = 16");
    assert_eq!(check(d.path(), &inside).status.code(), Some(0));
    let outside = inside.replace("cols = 250", "cols = 251");
    assert_eq!(check(d.path(), &outside).status.code(), Some(2));
}

// ---- 7. interruption ----

fn wait_for_tmp(out_parent: &Path, stem: &str, limit: Duration) -> bool {
    let t = Instant::now();
    while t.elapsed() < limit {
        if let Ok(rd) = fs::read_dir(out_parent) {
            if rd.filter_map(|e| e.ok()).any(|e| {
                e.file_name()
                    .to_string_lossy()
                    .starts_with(&format!(".{stem}.tmp-"))
            }) {
                return true;
            }
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    false
}

fn leftovers(out_parent: &Path) -> Vec<String> {
    fs::read_dir(out_parent)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect()
}

#[test]
fn interrupted_runs_remove_their_temporary_output_and_keep_the_previous() {
    let d = tempfile::tempdir().unwrap();
    // Long enough to be interrupted: 400 panels of 32 × 32.
    fs::write(
        d.path().join("job.toml"),
        "[project]\nunits = \"m\"\noutput = \"out/job\"\n[surface]\nsample = \"wave-roof\"\n\
         [layout]\nrows = 20\ncols = 20\nresolution = 32\n",
    )
    .unwrap();
    // Previous outputs.
    let out = isopanel_in(
        d.path(),
        &["analyze", "--quiet", "job.toml"],
        Duration::from_secs(120),
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let previous = fs::read(d.path().join("out/job/analysis.json")).unwrap();
    let parent = d.path().join("out");

    for (signal, code) in [("INT", 130), ("TERM", 143)] {
        let child = Command::new(BIN)
            .args(["run", "--quiet", "job.toml"])
            .current_dir(d.path())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        assert!(
            wait_for_tmp(&parent, "job", Duration::from_secs(60)),
            "no temporary directory appeared"
        );
        std::thread::sleep(Duration::from_millis(300));
        let k = Command::new("kill")
            .args([&format!("-{signal}"), &child.id().to_string()])
            .status()
            .expect("kill(1)");
        assert!(k.success());
        let t = Instant::now();
        let out = child.wait_with_output().unwrap();
        assert!(t.elapsed() < Duration::from_secs(30), "slow to stop");
        assert_eq!(
            out.status.code(),
            Some(code),
            "SIG{signal}: {}",
            stderr(&out)
        );
        assert!(stderr(&out).is_empty(), "{}", stderr(&out));
        assert_eq!(leftovers(&parent), Vec::<String>::new(), "SIG{signal}");
        assert_eq!(
            fs::read(d.path().join("out/job/analysis.json")).unwrap(),
            previous
        );
        assert!(!d.path().join("out/job/report.json").exists());
    }

    // What SIGKILL leaves: a temporary directory of a dead process, with the
    // marker. The next run removes it, and nothing that is not ours.
    let dead = Command::new("true").spawn().unwrap();
    let pid = dead.id();
    let _ = dead.wait_with_output();
    let stale = parent.join(format!(".job.tmp-{pid}-AbC123"));
    fs::create_dir_all(stale.join("cut")).unwrap();
    fs::write(stale.join(".isopanel-output"), "x").unwrap();
    fs::write(stale.join("cut/R01C01.dxf"), "half").unwrap();
    let empty = parent.join(format!(".job.tmp-{pid}-Empty1"));
    fs::create_dir(&empty).unwrap();
    let foreign = parent.join(format!(".job.tmp-{pid}-NotOurs"));
    fs::create_dir(&foreign).unwrap();
    fs::write(foreign.join("precious.txt"), "keep").unwrap();
    let live = parent.join(format!(".job.tmp-{}-Live01", std::process::id()));
    fs::create_dir(&live).unwrap();
    fs::write(live.join(".isopanel-output"), "x").unwrap();
    let out = isopanel_in(
        d.path(),
        &["analyze", "--quiet", "job.toml"],
        Duration::from_secs(120),
    );
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        !stale.exists() && !empty.exists(),
        "stale temporary directories left"
    );
    assert!(
        foreign.join("precious.txt").is_file(),
        "removed a directory that is not ours"
    );
    assert!(live.exists(), "removed the directory of a live process");
}

// ---- 8. exit status 3 is for bugs ----

#[test]
fn internal_errors_say_they_are_bugs_and_user_errors_are_not() {
    let e = isopanel::Error::Numerical("x".into());
    assert_eq!(e.exit_code(), 3);
    let msg = e.to_string();
    assert!(msg.contains("bug") && msg.contains("report"), "{msg}");
    assert_eq!(isopanel::Error::input("f.obj", "bad").exit_code(), 2);
    assert_eq!(isopanel::Error::Usage("bad".into()).exit_code(), 2);
}

// ---- 9. messages name real keys, escape control bytes ----

#[test]
fn mold_problems_fail_their_panels_naming_the_key_that_fixes_them() {
    // A mold that cannot be made is the mold's problem, not the job's: its
    // panels fail check `mold` with the reason on the mold row, everything
    // else is written, exit 1.
    let run = |d: &Path, needles: &[&str]| {
        let out = isopanel_in(d, &["run", "--quiet", "job.toml"], Duration::from_secs(120));
        assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
        let rep: serde_json::Value =
            serde_json::from_slice(&fs::read(d.join("out/job/report.json")).unwrap()).unwrap();
        let mold = &rep["molds"][0];
        let why = mold["error"]
            .as_str()
            .unwrap_or_else(|| panic!("no error on {mold}"));
        for n in needles {
            assert!(why.contains(n), "`{n}` not in: {why}");
        }
        for p in rep["panels"].as_array().unwrap() {
            assert!(
                p["failures"].as_array().unwrap().contains(&"mold".into()),
                "{p}"
            );
            assert!(d.join("out/job").join(p["dxf"].as_str().unwrap()).is_file());
        }
        assert!(
            !d.join("out/job/molds/S1").exists(),
            "blocks of an unmillable mold"
        );
    };
    // A 200 mm sphere: panels 500 mm thick do not fit.
    let dome = dome_obj(9, 200.0, 60.0);
    let d = job(&dome, "mm", "[fabrication]\npanel_thickness_mm = 500.0\n");
    run(d.path(), &["mold S1", "fabrication.panel_thickness_mm"]);
    // A 1 m margin on it reaches past the equator.
    let d = job(&dome, "mm", "[fabrication]\nmold_margin_mm = 1000.0\n");
    run(
        d.path(),
        &["mold S1", "fabrication.mold_margin_mm", "equator"],
    );
}

#[test]
fn every_key_a_message_names_exists() {
    let mut real: BTreeSet<String> = NUMERIC_RANGES.iter().map(|r| r.key.to_string()).collect();
    for k in [
        "project.name",
        "project.units",
        "project.output",
        "surface.path",
        "surface.sample",
        "surface.reference",
        "layout.mode",
        "layout.param",
        "layout.corners",
        "clustering.method",
        "clustering.compare",
        "registration.move_panel",
    ] {
        real.insert(k.into());
    }
    let sections = [
        "project",
        "surface",
        "layout",
        "clustering",
        "registration",
        "tolerance",
        "fabrication",
    ];
    let mut bad = Vec::new();
    fn rs_files(dir: &Path, out: &mut Vec<PathBuf>) {
        for e in fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                rs_files(&p, out);
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push(p);
            }
        }
    }
    let mut srcs = Vec::new();
    rs_files(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("src"),
        &mut srcs,
    );
    for path in srcs {
        let text = fs::read_to_string(&path).unwrap();
        // String literals: the odd pieces between unescaped quotes.
        let text = text.replace("\\\"", "").replace("'\"'", "");
        for lit in text.split('"').skip(1).step_by(2) {
            for s in sections {
                for (at, _) in lit.match_indices(&format!("{s}.")) {
                    let before = lit[..at].chars().next_back();
                    if before.is_some_and(|c| c.is_alphanumeric() || "_.-/".contains(c)) {
                        continue;
                    }
                    let name: String = lit[at + s.len() + 1..]
                        .chars()
                        .take_while(|c| c.is_ascii_lowercase() || *c == '_')
                        .collect();
                    if name.is_empty() {
                        continue;
                    }
                    let key = format!("{s}.{name}");
                    if !real.contains(&key) {
                        bad.push(format!("{}: `{key}`", path.display()));
                    }
                }
            }
        }
        for gone in [
            "faceting tolerance needs",
            "raise the tolerance",
            "not below π\"",
        ] {
            assert!(!text.contains(gone), "{}: `{gone}`", path.display());
        }
    }
    assert!(
        bad.is_empty(),
        "messages name keys that do not exist: {bad:#?}"
    );
}

#[test]
fn control_bytes_in_echoed_input_are_escaped() {
    let d = tempfile::tempdir().unwrap();
    // A name with a terminal escape and a slash (so it is echoed back).
    let text = range_config("project.name", "\"a\\u001b[2Jb/c\"");
    let out = check(d.path(), &text);
    let msg = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{msg}");
    assert!(msg.contains("project.name"), "{msg}");
    assert!(!msg.bytes().any(|b| b < 0x20 && b != b'\n'), "{msg:?}");
    assert!(msg.contains("\\u{1b}[2J"), "{msg}");
    // A vertex line with control bytes.
    let obj = grid_obj(3, 1.0).replacen("v 0e0 0e0 0e0", "v 0 0 \x1b[31m\x07", 1);
    let d = job(&obj, "m", "");
    let msg = assert_refused(
        d.path(),
        &["analyze", "job.toml"],
        &["surface.obj", "line 1: vertex 1"],
    );
    assert!(!msg.bytes().any(|b| b < 0x20 && b != b'\n'), "{msg:?}");
}

#[test]
fn empty_output_and_name_are_errors_not_defaults() {
    let d = tempfile::tempdir().unwrap();
    for key in ["project.output", "project.name"] {
        let out = check(d.path(), &range_config(key, "\"\""));
        let msg = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{msg}");
        assert!(msg.contains(key) && msg.contains("is empty"), "{msg}");
    }
}

// ---- 11. -o/--out on every command ----

#[test]
fn every_command_takes_dash_o_and_dash_dash_out() {
    let d = job(&grid_obj(9, 1.0), "m", "");
    let p = d.path();
    let ok = |args: &[&str]| {
        let out = isopanel_in(p, args, Duration::from_secs(120));
        assert!(
            matches!(out.status.code(), Some(0 | 1)),
            "{args:?}: {}",
            stderr(&out)
        );
    };
    for (k, flag) in ["-o", "--out", "--output"].iter().enumerate() {
        let dir = format!("analyze{k}");
        ok(&["analyze", "--quiet", "job.toml", flag, &dir]);
        assert!(
            p.join(&dir).join("analysis.json").is_file(),
            "analyze {flag}"
        );

        let dir = format!("killing{k}");
        ok(&["killing", "surface.obj", flag, &dir]);
        assert!(
            p.join(&dir).join("killing.json").is_file(),
            "killing {flag}"
        );

        let dir = format!("register{k}");
        ok(&[
            "register",
            "--panel",
            "surface.obj",
            "--mold",
            "plane",
            flag,
            &dir,
        ]);
        assert!(
            p.join(&dir).join("metrics.json").is_file(),
            "register {flag}"
        );
    }
    for flag in ["-o", "--out"] {
        let dir = format!("run{flag}");
        ok(&["run", "--quiet", "job.toml", flag, &dir]);
        assert!(p.join(&dir).join("report.json").is_file(), "run {flag}");
    }
    assert!(
        !p.join("out/job").exists(),
        "the config's output was written"
    );

    // bend: the flag overrides the spec's `output`.
    fs::write(
        p.join("bend.toml"),
        "mesh = \"surface.obj\"\noutput = \"spec-frames\"\nsteps = 2\n\
         [[handles]]\nij = [0, 0]\ntrajectory = [[0.0, 0.0, 0.0]]\n\
         [[handles]]\nij = [8, 8]\ntrajectory = [[4.0, 4.0, 0.3]]\n",
    )
    .unwrap();
    for flag in ["-o", "--out"] {
        let dir = format!("bend{flag}");
        ok(&["bend", "bend.toml", flag, &dir]);
        assert!(p.join(&dir).join("frames.json").is_file(), "bend {flag}");
    }
    assert!(
        !p.join("spec-frames").exists(),
        "bend wrote the spec's output"
    );
}

#[test]
fn command_flags_with_absurd_sizes_are_refused() {
    let d = job(&grid_obj(9, 1.0), "m", "");
    // A 1e300 sphere used to give δ_mold = inf in metrics.json.
    for (args, needles) in [
        (
            vec![
                "register",
                "--panel",
                "surface.obj",
                "--mold",
                "sphere:1e300",
                "-o",
                "r",
            ],
            vec!["--mold sphere:1e300", "out of range for this panel"],
        ),
        (
            vec![
                "register",
                "--panel",
                "surface.obj",
                "--mold",
                "sphere:1e-300",
                "-o",
                "r",
            ],
            vec!["--mold sphere:1e-300", "out of range for this panel"],
        ),
        (
            vec![
                "register",
                "--panel",
                "surface.obj",
                "--mold",
                "plane",
                "--iterations",
                "100000000",
                "-o",
                "r",
            ],
            vec!["--iterations", "1 to 1000"],
        ),
        (
            vec![
                "killing",
                "surface.obj",
                "--lambda-orth",
                "1e300",
                "-o",
                "k",
            ],
            vec!["--lambda-orth", "out of range"],
        ),
        (
            vec!["killing", "surface.obj", "--lambda-fair", "nan", "-o", "k"],
            vec!["--lambda-fair", "out of range"],
        ),
        (
            vec!["killing", "surface.obj", "--gap-ratio", "0.5", "-o", "k"],
            vec!["--gap-ratio", "out of range"],
        ),
    ] {
        assert_refused(d.path(), &args, &needles);
    }
}

#[test]
fn total_panel_vertices_are_bounded_in_groups_mode() {
    // 245 one-quad groups at resolution 256: 245 × 256² > 16 M.
    let mut obj = String::new();
    for g in 0..245 {
        let x = g as f64;
        obj.push_str(&format!(
            "g P{g}\nv {x} 0 0\nv {} 0 0\nv {} 1 0\nv {x} 1 0\nf -4 -3 -2 -1\n",
            x + 1.0,
            x + 1.0
        ));
    }
    let d = tempfile::tempdir().unwrap();
    fs::write(d.path().join("groups.obj"), obj).unwrap();
    fs::write(
        d.path().join("job.toml"),
        "[project]\nunits = \"m\"\n[surface]\npath = \"groups.obj\"\n[layout]\nmode = \"groups\"\nresolution = 256\n",
    )
    .unwrap();
    assert_refused(
        d.path(),
        &["analyze", "job.toml"],
        &[
            "job.toml",
            "layout.resolution",
            "245 OBJ groups × layout.resolution² = 245 × 256²",
        ],
    );
}

// ---- 12. STL, PLY and OBJ texture coordinates as design surfaces ----

/// A job directory whose `surface.path` is `name` holding `bytes`, 2 × 2
/// panels at resolution 8 in metres, plus `extra` TOML in `[layout]`.
fn job_file(name: &str, bytes: &[u8], extra: &str) -> tempfile::TempDir {
    let d = tempfile::tempdir().unwrap();
    fs::write(d.path().join(name), bytes).unwrap();
    fs::write(
        d.path().join("job.toml"),
        format!(
            "[project]\nunits = \"m\"\noutput = \"out/job\"\n\n[surface]\npath = \"{name}\"\n\n\
             [layout]\nrows = 2\ncols = 2\nresolution = 8\n{extra}"
        ),
    )
    .unwrap();
    d
}

/// The `grid_obj(n, 1)` wave as PLY: `double` coordinates, `list uchar
/// int` quads; `format` is "ascii" or "binary_little_endian".
fn grid_ply(n: usize, format: &str) -> Vec<u8> {
    let mut out = format!(
        "ply\nformat {format} 1.0\nelement vertex {}\nproperty double x\nproperty double y\nproperty double z\n\
         element face {}\nproperty list uchar int vertex_indices\nend_header\n",
        n * n,
        (n - 1) * (n - 1)
    )
    .into_bytes();
    let mut ascii = String::new();
    for i in 0..n {
        for j in 0..n {
            let (x, y) = (0.5 * i as f64, 0.5 * j as f64);
            let p = [x, y, 0.1 * x.sin() * y.cos()];
            if format == "ascii" {
                ascii += &format!("{} {} {}\n", p[0], p[1], p[2]);
            } else {
                p.iter()
                    .for_each(|c| out.extend_from_slice(&c.to_le_bytes()));
            }
        }
    }
    for i in 0..n - 1 {
        for j in 0..n - 1 {
            let a = i * n + j;
            let q = [a, a + n, a + n + 1, a + 1];
            if format == "ascii" {
                ascii += &format!("4 {} {} {} {}\n", q[0], q[1], q[2], q[3]);
            } else {
                out.push(4);
                q.iter()
                    .for_each(|&v| out.extend_from_slice(&(v as i32).to_le_bytes()));
            }
        }
    }
    out.extend_from_slice(ascii.as_bytes());
    out
}

#[test]
fn hostile_ply_files_are_refused_naming_the_file() {
    // the good files pass `check`, so every refusal below is the damage's
    for format in ["ascii", "binary_little_endian"] {
        let d = job_file("surface.ply", &grid_ply(9, format), "");
        let o = isopanel_in(d.path(), &["check", "job.toml"], Duration::from_secs(60));
        assert_eq!(o.status.code(), Some(0), "{format}: {}", stderr(&o));
    }
    let binary = grid_ply(9, "binary_little_endian");
    let ascii = String::from_utf8(grid_ply(9, "ascii")).unwrap();
    let cases: Vec<(&str, Vec<u8>, Vec<&str>)> = vec![
        (
            "truncated binary",
            binary[..binary.len() * 2 / 3].to_vec(),
            vec!["surface.ply", "announces 64 `face` elements", "truncated"],
        ),
        (
            "binary cut in the last face",
            binary[..binary.len() - 7].to_vec(),
            vec!["surface.ply", "in face 64 of 64", "truncated"],
        ),
        (
            "truncated ascii",
            ascii.as_bytes()[..ascii.len() / 3].to_vec(),
            vec!["surface.ply", "in vertex ", "of 81", "truncated"],
        ),
        (
            "huge vertex count",
            {
                let at = binary
                    .windows(17)
                    .position(|w| w == b"element vertex 81")
                    .unwrap();
                [
                    &binary[..at],
                    b"element vertex 4000000000",
                    &binary[at + 17..],
                ]
                .concat()
            },
            vec![
                "surface.ply",
                "announces 4000000000 `vertex` elements",
                "header is wrong",
            ],
        ),
        (
            "huge face count",
            ascii
                .replacen("element face 64", "element face 18446744073709551615", 1)
                .into_bytes(),
            vec![
                "surface.ply",
                "announces 18446744073709551615 `face` elements",
            ],
        ),
        (
            "huge list length",
            ascii
                .replacen("\n4 0 9 10 1\n", "\n2000000000 0 9 10 1\n", 1)
                .into_bytes(),
            vec!["surface.ply", "in face 1 of 64", "truncated"],
        ),
        (
            "NaN coordinate",
            ascii.replacen("\n0 0.5 0\n", "\n0 nan 0\n", 1).into_bytes(),
            vec![
                "surface.ply",
                "vertex 2 has a non-finite coordinate (y = NaN)",
            ],
        ),
        (
            "index out of range",
            ascii
                .replacen("\n4 0 9 10 1\n", "\n4 0 9 10 99\n", 1)
                .into_bytes(),
            vec![
                "surface.ply",
                "face 1 refers to vertex index 99",
                "81 vertices",
            ],
        ),
        (
            "two-corner face",
            ascii
                .replacen("\n4 0 9 10 1\n", "\n2 0 9\n", 1)
                .into_bytes(),
            vec!["surface.ply", "face 1 has 2 corners"],
        ),
        (
            "no end_header",
            b"ply\nformat ascii 1.0\nelement vertex 3\n".to_vec(),
            vec!["surface.ply", "no `end_header`"],
        ),
        (
            "not PLY",
            b"solid x\n".to_vec(),
            vec!["surface.ply", "not a PLY file"],
        ),
    ];
    for (what, bytes, needles) in cases {
        assert_ne!(bytes, binary, "{what}: the damage did not apply");
        let d = job_file("surface.ply", &bytes, "");
        let msg = assert_refused(d.path(), &["check", "job.toml"], &needles);
        assert!(!msg.contains("internal error"), "{what}: {msg}");
    }
    // an element of no properties and a count of 2^64 - 1 is read in no time
    let empty = ascii.replacen(
        "end_header",
        "element junk 18446744073709551615\nend_header",
        1,
    );
    let d = job_file("surface.ply", empty.as_bytes(), "");
    let o = isopanel_in(d.path(), &["check", "job.toml"], Duration::from_secs(30));
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    // and `run` refuses as `check` does
    let d = job_file("surface.ply", &binary[..binary.len() - 7], "");
    assert_refused(
        d.path(),
        &["run", "job.toml"],
        &["surface.ply", "truncated"],
    );
}

#[test]
fn hostile_stl_and_obj_texture_coordinates_are_refused_naming_the_file() {
    let mut stl = String::from("solid s\n");
    for (a, b, c) in [((0, 0), (1, 0), (1, 1)), ((0, 0), (1, 1), (0, 1))] {
        stl += "facet normal 0 0 1\nouter loop\n";
        for (x, y) in [a, b, c] {
            stl += &format!("vertex {x} {y} 0\n");
        }
        stl += "endloop\nendfacet\n";
    }
    stl += "endsolid s\n";
    let d = job_file("surface.stl", stl.as_bytes(), "rows = 1\ncols = 1\n");
    let toml = fs::read_to_string(d.path().join("job.toml")).unwrap();
    fs::write(
        d.path().join("job.toml"),
        toml.replace("rows = 2\ncols = 2\n", ""),
    )
    .unwrap();
    let o = isopanel_in(d.path(), &["check", "job.toml"], Duration::from_secs(60));
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let mut binary = vec![0u8; 80];
    binary.extend_from_slice(&u32::MAX.to_le_bytes());
    binary.extend_from_slice(&[0u8; 100]);
    let cases: Vec<(&str, &str, Vec<u8>, Vec<&str>)> = vec![
        (
            "surface.stl",
            "truncated ascii",
            stl.as_bytes()[..stl.len() / 2].to_vec(),
            vec!["surface.stl", "not a readable STL file"],
        ),
        (
            "surface.stl",
            "huge triangle count",
            binary,
            vec!["surface.stl", "do not hold the triangles"],
        ),
        (
            "surface.stl",
            "NaN",
            stl.replacen("vertex 1 0 0", "vertex NaN 0 0", 1)
                .into_bytes(),
            vec!["surface.stl", "not a readable STL file", "NaN"],
        ),
        (
            "surface.obj",
            "vt NaN",
            (grid_obj(3, 1.0) + "vt nan 0\n").into_bytes(),
            vec![
                "surface.obj",
                "line 14: texture coordinate 1 cannot be read",
            ],
        ),
        (
            "surface.obj",
            "vt out of range",
            grid_obj(3, 1.0)
                .replacen("f 1 4 5 2", "f 1/1 4/2 5/3 2/7", 1)
                .replacen("v 0e0 0e0 0e0", "v 0e0 0e0 0e0\nvt 0 0\nvt 1 0\nvt 1 1", 1)
                .into_bytes(),
            vec![
                "surface.obj",
                "face 1 refers to texture coordinate `2/7`",
                "1..3 only",
            ],
        ),
    ];
    for (name, what, bytes, needles) in cases {
        let d = job_file(name, &bytes, "");
        let msg = assert_refused(d.path(), &["check", "job.toml"], &needles);
        assert!(!msg.contains("internal error"), "{what}: {msg}");
    }
    // groups come from OBJ groups only
    let d = job_file("surface.stl", stl.as_bytes(), "");
    let toml = fs::read_to_string(d.path().join("job.toml")).unwrap();
    fs::write(
        d.path().join("job.toml"),
        toml.replace("rows = 2\ncols = 2\n", "mode = \"groups\"\n"),
    )
    .unwrap();
    assert_refused(
        d.path(),
        &["check", "job.toml"],
        &[
            "layout.mode",
            "surface.stl is not an OBJ file, so it has no groups",
        ],
    );
}
