//! Progress of the long stages on stderr: an indicatif bar on a terminal,
//! plain lines otherwise (logs, CI), nothing with `--quiet`.
//!
//! In: a stage name and its number of items; workers call [`Stage::inc`] from
//! any thread. Out: text on stderr only — never anything in the outputs.

use std::io::IsTerminal;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// How progress is shown.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Progress {
    Quiet,
    /// One line per stage and every tenth of it.
    Lines,
    Bar,
}

impl Progress {
    /// `Quiet` if asked, else a bar when stderr is a terminal, else lines.
    pub fn detect(quiet: bool) -> Progress {
        if quiet {
            Progress::Quiet
        } else if std::io::stderr().is_terminal() {
            Progress::Bar
        } else {
            Progress::Lines
        }
    }

    /// A message line (stage results, warnings), unless quiet.
    pub fn line(&self, msg: &str) {
        if *self != Progress::Quiet {
            eprintln!("{msg}");
        }
    }

    /// Start a stage of `len` items.
    pub fn stage(&self, name: &str, len: usize) -> Stage {
        let bar = (*self == Progress::Bar).then(|| {
            let b = ProgressBar::with_draw_target(Some(len as u64), ProgressDrawTarget::stderr());
            b.set_style(
                ProgressStyle::with_template(
                    "{prefix:>12} [{bar:40}] {pos}/{len} {elapsed} (eta {eta})",
                )
                .expect("a valid template")
                .progress_chars("=> "),
            );
            b.set_prefix(name.to_string());
            b.enable_steady_tick(Duration::from_millis(200));
            b
        });
        if *self == Progress::Lines {
            eprintln!("{name}: {len} …");
        }
        Stage {
            mode: *self,
            name: name.to_string(),
            len,
            done: AtomicUsize::new(0),
            bar,
            start: Instant::now(),
        }
    }
}

/// One running stage.
pub struct Stage {
    mode: Progress,
    name: String,
    len: usize,
    done: AtomicUsize,
    bar: Option<ProgressBar>,
    start: Instant,
}

impl Stage {
    /// One more item done.
    pub fn inc(&self) {
        let k = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        if let Some(b) = &self.bar {
            b.inc(1);
        } else if self.mode == Progress::Lines && self.len >= 20 {
            let tenth = self.len.div_ceil(10);
            if k.is_multiple_of(tenth) && k < self.len {
                eprintln!("{}: {k}/{}", self.name, self.len);
            }
        }
    }

    /// `done` items done so far (a stage counting iterations of one loop
    /// rather than finished items); never goes back.
    pub fn set(&self, done: usize) {
        let done = done.min(self.len);
        let before = self.done.fetch_max(done, Ordering::Relaxed);
        if done <= before {
            return;
        }
        if let Some(b) = &self.bar {
            b.set_position(done as u64);
        } else if self.mode == Progress::Lines && self.len >= 20 {
            let tenth = self.len.div_ceil(10);
            if done / tenth > before / tenth && done < self.len {
                eprintln!("{}: {done}/{}", self.name, self.len);
            }
        }
    }

    /// The stage is over: clear the bar, print its time.
    pub fn finish(self) -> Duration {
        let t = self.start.elapsed();
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
        if self.mode != Progress::Quiet {
            eprintln!(
                "{}: {} done in {:.2} s",
                self.name,
                self.len,
                t.as_secs_f64()
            );
        }
        t
    }
}
