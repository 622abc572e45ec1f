//! [`RetargetOptions`]: the knobs of the solve and their valid ranges.

use crate::error::RetargetError;

/// Knobs of the solve. Defaults are the documented behaviour; every constraint is on.
#[derive(Debug, Clone, PartialEq)]
pub struct RetargetOptions {
    /// Output frame rate (Hz).
    pub fps: f64,
    /// Joints stay this far inside their soft limits (rad).
    pub limit_margin_rad: f64,
    /// Fraction of the servo's no-load speed at the supply voltage that is allowed
    /// (load derating).
    pub speed_fraction: f64,
    /// Fraction of each joint's acceleration bound that is allowed. The bound is the
    /// servo's stall torque over the most inertia the joint ever moves (its armature plus
    /// the links below it, [`crate::dynamics::accel_caps`]); there is no per-model constant.
    pub accel_fraction: f64,
    /// Speed and acceleration together: every joint's torque |v/v₀ + (I·a + b)/τ_stall|
    /// stays at most this fraction of the servo's torque–speed line (v₀ the no-load
    /// speed, the lower of the datasheet's at the supply voltage and the identified servo
    /// model's; I·a + b the joint torque by inverse dynamics on the URDF's masses and
    /// inertias, gravity and the servo's armature, per frame, [`crate::dynamics::loads`]).
    /// Signed: braking takes less. At full speed a position servo has little torque left
    /// to accelerate, and MuJoCo's servo model saturates there. The amplitude reduction
    /// aims for it and the safety net enforces it (never below what holding the pose
    /// takes); 0 turns both off (the net then keeps the torque line itself, fraction 1).
    pub torque_budget: f64,
    /// The COM's ground projection stays this far inside the support polygon (m).
    pub com_margin_m: f64,
    /// The cart-table zero-moment point (COM acceleration included) stays this far
    /// inside the support polygon (m).
    pub zmp_margin_m: f64,
    /// Self-collision avoidance (capsule per link).
    pub self_collision: bool,
    /// Minimum distance between link capsules (m).
    pub min_link_distance_m: f64,
    /// Low-pass on the human input (Gaussian σ, s).
    pub smoothing_s: f64,
    /// Nominal knee bend: the base sits this fraction of the leg length below straight legs.
    pub crouch: f64,
    /// Copy the human's steps (single-support phases). `None` (the default) lets the robot
    /// decide: on when its profile has an IMU, because then the balance stabilizer runs in
    /// the loop (MuJoCo check and player) and holds single support; off without one,
    /// because replayed open loop on position servos the robot lags a weight shift by
    /// ~0.1 s, overshoots it and tips over the stance foot's edge (issue 7's clip runs: 11
    /// of 12 fell, every fall in the first single-support phase). The report says which
    /// and why ([`crate::RetargetReport::steps_policy`]).
    pub steps: Option<bool>,
    /// Shortest swing (s): a quicker lift of the dancer's is stretched around its middle,
    /// to `swing_s` where the neighbouring steps leave room and to no less than this.
    pub min_swing_s: f64,
    /// The swing a quick lift is stretched to where its neighbours leave room (s).
    pub swing_s: f64,
    /// Shortest touch between two lifts of the same foot (s): the other foot carries the
    /// weight throughout, so a tap needs no weight shift (0.2 merged a third of the Dai
    /// demo's lifts into the ones before; 0.1 left out 11 of the Odissi clip's steps).
    pub min_stance_s: f64,
    /// Time to shift the weight onto the stance foot before a lift and back after (s),
    /// from and to rest on both feet (between dynamic steps it is the double support).
    /// 1.0 s left out every step the choreographer's popping dances take in their first
    /// and last second; 0.6 s keeps them and stands in every MuJoCo robustness run.
    pub weight_shift_s: f64,
    /// Time the COM rests over the stance foot before a lift and after a touch-down (s).
    pub dwell_s: f64,
    /// Double support between lifts of opposite feet (s), when steps are taken
    /// dynamically ([`RetargetOptions::dynamic_steps`]): the zero-moment point crosses
    /// from one foot to the other in this time; where the human's is shorter the two
    /// swings give up the difference (0.16 left out 52 of the shared clips' 548 steps
    /// as too quick on each robot, 0.12 with the floors below 25).
    pub double_support_s: f64,
    /// Where the swings leave less than `double_support_s` (both already at
    /// `min_swing_s`), a change of feet still quicker than this is left out (s).
    pub min_double_support_s: f64,
    /// Step dynamically, as walking robots do: in single support the zero-moment point
    /// sits on the stance foot while the COM swings between the feet (preview control
    /// plans it), so alternating steps follow each other with only `double_support_s`
    /// between them. Off, every step is quasi-static: the COM comes to rest over the
    /// stance foot before the lift (`weight_shift_s` + `dwell_s`), about 2 s per step.
    pub dynamic_steps: bool,
    /// The COM target following the human's sway keeps this far inside the support
    /// polygon (m); the hard limit is `com_margin_m`.
    pub sway_margin_m: f64,
    /// Low-pass on the sway the COM follows (Gaussian σ, s).
    pub sway_smoothing_s: f64,
    /// Fraction of the human's (leg-scaled) sway the COM follows.
    pub sway_gain: f64,
    /// Beat times (s) to mark in the trajectory; between them the upper body may be
    /// re-timed (see `retime`).
    pub beats_s: Vec<f64>,
    /// Re-time the arms' and head's moves between beats where the dancer is faster than
    /// the servos, before reducing amplitude (each beat's pose stays on its beat). Off by
    /// default: on the demo it keeps more amplitude (arms 0.78 -> 0.80 of their fast part)
    /// but the executed motion's beat alignment drops (BAS 0.349 -> 0.329), because a hold
    /// around a beat is where the time is borrowed from.
    pub retime: bool,
    /// Name of the motion, for the trajectory's provenance.
    pub source: String,
}

