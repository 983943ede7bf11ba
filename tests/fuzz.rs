//! Deterministic mutation fuzzing of the readers and of `isopanel run` as a
//! whole. A 2 × 2-panel job at resolution 8 (a small OBJ quad grid with
//! K > 0 and K < 0 regions, a finer STL reference mesh, a config with every
//! key written) is mutated 300 times from a fixed seed: byte flips,
//! truncations, duplicated and deleted lines (STL records in a binary file),
//! and numbers replaced by huge, negative, NaN and infinite values, or by
//! nearby ones so that a fair share runs the whole pipeline. Every case
//! runs the real binary with a 20 s timeout and must
//! - exit 0, 1 or 2: no panic (101, or "panicked" on stderr), no abort (134
//!   or a signal, which is also how running out of memory ends), no exit 3
//!   (an internal error), no hang;
//! - on exit 2, write nothing;
//! - on exit 0 or 1, write only finite numbers: every STL coordinate (binary
//!   or ASCII), every DXF real, every JSON number (serde_json writes a
//!   non-finite one as `null`, so a `null` where the unmutated job has a
//!   number counts as one) and every CSV field.
//!
//! A failing case prints its number, its mutations and the command that
//! reproduces it on the inputs kept under `<CARGO_TARGET_TMPDIR>/fuzz/`.
//! `ISOPANEL_FUZZ_CASES=N` runs N cases instead of 300 and
//! `ISOPANEL_FUZZ_CASE=K` only case K (`docs/testing.md`).

use std::collections::BTreeSet;
use std::fs;
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use isopanel::config::Config;
use isopanel::fabricate::mold_stl::Solid;
use isopanel::mesh::io::write_obj_grid;
use isopanel::mesh::Grid;
use isopanel::Vec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::Value;

const BIN: &str = env!("CARGO_BIN_EXE_isopanel");
const SEED: u64 = 0x1507_a9e1_2021;
const CASES: usize = 300;
const TIMEOUT: Duration = Duration::from_secs(20);
/// Parallel cases (each child runs one rayon thread).
const WORKERS: usize = 3;
/// Address-space limit of a child, so that a runaway allocation aborts the
/// case instead of exhausting the machine.
const MEMORY_LIMIT: u64 = 3 << 30;

/// The unmutated job's files, by name in the case directory.
struct Job {
    obj: Vec<u8>,
    stl_ascii: Vec<u8>,
    stl_binary: Vec<u8>,
    toml: String,
}

/// `z = 0.06 sin(0.9 x) sin(0.9 y)` over 4 m × 4 m: sphere, pseudosphere
/// and near-flat panels in a 2 × 2 split.
fn wave(x: f64, y: f64) -> Vec3 {
    Vec3::new(x, y, 0.06 * (0.9 * x).sin() * (0.9 * y).sin())
}

