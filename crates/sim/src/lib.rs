//! dancebot-sim: checks a `Trajectory` before any servo moves.
//!
//! Owns the built-in kinematic/quasi-static check, the MuJoCo physics check (libmujoco
//! loaded at run time), the shared `Report`, and the preview plot and animation.

mod builtin;
mod interp;
mod mjcf;
pub mod mujoco;
mod physics;
mod preview;
mod report;

pub use builtin::check_builtin;
pub use interp::{frame_at, sample_into};
pub use mjcf::{
    robot_mjcf, servo_dynamics, urdf_text, MjcfOptions, RobotMjcf, ServoDynamics, SCENE_XML,
};
pub use physics::{check_mujoco, run_mujoco, CheckOptions, Recording};
pub use preview::{trajectory_poses, write_stick_gif, write_timeline, Pose};
pub use report::{Backend, Report, Thresholds};

use std::path::PathBuf;

/// What went wrong running a check or writing a preview.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    #[error(transparent)]
    Mujoco(#[from] mujoco::MujocoError),
    #[error("{path}: {reason}")]
    Io { path: PathBuf, reason: String },
    #[error("{what}: {problem}")]
    Model { what: String, problem: String },
    #[error("trajectory for robot {robot}: {problem}")]
    Mismatch { robot: String, problem: String },
    #[error("preview {path}: {reason}")]
    Preview { path: PathBuf, reason: String },
}
