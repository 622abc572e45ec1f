//! The one error type of the retarget crate. Every variant names the file (or producer)
//! and the field or frame that was wrong.

use std::path::PathBuf;

/// Errors from loading robots and trajectories and from retargeting.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RetargetError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A profile, URDF or trajectory file does not parse.
    #[error("{path}: {problem}")]
    Parse { path: PathBuf, problem: String },
    /// A profile or URDF parsed but a field is wrong (unknown joint, reversed limits, ...).
    #[error("{path}: {field}: {problem}")]
    Field {
        path: PathBuf,
        field: String,
        problem: String,
    },
    /// `Robot::load` was given a name that is neither a shipped profile nor a file.
    #[error("unknown robot {name:?}: not a shipped profile ({known}) and not a file")]
    UnknownRobot { name: String, known: String },
    /// The input motion is unusable (NaN, no frames, bad frame rate, ...).
    #[error("{what}: {problem}")]
    Motion { what: String, problem: String },
    /// A trajectory breaks an invariant (shape, NaN, joint names).
    #[error("{what}: {problem}")]
    Trajectory { what: String, problem: String },
    /// Retargeting options are out of range.
    #[error("option {option}: {problem}")]
    Option { option: String, problem: String },
}

impl RetargetError {
    pub(crate) fn field(
        path: &std::path::Path,
        field: impl Into<String>,
        problem: impl Into<String>,
    ) -> Self {
        RetargetError::Field {
            path: path.to_path_buf(),
            field: field.into(),
            problem: problem.into(),
        }
    }
}
