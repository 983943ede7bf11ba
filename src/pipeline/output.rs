//! Output directory handling: write to a temporary dir, move into place.
//!
//! In: the target directory of a job (`project.output` or `--out`). A job
//! writes all its files into [`OutputDir::path`], a fresh temporary
//! directory next to the target (same filesystem, so the final move is a
//! rename). [`OutputDir::commit`] replaces the previous target with it in
//! one step; dropping an uncommitted `OutputDir` (an error, a panic) removes
//! the temporary directory and any parent directories it had to create, so
//! a failed job leaves neither half-written files nor the previous outputs
//! damaged.
//!
//! An existing target is only replaced if it is empty or carries the marker
//! file [`MARKER`] of an earlier isopanel job — a mistyped `output` must not
//! delete someone's folder.
//!
//! Interruption: [`install_signal_handler`] makes SIGINT and SIGTERM remove
//! every temporary directory in flight and exit with status 130 or 143
//! (128 + the signal), the previous outputs untouched. A process killed
//! outright (SIGKILL, power loss) cannot clean up, so temporary directories
//! carry the owning process id in their name (`.<name>.tmp-<pid>-…`) and
//! [`OutputDir::create`] sweeps away those of dead processes that carry the
//! marker (or are empty), restoring a previous output that was moved aside
//! for the final rename.

use std::fs;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, MutexGuard};

use crate::{Error, Result};

/// Temporary directories of jobs in flight (and the topmost parent each had
/// to create), removed by the signal handler. Held while a directory is
/// created, committed or dropped, so the handler never races those steps.
static IN_FLIGHT: Mutex<Vec<(PathBuf, Option<PathBuf>)>> = Mutex::new(Vec::new());

/// Set once a termination signal arrived.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

fn in_flight() -> MutexGuard<'static, Vec<(PathBuf, Option<PathBuf>)>> {
    IN_FLIGHT.lock().unwrap_or_else(|e| e.into_inner())
}

/// On SIGINT or SIGTERM: remove the temporary directories in flight (and
/// the parents they created), then exit with 128 + the signal (130, 143).
/// Call once, at the start of `main`.
pub fn install_signal_handler() -> std::io::Result<()> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM])?;
    std::thread::Builder::new()
        .name("isopanel-signals".into())
        .spawn(move || {
            if let Some(sig) = signals.forever().next() {
                INTERRUPTED.store(true, Ordering::SeqCst);
                let dirs = in_flight();
                for (tmp, created) in dirs.iter() {
                    discard(tmp);
                    remove_created(created.as_deref());
                }
                // Exit with the lock held: no job can commit after this.
                std::process::exit(128 + sig);
            }
        })?;
    Ok(())
}

/// Whether a termination signal arrived (the handler is about to exit the
/// process; a failure seen now is its doing, not worth a message).
pub fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::SeqCst)
}

/// Remove a temporary directory other threads may still be writing into:
/// rename it first, so no new file can appear in it by its old path.
fn discard(tmp: &Path) {
    let doomed = tmp.with_file_name(format!(
        "{}.discard",
        tmp.file_name().unwrap_or_default().to_string_lossy()
    ));
    let dir = if fs::rename(tmp, &doomed).is_ok() {
        doomed
    } else {
        tmp.to_path_buf()
    };
    for _ in 0..10 {
        if fs::remove_dir_all(&dir).is_ok() || !dir.exists() {
            return;
        }
    }
}

/// Name of the marker file every output directory carries.
pub const MARKER: &str = ".isopanel-output";

/// A job's output directory in the making.
#[derive(Debug)]
pub struct OutputDir {
    target: PathBuf,
    tmp: Option<tempfile::TempDir>,
    /// The topmost ancestor directory we created for the target (removed
    /// again if the job fails).
    created: Option<PathBuf>,
}

