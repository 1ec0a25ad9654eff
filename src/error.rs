//! The library's one error type.

use std::path::PathBuf;

/// Everything that can go wrong in gpu-reflect, with enough context to fix it.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A file was read but its content is wrong.
    #[error("{path}: {message}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong and how to fix it.
        message: String,
    },
    /// No usable GPU adapter, or the device failed.
    #[error("GPU: {0}")]
    Gpu(String),
    /// A request that the device's limits cannot serve.
    #[error("limits: {0}")]
    Limits(String),
    /// A bad argument from the caller.
    #[error("{0}")]
    Argument(String),
    /// An output the command must not write: it is, holds or lies inside one of the command's
    /// inputs, or it would replace a folder or file that gpu-reflect did not make. A bad
    /// command line found once the paths are known: exit 2, before any work.
    #[error("{0}")]
    Refused(String),
    /// The run was interrupted (Ctrl-C); nothing was written as complete.
    #[error("interrupted")]
    Interrupted,
}

/// The library's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// An `Invalid` error for `path`.
    pub fn invalid(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        Error::Invalid { path: path.into(), message: message.into() }
    }
    /// An `Io` error for `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io { path: path.into(), source }
    }
}
