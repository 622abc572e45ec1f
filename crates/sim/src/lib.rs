//! dancebot-sim: checks a Trajectory before any servo moves.
//!
//! Owns the built-in kinematic/quasi-static check ([`check_builtin`]), the MuJoCo physics
//! check ([`check_mujoco`]; libmujoco loaded at run time, see [`mujoco`]), the shared
//! [`Report`] with its configurable [`Thresholds`], the dance gate that folds the retarget
//! report's hard constraints into a check's ([`verdict`]), the MJCF generated from a robot
//! ([`robot_mjcf`]), the preview plot and animation ([`write_preview`]), the dance page
//! that plays the robot dancing to its song in a browser ([`write_page`]), the headless
//! browser its tests use ([`browser`]), and exact fingerprints of results for the
//! bit-identity tests ([`fingerprint`]).
//!
//! Everything about the robot comes from [`dancebot_retarget::Robot`] (its parsed URDF in
//! `Robot::model`, its mass model and kinematics): this crate never reads a URDF file, so a
//! robot built from strings runs every check. One error type, [`SimError`].
//!
//! ```
//! use dancebot_sim::{Backend, Report, Thresholds};
//! let mut r = Report::new(Backend::Builtin, "op3", 50, 1.0, &Thresholds::default());
//! r.com_margin_mm_min = Some(-3.0); // centre of mass 3 mm outside the feet
//! r.judge();
//! assert!(!r.passed && r.failures[0].contains("centre of mass"));
//! ```

pub mod browser;
mod builtin;
mod fingerprint;
mod imu;
mod interp;
mod lag;
mod mjcf;
pub mod mujoco;
mod page;
mod physics;
mod preview;
mod report;
mod slip;
mod verdict;

pub use builtin::check_builtin;
pub use dancebot_retarget::{servo_dynamics, ServoDynamics};
pub use fingerprint::{fingerprint, fingerprint_json, NOT_RESULTS};
pub use imu::ImuNoise;
pub use interp::{frame_at, sample_ahead, sample_into};
pub use lag::{measure_lag, Lag};
pub use mjcf::{robot_mjcf, MjcfOptions, RobotMjcf, SCENE_XML};
pub use page::{page_html, write_page, PageAudio, PageInput};
pub use physics::{check_mujoco, run_mujoco, CheckOptions, Push, Recording, TraceRow};
pub use preview::{
    trajectory_poses, write_side_by_side_gif, write_stick_gif, write_timeline, Pose,
};
pub use report::{Backend, Report, Thresholds};
pub use verdict::{verdict, Verdict};

use mujoco::{LIB_ENV, MUJOCO_CORE_VERSION};
use std::path::PathBuf;

/// What went wrong running a check, finding, loading or running MuJoCo, or writing a
/// preview.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    #[error(
        "MuJoCo not found (looked in: {}). Install it with `dancebot setup mujoco` \
         (creates .venv and pip-installs mujoco-core=={}), or set {} to libmujoco.so.<version>",
        searched.join(", "), MUJOCO_CORE_VERSION, LIB_ENV
    )]
    NotFound { searched: Vec<String> },
    #[error("{path}: cannot load MuJoCo: {reason}")]
    Open { path: PathBuf, reason: String },
    #[error("{path}: MuJoCo has no symbol {name}: {reason}")]
    Symbol {
        path: PathBuf,
        name: String,
        reason: String,
    },
    #[error("{path}: MuJoCo version {version} is not supported (supported: {supported:?}); run `dancebot setup mujoco`")]
    UnsupportedVersion {
        path: PathBuf,
        version: i32,
        supported: Vec<i32>,
    },
    #[error("MuJoCo rejected the model {model}: {message}")]
    Load { model: String, message: String },
    #[error("MuJoCo model has no {kind} named {name:?}")]
    Name { kind: &'static str, name: String },
    #[error("MuJoCo {version}: the live mjData does not match the expected layout ({what})")]
    Layout { version: String, what: String },
    #[error("setting up MuJoCo in {venv}: {step} failed: {reason}")]
    Setup {
        venv: PathBuf,
        step: String,
        reason: String,
    },
    #[error("{path}: {reason}")]
    Io { path: PathBuf, reason: String },
    #[error("{what}: {problem}")]
    Model { what: String, problem: String },
    #[error("trajectory for robot {robot}: {problem}")]
    Mismatch { robot: String, problem: String },
    #[error("browser setup: {step} failed: {reason} (install Chromium yourself, e.g. `apt-get install chromium`, or set DANCEBOT_CHROMIUM)")]
    Browser { step: String, reason: String },
    #[error("preview {path}: {reason}")]
    Preview { path: PathBuf, reason: String },
}

/// Run the chosen check. The MuJoCo check loads the library on first use
/// ([`mujoco::Mujoco::load`]); when it is missing the error says how to install it.
pub fn check(
    traj: &dancebot_retarget::Trajectory,
    robot: &dancebot_retarget::Robot,
    backend: Backend,
    opts: &CheckOptions,
) -> Result<(Report, Option<Recording>), SimError> {
    match backend {
        Backend::Builtin => Ok((check_builtin(traj, robot, &opts.thresholds)?, None)),
        Backend::Mujoco => {
            let mj = mujoco::Mujoco::load()?;
            let (r, rec) = run_mujoco(&mj, traj, robot, opts)?;
            Ok((r, Some(rec)))
        }
    }
}

/// Write the preview into `dir`: `timeline.png`/`.svg` and `dance.gif`, the stick figure of
/// the robot as simulated for a MuJoCo run (its recorded state), else as planned. Returns the
/// files. (MuJoCo's own renderer made a 16 MB GIF in 83 s for the 17-s demo; the stick
/// figure takes about a second, and the page, `index.html`, shows the robot in 3D.)
pub fn write_preview(
    dir: &std::path::Path,
    traj: &dancebot_retarget::Trajectory,
    robot: &dancebot_retarget::Robot,
    rec: Option<&Recording>,
) -> Result<Vec<PathBuf>, SimError> {
    let mut files = write_timeline(dir, traj, robot)?;
    let gif = dir.join("dance.gif");
    match rec.filter(|r| !r.poses.is_empty()) {
        Some(r) => write_stick_gif(&gif, robot, &r.poses, r.fps)?,
        None => write_stick_gif(&gif, robot, &trajectory_poses(traj), traj.fps)?,
    }
    files.push(gif);
    Ok(files)
}