impl OutputDir {
    /// Prepare to write `target`. Refuses (before touching anything) a target
    /// that is a file or a non-empty directory not made by isopanel.
    pub fn create(target: &Path) -> Result<OutputDir> {
        let parent = target
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        let stem = target
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "out".into());
        let mut flying = in_flight();
        sweep_stale(parent, &stem, target);
        check_replaceable(target)?;
        let created = first_missing_ancestor(parent);
        fs::create_dir_all(parent).map_err(|e| output_err(parent, e))?;
        let tmp = tempfile::Builder::new()
            .prefix(&format!(".{stem}.tmp-{}-", std::process::id()))
            .tempdir_in(parent)
            .map_err(|e| {
                let err = output_err(parent, e);
                remove_created(created.as_deref());
                err
            })?;
        flying.push((tmp.path().to_path_buf(), created.clone()));
        drop(flying);
        let dir = OutputDir {
            target: target.to_path_buf(),
            tmp: Some(tmp),
            created,
        };
        fs::write(
            dir.path().join(MARKER),
            b"written by isopanel; this directory is replaced on every run\n",
        )
        .map_err(|e| output_err(&dir.path().join(MARKER), e))?;
        Ok(dir)
    }

    /// Where to write now (the temporary directory).
    pub fn path(&self) -> &Path {
        self.tmp.as_ref().expect("not committed").path()
    }

    /// `path()/rel`, creating `rel`'s parent directories.
    pub fn file(&self, rel: impl AsRef<Path>) -> Result<PathBuf> {
        let p = self.path().join(rel);
        if let Some(parent) = p.parent() {
            fs::create_dir_all(parent).map_err(|e| output_err(parent, e))?;
        }
        Ok(p)
    }

    /// The final location.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Move the finished outputs into place, replacing the previous target.
    /// Returns the target path.
    pub fn commit(mut self) -> Result<PathBuf> {
        let mut flying = in_flight();
        let tmp = self.tmp.take().expect("commit once");
        let staged = tmp.keep();
        flying.retain(|(p, _)| *p != staged);
        // Re-check: the target may have appeared while the job ran.
        if let Err(e) = check_replaceable(&self.target) {
            let _ = fs::remove_dir_all(&staged);
            return Err(e);
        }
        let backup = if self.target.exists() {
            let b = sibling(&self.target, "old");
            fs::rename(&self.target, &b).map_err(|e| {
                let _ = fs::remove_dir_all(&staged);
                output_err(&self.target, e)
            })?;
            Some(b)
        } else {
            None
        };
        if let Err(e) = fs::rename(&staged, &self.target) {
            // Put the previous outputs back.
            if let Some(b) = &backup {
                let _ = fs::rename(b, &self.target);
            }
            let _ = fs::remove_dir_all(&staged);
            return Err(output_err(&self.target, e));
        }
        self.created = None;
        if let Some(b) = backup {
            fs::remove_dir_all(&b).map_err(|e| output_err(&b, e))?;
        }
        Ok(self.target.clone())
    }
}

impl Drop for OutputDir {
    fn drop(&mut self) {
        if let Some(tmp) = self.tmp.take() {
            let mut flying = in_flight();
            flying.retain(|(p, _)| p != tmp.path());
            let _ = tmp.close();
            remove_created(self.created.as_deref());
        }
    }
}

/// Remove what killed jobs on `target` left in `parent`: temporary
/// directories `.<stem>.tmp-<pid>-…` whose process is gone and that carry
/// the marker (or are empty, killed before the marker was written), and
/// backups `.<stem>.old-<pid>-<n>` of a previous output, moved back into
/// place if the job died before its output replaced them. Directories of
/// live processes, and anything without the marker, are left alone.
fn sweep_stale(parent: &Path, stem: &str, target: &Path) {
    let Ok(entries) = fs::read_dir(parent) else {
        return;
    };
    let mut names: Vec<(String, PathBuf)> = entries
        .filter_map(|e| e.ok())
        .map(|e| (e.file_name().to_string_lossy().into_owned(), e.path()))
        .collect();
    names.sort();
    for (name, path) in names {
        let Some(rest) = name.strip_prefix(&format!(".{stem}.")) else {
            continue;
        };
        let (tag, rest) = match rest.split_once('-') {
            Some((tag @ ("tmp" | "old"), rest)) => (tag, rest),
            _ => continue,
        };
        let Some(pid) = rest
            .split(['-', '.'])
            .next()
            .and_then(|p| p.parse::<u32>().ok())
        else {
            continue;
        };
        if pid == std::process::id() || process_alive(pid) {
            continue;
        }
        let is_dir = fs::symlink_metadata(&path).is_ok_and(|m| m.is_dir());
        let ours = is_dir
            && (path.join(MARKER).is_file()
                || fs::read_dir(&path).is_ok_and(|mut d| d.next().is_none()));
        if !ours {
            continue;
        }
        if tag == "old" && fs::symlink_metadata(target).is_err() {
            let _ = fs::rename(&path, target);
        } else {
            let _ = fs::remove_dir_all(&path);
        }
    }
}

