//! The retarget report and the checks behind it, computed from the finished trajectory
//! alone (forward kinematics from its base poses and angles), never from solver state.

use crate::collide::Collider;
use crate::geometry::{convex_hull, signed_distance};
use crate::human::HFrame;
use crate::robot::Robot;
use crate::solve::{RetargetOptions, Setup};
use crate::trajectory::Trajectory;
use nalgebra::{Isometry3, Point2, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};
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

/// What `dancebot retarget` prints. Speeds and accelerations are judged against the
/// allowed values (`speed_fraction` × no-load speed at the supply voltage, and
/// `accel_fraction` × the servo table's acceleration), so a ratio ≤ 1 is within limits.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RetargetReport {
    pub robot: String,
    pub source: String,
    pub frames: usize,
    pub fps: f64,
    pub duration_s: f64,
    /// (frame, joint) samples outside the soft limits.
    pub limit_violations: usize,
    /// (frame, joint) samples over the allowed speed.
    pub speed_violations: usize,
    /// (frame, joint) samples over the allowed acceleration.
    pub accel_violations: usize,
    pub max_speed_ratio: f64,
    pub max_accel_ratio: f64,
    /// Largest torque fraction |v|/v₀ + |a|/a_stall of any joint (see
    /// [`RetargetOptions::torque_budget`]); above 1 the servo saturates.
    pub max_torque_fraction: f64,
    /// Frames where some joint's torque fraction is above the budget.
    pub torque_frames: usize,
    /// Largest horizontal drift of a planted sole corner within one stance phase.
    pub foot_slip_mm_max: f64,
    /// Deepest point of any sole corner or link capsule below the ground.
    pub ground_penetration_mm_max: f64,
    /// Largest |height| of a planted sole corner (flat-on-the-ground check).
    pub stance_height_mm_max: f64,
    /// Smallest signed distance of the COM projection inside the support polygon.
    pub com_margin_min_m: f64,
    /// Smallest signed distance of the cart-table zero-moment point inside the support
    /// polygon (see [`zmp_margins`]); negative means the robot would tip.
    pub zmp_margin_min_m: f64,
    /// Frames with two link capsules closer than the minimum distance.
    pub self_collision_frames: usize,
    pub min_link_distance_m: f64,
    /// The two links that came closest (URDF names).
    pub closest_links: Option<(String, String)>,
    /// Angle between human and robot limb directions (torso frame), over all limbs.
    pub tracking_error_deg_mean: f64,
    pub tracking_error_deg_max: f64,
    /// Frames where any part's amplitude was reduced.
    pub attenuated_frames: usize,
    pub attenuated_spans: Vec<AttenuatedSpan>,
    /// Foot lifts found in the human contacts (after hysteresis) and kept on the robot.
    pub steps_detected: usize,
    pub steps_kept: usize,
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
    /// Where the tracking error and the attenuation come from.
    pub breakdown: Breakdown,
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

/// Physical figures of a trajectory on a robot.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CheckFigures {
    pub limit_violations: usize,
    pub speed_violations: usize,
    pub accel_violations: usize,
    pub max_speed_ratio: f64,
    pub max_accel_ratio: f64,
    pub max_torque_fraction: f64,
    pub torque_frames: usize,
    pub foot_slip_mm_max: f64,
    pub ground_penetration_mm_max: f64,
    pub stance_height_mm_max: f64,
    pub com_margin_min_m: f64,
    pub com_margin_per_frame: Vec<f64>,
    pub zmp_margin_min_m: f64,
    pub zmp_margin_per_frame: Vec<f64>,
    pub self_collision_frames: usize,
    pub min_link_distance_m: f64,
    /// The two links that came closest (URDF names).
    pub closest_links: Option<(String, String)>,
}

pub(crate) fn base_of(t: &Trajectory, i: usize) -> Isometry3<f64> {
    let p = t.base_position[i];
    let q = t.base_orientation[i];
    Isometry3::from_parts(
        Translation3::new(p[0], p[1], p[2]),
        UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3])),
    )
}

