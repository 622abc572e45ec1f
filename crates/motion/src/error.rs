//! Errors of the motion crate. Every variant names the file (or producer) and the problem.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum MotionError {
    /// The file could not be read or written (the OS error is the source).
    #[error("{path}: cannot access the file")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The file is not of the expected format or is corrupt.
    #[error("{path}: {problem}")]
    Format { path: PathBuf, problem: String },
    /// The data parsed but breaks an invariant (wrong shape, NaN, ...).
    #[error("{what}: {problem}")]
    Invalid { what: String, problem: String },
}
