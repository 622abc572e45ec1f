//! The report types: [`RetargetReport`] (what `dancebot retarget` prints), the
//! [`CheckFigures`] it shares with the check, and the breakdown of where the tracking error
//! and the attenuation come from. Plain data; [`crate::check`] and the solve's report stage
//! fill them in.

use serde::Serialize;

/// A stretch where amplitude was reduced to keep the robot inside its limits.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AttenuatedSpan {
    /// `left arm`, `right arm`, `head` or `lower body`.
    pub part: String,
    pub start: usize,
    pub end: usize,
    pub start_s: f64,
    pub end_s: f64,
    /// Lowest amplitude factor in the span (1 = as the human, 0 = nominal pose).
    pub min_amplitude: f64,
}

/// Why the human's foot lifts were not copied (with the steps kept and those the solve
/// cancelled, they add up to every lift, `human_foot_lifts`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct StepsDropped {
    /// Joined to the lift before it: the foot touched down for less than the shortest
    /// stance in between.
    pub merged: usize,
    /// Shorter than a step (contact flicker: a pivot, a heel rocking).
    pub flicker: usize,
    /// Too long a swing and too little double support around it to fit between its
    /// neighbours: the robot cannot change feet that quickly.
    pub too_quick: usize,
    /// The same foot again before the shortest stance.
    pub same_foot: usize,
    /// Too close to the clip's start or end to shift the weight first and back after.
    pub at_edge: usize,
    /// Copyable, but cancelled by the solve: no amplitude made the step feasible (reach,
    /// balance, the servos' speed and acceleration, leg collisions).
    pub cancelled: usize,
}

/// What `dancebot retarget` prints: the trajectory's [`CheckFigures`] and what each stage
/// of the solve did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RetargetReport {
    pub robot: String,
    pub source: String,
    pub frames: usize,
    pub fps: f64,
    pub duration_s: f64,
    /// The physical figures of the trajectory (the same as [`crate::check`] with the
    /// options of the solve), flattened into the report.
    #[serde(flatten)]
    pub figures: CheckFigures,
    /// Angle between human and robot limb directions (arms in the chest frame, legs in the
    /// pelvis frame; one torso frame for a robot without a spine), over all limbs.
    pub tracking_error_deg_mean: f64,
    pub tracking_error_deg_max: f64,
    /// Angle between the human's and the robot's chest orientation relative to the pelvis:
    /// the spine's tracking (for a robot without one, how far the dancer bends).
    pub chest_tracking_deg_mean: f64,
    pub chest_tracking_deg_max: f64,
    /// Frames where any part's amplitude was reduced.
    pub attenuated_frames: usize,
    pub attenuated_spans: Vec<AttenuatedSpan>,
    /// Foot lifts in the human contacts a robot can copy (after hysteresis: long enough,
    /// with time to shift the weight before and after), and how many of them it kept.
    pub steps_detected: usize,
    /// Every foot lift of the human (flights counted as the lower foot down), copyable or not.
    pub human_foot_lifts: usize,
    /// The human's steps: those lifts that last at least 0.1 s and raise the ankle 1.5 cm
    /// or move it 3 cm (the rest are contact flicker: pivots, a heel rocking). The
    /// robot's `steps_kept` is measured against this.
    pub human_steps: usize,
    /// Why the other foot lifts were not copied.
    pub steps_dropped: StepsDropped,
    pub steps_kept: usize,
    /// Whether steps were copied and why (the robot's IMU, or the options).
    pub steps_policy: String,
    /// Frames the final safety net had to change (0 when the solve alone met the bounds).
    pub safety_net_frames: usize,
    pub leg_ik_error_mm_max: f64,
    /// PFC (EDGE) of the human input and of the robot (robot judged at human size).
    pub pfc_human: f64,
    pub pfc_robot: f64,
    /// Frames that needed lower-body attenuation in the first full pass, by reason.
    pub lower_body_limits: LowerBodyLimits,
    /// Lower-body passes run (each re-solves the clip with the reduced amplitude).
    pub lower_body_passes: usize,
    /// How much of the upper body was re-timed between beats before any amplitude was
    /// reduced (what re-timing could not fit is in `attenuated_frames`).
    pub retimed: Retiming,
    /// Where the tracking error and the attenuation come from.
    pub breakdown: Breakdown,
}

/// The time-warp between beats: the upper body's moves that were faster than the servos,
/// stretched over the slower time around them, each beat's pose kept on its beat.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Retiming {
    /// Beat intervals whose moves were re-timed.
    pub intervals: usize,
    /// Intervals whose moves would not fit even with every step at its bound: left as the
    /// dancer timed them, and shrunk by the amplitude reduction instead.
    pub intervals_short: usize,
    /// Frames that show the dance more than half a frame away from their own time.
    pub frames: usize,
    /// The largest such shift (ms).
    pub shift_ms_max: f64,
}