/// Checks a trajectory against the robot: limits, speeds, accelerations (bounds from
/// `o`), planted feet (slip, flatness), ground penetration, COM margin, self-collision.
/// The trajectory's joint columns must be the robot's joints in profile order.
pub fn check(t: &Trajectory, robot: &Robot, o: &RetargetOptions) -> CheckFigures {
    let m = &robot.model;
    let c = &robot.chains;
    let n = t.frames();
    let dt = 1.0 / t.fps;
    let nj = robot.joints.len();
    let vmax: Vec<f64> = robot
        .joints
        .iter()
        .map(|j| j.servo.speed_at(robot.supply_voltage_v) * o.speed_fraction)
        .collect();
    let amax: Vec<f64> = robot
        .joints
        .iter()
        .map(|j| j.servo.max_accel_rad_s2 * o.accel_fraction)
        .collect();
    let (mut lv, mut sv, mut av) = (0, 0, 0);
    let (mut sr, mut ar): (f64, f64) = (0.0, 0.0);
    let (v0, a0) = crate::solve::torque_model(robot);
    let (mut tmax, mut tframes): (f64, usize) = (0.0, 0);
    for i in 0..n {
        let mut over = false;
        for j in 0..nj.min(t.angles[i].len()) {
            let (l, u) = robot.joints[j].limits_rad;
            let x = t.angles[i][j];
            if x < l - 1e-9 || x > u + 1e-9 {
                lv += 1;
            }
            if i >= 1 {
                let r = (x - t.angles[i - 1][j]).abs() / dt / vmax[j];
                sr = sr.max(r);
                if r > 1.0 + 1e-6 {
                    sv += 1;
                }
            }
            if i >= 1 && i + 1 < n {
                let a = (t.angles[i + 1][j] - 2.0 * x + t.angles[i - 1][j]).abs() / (dt * dt);
                let r = a / amax[j];
                ar = ar.max(r);
                if r > 1.0 + 1e-6 {
                    av += 1;
                }
                let v = (t.angles[i + 1][j] - t.angles[i - 1][j]) / (2.0 * dt);
                let f = crate::filter::torque_fraction(v, a, v0[j], a0[j]);
                tmax = tmax.max(f);
                over |= o.torque_budget > 0.0 && f > o.torque_budget + 1e-6;
            }
        }
        tframes += over as usize;
    }
    let collider = {
        let mut o2 = o.clone();
        o2.self_collision = true;
        Setup::new(robot, &o2).ok().and_then(|s| s.collider)
    };
    let foot_links = [c.feet[0].link, c.feet[1].link];
    let mut slip: f64 = 0.0;
    let mut pen: f64 = 0.0;
    let mut flat: f64 = 0.0;
    let mut margins = Vec::with_capacity(n);
    let mut coll_frames = 0;
    let mut min_dist = f64::INFINITY;
    let mut closest = None;
    let mut anchor: [Option<[Point3<f64>; 4]>; 2] = [None, None];
    let mut coms = Vec::with_capacity(n);
    let mut hulls = Vec::with_capacity(n);
    for i in 0..n {
        let poses = m.fk(&base_of(t, i), &t.angles[i]);
        let corners = [
            c.feet[0].corners(&poses[c.feet[0].link]),
            c.feet[1].corners(&poses[c.feet[1].link]),
        ];
        let mut low = f64::INFINITY;
        for s in 0..2 {
            for p in &corners[s] {
                low = low.min(p.z);
            }
        }
        for (li, l) in m.links.iter().enumerate() {
            if foot_links.contains(&li) {
                continue;
            }
            for cap in &l.capsules {
                low = low
                    .min((poses[li] * cap.a).z - cap.radius)
                    .min((poses[li] * cap.b).z - cap.radius);
            }
        }
        pen = pen.max(-low * 1000.0);
        let mut pts = Vec::new();
        for s in 0..2 {
            if t.stance[i][s] {
                for p in &corners[s] {
                    flat = flat.max(p.z.abs() * 1000.0);
                    pts.push(Point2::new(p.x, p.y));
                }
                match &anchor[s] {
                    Some(a) => {
                        for (p, q) in corners[s].iter().zip(a) {
                            slip = slip
                                .max(((p.x - q.x).powi(2) + (p.y - q.y).powi(2)).sqrt() * 1000.0);
                        }
                    }
                    None => anchor[s] = Some(corners[s]),
                }
            } else {
                anchor[s] = None;
            }
        }
        let com = m.com(&poses);
        let hull = convex_hull(&pts);
        margins.push(signed_distance(&hull, &Point2::new(com.x, com.y)).max(-1.0));
        coms.push(com);
        hulls.push(hull);
        if let Some(col) = &collider {
            let (d, pair) = col.min_distance(&poses);
            if d < min_dist {
                min_dist = d;
                closest = pair.map(|(i, j)| {
                    (
                        m.links[col.caps[i].link].name.clone(),
                        m.links[col.caps[j].link].name.clone(),
                    )
                });
            }
            if d < o.min_link_distance_m - 1e-4 {
                coll_frames += 1;
            }
        }
    }
    let zmp = zmp_margins(&coms, &hulls, t.fps);
    CheckFigures {
        limit_violations: lv,
        speed_violations: sv,
        accel_violations: av,
        max_speed_ratio: sr,
        max_accel_ratio: ar,
        max_torque_fraction: tmax,
        torque_frames: tframes,
        foot_slip_mm_max: slip,
        ground_penetration_mm_max: pen.max(0.0),
        stance_height_mm_max: flat,
        com_margin_min_m: margins.iter().cloned().fold(f64::INFINITY, f64::min),
        com_margin_per_frame: margins,
        zmp_margin_min_m: zmp.iter().cloned().fold(f64::INFINITY, f64::min),
        zmp_margin_per_frame: zmp,
        self_collision_frames: coll_frames,
        min_link_distance_m: if min_dist.is_finite() { min_dist } else { 0.0 },
        closest_links: closest,
    }
}

