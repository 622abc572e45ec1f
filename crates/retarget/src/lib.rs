//! dancebot-retarget: robots and retargeting.
//!
//! Owns the robot model (URDF + TOML profile + servo table, proportions measured from the
//! URDF), the whole-clip constrained solve from a human `Motion` to a robot [`Trajectory`]
//! and its report.
