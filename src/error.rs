//! One error type for the whole tool. Every variant that comes from the user's
//! input names the file (and the key or element) and says what to do; all of
//! them map to exit status 2. Internal failures ([`Error::Numerical`], exit
//! status 3) are distinguished so the CLI never reports a bug as bad input,
//! nor bad input as a bug: anything the user can fix is one of the others.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file the user gave us is missing, unreadable or malformed
    /// (`file`: what is wrong; what to do).
    #[error("{}: {msg}", file.display())]
    Input { file: PathBuf, msg: String },

    /// A project config key is wrong. `location` is "line L, column C" where
    /// TOML gives it.
    #[error("{}: {}{}{msg}", file.display(), key.as_ref().map(|k| format!("key `{k}`: ")).unwrap_or_default(), location.as_ref().map(|l| format!("({l}) ")).unwrap_or_default())]
    Config {
        file: PathBuf,
        key: Option<String>,
        location: Option<String>,
        msg: String,
    },

    /// A command-line argument is wrong.
    #[error("{0}")]
    Usage(String),

    /// Writing an output failed.
    #[error("cannot write {}: {source}", path.display())]
    Output {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },

    /// A numerical step failed in a way no input should cause: a bug.
    #[error("internal error: {0}. This is a bug in isopanel; please report it together with the config and input files that caused it")]
    Numerical(String),
}

impl Error {
    /// Shorthand for [`Error::Input`].
    pub fn input(file: impl Into<PathBuf>, msg: impl Into<String>) -> Self {
        Error::Input {
            file: file.into(),
            msg: msg.into(),
        }
    }

    /// Process exit status for this error: 2 for anything the user can fix
    /// in their input, config, arguments or output folder; 3 for internal
    /// errors (bugs) only.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Input { .. } | Error::Config { .. } | Error::Usage(_) | Error::Output { .. } => {
                2
            }
            Error::Numerical(_) => 3,
        }
    }
}

pub type Result<T> = std::result::Result<T, Error>;
