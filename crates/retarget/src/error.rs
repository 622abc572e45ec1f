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
    /// The input motion's frame rate is not a positive number.
    #[error("{what}: frame rate {fps} is not a positive number")]
    MotionFrameRate { what: String, fps: f64 },
    /// The input motion has fewer than the two frames the solve needs.
    #[error("{what}: {frames} frames; at least 2 are needed")]
    TooFewFrames { what: String, frames: usize },
    /// The input motion has a NaN or infinite value in one segment of one frame.
    #[error("{what}: frame {frame}, segment {segment:?}: NaN or infinite value")]
    MotionNotFinite {
        what: String,
        frame: usize,
        segment: dancebot_motion::Segment,
    },
    /// A trajectory breaks an invariant (shape, NaN, joint names).
    #[error("{what}: {problem}")]
    Trajectory { what: String, problem: String },
    /// A retargeting option is outside its valid range.
    #[error("option {option}: {value} is outside [{lo}, {hi}]")]
    OptionOutOfRange {
        option: &'static str,
        value: f64,
        lo: f64,
        hi: f64,
    },
    /// A beat time in `RetargetOptions::beats_s` is negative or not finite.
    #[error("option beats_s: {value} is not a time")]
    BeatNotATime { value: f64 },
    /// A limb or head chain of the robot is longer than the IK supports.
    #[error("{path}: links: {chain} chain has {joints} joints ({movable} movable); at most 16 (8 movable) are supported")]
    ChainTooLong {
        path: PathBuf,
        /// `limb` or `head`.
        chain: &'static str,
        joints: usize,
        movable: usize,
    },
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
