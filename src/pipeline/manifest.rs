//! `manifest.json`: what a run read, what it wrote and how long it took.
//!
//! In: the resolved config, the input files, the finished output directory
//! and the stage timings. Out: a JSON file with the tool's name and version,
//! the resolved config, the sha256 of every input and of every output file
//! (paths relative to the output directory, sorted), the per-stage wall
//! times, the thread count, the date and time of the run (UTC) and any
//! warnings, with every path absolute. It is the only output that differs
//! between runs of the same config (date, timings, thread count, where the
//! project lives): every other file is byte-identical, which the hashes let
//! anyone check. [`run_id`] gives the report the part of this record that
//! does not change between runs (`docs/design.md`, "The report").

use std::fs;
use std::path::{Path, PathBuf};
use std::time::Duration;

use serde::Serialize;
use sha2::{Digest, Sha256};

use crate::config::{Config, SurfaceSource};
use crate::report::{InputFile, RunId};
use crate::{Error, Result};

/// Name of the manifest in the output directory.
pub const MANIFEST_JSON: &str = "manifest.json";

/// One file and its digest.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FileHash {
    pub path: String,
    pub bytes: u64,
    pub sha256: String,
}

/// One stage's wall time.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StageTime {
    pub stage: String,
    pub seconds: f64,
}

#[derive(Serialize)]
struct Manifest<'a> {
    tool: &'static str,
    version: &'static str,
    /// When the manifest was written, UTC, RFC 3339 to the second.
    created_utc: String,
    /// The output directory's final location (absolute).
    output_dir: String,
    config_file: String,
    config: &'a Config,
    inputs: Vec<FileHash>,
    design_distance: &'a str,
    threads: usize,
    timings: Vec<StageTime>,
    /// Extra per-stage figures (e.g. summed per-panel times), seconds.
    details: &'a [(String, f64)],
    warnings: &'a [String],
    outputs: Vec<FileHash>,
}

/// sha256 of a file as lowercase hex.
pub fn sha256_file(path: &Path) -> Result<(u64, String)> {
    let bytes = fs::read(path).map_err(|source| Error::Output {
        path: path.to_path_buf(),
        source,
    })?;
    Ok((bytes.len() as u64, hex(&Sha256::digest(&bytes))))
}

fn hex(d: &[u8]) -> String {
    d.iter().map(|b| format!("{b:02x}")).collect()
}

/// Every file under `dir` (relative paths with `/`, sorted), except `skip`.
pub fn hash_tree(dir: &Path, skip: &[&str]) -> Result<Vec<FileHash>> {
    let mut files = Vec::new();
    collect(dir, dir, &mut files)?;
    files.sort();
    files
        .into_iter()
        .filter(|(rel, _)| !skip.contains(&rel.as_str()))
        .map(|(rel, path)| {
            let (bytes, sha256) = sha256_file(&path)?;
            Ok(FileHash {
                path: rel,
                bytes,
                sha256,
            })
        })
        .collect()
}

fn collect(root: &Path, dir: &Path, out: &mut Vec<(String, PathBuf)>) -> Result<()> {
    let err = |source| Error::Output {
        path: dir.to_path_buf(),
        source,
    };
    for entry in fs::read_dir(dir).map_err(err)? {
        let entry = entry.map_err(err)?;
        let path = entry.path();
        if entry.file_type().map_err(err)?.is_dir() {
            collect(root, &path, out)?;
        } else {
            let rel = path
                .strip_prefix(root)
                .expect("under the root")
                .components()
                .map(|c| c.as_os_str().to_string_lossy().into_owned())
                .collect::<Vec<_>>()
                .join("/");
            out.push((rel, path));
        }
    }
    Ok(())
}

/// The config and the surface files it names, with their roles.
fn input_files(cfg: &Config) -> Vec<(&'static str, PathBuf)> {
    let mut inputs = vec![("config", cfg.source.clone())];
    inputs.extend(cfg.surface.path.iter().map(|p| ("surface", p.clone())));
    inputs.extend(
        cfg.surface
            .reference
            .iter()
            .map(|p| ("reference", p.clone())),
    );
    inputs
}