/// Half-width (frames) of the central difference used for the COM acceleration: ±40 ms,
/// as the simulator's built-in check, so frame noise does not pass for dynamics.
pub(crate) fn zmp_half_width(fps: f64) -> usize {
    ((0.04 * fps).round() as usize).max(1)
}

/// Signed distance (m, positive inside, ≥ −1) of the cart-table zero-moment point
/// `zmp = com_xy − z/(g + a_z) · a_xy` inside each frame's support polygon; the COM
/// acceleration is a central difference over ±40 ms (zero on the first and last 40 ms).
/// The same model as `dancebot-sim`'s built-in check.
pub fn zmp_margins(com: &[Point3<f64>], support: &[Vec<Point2<f64>>], fps: f64) -> Vec<f64> {
    let n = com.len().min(support.len());
    let k = zmp_half_width(fps);
    let h = k as f64 / fps;
    (0..n)
        .map(|i| {
            let acc = if i >= k && i + k < n {
                (com[i + k].coords - 2.0 * com[i].coords + com[i - k].coords) / (h * h)
            } else {
                nalgebra::Vector3::zeros()
            };
            let zmp =
                Point2::new(com[i].x, com[i].y) - acc.xy() * (com[i].z / (9.81 + acc.z).max(0.1));
            signed_distance(&support[i], &zmp).max(-1.0)
        })
        .collect()
}

/// The robot's limb directions in its torso frame: upper arm, forearm (left, right), then
/// thigh, shank (left, right); `None` for a zero-length limb.
pub(crate) fn limb_dirs(robot: &Robot, q: &[f64]) -> [Option<Vector3<f64>>; 8] {
    let m = &robot.model;
    let c = &robot.chains;
    let poses = m.fk(&Isometry3::identity(), q);
    let jpos = |j: usize| poses[m.joints[j].child_link] * Point3::origin();
    let mut out = [None; 8];
    for s in 0..2 {
        let arm = &c.arms[s];
        let leg = &c.legs[s];
        let (sh, el, hand) = (
            jpos(arm.root_joint),
            jpos(arm.mid_joint),
            poses[arm.end_link] * Point3::origin(),
        );
        let (hip, knee, ankle) = (
            jpos(leg.hip_joint),
            jpos(leg.mid_joint),
            jpos(leg.end_joint),
        );
        for (k, (a, b)) in [(sh, el), (el, hand), (hip, knee), (knee, ankle)]
            .into_iter()
            .enumerate()
        {
            let d = b - a;
            if d.norm() > 1e-9 {
                out[(k / 2) * 4 + s * 2 + k % 2] = Some(d.normalize());
            }
        }
    }
    out
}

/// The human's limb directions in the same order as [`limb_dirs`].
pub(crate) fn human_dirs(h: &HFrame) -> [Option<Vector3<f64>>; 8] {
    [
        Some(h.arm[0][0]),
        Some(h.arm[0][1]),
        Some(h.arm[1][0]),
        Some(h.arm[1][1]),
        Some(h.leg[0][0]),
        Some(h.leg[0][1]),
        Some(h.leg[1][0]),
        Some(h.leg[1][1]),
    ]
}

fn angle_deg(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    a.dot(b).clamp(-1.0, 1.0).acos().to_degrees()
}

/// Mean and max angle (deg) between two sets of limb directions per frame, for the limbs
/// in `limbs` (indices into the [`limb_dirs`] order).
pub(crate) fn dir_error(
    a: &[[Option<Vector3<f64>>; 8]],
    b: &[[Option<Vector3<f64>>; 8]],
    limbs: std::ops::Range<usize>,
) -> (f64, f64) {
    let (mut sum, mut max, mut cnt) = (0.0, 0.0f64, 0usize);
    for (x, y) in a.iter().zip(b) {
        for k in limbs.clone() {
            if let (Some(u), Some(v)) = (x[k], y[k]) {
                let ang = angle_deg(&u, &v);
                sum += ang;
                max = max.max(ang);
                cnt += 1;
            }
        }
    }
    (if cnt > 0 { sum / cnt as f64 } else { 0.0 }, max)
}

/// Mean and max angle (deg) between human and robot limb directions in their torso frames
/// (upper arm, forearm, thigh, shank on both sides).
pub(crate) fn tracking_error(t: &Trajectory, robot: &Robot, h: &[HFrame]) -> (f64, f64) {
    let n = t.frames().min(h.len());
    let r: Vec<_> = (0..n).map(|i| limb_dirs(robot, &t.angles[i])).collect();
    let hd: Vec<_> = (0..n).map(|i| human_dirs(&h[i])).collect();
    dir_error(&r, &hd, 0..8)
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

/// Whether a collider exists for a robot (used by tests).
#[allow(dead_code)]
pub(crate) fn has_pairs(c: &Option<Collider>) -> bool {
    c.as_ref().map(|c| !c.pairs.is_empty()).unwrap_or(false)
}
