//! dancebot-sim: checks a `Trajectory` before any servo moves.
//!
//! Owns the built-in kinematic/quasi-static check, the MuJoCo physics check (libmujoco
//! loaded at run time), the shared `Report`, and the preview plot and animation.
