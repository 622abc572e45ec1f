//! The profile's plain parts of a robot: an actuated joint and its servo ([`JointSpec`], the
//! one place ticks ↔ radians lives), a foot's sole ([`Foot`]) and the stop behaviour
//! ([`SafeStop`]).

use crate::servo::ServoModel;
use nalgebra::Point3;
use serde::Deserialize;
use std::f64::consts::PI;

/// One actuated joint: its servo and how servo ticks map to the URDF joint angle.
#[derive(Debug, Clone, PartialEq)]
pub struct JointSpec {
    /// URDF joint name.
    pub name: String,
    /// Bus id of the servo.
    pub motor_id: u8,
    /// Servo model, from the servo table.
    pub servo: &'static ServoModel,
    /// +1 when a positive URDF angle is a positive tick change, −1 when mounted mirrored.
    pub direction: i8,
    /// Ticks added to the servo's centre tick to reach URDF angle 0 (calibration).
    pub zero_offset_ticks: i32,
    /// Soft limits (rad, URDF convention), lower < upper. The retargeter keeps a margin
    /// inside these.
    pub limits_rad: (f64, f64),
}

impl JointSpec {
    /// URDF angle (rad) → servo goal position (ticks). The one place this mapping lives.
    pub fn rad_to_ticks(&self, rad: f64) -> i32 {
        let t = self.servo.center_tick as f64
            + self.zero_offset_ticks as f64
            + self.direction as f64 * rad * self.servo.ticks_per_turn / (2.0 * PI);
        t.round() as i32
    }

    /// Servo position (ticks) → URDF angle (rad); inverse of [`JointSpec::rad_to_ticks`].
    pub fn ticks_to_rad(&self, ticks: i32) -> f64 {
        (ticks - self.servo.center_tick - self.zero_offset_ticks) as f64 * 2.0 * PI
            / self.servo.ticks_per_turn
            * self.direction as f64
    }

    /// The soft limits as servo ticks, low to high (a reversed joint maps the upper limit to
    /// the lower tick).
    pub fn limit_ticks(&self) -> (i32, i32) {
        let (a, b) = (
            self.rad_to_ticks(self.limits_rad.0),
            self.rad_to_ticks(self.limits_rad.1),
        );
        (a.min(b), a.max(b))
    }

    /// Ticks/(rad/s) for converting speed limits (always positive).
    pub fn ticks_per_rad(&self) -> f64 {
        self.servo.ticks_per_turn / (2.0 * PI)
    }
}

/// What the player does when it stops (end of dance, fault, Ctrl-C).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SafeStop {
    /// Keep torque on and hold the last commanded pose.
    Hold,
    /// Move to the rest pose within the speed limits over at least `ramp_s` seconds, then
    /// switch torque off.
    RampToRest { ramp_s: f64 },
}

/// A foot: its link and sole rectangle.
#[derive(Debug, Clone, PartialEq)]
pub struct Foot {
    /// URDF link of the foot.
    pub link: String,
    /// Sole centre in the foot link's frame (m).
    pub sole_center_in_link: Point3<f64>,
    /// Sole length (along the robot's forward axis at the zero pose) and width (m).
    pub sole_size_m: (f64, f64),
}