impl Default for RetargetOptions {
    fn default() -> Self {
        RetargetOptions {
            fps: 50.0,
            limit_margin_rad: 0.05,
            speed_fraction: 0.8,
            accel_fraction: 1.0,
            torque_budget: 0.9,
            com_margin_m: 0.01,
            zmp_margin_m: 0.003,
            self_collision: true,
            min_link_distance_m: 0.01,
            smoothing_s: 0.04,
            crouch: 0.08,
            steps: None,
            min_swing_s: 0.2,
            swing_s: 0.25,
            min_stance_s: 0.06,
            weight_shift_s: 0.6,
            dwell_s: 0.3,
            double_support_s: 0.12,
            min_double_support_s: 0.06,
            dynamic_steps: true,
            sway_margin_m: 0.035,
            sway_smoothing_s: 0.2,
            sway_gain: 0.75,
            beats_s: Vec::new(),
            retime: false,
            source: String::new(),
        }
    }
}

impl RetargetOptions {
    /// Whether `robot` copies steps under these options, and why (for the report).
    pub fn steps_for(&self, robot: &crate::Robot) -> (bool, String) {
        if !robot.legs_roll() {
            // A weight shift onto one foot leans the legs over it; a leg without an ankle
            // roll then tilts its foot off the floor.
            return (false, format!("off ({}'s legs have no ankle roll: a foot stays flat only with its leg upright in the frontal plane, so the weight cannot shift onto one foot and both feet stay planted)", robot.name));
        }
        match (self.steps, &robot.imu) {
            (Some(true), Some(_)) => (true, "on (asked for; the stabilizer balances in the loop)".into()),
            (Some(true), None) => (true, format!("on (asked for; {} has no IMU, so nothing balances single support in the loop)", robot.name)),
            (Some(false), _) => (false, "off (asked for: both feet stay planted)".into()),
            (None, Some(_)) => (true, format!("on ({} has an IMU: the stabilizer balances single support in the loop)", robot.name)),
            (None, None) => (false, format!("off ({} has no [imu] in its profile: without balance feedback single support tips the robot over, so both feet stay planted)", robot.name)),
        }
    }

    pub(crate) fn validate(&self) -> Result<(), RetargetError> {
        let check = |option: &'static str, v: f64, lo: f64, hi: f64| {
            if v.is_finite() && v >= lo && v <= hi {
                Ok(())
            } else {
                Err(RetargetError::OptionOutOfRange {
                    option,
                    value: v,
                    lo,
                    hi,
                })
            }
        };
        check("fps", self.fps, 5.0, 500.0)?;
        check("limit_margin_rad", self.limit_margin_rad, 0.0, 0.5)?;
        check("speed_fraction", self.speed_fraction, 0.05, 1.0)?;
        check("accel_fraction", self.accel_fraction, 0.05, 1.0)?;
        check("torque_budget", self.torque_budget, 0.0, 2.0)?;
        check("com_margin_m", self.com_margin_m, 0.0, 0.05)?;
        check("zmp_margin_m", self.zmp_margin_m, 0.0, 0.05)?;
        check("min_link_distance_m", self.min_link_distance_m, 0.0, 0.05)?;
        check("smoothing_s", self.smoothing_s, 0.0, 1.0)?;
        check("crouch", self.crouch, 0.0, 0.3)?;
        check("min_swing_s", self.min_swing_s, 0.0, 5.0)?;
        check("min_stance_s", self.min_stance_s, 0.0, 5.0)?;
        check("weight_shift_s", self.weight_shift_s, 0.05, 2.0)?;
        check("dwell_s", self.dwell_s, 0.0, 2.0)?;
        check("double_support_s", self.double_support_s, 0.02, 2.0)?;
        check("min_double_support_s", self.min_double_support_s, 0.02, 2.0)?;
        check("swing_s", self.swing_s, 0.0, 5.0)?;
        check("sway_margin_m", self.sway_margin_m, 0.0, 0.1)?;
        check("sway_smoothing_s", self.sway_smoothing_s, 0.0, 1.0)?;
        check("sway_gain", self.sway_gain, 0.0, 1.0)?;
        if let Some(b) = self.beats_s.iter().find(|b| !b.is_finite() || **b < 0.0) {
            return Err(RetargetError::BeatNotATime { value: *b });
        }
        Ok(())
    }
}