fn job() -> Job {
    let dir = tempfile::tempdir().unwrap();
    let obj = dir.path().join("surface.obj");
    write_obj_grid(&obj, &Grid::from_fn(17, 17, (0.0, 4.0), (0.0, 4.0), wave)).unwrap();
    let fine = Grid::from_fn(25, 25, (0.0, 4.0), (0.0, 4.0), wave);
    let solid = Solid {
        vertices: fine.pts.clone(),
        triangles: fine.triangles(),
    };
    let mut ascii = String::from("solid reference\n");
    for t in &solid.triangles {
        let [a, b, c] = t.map(|i| solid.vertices[i]);
        let n = (b - a).cross(&(c - a)).normalize();
        ascii += &format!("facet normal {} {} {}\n outer loop\n", n.x, n.y, n.z);
        for p in [a, b, c] {
            ascii += &format!("  vertex {} {} {}\n", p.x, p.y, p.z);
        }
        ascii += " endloop\nendfacet\n";
    }
    ascii += "endsolid reference\n";
    fs::write(dir.path().join("reference.stl"), &ascii).unwrap();
    // Every key written out (the resolved config), paths relative again.
    let base = dir.path();
    let minimal = "[project]\nname = \"fuzz\"\nunits = \"m\"\noutput = \"out\"\n\
         [surface]\npath = \"surface.obj\"\nreference = \"reference.stl\"\n\
         [layout]\nmode = \"grid\"\nrows = 2\ncols = 2\nresolution = 8\n\
         [clustering]\npositive_molds = 2\nnegative_molds = 2\n[registration]\niterations = 50\n";
    let toml = Config::parse(minimal, &base.join("config.toml"))
        .unwrap()
        .to_toml()
        .replace(&format!("{}/", base.display()), "");
    assert!(!toml.contains(&*base.to_string_lossy()), "{toml}");
    Job {
        obj: fs::read(&obj).unwrap(),
        stl_ascii: ascii.into_bytes(),
        stl_binary: solid.stl_bytes(),
        toml,
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Target {
    Obj,
    Stl,
    Toml,
}

/// One mutated job.
struct Case {
    n: usize,
    target: Target,
    binary_stl: bool,
    mutations: Vec<String>,
    obj: Vec<u8>,
    stl: Vec<u8>,
    toml: Vec<u8>,
}

/// Values a number is replaced by: huge, negative, tiny, NaN, infinite,
/// and integers past `u32`/`u64`.
const NUMBERS: [&str; 24] = [
    "1e308",
    "-1e308",
    "1e300",
    "1e200",
    "1e40",
    "-1e40",
    "1e30",
    "1e15",
    "-1",
    "-0",
    "0",
    "-1e-300",
    "1e-320",
    "nan",
    "NaN",
    "-nan",
    "inf",
    "-inf",
    "+inf",
    "18446744073709551616",
    "4294967297",
    "-2147483649",
    "999999999",
    "65536",
];
const FLOATS: [f32; 9] = [
    f32::NAN,
    f32::INFINITY,
    f32::NEG_INFINITY,
    f32::MAX,
    -f32::MAX,
    1e30,
    -1.0,
    0.0,
    1e-45,
];

/// One of the numbers in `bytes`, drawn by `rng`: its byte range and text.
fn pick_number(bytes: &[u8], rng: &mut ChaCha8Rng) -> Option<(usize, usize, String)> {
    let nums = numbers(bytes);
    if nums.is_empty() {
        return None;
    }
    let (s, e) = nums[rng.random_range(0..nums.len())];
    Some((s, e, String::from_utf8_lossy(&bytes[s..e]).into_owned()))
}

/// Byte ranges of the numbers in `text`.
fn numbers(text: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < text.len() {
        let c = text[i];
        let starts = c.is_ascii_digit()
            || ((c == b'-' || c == b'+' || c == b'.')
                && text.get(i + 1).is_some_and(|d| d.is_ascii_digit()));
        let after_word = i > 0 && (text[i - 1].is_ascii_alphanumeric() || text[i - 1] == b'_');
        if !starts || after_word {
            i += 1;
            continue;
        }
        let s = i;
        i += 1;
        while i < text.len() {
            let c = text[i];
            let exp_sign = (c == b'-' || c == b'+') && matches!(text[i - 1], b'e' | b'E');
            if c.is_ascii_digit() || c == b'.' || c == b'e' || c == b'E' || exp_sign {
                i += 1;
            } else {
                break;
            }
        }
        out.push((s, i));
    }
    out
}

/// Lines (text) or the 84-byte header and 50-byte triangle records (binary
/// STL), as byte ranges covering the whole input.
fn chunks(bytes: &[u8], binary: bool) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    if binary {
        let mut s = 0;
        let mut e = bytes.len().min(84);
        while s < bytes.len() {
            out.push((s, e));
            s = e;
            e = (e + 50).min(bytes.len());
        }
    } else {
        let mut s = 0;
        for (i, &b) in bytes.iter().enumerate() {
            if b == b'\n' {
                out.push((s, i + 1));
                s = i + 1;
            }
        }
        if s < bytes.len() {
            out.push((s, bytes.len()));
        }
    }
    out
}

/// Apply one random mutation to `bytes`; returns its description.
fn mutate(rng: &mut ChaCha8Rng, bytes: &mut Vec<u8>, binary: bool) -> String {
    if bytes.is_empty() {
        bytes.extend_from_slice(b"\n");
        return "empty input given one newline".into();
    }
    match rng.random_range(0..12) {
        0 | 1 => {
            let k = rng.random_range(1..=4);
            let mut at = Vec::new();
            for _ in 0..k {
                let i = rng.random_range(0..bytes.len());
                // Mostly text stays text (ASCII to ASCII), so that the flip
                // reaches more than the UTF-8 check.
                let mask: u8 = if !binary && bytes[i].is_ascii() && rng.random_bool(0.7) {
                    rng.random_range(1..=127)
                } else {
                    rng.random_range(1..=255)
                };
                bytes[i] ^= mask;
                at.push(format!("{i} ^= {mask:#04x}"));
            }
            format!("byte flips at {}", at.join(", "))
        }
        2 => {
            let at = rng.random_range(0..bytes.len());
            bytes.truncate(at);
            format!("truncated to {at} bytes")
        }
        3 | 4 => {
            let c = chunks(bytes, binary);
            let (s, e) = c[rng.random_range(0..c.len())];
            let times = if rng.random_bool(0.8) {
                1
            } else {
                rng.random_range(2..200)
            };
            let piece = bytes[s..e].to_vec();
            for _ in 0..times {
                bytes.splice(e..e, piece.iter().copied());
            }
            let what = if binary { "record" } else { "line" };
            format!(
                "{what} at bytes {s}..{e} ({:?}) duplicated {times}×",
                String::from_utf8_lossy(&piece[..piece.len().min(60)])
            )
        }
        5 => {
            let c = chunks(bytes, binary);
            let k = rng.random_range(0..c.len());
            let n = if rng.random_bool(0.8) {
                1
            } else {
                rng.random_range(2..20)
            };
            let (s, _) = c[k];
            let e = c[(k + n - 1).min(c.len() - 1)].1;
            let gone = String::from_utf8_lossy(&bytes[s..e.min(s + 60)]).into_owned();
            bytes.drain(s..e);
            let what = if binary { "records" } else { "lines" };
            format!("{n} {what} deleted at bytes {s}..{e} ({gone:?}…)")
        }
        6 | 7 if !binary => {
            // A plausible value: the job stays valid more often and runs
            // on through the pipeline with changed geometry or parameters.
            let Some((s, e, old)) = pick_number(bytes, rng) else {
                bytes.insert(0, b'2');
                return "no number: a digit inserted at byte 0".into();
            };
            let x: f64 = old.parse().unwrap_or(1.0);
            let new = if old.contains(['.', 'e', 'E']) {
                format!("{}", x * rng.random_range(0.5..2.0))
            } else {
                format!("{}", (x as i64 + rng.random_range(-2..=2)).max(0))
            };
            bytes.splice(s..e, new.bytes());
            format!("number at bytes {s}..{e} `{old}` → `{new}`")
        }
        _ if binary => {
            // A float of a triangle record: its normal or a corner.
            let records = (bytes.len().saturating_sub(84)) / 50;
            if records == 0 {
                bytes.truncate(bytes.len() / 2);
                return "binary STL without records halved".into();
            }
            let r = rng.random_range(0..records);
            let slot = rng.random_range(0..12);
            let at = 84 + 50 * r + 4 * slot;
            let old = f32::from_le_bytes(bytes[at..at + 4].try_into().unwrap());
            let new = if rng.random_bool(0.15) {
                -old
            } else {
                FLOATS[rng.random_range(0..FLOATS.len())]
            };
            bytes[at..at + 4].copy_from_slice(&new.to_le_bytes());
            format!("record {r} float {slot} {old} → {new}")
        }
        _ => {
            let Some((s, e, old)) = pick_number(bytes, rng) else {
                bytes.insert(0, b'1');
                return "no number: a digit inserted at byte 0".into();
            };
            let new = if rng.random_bool(0.15) {
                match old.strip_prefix('-') {
                    Some(pos) => pos.to_string(),
                    None => format!("-{old}"),
                }
            } else {
                NUMBERS[rng.random_range(0..NUMBERS.len())].to_string()
            };
            bytes.splice(s..e, new.bytes());
            format!("number at bytes {s}..{e} `{old}` → `{new}`")
        }
    }
}

fn case(job: &Job, n: usize) -> Case {
    let mut rng = ChaCha8Rng::seed_from_u64(SEED);
    rng.set_stream(n as u64);
    let target = match rng.random_range(0..20) {
        0..=7 => Target::Obj,
        8..=12 => Target::Stl,
        _ => Target::Toml,
    };
    let binary_stl = rng.random_bool(0.5);
    let mut c = Case {
        n,
        target,
        binary_stl,
        mutations: Vec::new(),
        obj: job.obj.clone(),
        stl: if binary_stl {
            job.stl_binary.clone()
        } else {
            job.stl_ascii.clone()
        },
        toml: job.toml.clone().into_bytes(),
    };
    let k = match rng.random_range(0..10) {
        0..=7 => 1,
        8 => 2,
        _ => 3,
    };
    for _ in 0..k {
        let (bytes, binary) = match target {
            Target::Obj => (&mut c.obj, false),
            Target::Stl => (&mut c.stl, binary_stl),
            Target::Toml => (&mut c.toml, false),
        };
        let m = mutate(&mut rng, bytes, binary);
        c.mutations.push(m);
    }
    c
}

impl Case {
    fn describe(&self) -> String {
        let file = match self.target {
            Target::Obj => "surface.obj",
            Target::Stl if self.binary_stl => "reference.stl (binary)",
            Target::Stl => "reference.stl (ASCII)",
            Target::Toml => "config.toml",
        };
        format!(
            "case {} (seed {SEED:#x}) mutated {file}: {}",
            self.n,
            self.mutations.join("; ")
        )
    }

    fn write(&self, dir: &Path) {
        let _ = fs::remove_dir_all(dir);
        fs::create_dir_all(dir).unwrap();
        fs::write(dir.join("surface.obj"), &self.obj).unwrap();
        fs::write(dir.join("reference.stl"), &self.stl).unwrap();
        fs::write(dir.join("config.toml"), &self.toml).unwrap();
        fs::write(dir.join("mutation.txt"), self.describe() + "\n").unwrap();
    }
}

/// How a child ended.
enum End {
    Exit(i32),
    Signal(i32),
    Hang,
}

/// `isopanel run config.toml --out out` in `dir`, killed after [`TIMEOUT`].
fn run(dir: &Path) -> (End, String) {
    let stdout = fs::File::create(dir.join("stdout.txt")).unwrap();
    let stderr = fs::File::create(dir.join("stderr.txt")).unwrap();
    let mut cmd = Command::new(BIN);
    cmd.current_dir(dir)
        .args(["run", "config.toml", "--out", "out", "--quiet"])
        .env("RAYON_NUM_THREADS", "1")
        .stdin(Stdio::null())
        .stdout(stdout)
        .stderr(stderr);
    // SAFETY: setrlimit is async-signal-safe; nothing else runs in the child
    // between fork and exec.
    unsafe {
        cmd.pre_exec(|| {
            let lim = libc::rlimit {
                rlim_cur: MEMORY_LIMIT,
                rlim_max: MEMORY_LIMIT,
            };
            if libc::setrlimit(libc::RLIMIT_AS, &lim) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    let mut child = cmd.spawn().expect("start isopanel");
    let start = Instant::now();
    let end = loop {
        if let Some(st) = child.try_wait().unwrap() {
            break match (st.code(), st.signal()) {
                (Some(c), _) => End::Exit(c),
                (None, Some(s)) => End::Signal(s),
                (None, None) => End::Signal(0),
            };
        }
        if start.elapsed() > TIMEOUT {
            let _ = child.kill();
            let _ = child.wait();
            break End::Hang;
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    let err = fs::read_to_string(dir.join("stderr.txt")).unwrap_or_default();
    (end, err)
}

/// Every file under `dir`, relative paths.
fn files(dir: &Path) -> Vec<PathBuf> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        let Ok(rd) = fs::read_dir(dir) else { return };
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(&p, out);
            } else {
                out.push(p);
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, &mut out);
    out.sort();
    out
}

/// Non-finite numbers of a binary or ASCII STL file.
fn check_stl(bytes: &[u8]) -> Result<(), String> {
    let binary = bytes.len() >= 84 && {
        let n = u32::from_le_bytes(bytes[80..84].try_into().unwrap()) as usize;
        bytes.len() == 84 + 50 * n
    };
    if binary {
        for (r, rec) in bytes[84..].chunks(50).enumerate() {
            for k in 0..12 {
                let x = f32::from_le_bytes(rec[4 * k..4 * k + 4].try_into().unwrap());
                if !x.is_finite() {
                    return Err(format!("binary STL: triangle {r}, float {k} is {x}"));
                }
            }
        }
        return Ok(());
    }
    let text = std::str::from_utf8(bytes).map_err(|_| "STL neither binary nor text")?;
    if !text.trim_start().starts_with("solid") {
        return Err("STL neither binary nor ASCII (no `solid`)".into());
    }
    for (l, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        let skip = match words.next() {
            Some("vertex") => 0,
            Some("facet") => 1,
            _ => continue,
        };
        let vals: Vec<&str> = words.skip(skip).collect();
        if vals.len() != 3 {
            return Err(format!("ASCII STL line {}: {line:?}", l + 1));
        }
        for v in vals {
            match v.parse::<f64>() {
                Ok(x) if x.is_finite() => {}
                _ => return Err(format!("ASCII STL line {}: {v:?} in {line:?}", l + 1)),
            }
        }
    }
    Ok(())
}

/// DXF group codes whose values are reals.
fn dxf_real(code: i32) -> bool {
    matches!(code, 10..=59 | 110..=149 | 210..=239 | 460..=469 | 1010..=1059)
}

/// Non-finite (or unreadable) reals of an ASCII DXF file.
fn check_dxf(bytes: &[u8]) -> Result<(), String> {
    let text = std::str::from_utf8(bytes).map_err(|_| "DXF is not text")?;
    let lines: Vec<&str> = text.lines().collect();
    if lines.len() % 2 != 0 {
        return Err(format!("DXF has an odd number of lines ({})", lines.len()));
    }
    for (k, pair) in lines.chunks(2).enumerate() {
        let code: i32 = pair[0]
            .trim()
            .parse()
            .map_err(|_| format!("DXF line {}: group code {:?}", 2 * k + 1, pair[0]))?;
        if dxf_real(code) {
            match pair[1].trim().parse::<f64>() {
                Ok(x) if x.is_finite() => {}
                _ => {
                    return Err(format!(
                        "DXF line {}: group {code} value {:?}",
                        2 * k + 2,
                        pair[1]
                    ))
                }
            }
        }
    }
    Ok(())
}

/// Key paths of a JSON value, array indices as `[]`, with what is there:
/// `true` for a number, `false` for a `null`.
fn json_leaves(v: &Value, path: String, out: &mut Vec<(String, bool)>) {
    match v {
        Value::Number(_) => out.push((path, true)),
        Value::Null => out.push((path, false)),
        Value::Array(a) => a
            .iter()
            .for_each(|x| json_leaves(x, format!("{path}[]"), out)),
        Value::Object(o) => o
            .iter()
            .for_each(|(k, x)| json_leaves(x, format!("{path}.{k}"), out)),
        _ => {}
    }
}

/// Non-finite numbers of a JSON file: unparsable (NaN is not JSON), or a
/// `null` at a key path that holds a number in the unmutated job's file.
fn check_json(bytes: &[u8], numeric: &BTreeSet<String>) -> Result<(), String> {
    let v: Value = serde_json::from_slice(bytes).map_err(|e| format!("JSON: {e}"))?;
    let mut leaves = Vec::new();
    json_leaves(&v, String::new(), &mut leaves);
    // A plane mold has no radius: its null is no number.
    let planes = v["molds"]
        .as_array()
        .map_or(0, |m| m.iter().filter(|m| m["kind"] == "plane").count());
    let mut radius_nulls = 0;
    for (p, num) in &leaves {
        if *num || !numeric.contains(p) {
            continue;
        }
        if p == ".molds[].radius_mm" && radius_nulls < planes {
            radius_nulls += 1;
            continue;
        }
        return Err(format!("JSON: `{p}` is null (a non-finite number)"));
    }
    Ok(())
}

/// Non-finite numbers of a CSV file (a field that reads as NaN or ±inf).
fn check_csv(bytes: &[u8]) -> Result<(), String> {
    let mut r = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(bytes);
    for (l, rec) in r.records().enumerate() {
        let rec = rec.map_err(|e| format!("CSV: {e}"))?;
        for f in rec.iter() {
            if f.trim().parse::<f64>().is_ok_and(|x| !x.is_finite()) {
                return Err(format!("CSV line {}: field {f:?}", l + 1));
            }
        }
    }
    Ok(())
}

/// Check every written file; returns how many of each kind were checked.
fn check_outputs(out: &Path, numeric: &BTreeSet<String>) -> Result<[usize; 4], String> {
    let mut n = [0; 4];
    for p in files(out) {
        let bytes = fs::read(&p).map_err(|e| format!("{}: {e}", p.display()))?;
        let ext = p.extension().and_then(|e| e.to_str()).unwrap_or("");
        let (k, r) = match ext {
            "stl" => (0, check_stl(&bytes)),
            "dxf" => (1, check_dxf(&bytes)),
            "json" => (2, check_json(&bytes, numeric)),
            "csv" => (3, check_csv(&bytes)),
            _ => continue,
        };
        r.map_err(|e| format!("{}: {e}", p.strip_prefix(out).unwrap_or(&p).display()))?;
        n[k] += 1;
    }
    Ok(n)
}

/// Run one case in `dir`; `Err` says what failed.
fn verdict(dir: &Path, numeric: &BTreeSet<String>) -> Result<i32, String> {
    let (end, stderr) = run(dir);
    let tail: String = stderr.trim_start().chars().take(600).collect();
    let code = match end {
        End::Hang => return Err(format!("hang: killed after {} s", TIMEOUT.as_secs())),
        End::Signal(s) => return Err(format!("abort: killed by signal {s}; stderr: {tail}")),
        End::Exit(c) => c,
    };
    if code == 101 || stderr.contains("panicked") {
        return Err(format!("panic (exit {code}): {tail}"));
    }
    if code == 134 {
        return Err(format!("abort (exit 134): {tail}"));
    }
    if !(0..=2).contains(&code) {
        return Err(format!("exit {code} (not 0, 1 or 2): {tail}"));
    }
    if code == 2 {
        const INPUTS: [&str; 6] = [
            "surface.obj",
            "reference.stl",
            "config.toml",
            "mutation.txt",
            "stdout.txt",
            "stderr.txt",
        ];
        let written: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|name| !INPUTS.contains(&name.as_str()))
            .collect();
        if !written.is_empty() {
            return Err(format!("exit 2 but wrote {written:?}"));
        }
        return Ok(code);
    }
    check_outputs(&dir.join("out"), numeric)?;
    Ok(code)
}

fn env_usize(key: &str) -> Option<usize> {
    std::env::var(key).ok().map(|v| {
        v.parse()
            .unwrap_or_else(|_| panic!("{key}={v:?} is not a number"))
    })
}

/// The unmutated job runs clean and writes every kind of output; returns
/// the key paths of its JSON files that hold numbers.
fn baseline(job: &Job, root: &Path) -> BTreeSet<String> {
    let dir = root.join("baseline");
    let c = Case {
        n: usize::MAX,
        target: Target::Obj,
        binary_stl: true,
        mutations: vec!["none".into()],
        obj: job.obj.clone(),
        stl: job.stl_binary.clone(),
        toml: job.toml.clone().into_bytes(),
    };
    c.write(&dir);
    let none = BTreeSet::new();
    let code = verdict(&dir, &none).unwrap_or_else(|e| panic!("the unmutated job: {e}"));
    assert_eq!(code, 0, "the unmutated job must pass");
    let out = dir.join("out");
    let n = check_outputs(&out, &none).unwrap();
    assert!(
        n[0] >= 1 && n[1] >= 4 && n[2] >= 2 && n[3] >= 1,
        "the unmutated job writes STL, DXF, JSON and CSV files: {n:?}"
    );
    let mut numeric = BTreeSet::new();
    for p in files(&out) {
        if p.extension().is_some_and(|e| e == "json") {
            let v: Value = serde_json::from_slice(&fs::read(&p).unwrap()).unwrap();
            let mut leaves = Vec::new();
            json_leaves(&v, String::new(), &mut leaves);
            numeric.extend(leaves.into_iter().filter(|l| l.1).map(|l| l.0));
        }
    }
    fs::remove_dir_all(&dir).unwrap();
    numeric
}

#[test]
fn three_hundred_mutated_jobs_exit_cleanly_and_write_only_finite_numbers() {
    let job = job();
    let root = Path::new(env!("CARGO_TARGET_TMPDIR")).join("fuzz");
    let _ = fs::remove_dir_all(&root);
    fs::create_dir_all(&root).unwrap();
    let start = Instant::now();
    let numeric = baseline(&job, &root);
    assert!(numeric.contains(".summary.l_err"), "{numeric:?}");

    let cases: Vec<usize> = match env_usize("ISOPANEL_FUZZ_CASE") {
        Some(k) => vec![k],
        None => (0..env_usize("ISOPANEL_FUZZ_CASES").unwrap_or(CASES)).collect(),
    };
    let next = AtomicUsize::new(0);
    let results = Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..WORKERS {
            s.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::Relaxed);
                let Some(&n) = cases.get(k) else { break };
                let c = case(&job, n);
                let dir = root.join(format!("case-{n:03}"));
                c.write(&dir);
                let t = Instant::now();
                let r = verdict(&dir, &numeric);
                let secs = t.elapsed().as_secs_f64();
                if r.is_ok() {
                    let _ = fs::remove_dir_all(&dir);
                }
                results.lock().unwrap().push((n, c.describe(), r, secs));
            });
        }
    });
    let mut results = results.into_inner().unwrap();
    results.sort_by_key(|r| r.0);

    let mut exits = [0usize; 3];
    let mut failures = Vec::new();
    for (n, what, r, _) in &results {
        match r {
            Ok(code) => exits[*code as usize] += 1,
            Err(e) => {
                let dir = root.join(format!("case-{n:03}"));
                failures.push(format!(
                    "FAIL {what}\n  {e}\n  reproduce: cd {} && {BIN} run config.toml --out out",
                    dir.display()
                ));
            }
        }
    }
    let slowest = results.iter().map(|r| r.3).fold(0.0, f64::max);
    eprintln!(
        "fuzz: {} cases in {:.1} s ({WORKERS} workers; slowest case {slowest:.1} s): exit 0 ×{}, exit 1 ×{}, exit 2 ×{}, failures ×{}",
        results.len(),
        start.elapsed().as_secs_f64(),
        exits[0],
        exits[1],
        exits[2],
        failures.len()
    );
    for f in &failures {
        eprintln!("{f}");
    }
    assert!(
        failures.is_empty(),
        "{} of {} mutated jobs failed (above; inputs kept under {})",
        failures.len(),
        results.len(),
        root.display()
    );
    // The mutations must also reach the pipeline, not only the readers.
    if cases.len() == CASES {
        assert!(
            exits[0] + exits[1] >= CASES / 6,
            "only {} of {CASES} mutated jobs ran to the end",
            exits[0] + exits[1]
        );
    }
}