/// One input file as this run read it.
pub struct InputHash {
    pub role: &'static str,
    pub path: PathBuf,
    pub bytes: u64,
    pub sha256: String,
}

/// Read and hash every input once (config, surface, reference); the
/// report's identity and the manifest both come from the result.
pub fn input_hashes(cfg: &Config) -> Result<Vec<InputHash>> {
    input_files(cfg)
        .into_iter()
        .map(|(role, path)| {
            let (bytes, sha256) = sha256_file(&path).map_err(|_| {
                Error::input(
                    &path,
                    "cannot be read again to record its sha256 (was it moved or deleted during the run?)",
                )
            })?;
            Ok(InputHash {
                role,
                path,
                bytes,
                sha256,
            })
        })
        .collect()
}

/// What identifies a run in its report: the project, the tool's name and
/// version and the sha256 of the config and of each surface file, named by
/// file name only (the absolute paths are the manifest's).
pub fn run_id(cfg: &Config, inputs: &[InputHash]) -> RunId {
    let inputs = inputs
        .iter()
        .map(|i| InputFile {
            role: i.role.into(),
            file: i
                .path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default(),
            sha256: i.sha256.clone(),
        })
        .collect();
    RunId {
        project: cfg.project.name.clone(),
        tool: env!("CARGO_PKG_NAME").into(),
        version: env!("CARGO_PKG_VERSION").into(),
        inputs,
        sample: match cfg.surface.source() {
            SurfaceSource::Sample(s) => Some(s.to_string()),
            SurfaceSource::Obj(_) => None,
        },
    }
}

/// What goes into the manifest besides the hashes.
pub struct RunRecord<'a> {
    pub config: &'a Config,
    /// The inputs as hashed for the report ([`input_hashes`]).
    pub inputs: &'a [InputHash],
    /// Where the outputs end up (the manifest is written before the move).
    pub output_dir: &'a Path,
    pub design_distance: &'a str,
    pub timings: &'a [(String, Duration)],
    pub details: &'a [(String, f64)],
    pub warnings: &'a [String],
}

/// Write `dir/manifest.json`, hashing every file already in
/// `dir` (except the manifest itself and `skip`).
pub fn write_manifest(dir: &Path, rec: &RunRecord, skip: &[&str]) -> Result<()> {
    let cfg = rec.config;
    let abs = |p: &Path| {
        std::path::absolute(p)
            .unwrap_or_else(|_| p.to_path_buf())
            .to_string_lossy()
            .into_owned()
    };
    let inputs = rec
        .inputs
        .iter()
        .map(|i| FileHash {
            path: abs(&i.path),
            bytes: i.bytes,
            sha256: i.sha256.clone(),
        })
        .collect::<Vec<_>>();
    let mut all_skip = vec![MANIFEST_JSON];
    all_skip.extend_from_slice(skip);
    let m = Manifest {
        tool: env!("CARGO_PKG_NAME"),
        version: env!("CARGO_PKG_VERSION"),
        created_utc: chrono::Utc::now().to_rfc3339_opts(chrono::SecondsFormat::Secs, true),
        output_dir: abs(rec.output_dir),
        config_file: abs(&cfg.source),
        config: cfg,
        inputs,
        design_distance: rec.design_distance,
        threads: rayon::current_num_threads(),
        timings: rec
            .timings
            .iter()
            .map(|(s, d)| StageTime {
                stage: s.clone(),
                seconds: d.as_secs_f64(),
            })
            .collect(),
        details: rec.details,
        warnings: rec.warnings,
        outputs: hash_tree(dir, &all_skip)?,
    };
    let mut text = serde_json::to_string_pretty(&m).expect("the manifest serializes");
    text.push('\n');
    let path = dir.join(MANIFEST_JSON);
    fs::write(&path, text).map_err(|source| Error::Output { path, source })
}
