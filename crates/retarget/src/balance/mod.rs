//! Balance in the loop: the stabilizer the MuJoCo check and the servo player both run at the
//! control rate, its IMU readings and its gains.
//!
//! The structure is the ROBOTIS OP3 walking module's (anchors-robotics.md §4d), with a tilt
//! and a ZMP term on top: each cycle the IMU's angular rate (low-passed), its tilt against
//! the planned torso orientation and the horizontal acceleration against the planned one
//! give a torso rotation to make, which the stance legs' ankle pitch and knee (pitch) and
//! ankle and hip roll (roll) turn into joint offsets, with the sign of each joint's axis
//! read from the robot's kinematics. Offsets are bounded and rate-limited, the goals stay
//! inside the joint limits and the servo speed, and a tilt past the fall angle reports a
//! fall so the caller can run the profile's safe stop.
//!
//! Gains live in the profile's `[balance]` table; each missing one is derived from the
//! robot's mass, COM height and servo stiffness ([`BalanceGains::derive`]).

mod gains;
mod imu;
mod stabilizer;

pub use gains::{BalanceGains, BalanceToml};
pub use imu::{ImuBoard, ImuSample, ImuSpec, ImuToml};
pub use stabilizer::{BalanceStep, Reference, Stabilizer};