/// Why lower-body frames were infeasible before attenuation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct LowerBodyLimits {
    /// A planted or swinging foot out of the leg's reach (or only reachable past a limit).
    pub reach: usize,
    /// COM projection closer than the margin to the support polygon's edge.
    pub balance: usize,
    /// Zero-moment point closer than the margin to the support polygon's edge.
    pub zmp: usize,
    /// Leg joint speed or acceleration over the bound.
    pub speed_accel: usize,
    /// Leg capsules closer than the minimum distance.
    pub leg_collision: usize,
}

/// Physical figures of a trajectory on a robot. Speeds and accelerations are judged
/// against the allowed values (`speed_fraction` × no-load speed at the supply voltage, and
/// `accel_fraction` × the servo table's acceleration), so a fraction ≤ 1 is within limits.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CheckFigures {
    /// (frame, joint) samples outside the soft limits.
    pub joint_limit_violations: usize,
    /// (frame, joint) samples over the allowed speed.
    pub speed_violations: usize,
    /// (frame, joint) samples over the allowed acceleration.
    pub accel_violations: usize,
    pub speed_fraction_max: f64,
    pub accel_fraction_max: f64,
    /// Largest torque fraction |v/v₀ + a/a_stall| of any joint (see
    /// [`crate::RetargetOptions::torque_budget`]); above 1 the servo saturates.
    pub torque_fraction_max: f64,
    /// Frames where some joint's torque fraction is above the budget.
    pub torque_frames: usize,
    /// Largest horizontal drift of a planted sole corner within one stance phase.
    pub foot_slip_mm_max: f64,
    /// Deepest point of any sole corner or link capsule below the ground.
    pub penetration_mm_max: f64,
    /// Largest |height| of a planted sole corner (flat-on-the-ground check).
    pub stance_height_mm_max: f64,
    /// Smallest balance margin: the signed distance of the COM projection inside the
    /// support polygon in double support; in single support, where a dynamic step
    /// balances on its zero-moment point (the COM swings between the feet), the ZMP's.
    pub com_margin_mm_min: f64,
    /// Per frame, that balance margin (m); not serialized.
    #[serde(skip)]
    pub com_margin_per_frame: Vec<f64>,
    /// Smallest signed distance of the cart-table zero-moment point inside the support
    /// polygon (see [`crate::zmp_margins`]); negative means the robot would tip.
    pub zmp_margin_mm_min: f64,
    /// Per frame, the ZMP margin (m); not serialized.
    #[serde(skip)]
    pub zmp_margin_per_frame: Vec<f64>,
    /// Frames with two link capsules closer than the minimum distance.
    pub self_collision_frames: usize,
    /// Smallest distance between two link capsules that are checked.
    pub link_distance_mm_min: f64,
    /// The two links that came closest (URDF names).
    pub closest_links: Option<(String, String)>,
}

/// Limb-direction error against the human after one stage of the solve.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StageError {
    /// `reachable` (per-frame IK inside the joint limits; legs: feet planted, COM over the
    /// feet, no amplitude reduction), `collision push` (arms pushed clear in the IK),
    /// `amplitude reduction` (upper-body speed/accel and lower-body reduction), `safety net`,
    /// `final` (arm push rounds and their safety net).
    pub stage: String,
    pub arms_deg_mean: f64,
    pub arms_deg_max: f64,
    pub legs_deg_mean: f64,
    pub legs_deg_max: f64,
}

/// What one joint's angle lost at each stage: RMS change over the clip (deg).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointBreakdown {
    pub joint: String,
    pub collision_push_deg: f64,
    pub amplitude_reduction_deg: f64,
    pub safety_net_deg: f64,
    pub arm_push_deg: f64,
    /// Frames where this joint was its chain's worst speed/accel offender in a reduction round.
    pub offending: usize,
}

/// Attenuated frames by what asked for the reduction (a frame can count under several).
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize)]
pub struct AttenuationCauses {
    /// Upper-body frames whose reduction a servo-speed bound asked for.
    pub speed: usize,
    /// Upper-body frames whose reduction an acceleration bound asked for.
    pub accel: usize,
    /// Upper-body frames whose reduction the torque budget (speed and acceleration
    /// together) asked for.
    pub torque: usize,
    /// Frames with lower-body reduction (reach, balance, ZMP, leg speed/accel, leg collision;
    /// see `lower_body_limits`).
    pub lower_body: usize,
    /// Frames with some reduction, all of it under 2 % (not counted as attenuated).
    pub negligible: usize,
}

/// Where tracking error and amplitude reduction come from.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct Breakdown {
    /// Error against the human after each stage.
    pub stages: Vec<StageError>,
    /// The final trajectory against the reachable target (limit-clamped IK; legs: the
    /// planted-feet solve without reduction), all limbs: what the speed, acceleration,
    /// balance and collision handling cost, without what the joint limits make impossible.
    pub vs_reachable_deg_mean: f64,
    pub vs_reachable_deg_max: f64,
    pub attenuated_by: AttenuationCauses,
    /// Mean amplitude factor of the upper-body chains past the start/end fade (1 = the
    /// fast part as the human moved it, 0 = only the slow posture); a chain's factor is
    /// its most reduced joint's.
    pub upper_amplitude_mean: f64,
    pub joints: Vec<JointBreakdown>,
}