#[test]
fn the_output_checks_catch_non_finite_numbers() {
    let s = Solid {
        vertices: vec![Vec3::zeros(), Vec3::x(), Vec3::y()],
        triangles: vec![[0, 1, 2]],
    };
    let mut stl = s.stl_bytes();
    assert_eq!(check_stl(&stl), Ok(()));
    stl[84 + 12 + 4..84 + 12 + 8].copy_from_slice(&f32::INFINITY.to_le_bytes());
    assert!(check_stl(&stl).unwrap_err().contains("inf"));
    let ascii = "solid a\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 NaN 0\nendloop\nendfacet\nendsolid a\n";
    assert!(check_stl(ascii.as_bytes()).unwrap_err().contains("NaN"));
    assert_eq!(check_stl(ascii.replace("NaN", "1").as_bytes()), Ok(()));

    let dxf = "0\nSECTION\n10\n1.5\n20\nNaN\n0\nEOF\n";
    assert!(check_dxf(dxf.as_bytes()).unwrap_err().contains("group 20"));
    assert_eq!(check_dxf(dxf.replace("NaN", "2").as_bytes()), Ok(()));
    assert!(check_dxf(b"10\ninf\n").is_err());

    let numeric = BTreeSet::from([".a[].x".to_string()]);
    assert_eq!(check_json(br#"{"a":[{"x":1.0}]}"#, &numeric), Ok(()));
    assert!(check_json(br#"{"a":[{"x":null}]}"#, &numeric)
        .unwrap_err()
        .contains(".a[].x"));
    assert!(check_json(br#"{"a":NaN}"#, &numeric).is_err());
    let numeric = BTreeSet::from([".molds[].radius_mm".to_string()]);
    let molds =
        br#"{"molds":[{"kind":"plane","radius_mm":null},{"kind":"sphere","radius_mm":2.0}]}"#;
    assert_eq!(check_json(molds, &numeric), Ok(()));
    let molds =
        br#"{"molds":[{"kind":"plane","radius_mm":null},{"kind":"sphere","radius_mm":null}]}"#;
    assert!(check_json(molds, &numeric).is_err());

    assert_eq!(check_csv(b"id,l_err\nR01C01,1e-6\n"), Ok(()));
    assert!(check_csv(b"id,l_err\nR01C01,inf\n").is_err());
    assert!(check_csv(b"id,l_err\nR01C01,NaN\n").is_err());
}

#[test]
fn cases_are_reproducible_and_varied() {
    let job = job();
    let a: Vec<String> = (0..CASES).map(|n| case(&job, n).describe()).collect();
    let b: Vec<String> = (0..CASES).map(|n| case(&job, n).describe()).collect();
    assert_eq!(a, b, "the same seed gives the same cases");
    let mut targets = [0usize; 3];
    for n in 0..CASES {
        targets[case(&job, n).target as usize] += 1;
    }
    assert!(targets.iter().all(|&t| t >= CASES / 6), "{targets:?}");
    for kind in [
        "byte flips",
        "truncated",
        "duplicated",
        "deleted",
        "→ `nan`",
        "→ `1e308`",
        "→ `-1`",
        "record",
    ] {
        assert!(a.iter().any(|d| d.contains(kind)), "no case of {kind:?}");
    }
}

/// The fuzz job's surface as the other formats `surface.path` reads: OBJ
/// with `vt`, PLY (ASCII and binary little-endian, with `s`/`t`), STL
/// (ASCII and binary), each named as it is written.
fn surface_formats(obj: &[u8]) -> Vec<(&'static str, Vec<u8>, bool)> {
    let m = {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("s.obj");
        fs::write(&p, obj).unwrap();
        isopanel::mesh::read_obj(&p).unwrap()
    };
    let (lo, hi) = m.vertices.iter().fold(
        (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY)),
        |(lo, hi), p| (lo.inf(p), hi.sup(p)),
    );
    let uv: Vec<[f64; 2]> = m
        .vertices
        .iter()
        .map(|p| [(p.x - lo.x) / (hi.x - lo.x), (p.y - lo.y) / (hi.y - lo.y)])
        .collect();
    let mut with_vt = String::new();
    for (p, t) in m.vertices.iter().zip(&uv) {
        with_vt += &format!("v {} {} {}\nvt {} {}\n", p.x, p.y, p.z, t[0], t[1]);
    }
    for f in &m.faces {
        let c: Vec<String> = f.iter().map(|v| format!("{0}/{0}", v + 1)).collect();
        with_vt += &format!("f {}\n", c.join(" "));
    }
    let ply = |binary: bool| {
        let mut out = format!(
            "ply\nformat {} 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\n\
             property float s\nproperty float t\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
            if binary { "binary_little_endian" } else { "ascii" },
            m.vertices.len(),
            m.faces.len()
        )
        .into_bytes();
        let mut text = String::new();
        for (p, t) in m.vertices.iter().zip(&uv) {
            let vals = [p.x, p.y, p.z, t[0], t[1]].map(|x| x as f32);
            if binary {
                vals.iter()
                    .for_each(|x| out.extend_from_slice(&x.to_le_bytes()));
            } else {
                text += &format!(
                    "{} {} {} {} {}\n",
                    vals[0], vals[1], vals[2], vals[3], vals[4]
                );
            }
        }
        for f in &m.faces {
            if binary {
                out.push(f.len() as u8);
                f.iter()
                    .for_each(|&v| out.extend_from_slice(&(v as i32).to_le_bytes()));
            } else {
                let c: Vec<String> = f.iter().map(|v| v.to_string()).collect();
                text += &format!("{} {}\n", f.len(), c.join(" "));
            }
        }
        out.extend_from_slice(text.as_bytes());
        out
    };
    let t = m.triangulated();
    let tris: Vec<stl_io::Triangle> = t
        .triangles
        .iter()
        .map(|tr| stl_io::Triangle {
            normal: stl_io::Normal::new([0.0, 0.0, 1.0]),
            vertices: tr.map(|k| {
                let p = t.vertices[k];
                stl_io::Vertex::new([p.x as f32, p.y as f32, p.z as f32])
            }),
        })
        .collect();
    let mut stl_binary = Vec::new();
    stl_io::write_stl(&mut stl_binary, tris.iter()).unwrap();
    let mut stl_ascii = String::from("solid s\n");
    for tr in &tris {
        stl_ascii += "facet normal 0 0 1\nouter loop\n";
        for c in &tr.vertices {
            stl_ascii += &format!("vertex {} {} {}\n", c[0], c[1], c[2]);
        }
        stl_ascii += "endloop\nendfacet\n";
    }
    stl_ascii += "endsolid s\n";
    vec![
        ("surface.obj", with_vt.into_bytes(), false),
        ("surface.ply", ply(false), false),
        ("surface.ply", ply(true), true),
        ("surface.stl", stl_ascii.into_bytes(), false),
        ("surface.stl", stl_binary, true),
    ]
}

#[test]
fn mutated_obj_vt_ply_and_stl_surfaces_are_read_or_refused_cleanly() {
    use isopanel::mesh::io::{read_surface, UvStatus};
    use isopanel::pipeline::survey::survey;
    let job = job();
    let formats = surface_formats(&job.obj);
    let dir = tempfile::tempdir().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(SEED ^ 0x9e);
    let (mut read, mut refused) = (0usize, 0usize);
    for (fi, (name, good, binary)) in formats.iter().enumerate() {
        // the unmutated files read, with their texture coordinates
        let p = dir.path().join(name);
        fs::write(&p, good).unwrap();
        let f = read_surface(&p).unwrap_or_else(|e| panic!("{name} #{fi}: {e}"));
        let want_uv = if name.ends_with(".stl") {
            UvStatus::Absent
        } else {
            UvStatus::Complete
        };
        assert_eq!(f.uv, want_uv, "{name} #{fi}");
        assert_eq!(
            f.mesh.faces.len(),
            if name.ends_with(".stl") { 512 } else { 256 }
        );
        for n in 0..100 {
            let mut bytes = good.clone();
            let what: Vec<String> = (0..rng.random_range(1..=3))
                .map(|_| mutate(&mut rng, &mut bytes, *binary))
                .collect();
            fs::write(&p, &bytes).unwrap();
            let toml = dir.path().join("job.toml");
            fs::write(
                &toml,
                format!("[project]\nunits = \"m\"\n[surface]\npath = \"{name}\"\n[layout]\nrows = 2\ncols = 2\nresolution = 8\n"),
            )
            .unwrap();
            let outcome = std::panic::catch_unwind(|| {
                let r = read_surface(&p).map(|_| ());
                // what `check` does with it
                let c = Config::load(&toml).and_then(|cfg| survey(&cfg).map(|_| ()));
                (r, c)
            });
            let case = format!("{name} (format #{fi}) case {n}: {}", what.join("; "));
            let Ok((r, c)) = outcome else {
                panic!("{case}: panicked");
            };
            for e in [r.err(), c.err()].into_iter().flatten() {
                assert_eq!(e.exit_code(), 2, "{case}: {e}");
                assert!(e.to_string().contains(name), "{case}: {e}");
            }
            if read_surface(&p).is_ok() {
                read += 1;
            } else {
                refused += 1;
            }
        }
    }
    // both outcomes are reached: the mutations are neither all harmless nor all fatal
    assert!(
        read >= 50 && refused >= 50,
        "read {read}, refused {refused}"
    );
}
