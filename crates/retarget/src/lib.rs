//! dancebot-retarget: robots and retargeting.
//!
//! Owns the robot model (URDF + TOML profile + servo table, proportions measured from the
//! URDF), the whole-clip constrained solve from a human `Motion` (as its key-segment
//! [`SegmentView`](dancebot_motion::SegmentView)) to a robot [`Trajectory`] and its report.
//!
//! Boundary types: [`Robot`] (immutable once loaded; [`Robot::load`] takes a shipped name
//! or a profile path), [`ServoModel`] (the servo table), [`JointSpec`] (the one place
//! ticks ↔ radians lives) and [`Trajectory`] (JSON/CSV).
//!
//! ```
//! let op3 = dancebot_retarget::Robot::load("op3").unwrap();
//! assert_eq!(op3.joints.len(), 20);
//! let knee = &op3.joints[op3.joint_index("l_knee").unwrap()];
//! assert_eq!(knee.ticks_to_rad(knee.rad_to_ticks(0.5)), 2.0 * std::f64::consts::PI * 326.0 / 4096.0);
//! ```

// Index loops over parallel per-frame / per-joint arrays read clearer than zipped iterators.
#![allow(clippy::needless_range_loop)]

mod collide;
mod error;
mod filter;
pub mod geometry;
mod human;
mod ik;
pub mod model;
mod parts;
mod pfc;
mod plan;
mod proportions;
mod report;
mod robot;
mod servo;
mod solve;
mod trajectory;

pub use error::RetargetError;
pub use proportions::Proportions;
pub use report::{
    check, zmp_margins, AttenuatedSpan, AttenuationCauses, Breakdown, CheckFigures, JointBreakdown,
    LowerBodyLimits, RetargetReport, StageError,
};
pub use parts::{Foot, JointSpec, SafeStop};
pub use robot::{shipped_robots, Robot};
pub use servo::{BusKind, Rating, ServoModel, SERVO_TABLE};
pub use solve::{retarget, RetargetOptions, Retargeted};
pub use trajectory::{Provenance, Trajectory};

/// nalgebra as used in this crate's public API (0.30, the version `k` uses).
pub mod external {
    pub use nalgebra;
}
