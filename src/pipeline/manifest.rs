//! `manifest.json`: what a run read, what it wrote and how long it took.
//!
//! In: the resolved config, the input files, the finished output directory
//! and the stage timings. Out: a JSON file with the tool's name and version,
//! the resolved config, the sha256 of every input and of every output file
//! (paths relative to the output directory, sorted), the per-stage wall
//! times, the thread count and any warnings. It is the only output that
//! differs between runs of the same config (timings, thread count): every
//! other file is byte-identical, which the hashes let anyone check.

use std::fs;
use std::path::{Path, PathBuf};
use std::time::Duration;

use serde::Serialize;
use sha2::{Digest, Sha256};

use crate::config::Config;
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

/// What goes into the manifest besides the hashes.
pub struct RunRecord<'a> {
    pub config: &'a Config,
    pub design_distance: &'a str,
    pub timings: &'a [(String, Duration)],
    pub details: &'a [(String, f64)],
    pub warnings: &'a [String],
}

/// Write `dir/manifest.json`, hashing the inputs and every file already in
/// `dir` (except the manifest itself and `skip`).
pub fn write_manifest(dir: &Path, rec: &RunRecord, skip: &[&str]) -> Result<()> {
    let cfg = rec.config;
    let mut inputs = vec![cfg.source.clone()];
    inputs.extend(cfg.surface.path.iter().cloned());
    inputs.extend(cfg.surface.reference.iter().cloned());
    let inputs = inputs
        .iter()
        .map(|p| {
            let (bytes, sha256) = sha256_file(p).map_err(|_| {
                Error::input(
                    p,
                    "cannot be read again to record its sha256 in the manifest",
                )
            })?;
            Ok(FileHash {
                path: p.to_string_lossy().into_owned(),
                bytes,
                sha256,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let mut all_skip = vec![MANIFEST_JSON];
    all_skip.extend_from_slice(skip);
    let m = Manifest {
        tool: env!("CARGO_PKG_NAME"),
        version: env!("CARGO_PKG_VERSION"),
        config_file: cfg.source.to_string_lossy().into_owned(),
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