/// Whether a process of that id exists (unknown counts as alive, so
/// nothing is removed on a guess).
fn process_alive(pid: u32) -> bool {
    #[cfg(unix)]
    {
        let Ok(pid) = libc::pid_t::try_from(pid) else {
            return true;
        };
        // SAFETY: signal 0 only checks that the process exists.
        let r = unsafe { libc::kill(pid, 0) };
        r == 0 || std::io::Error::last_os_error().raw_os_error() != Some(libc::ESRCH)
    }
    #[cfg(not(unix))]
    {
        let _ = pid;
        true
    }
}

fn output_err(path: &Path, source: std::io::Error) -> Error {
    Error::Output {
        path: path.to_path_buf(),
        source,
    }
}

/// A target may be replaced if absent, an empty directory, or an earlier
/// isopanel output directory.
fn check_replaceable(target: &Path) -> Result<()> {
    match fs::symlink_metadata(target) {
        Err(_) => Ok(()),
        Ok(m) if m.is_dir() => {
            if target.join(MARKER).is_file() {
                return Ok(());
            }
            let empty = fs::read_dir(target)
                .map_err(|e| output_err(target, e))?
                .next()
                .is_none();
            if empty {
                Ok(())
            } else {
                Err(output_err(
                    target,
                    std::io::Error::other(
                        "it is a non-empty directory that isopanel did not create; \
                         choose another output directory (project.output or --out) or remove it",
                    ),
                ))
            }
        }
        Ok(_) => Err(output_err(
            target,
            std::io::Error::other(
                "it exists and is not a directory; choose another output directory",
            ),
        )),
    }
}

/// The topmost directory on the way to `dir` that does not exist yet.
fn first_missing_ancestor(dir: &Path) -> Option<PathBuf> {
    let mut missing = None;
    for a in dir.ancestors() {
        if a.as_os_str().is_empty() || a.exists() {
            break;
        }
        missing = Some(a.to_path_buf());
    }
    missing
}

/// Remove the directories we created, if they are still empty.
fn remove_created(top: Option<&Path>) {
    if let Some(top) = top {
        // Innermost first; remove_dir refuses non-empty directories.
        let _ = remove_empty_tree(top);
    }
}

fn remove_empty_tree(dir: &Path) -> std::io::Result<()> {
    for entry in fs::read_dir(dir)? {
        let entry = entry?;
        if entry.file_type()?.is_dir() {
            remove_empty_tree(&entry.path())?;
        }
    }
    fs::remove_dir(dir)
}

/// A fresh unused sibling name `.<name>.<tag>-<n>`.
fn sibling(target: &Path, tag: &str) -> PathBuf {
    let name = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let parent = target.parent().unwrap_or(Path::new("."));
    (0u32..)
        .map(|n| parent.join(format!(".{name}.{tag}-{}-{n}", std::process::id())))
        .find(|p| !p.exists())
        .expect("a free name")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commit_replaces_and_drop_cleans_up() {
        let root = tempfile::tempdir().unwrap();
        let target = root.path().join("a/b/out");

        // A failed job: nothing left, not even the parents it created.
        {
            let o = OutputDir::create(&target).unwrap();
            fs::write(o.file("x/y.txt").unwrap(), "half").unwrap();
        }
        assert!(!root.path().join("a").exists());

        // A successful job.
        let o = OutputDir::create(&target).unwrap();
        fs::write(o.file("first.txt").unwrap(), "1").unwrap();
        o.commit().unwrap();
        assert_eq!(fs::read_to_string(target.join("first.txt")).unwrap(), "1");

        // A failing second job leaves the first outputs intact.
        {
            let o = OutputDir::create(&target).unwrap();
            fs::write(o.file("second.txt").unwrap(), "2").unwrap();
        }
        assert!(target.join("first.txt").is_file());
        assert!(!target.join("second.txt").exists());

        // A successful second job replaces the whole directory.
        let o = OutputDir::create(&target).unwrap();
        fs::write(o.file("second.txt").unwrap(), "2").unwrap();
        o.commit().unwrap();
        assert!(!target.join("first.txt").exists());
        assert!(target.join("second.txt").is_file());
        let leftovers: Vec<_> = fs::read_dir(target.parent().unwrap())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(leftovers, vec![std::ffi::OsString::from("out")]);
    }

    #[test]
    fn refuses_foreign_directory() {
        let root = tempfile::tempdir().unwrap();
        fs::write(root.path().join("precious.txt"), "keep").unwrap();
        let err = OutputDir::create(root.path()).unwrap_err();
        assert_eq!(err.exit_code(), 2);
        assert!(err.to_string().contains("did not create"), "{err}");
        assert!(root.path().join("precious.txt").is_file());
    }
}
