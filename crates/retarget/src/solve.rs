//! The whole-clip retargeting solve: human key segments → robot joint trajectory.
//!
//! Stages (each over the whole clip, so nothing is decided frame by frame in isolation):
//! 1. human features, resampled to the robot's rate through a Gaussian low-pass;
//! 2. the robot's contact plan (human contacts re-detected with hysteresis), step
//!    placements scaled by the leg-length ratio, swing paths, weight-shift targets with a
//!    rest over the stance foot either side of a lift (steps are opt-in,
//!    [`RetargetOptions::steps`]; by default both feet stay planted and the COM follows the
//!    human's sway, low-passed, scaled and kept well inside the feet, which is what an
//!    open-loop servo robot survives in MuJoCo);
//! 3. upper body: IK of the arm directions (warm-started forwards and backwards through
//!    the clip, per frame the better pass where switching makes no jump) and the head
//!    orientation, then local amplitude reduction per joint around a 0.3 s low-passed
//!    baseline (the posture stays, only the fast part shrinks) wherever servo speed,
//!    acceleration or the two together (the torque budget) would be exceeded;
//! 4. lower body: base pose from the human pelvis (scaled), the centre of mass moved over
//!    the support polygon by shifting the base, legs solved so planted soles stay flat and
//!    fixed; where a frame is infeasible (reach, balance, speed, acceleration, leg
//!    collisions) the lower-body amplitude is reduced around it and the pass repeats; a
//!    step that still cannot be made is cancelled (the foot stays planted);
//! 5. arms pushed out of self-collision, then the safety net that bounds every joint's
//!    position, speed and acceleration by construction.
//!
//! The report's `breakdown` says what each stage cost against the human (see
//! [`crate::Breakdown`]).

use crate::collide::Collider;
use crate::error::RetargetError;
use crate::filter::{attenuate_chain, dip, ratio_at, safety_net, Bounds};
use crate::geometry::{convex_hull, project_inside, signed_distance};
use crate::human;
use crate::ik::{self, ChainPath, Goal, Limits, MAX_DOF};
use crate::plan::{self, FootPose, PlanKnobs, StepKnobs, Swing};
use crate::report::{self, AttenuatedSpan, LowerBodyLimits, RetargetReport};
use crate::robot::Robot;
use crate::trajectory::{Provenance, Trajectory};
use dancebot_motion::SegmentView;
use nalgebra::{
    Isometry3, Point2, Point3, Rotation2, Translation3, UnitQuaternion, Vector2, Vector3,
};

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
    /// Fraction of the servo table's maximum acceleration that is allowed.
    pub accel_fraction: f64,
    /// Speed and acceleration together: the amplitude reduction keeps every joint's
    /// torque fraction |v|/v₀ + |a|/a_stall (v₀ the no-load speed at the supply voltage,
    /// a_stall twice the servo table's acceleration, the table's derivation for the XM430)
    /// at most this. Each bound alone allows 0.8 + 0.5: at full speed a position servo has
    /// little torque left to accelerate, and MuJoCo's servo model saturates there. 0 turns
    /// it off. A target of the reduction, not a guarantee of the safety net (which bounds
    /// speed and acceleration separately); the report gives the largest fraction reached.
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
    /// Copy the human's steps (single-support phases). Off by default: replayed open loop
    /// on position servos (MuJoCo with the servos' identified gains), the robot lags a
    /// weight shift by ~0.1 s, overshoots it, and in single support tips over the stance
    /// foot's edge or lets it creep (issue 7's clip runs: 11 of 12 fell, every fall in the
    /// first single-support phase). With both feet planted the robot follows the human's
    /// sway, squats and turns of the upper body. A player with balance feedback can turn
    /// this on.
    pub steps: bool,
    /// Shortest foot lift the robot copies (s); shorter ones keep the foot planted.
    pub min_swing_s: f64,
    /// Shortest touch between two lifts of the same foot (s).
    pub min_stance_s: f64,
    /// Time to shift the weight onto the stance foot before a lift and back after (s).
    pub weight_shift_s: f64,
    /// Time the COM rests over the stance foot before a lift and after a touch-down (s).
    pub dwell_s: f64,
    /// The COM target following the human's sway keeps this far inside the support
    /// polygon (m); the hard limit is `com_margin_m`.
    pub sway_margin_m: f64,
    /// Low-pass on the sway the COM follows (Gaussian σ, s).
    pub sway_smoothing_s: f64,
    /// Fraction of the human's (leg-scaled) sway the COM follows.
    pub sway_gain: f64,
    /// Beat times (s) to mark in the trajectory.
    pub beats_s: Vec<f64>,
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
            steps: false,
            min_swing_s: 0.25,
            min_stance_s: 0.2,
            weight_shift_s: 1.0,
            dwell_s: 0.3,
            sway_margin_m: 0.035,
            sway_smoothing_s: 0.2,
            sway_gain: 0.75,
            beats_s: Vec::new(),
            source: String::new(),
        }
    }
}

impl RetargetOptions {
    fn validate(&self) -> Result<(), RetargetError> {
        let check = |name: &str, v: f64, lo: f64, hi: f64| {
            if v.is_finite() && v >= lo && v <= hi {
                Ok(())
            } else {
                Err(RetargetError::Option {
                    option: name.into(),
                    problem: format!("{v} is outside [{lo}, {hi}]"),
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
        check("sway_margin_m", self.sway_margin_m, 0.0, 0.1)?;
        check("sway_smoothing_s", self.sway_smoothing_s, 0.0, 1.0)?;
        check("sway_gain", self.sway_gain, 0.0, 1.0)?;
        if let Some(b) = self.beats_s.iter().find(|b| !b.is_finite() || **b < 0.0) {
            return Err(RetargetError::Option {
                option: "beats_s".into(),
                problem: format!("{b} is not a time"),
            });
        }
        Ok(())
    }
}

/// Everything about the robot the solve needs, derived once.
pub(crate) struct Setup<'r> {
    pub robot: &'r Robot,
    pub legs: [ChainPath; 2],
    pub arms: [ChainPath; 2],
    pub head: Option<(ChainPath, usize)>,
    pub foot_at: [usize; 2],
    pub elbow_at: [usize; 2],
    pub hand_at: [usize; 2],
    pub lo: Vec<f64>,
    pub hi: Vec<f64>,
    pub vmax: Vec<f64>,
    pub amax: Vec<f64>,
    pub v_noload: Vec<f64>,
    pub a_stall: Vec<f64>,
    pub torque_budget: f64,
    pub dt: f64,
    pub sole_to_link: [Isometry3<f64>; 2],
    pub nominal_feet: [FootPose; 2],
    pub z_straight: f64,
    pub z_nominal: f64,
    pub hip0: [Point3<f64>; 2],
    pub ankle_in_foot: [Point3<f64>; 2],
    pub reach: [f64; 2],
    pub has_yaw: bool,
    pub shoulder0: [Point3<f64>; 2],
    pub upper_len: [f64; 2],
    pub fore_len: [f64; 2],
    pub head_rot0: UnitQuaternion<f64>,
    pub collider: Option<Collider>,
    pub leg_links: Vec<bool>,
    pub arm_links: [Vec<bool>; 2],
    pub q_nominal: Vec<f64>,
    pub min_distance: f64,
}

impl<'r> Setup<'r> {
    pub fn new(robot: &'r Robot, o: &RetargetOptions) -> Result<Setup<'r>, RetargetError> {
        let m = &robot.model;
        let c = &robot.chains;
        let too_long = |p: &ChainPath, what: &str| {
            if p.joints.len() > 16 || p.dofs.len() > MAX_DOF {
                Err(RetargetError::field(&robot.profile_path, "links", format!("{what} chain has {} joints ({} movable); at most 16 (8 movable) are supported", p.joints.len(), p.dofs.len())))
            } else {
                Ok(())
            }
        };
        let legs = [
            ChainPath::to_link(m, c.legs[0].end_link),
            ChainPath::to_link(m, c.legs[1].end_link),
        ];
        let arms = [
            ChainPath::to_link(m, c.arms[0].end_link),
            ChainPath::to_link(m, c.arms[1].end_link),
        ];
        for p in legs.iter().chain(arms.iter()) {
            too_long(p, "limb")?;
        }
        let at =
            |p: &ChainPath, link: usize| p.index_of_link(m, link).unwrap_or(p.joints.len() - 1);
        let foot_at = [
            at(&legs[0], c.legs[0].end_link),
            at(&legs[1], c.legs[1].end_link),
        ];
        let hand_at = [
            at(&arms[0], c.arms[0].end_link),
            at(&arms[1], c.arms[1].end_link),
        ];
        let elbow_at = [0, 1].map(|s| {
            arms[s]
                .joints
                .iter()
                .position(|&j| j == c.arms[s].mid_joint)
                .unwrap_or(0)
        });
        let head = match &c.head {
            Some((dofs, link)) if !dofs.is_empty() => {
                let p = ChainPath::to_link(m, *link);
                too_long(&p, "head")?;
                let a = at(&p, *link);
                Some((p, a))
            }
            _ => None,
        };
        let n = robot.joints.len();
        let mut lo = vec![0.0; n];
        let mut hi = vec![0.0; n];
        let mut vmax = vec![0.0; n];
        let mut amax = vec![0.0; n];
        let (v_noload, a_stall) = torque_model(robot);
        for (i, j) in robot.joints.iter().enumerate() {
            let (l, u) = j.limits_rad;
            let mg = o.limit_margin_rad.min((u - l) / 4.0);
            lo[i] = l + mg;
            hi[i] = u - mg;
            vmax[i] = j.servo.speed_at(robot.supply_voltage_v) * o.speed_fraction;
            amax[i] = j.servo.max_accel_rad_s2 * o.accel_fraction;
        }
        let q0 = vec![0.0; n];
        let poses0 = m.fk(&Isometry3::identity(), &q0);
        let sole_to_link = [0, 1].map(|s| c.feet[s].link_from_sole.inverse());
        let sole0 = [0, 1].map(|s| poses0[c.feet[s].link] * c.feet[s].link_from_sole);
        let z_straight = -(sole0[0].translation.z + sole0[1].translation.z) / 2.0;
        let leg_len = robot.proportions.leg_length_m;
        let z_nominal = z_straight - o.crouch * leg_len;
        let nominal_feet = [0, 1].map(|s| FootPose {
            xy: Point2::new(sole0[s].translation.x, sole0[s].translation.y),
            z: 0.0,
            yaw: 0.0,
        });
        let hip0 = [c.legs[0].hip0, c.legs[1].hip0];
        let ankle_in_foot = [0, 1].map(|s| poses0[c.legs[s].end_link].inverse() * c.legs[s].end0);
        let reach = [0, 1].map(|s| 0.97 * (c.legs[s].end0 - c.legs[s].hip0).norm());
        let has_yaw = legs.iter().all(|p| {
            p.joints.iter().any(|&j| {
                let jj = &m.joints[j];
                jj.axis
                    .map(|a| (poses0[jj.child_link].rotation * a.into_inner()).z.abs() > 0.9)
                    .unwrap_or(false)
            })
        });
        let shoulder0 = [c.arms[0].root0, c.arms[1].root0];
        let hand0 = [0, 1].map(|s| poses0[c.arms[s].end_link] * Point3::origin());
        let upper_len = [0, 1].map(|s| (c.arms[s].mid0 - c.arms[s].root0).norm());
        let fore_len = [0, 1].map(|s| (hand0[s] - c.arms[s].mid0).norm());
        let head_rot0 = head
            .as_ref()
            .map(|(p, a)| ik::frame_at(m, p, &q0, *a).rotation)
            .unwrap_or_default();
        let mut leg_links = vec![false; m.links.len()];
        for p in &legs {
            for &j in &p.joints {
                leg_links[m.joints[j].child_link] = true;
            }
        }
        let mut arm_links = [vec![false; m.links.len()], vec![false; m.links.len()]];
        for (s, p) in arms.iter().enumerate() {
            for &j in &p.joints {
                arm_links[s][m.joints[j].child_link] = true;
            }
        }
        let mut setup = Setup {
            robot,
            legs,
            arms,
            head,
            foot_at,
            elbow_at,
            hand_at,
            lo,
            hi,
            vmax,
            amax,
            v_noload,
            a_stall,
            torque_budget: o.torque_budget,
            dt: 1.0 / o.fps,
            sole_to_link,
            nominal_feet,
            z_straight,
            z_nominal,
            hip0,
            ankle_in_foot,
            reach,
            has_yaw,
            shoulder0,
            upper_len,
            fore_len,
            head_rot0,
            collider: None,
            leg_links,
            arm_links,
            q_nominal: vec![0.0; n],
            min_distance: o.min_link_distance_m,
        };
        // Nominal stance: rest pose as the seed, then the legs solved for the crouched base.
        let mut q = robot.rest_pose.clone();
        for (i, v) in q.iter_mut().enumerate() {
            *v = v.clamp(setup.lo[i], setup.hi[i]);
        }
        let base = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, z_nominal),
            UnitQuaternion::identity(),
        );
        for s in 0..2 {
            setup.solve_leg(s, &base, &nominal_feet[s], &mut q, 200);
        }
        setup.q_nominal = q;
        if o.self_collision {
            let pn = m.fk(&base, &setup.q_nominal);
            let p0 = m.fk(&Isometry3::identity(), &q0);
            setup.collider = Some(Collider::new(m, &[&p0, &pn], o.min_link_distance_m));
        }
        Ok(setup)
    }

    pub fn foot_link_pose(&self, s: usize, f: &FootPose) -> Isometry3<f64> {
        let sole = Isometry3::from_parts(
            Translation3::new(f.xy.x, f.xy.y, f.z),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), f.yaw),
        );
        sole * self.sole_to_link[s]
    }

    pub fn solve_leg(
        &self,
        s: usize,
        base: &Isometry3<f64>,
        f: &FootPose,
        q: &mut [f64],
        iters: usize,
    ) -> ik::Residual {
        let t = base.inverse() * self.foot_link_pose(s, f);
        let goal = Goal::Pose {
            at: self.foot_at[s],
            offset: Vector3::zeros(),
            pos: Point3::from(t.translation.vector),
            rot: t.rotation,
            rot_scale_m: 0.05,
        };
        ik::solve(
            &self.robot.model,
            &self.legs[s],
            &goal,
            q,
            &Limits {
                lo: &self.lo,
                hi: &self.hi,
                active_set: false,
            },
            iters,
        )
    }

    fn bounds(&self) -> Bounds<'_> {
        Bounds {
            lo: &self.lo,
            hi: &self.hi,
            vmax: &self.vmax,
            amax: &self.amax,
            dt: self.dt,
            v_noload: &self.v_noload,
            a_stall: &self.a_stall,
            torque_budget: self.torque_budget,
        }
    }
}

/// Per joint: the no-load speed at the supply voltage and the acceleration that takes the
/// whole stall torque (twice the servo table's acceleration: the table derives the XM430's
/// from stall torque over rotor inertia, halved), for [`crate::filter::torque_fraction`].
pub(crate) fn torque_model(robot: &Robot) -> (Vec<f64>, Vec<f64>) {
    robot
        .joints
        .iter()
        .map(|j| {
            (
                j.servo.speed_at(robot.supply_voltage_v),
                2.0 * j.servo.max_accel_rad_s2,
            )
        })
        .unzip()
}

/// Support polygon of the planned stance feet.
fn support_polygon(setup: &Setup, feet: &[FootPose; 2], stance: [bool; 2]) -> Vec<Point2<f64>> {
    let mut pts = Vec::with_capacity(8);
    for s in 0..2 {
        if !stance[s] {
            continue;
        }
        let sole = &setup.robot.chains.feet[s];
        let r = Rotation2::new(feet[s].yaw);
        for (a, b) in [(1.0, 1.0), (1.0, -1.0), (-1.0, -1.0), (-1.0, 1.0)] {
            pts.push(feet[s].xy + r * Vector2::new(a * sole.half_length, b * sole.half_width));
        }
    }
    convex_hull(&pts)
}

fn rz(a: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), a)
}

/// Robot base orientation: the human torso relative to the human's feet heading, scaled
/// by `alpha`, tilt clamped, placed on the robot's feet heading.
fn base_rotation(
    torso: &UnitQuaternion<f64>,
    psi_h: f64,
    psi_r: f64,
    alpha: f64,
    has_yaw: bool,
) -> UnitQuaternion<f64> {
    let rel = rz(-psi_h) * torso;
    let z = rel * Vector3::z();
    let tilt = UnitQuaternion::rotation_between(&Vector3::z(), &z).unwrap_or_default();
    let yaw_part = tilt.inverse() * rel;
    let yaw = yaw_part.scaled_axis().z;
    let mut sa = tilt.scaled_axis() * alpha;
    let ang = sa.norm();
    if ang > 0.2 {
        sa *= 0.2 / ang;
    }
    let yaw = if has_yaw {
        (yaw * alpha).clamp(-0.4, 0.4)
    } else {
        0.0
    };
    rz(psi_r) * UnitQuaternion::from_scaled_axis(sa) * rz(yaw)
}

fn unit2(a: f64) -> Vector2<f64> {
    Vector2::new(a.cos(), a.sin())
}

/// The result of [`retarget`].
#[derive(Debug, Clone)]
pub struct Retargeted {
    pub trajectory: Trajectory,
    pub report: RetargetReport,
}

/// Retargets a human clip to `robot`. Errors on unusable input (NaN, < 2 frames, bad
/// frame rate) or options; otherwise always returns a trajectory inside the joint limits,
/// speeds and accelerations, with the report saying where amplitude was reduced.
pub fn retarget(
    view: &SegmentView,
    robot: &Robot,
    o: &RetargetOptions,
) -> Result<Retargeted, RetargetError> {
    let what = if o.source.is_empty() {
        "motion".to_string()
    } else {
        o.source.clone()
    };
    o.validate()?;
    human::validate(view, &what)?;
    let setup = Setup::new(robot, o)?;
    let hm = human::measure(view);
    let h = human::resample(view, o.fps, o.smoothing_s);
    let n = h.len();
    let fps = o.fps;
    let nj = robot.joints.len();
    let leg_scale = robot.proportions.leg_length_m / hm.leg_length;
    let frames = |s: f64| (s * fps).round() as usize;
    let b = setup.bounds();
    let headroom = 0.97;

    // ---- upper body: raw IK, then amplitude reduction per chain -------------------------
    let mut raw = vec![setup.q_nominal.clone(); n];
    // The same IK before the collision push: the reachable target the report compares with.
    let mut reach_q = vec![setup.q_nominal.clone(); n];
    let lim = Limits {
        lo: &setup.lo,
        hi: &setup.hi,
        active_set: true,
    };
    // Arms: warm-started IK forwards through the clip and again backwards, then per arm
    // the cheaper of the two at every frame, switching only where both agree (a greedy
    // warm start stays on whatever branch the past left it on; the backward pass comes
    // from the other side).
    let arm_goal = |t: usize, s: usize| {
        let e = setup.shoulder0[s] + h[t].arm[s][0] * setup.upper_len[s];
        let w = e + h[t].arm[s][1] * setup.fore_len[s];
        Goal::Points {
            a: (setup.elbow_at[s], e),
            b: (setup.hand_at[s], w),
        }
    };
    let mut passes: [Vec<(Vec<f64>, [f64; 2])>; 2] = [Vec::new(), Vec::new()];
    for (k, pass) in passes.iter_mut().enumerate() {
        let mut q = setup.q_nominal.clone();
        let order: Vec<usize> = if k == 0 {
            (0..n).collect()
        } else {
            (0..n).rev().collect()
        };
        let mut rows = vec![(Vec::new(), [0.0; 2]); n];
        for (i, &t) in order.iter().enumerate() {
            let mut r = [0.0; 2];
            for s in 0..2 {
                let iters = if i == 0 { 60 } else { 12 };
                let goal = arm_goal(t, s);
                r[s] = solve_arm(&setup, s, &goal, &mut q, &lim, iters, i == 0).pos_m;
                // Once more with the hand target taken from where the elbow actually got to
                // (its direction from there as the human's forearm): an upper arm the
                // robot cannot point exactly then does not also bend the forearm off its
                // direction, which is what the tracking is judged on. (Measured: arms'
                // reachable error on the op3 demo 23.4 -> 20.9 deg.)
                let el = ik::frame_at(&robot.model, &setup.arms[s], &q, setup.elbow_at[s])
                    * Point3::origin();
                if let Goal::Points { a, .. } = goal {
                    let goal = Goal::Points {
                        a,
                        b: (setup.hand_at[s], el + h[t].arm[s][1] * setup.fore_len[s]),
                    };
                    r[s] = ik::solve(&robot.model, &setup.arms[s], &goal, &mut q, &lim, 8).pos_m;
                }
            }
            rows[t] = (q.clone(), r);
        }
        *pass = rows;
    }
    let mut q = setup.q_nominal.clone();
    for s in 0..2 {
        let pick = pick_passes(&passes, s, &setup.arms[s].dofs);
        for t in 0..n {
            for &d in &setup.arms[s].dofs {
                reach_q[t][d] = passes[pick[t]][t].0[d];
            }
        }
    }
    for t in 0..n {
        for s in 0..2 {
            for &d in &setup.arms[s].dofs {
                q[d] = reach_q[t][d];
            }
        }
        if let Some((p, at)) = &setup.head {
            let goal = Goal::Orientation {
                at: *at,
                rot: h[t].head_in_torso * setup.head_rot0,
            };
            ik::solve(
                &robot.model,
                p,
                &goal,
                &mut q,
                &lim,
                if t == 0 { 60 } else { 10 },
            );
        }
        reach_q[t].copy_from_slice(&q);
        push_arms_clear(&setup, &Isometry3::identity(), &mut q, 0.006);
        raw[t].copy_from_slice(&q);
    }
    let mut out = raw.clone();
    let mut upper_alpha: Vec<(String, Vec<f64>)> = Vec::new();
    let mut chains_upper: Vec<(String, Vec<usize>)> = vec![
        ("left arm".into(), setup.arms[0].dofs.clone()),
        ("right arm".into(), setup.arms[1].dofs.clone()),
    ];
    if let Some((p, _)) = &setup.head {
        chains_upper.push(("head".into(), p.dofs.clone()));
    }
    // Every part fades in from the nominal pose over the first half second and back out
    // over the last: the robot starts and ends at rest.
    let fade = frames(0.5).max(1);
    let ramp: Vec<f64> = (0..n)
        .map(|t| {
            let e = t.min(n - 1 - t) as f64 / fade as f64;
            if e >= 1.0 {
                1.0
            } else {
                0.5 - 0.5 * (std::f64::consts::PI * e).cos()
            }
        })
        .collect();
    let mut dip_log = crate::filter::DipLog::new(n, nj);
    // Each joint gets its own amplitude factor: only the joints that would break a bound
    // lose amplitude, and only their fast part (around a baseline low-passed at 0.3 s, so
    // the posture stays). A chain's reported amplitude is its lowest joint's. (Measured on
    // the real clips: 0.1-0.4 deg less mean tracking error than one factor per chain.)
    for (name, dofs) in &chains_upper {
        let mut chain_alpha = vec![f64::INFINITY; n];
        for &d in dofs {
            let a = attenuate_chain(
                &raw,
                &mut out,
                &[d],
                &b,
                0.3 * fps,
                frames(0.25).max(2),
                headroom,
                &ramp,
                &mut dip_log,
            );
            for t in 0..n {
                chain_alpha[t] = chain_alpha[t].min(a[t]);
            }
        }
        if dofs.is_empty() {
            chain_alpha = ramp.clone();
        }
        upper_alpha.push((name.clone(), chain_alpha));
    }

    // ---- lower body ------------------------------------------------------------------------
    let knobs = PlanKnobs {
        min_swing: frames(o.min_swing_s).max(1),
        min_stance: frames(o.min_stance_s),
        lead: frames(o.weight_shift_s + o.dwell_s).max(1),
        lag: frames(o.weight_shift_s + o.dwell_s).max(1),
        dwell: frames(o.dwell_s),
    };
    let mut swings: Vec<Swing> = plan::detect_swings(&h, &knobs);
    let detected_steps = swings.len();
    if !o.steps {
        swings.clear();
    }
    let psi_h: Vec<f64> = {
        let c: Vec<f64> = h
            .iter()
            .map(|f| (unit2(f.foot_yaw[0]) + unit2(f.foot_yaw[1])).x)
            .collect();
        let s: Vec<f64> = h
            .iter()
            .map(|f| (unit2(f.foot_yaw[0]) + unit2(f.foot_yaw[1])).y)
            .collect();
        let (c, s) = (plan::smooth(&c, 0.3 * fps), plan::smooth(&s, 0.3 * fps));
        c.iter().zip(&s).map(|(c, s)| s.atan2(*c)).collect()
    };
    let pelvis_h: Vec<f64> = plan::smooth(
        &h.iter()
            .map(|f| f.pelvis.z - hm.ground_z)
            .collect::<Vec<_>>(),
        0.05 * fps,
    );
    let mut req_lower = ramp.clone();
    let mut alpha = crate::filter::smooth_alpha(&req_lower, frames(0.3).max(2));
    let win = frames(0.3).max(2);
    let mut legs_q = vec![setup.q_nominal.clone(); n];
    let mut bases = vec![Isometry3::identity(); n];
    let mut plan_out = None;
    let mut leg_res = vec![ik::Residual::default(); n];
    let mut offsets = vec![Vector2::zeros(); n];
    let mut first_reasons = LowerBodyLimits::default();
    let mut legs_reach = legs_q.clone();
    let mut passes = 0;
    for iter in 0..24 {
        let p = plan::build(
            &h,
            &swings,
            &StepKnobs {
                nominal: setup.nominal_feet,
                leg_scale,
                robot_leg: robot.proportions.leg_length_m,
                human_hip_width: hm.hip_width,
                human_ankle_height: hm.ankle_height,
                human_ground: hm.ground_z,
                has_yaw: setup.has_yaw,
                alpha: &alpha,
                smooth_sigma_frames: (0.06 * fps).max(1.0),
                lead: knobs.lead,
                lag: knobs.lag,
                dwell: knobs.dwell,
            },
        );
        // Targets for every frame first, so base height can be smoothed over the clip.
        let mut rots = Vec::with_capacity(n);
        let mut polys = Vec::with_capacity(n);
        let mut targets = Vec::with_capacity(n);
        let mut xys = Vec::with_capacity(n);
        let mut zs = Vec::with_capacity(n);
        // The human's sway, low-passed below the robot's own sway resonance: a servo-held
        // robot is compliant (MuJoCo with the identified gains lags the plan by ~0.1 s
        // and overshoots it), so faster sway only rocks it off its feet.
        let mut sway_x = Vec::with_capacity(n);
        let mut sway_y = Vec::with_capacity(n);
        for t in 0..n {
            let sway_h = Rotation2::new(-psi_h[t]) * (h[t].pelvis.xy() - p.human_support[t]);
            let mut sway = Rotation2::new(p.heading[t]) * sway_h * leg_scale;
            let cap = 0.5 * robot.proportions.leg_length_m;
            if sway.norm() > cap {
                sway *= cap / sway.norm();
            }
            let sway = sway * (o.sway_gain * alpha[t] * p.sway_weight[t]);
            sway_x.push(sway.x);
            sway_y.push(sway.y);
        }
        let sigma = (o.sway_smoothing_s * fps).max(0.5);
        let (sway_x, sway_y) = (plan::smooth(&sway_x, sigma), plan::smooth(&sway_y, sigma));
        for t in 0..n {
            let a = alpha[t];
            let rot = base_rotation(&h[t].torso, psi_h[t], p.heading[t], a, setup.has_yaw);
            let poly = support_polygon(&setup, &p.feet[t], p.stance[t]);
            let sway = Vector2::new(sway_x[t], sway_y[t]);
            // The target keeps well inside the feet (`sway_margin_m`), the hard COM margin
            // is what the check enforces.
            let margin = o.sway_margin_m.max(o.com_margin_m + 0.003);
            let com_target = project_inside(&poly, &(p.support[t] + sway), margin);
            rots.push(rot);
            polys.push(poly);
            targets.push(com_target);
        }
        // Projection leaves kinks where the target slides along the margin: smooth them out
        // (a short window), then put the target back inside the hard margin.
        let tx = plan::smooth(
            &targets.iter().map(|p| p.x).collect::<Vec<_>>(),
            sigma / 2.0,
        );
        let ty = plan::smooth(
            &targets.iter().map(|p| p.y).collect::<Vec<_>>(),
            sigma / 2.0,
        );
        for t in 0..n {
            targets[t] = project_inside(
                &polys[t],
                &Point2::new(tx[t], ty[t]),
                o.com_margin_m + 0.003,
            );
        }
        for t in 0..n {
            let a = alpha[t];
            let rot = rots[t];
            let drop = (hm.stand_pelvis_height - pelvis_h[t]).max(0.0) * leg_scale;
            let mut z = (setup.z_nominal - a * drop)
                .max(setup.z_straight - 0.35 * robot.proportions.leg_length_m);
            let xy = targets[t].coords + offsets[t];
            // Keep both legs within reach: cap the base height over each foot's ankle.
            for s in 0..2 {
                let foot = setup.foot_link_pose(s, &p.feet[t][s]);
                let ankle = foot * setup.ankle_in_foot[s];
                let hip = rot * setup.hip0[s];
                let d = Vector2::new(xy.x + hip.x - ankle.x, xy.y + hip.y - ankle.y).norm();
                z = z.min(ankle.z - hip.z + (setup.reach[s].powi(2) - d * d).max(0.0).sqrt());
            }
            xys.push(xy);
            zs.push(z);
        }
        // Erode then smooth: the result never exceeds any frame's cap, and is smooth.
        let zs = plan::smooth(
            &plan::sliding_min(&zs, frames(0.15).max(1)),
            (0.05 * fps).max(0.5),
        );
        let mut q = out[0].clone();
        for (i, v) in setup.q_nominal.iter().enumerate() {
            if setup.legs[0].dofs.contains(&i) || setup.legs[1].dofs.contains(&i) {
                q[i] = *v;
            }
        }
        let mut bad = vec![false; n];
        let mut reasons = LowerBodyLimits::default();
        let mut actual = vec![Vector2::zeros(); n];
        let mut coms = Vec::with_capacity(n);
        for t in 0..n {
            for i in 0..nj {
                if !(setup.legs[0].dofs.contains(&i) || setup.legs[1].dofs.contains(&i)) {
                    q[i] = out[t][i];
                }
            }
            let base = Isometry3::from_parts(Translation3::new(xys[t].x, xys[t].y, zs[t]), rots[t]);
            let mut res = [ik::Residual::default(); 2];
            for s in 0..2 {
                res[s] = setup.solve_leg(
                    s,
                    &base,
                    &p.feet[t][s],
                    &mut q,
                    if t == 0 { 80 } else { 20 },
                );
            }
            let poses = robot.model.fk(&base, &q);
            let com = robot.model.com(&poses);
            actual[t] = base.translation.vector.xy() - com.xy().coords;
            coms.push(com);
            let margin = signed_distance(&polys[t], &com.xy());
            leg_res[t] = ik::Residual {
                pos_m: res[0].pos_m.max(res[1].pos_m),
                rot_rad: res[0].rot_rad.max(res[1].rot_rad),
            };
            if leg_res[t].pos_m > 1e-3 || leg_res[t].rot_rad > 0.02 {
                bad[t] = true;
                reasons.reach += 1;
            }
            if margin < o.com_margin_m - 5e-4 {
                bad[t] = true;
                reasons.balance += 1;
            }
            if let Some(c) = &setup.collider {
                let at = c.at(&poses);
                for &(i, j) in &c.pairs {
                    let (li, lj) = (c.caps[i].link, c.caps[j].link);
                    // A leg against the other leg or the torso/head (arms move out of the
                    // way later, so arm pairs are theirs to fix).
                    let arm = |l: usize| setup.arm_links[0][l] || setup.arm_links[1][l];
                    if (setup.leg_links[li] || setup.leg_links[lj])
                        && !arm(li)
                        && !arm(lj)
                        && at.distance_below(i, j, o.min_link_distance_m).is_some()
                    {
                        bad[t] = true;
                        reasons.leg_collision += 1;
                    }
                }
            }
            let _ = &targets;
            legs_q[t].copy_from_slice(&q);
            bases[t] = base;
        }
        // Dynamic balance: the COM's acceleration moves the zero-moment point; where it
        // leaves the (planned) support polygon the amplitude comes down there.
        for (t, z) in report::zmp_margins(&coms, &polys, fps).iter().enumerate() {
            if *z < o.zmp_margin_m {
                bad[t] = true;
                reasons.zmp += 1;
            }
        }
        // The COM sits `offset` from the base; follow its slow part next pass.
        offsets = smooth_vec2(&actual, (0.06 * fps).max(0.5));
        let leg_dofs: Vec<usize> = setup.legs[0]
            .dofs
            .iter()
            .chain(&setup.legs[1].dofs)
            .copied()
            .collect();
        for t in 0..n {
            if ratio_at(&legs_q, &leg_dofs, &b, t) > headroom {
                bad[t] = true;
                bad[t.saturating_sub(1)] = true;
                reasons.speed_accel += 1;
            }
        }
        plan_out = Some(p);
        if iter == 1 {
            first_reasons = reasons;
            legs_reach = legs_q.clone();
        }
        passes = iter + 1;
        if !bad.iter().any(|&x| x) && iter >= 1 {
            break;
        }
        if iter == 0 {
            // The first pass only measures where the COM sits relative to the base.
            continue;
        }
        let snapshot = alpha.clone();
        let mut cancel = Vec::new();
        for t in (0..n).filter(|&t| bad[t]) {
            if snapshot[t] < 0.05 {
                if let Some(k) = swings
                    .iter()
                    .position(|s| t + knobs.lead >= s.start && t <= s.end + knobs.lag)
                {
                    cancel.push(k);
                }
            }
            // Late passes go straight to the nominal pose and drop nearby steps, so the
            // loop always ends feasible.
            let late = iter >= 6;
            let to = if late { 0.0 } else { snapshot[t] * 0.55 };
            if late {
                let reach = knobs.lead + win;
                let mut hit = false;
                for (k, s) in swings.iter().enumerate() {
                    if t + reach >= s.start && t <= s.end + reach {
                        cancel.push(k);
                        hit = true;
                    }
                }
                // Far from any step, the stance itself (where the last step put the foot)
                // is the problem: undo that step.
                if !hit {
                    if let Some(k) = swings.iter().rposition(|s| s.end < t) {
                        cancel.push(k);
                    }
                }
            }
            dip(
                &mut req_lower,
                t,
                if to < 0.05 { 0.0 } else { to },
                if late { 2 * win } else { win },
            );
        }
        alpha = crate::filter::smooth_alpha(&req_lower, win);
        cancel.sort();
        cancel.dedup();
        for k in cancel.into_iter().rev() {
            swings.remove(k);
        }
    }
    let p = plan_out.expect("at least one pass ran");

    // ---- assemble, push arms clear of the legs, safety net --------------------------------
    let mut qs: Vec<Vec<f64>> = (0..n)
        .map(|t| {
            let mut row = out[t].clone();
            for s in 0..2 {
                for &d in &setup.legs[s].dofs {
                    row[d] = legs_q[t][d];
                }
            }
            row
        })
        .collect();
    // Pushing arms clear frame by frame makes them jerk, and the safety net then pulls them
    // back into contact. So each round pushes every frame, spreads each arm joint's push
    // over its neighbourhood (the largest push within ±0.12 s, then a Gaussian of half
    // that, which keeps the peak), adds it, and lets the net bound the result; rounds
    // repeat while any frame is still too close, each asking 1 mm more clearance (the net
    // takes back part of a push where the arm is already at its speed limit).
    let arm_dofs: Vec<usize> = setup.arms[0]
        .dofs
        .iter()
        .chain(&setup.arms[1].dofs)
        .copied()
        .collect();
    let spread = frames(0.12).max(1);
    let assembled = qs.clone();
    let mut net_frames = safety_net(&mut qs, &b);
    let netted = qs.clone();
    // The best result so far (fewest frames too close), kept in case a later round only
    // makes it worse.
    let mut best = (close_frames(&setup, &qs), qs.clone(), net_frames);
    for round in 0..16 {
        if best.0 == 0 {
            break;
        }
        let mut pushed = qs.clone();
        for row in pushed.iter_mut() {
            push_arms_clear(
                &setup,
                &Isometry3::identity(),
                row,
                0.006 + 0.001 * round as f64,
            );
        }
        let mut moved = false;
        for &d in &arm_dofs {
            let delta: Vec<f64> = (0..n).map(|t| pushed[t][d] - qs[t][d]).collect();
            if delta.iter().all(|v| v.abs() < 1e-6) {
                continue;
            }
            moved = true;
            let widest: Vec<f64> = (0..n)
                .map(|t| {
                    delta[t.saturating_sub(spread)..(t + spread + 1).min(n)]
                        .iter()
                        .cloned()
                        .fold(0.0, |a: f64, v| if v.abs() > a.abs() { v } else { a })
                })
                .collect();
            let smooth = plan::smooth(&widest, spread as f64 / 2.0);
            for t in 0..n {
                qs[t][d] = (qs[t][d] + smooth[t]).clamp(setup.lo[d], setup.hi[d]);
            }
        }
        net_frames = safety_net(&mut qs, &b);
        let close = close_frames(&setup, &qs);
        if close < best.0 {
            best = (close, qs.clone(), net_frames);
        }
        if !moved {
            break;
        }
    }
    let (_, best_qs, best_net) = best;
    qs = best_qs;
    net_frames = best_net;

    let beats: Vec<usize> = {
        let mut v: Vec<usize> = o
            .beats_s
            .iter()
            .map(|&s| (s * fps).round() as usize)
            .filter(|&f| f < n)
            .collect();
        v.sort();
        v.dedup();
        v
    };
    let mut spans = Vec::new();
    for (name, a) in upper_alpha
        .iter()
        .chain(std::iter::once(&("lower body".to_string(), alpha.clone())))
    {
        spans.extend(spans_of(name, a, &ramp, fps));
    }
    // Reduction of the fast component by at least 2 % counts; less is noise.
    let reduced_by = |t: usize| {
        upper_alpha
            .iter()
            .map(|(_, a)| ramp[t] - a[t])
            .fold(ramp[t] - alpha[t], f64::max)
    };
    let attenuated_frames = (0..n).filter(|&t| reduced_by(t) >= NOTABLE).count();
    let upper_reduced = |t: usize| upper_alpha.iter().any(|(_, a)| ramp[t] - a[t] >= NOTABLE);
    let attenuated_by = report::AttenuationCauses {
        speed: (0..n)
            .filter(|&t| upper_reduced(t) && dip_log.speed[t])
            .count(),
        accel: (0..n)
            .filter(|&t| upper_reduced(t) && dip_log.accel[t])
            .count(),
        torque: (0..n)
            .filter(|&t| upper_reduced(t) && dip_log.torque[t])
            .count(),
        lower_body: (0..n).filter(|&t| ramp[t] - alpha[t] >= NOTABLE).count(),
        negligible: (0..n)
            .filter(|&t| (1e-3..NOTABLE).contains(&reduced_by(t)))
            .count(),
    };
    let mut notes = vec![format!(
        "fps {fps}, limit margin {} rad, speed {}x no-load at {} V, accel {}x table, COM margin {} m, ZMP margin {} m, self-collision {} ({} m), leg scale {leg_scale:.3}",
        o.limit_margin_rad, o.speed_fraction, robot.supply_voltage_v, o.accel_fraction, o.com_margin_m, o.zmp_margin_m, o.self_collision, o.min_link_distance_m
    )];
    for s in &spans {
        notes.push(format!(
            "{}: frames {}..={} ({:.2}-{:.2} s) amplitude down to {:.2}",
            s.part, s.start, s.end, s.start_s, s.end_s, s.min_amplitude
        ));
    }
    let trajectory = Trajectory {
        joint_names: robot.joint_names(),
        fps,
        angles: qs,
        base_position: bases.iter().map(|b| b.translation.vector.into()).collect(),
        base_orientation: bases
            .iter()
            .map(|b| {
                let q = b.rotation.quaternion();
                [q.w, q.i, q.j, q.k]
            })
            .collect(),
        stance: p.stance.clone(),
        com_margin_m: vec![0.0; n],
        beats,
        provenance: Provenance {
            source: o.source.clone(),
            robot: robot.name.clone(),
            generator: format!("dancebot-retarget {}", env!("CARGO_PKG_VERSION")),
            notes,
        },
    };
    let mut trajectory = trajectory;
    let figures = report::check(&trajectory, robot, o);
    trajectory.com_margin_m = figures.com_margin_per_frame.clone();
    let tracking = report::tracking_error(&trajectory, robot, &h);
    let (sum, cnt) = (0..n)
        .filter(|&t| ramp[t] >= 1.0)
        .flat_map(|t| upper_alpha.iter().map(move |(_, a)| a[t]))
        .fold((0.0, 0usize), |(s, c), a| (s + a, c + 1));
    let breakdown = report::Breakdown {
        upper_amplitude_mean: if cnt > 0 { sum / cnt as f64 } else { 1.0 },
        ..breakdown(
            robot,
            &setup,
            &h,
            [&reach_q, &raw, &out, &legs_reach, &legs_q],
            [&assembled, &netted, &trajectory.angles],
            attenuated_by,
            &dip_log,
        )
    };
    let pfc_human = crate::pfc::pfc_human(&h, fps);
    let pfc_robot = crate::pfc::pfc_robot(&trajectory, robot, leg_scale);
    let report = RetargetReport {
        robot: robot.name.clone(),
        source: o.source.clone(),
        frames: n,
        fps,
        duration_s: n as f64 / fps,
        limit_violations: figures.limit_violations,
        speed_violations: figures.speed_violations,
        accel_violations: figures.accel_violations,
        max_speed_ratio: figures.max_speed_ratio,
        max_accel_ratio: figures.max_accel_ratio,
        max_torque_fraction: figures.max_torque_fraction,
        torque_frames: figures.torque_frames,
        foot_slip_mm_max: figures.foot_slip_mm_max,
        ground_penetration_mm_max: figures.ground_penetration_mm_max,
        stance_height_mm_max: figures.stance_height_mm_max,
        com_margin_min_m: figures.com_margin_min_m,
        zmp_margin_min_m: figures.zmp_margin_min_m,
        self_collision_frames: figures.self_collision_frames,
        min_link_distance_m: figures.min_link_distance_m,
        closest_links: figures.closest_links.clone(),
        tracking_error_deg_mean: tracking.0,
        tracking_error_deg_max: tracking.1,
        attenuated_frames,
        attenuated_spans: spans,
        steps_detected: detected_steps,
        steps_kept: swings.len(),
        safety_net_frames: net_frames,
        leg_ik_error_mm_max: leg_res.iter().map(|r| r.pos_m * 1000.0).fold(0.0, f64::max),
        pfc_human,
        pfc_robot,
        lower_body_limits: first_reasons,
        lower_body_passes: passes,
        breakdown,
    };
    Ok(Retargeted { trajectory, report })
}

/// For arm `s`, which of the two IK passes (0 forwards, 1 backwards) each frame takes:
/// the least total residual, changing pass only at frames where the two agree within
/// 0.05 rad on every joint of the arm (so the choice never makes a jump).
fn pick_passes(passes: &[Vec<(Vec<f64>, [f64; 2])>; 2], s: usize, dofs: &[usize]) -> Vec<usize> {
    let n = passes[0].len();
    if n == 0 {
        return Vec::new();
    }
    let close = |t: usize| {
        dofs.iter()
            .all(|&d| (passes[0][t].0[d] - passes[1][t].0[d]).abs() < 0.05)
    };
    // cost[k]: least residual sum of frames 0..=t ending in pass k; from[t][k]: pass at t-1.
    let mut cost = [passes[0][0].1[s], passes[1][0].1[s]];
    let mut from = vec![[0usize, 1usize]; n];
    for t in 1..n {
        let mut next = [0.0; 2];
        for k in 0..2 {
            let (stay, other) = (cost[k], cost[1 - k]);
            // Switching at t-1 → t needs the passes to agree at t-1.
            if close(t - 1) && other < stay {
                next[k] = other;
                from[t][k] = 1 - k;
            } else {
                next[k] = stay;
                from[t][k] = k;
            }
            next[k] += passes[k][t].1[s];
        }
        cost = next;
    }
    let mut pick = vec![0; n];
    pick[n - 1] = if cost[1] < cost[0] { 1 } else { 0 };
    for t in (1..n).rev() {
        pick[t - 1] = from[t][pick[t]];
    }
    pick
}

/// Arm IK warm-started from the previous frame. On the first frame (no previous frame to
/// follow) a few seeds spread over the joint box are tried as well where the warm start ends
/// more than 1 cm off, and a clearly better one is kept: a start against the joint limits
/// otherwise stays stuck in that local minimum for the whole clip. Later frames never
/// switch branch (measured: switches mid-clip are jumps the servo cannot follow, and the
/// tracking lost while the safety net catches up outweighs what the better branch gains).
fn solve_arm(
    setup: &Setup,
    s: usize,
    goal: &Goal,
    q: &mut [f64],
    lim: &Limits,
    iters: usize,
    first: bool,
) -> ik::Residual {
    let m = &setup.robot.model;
    let chain = &setup.arms[s];
    let mut best = ik::solve(m, chain, goal, q, lim, iters);
    if !first || best.pos_m <= 0.01 {
        return best;
    }
    let dofs = &chain.dofs;
    let k = dofs.len().min(4);
    let mut trial = q.to_vec();
    let mut found: Option<Vec<f64>> = None;
    for code in 0..(1usize << k) {
        for (i, &d) in dofs.iter().enumerate() {
            let f = if i < k && code & (1 << i) != 0 {
                0.75
            } else {
                0.25
            };
            trial[d] = setup.lo[d] + f * (setup.hi[d] - setup.lo[d]);
        }
        let r = ik::solve(m, chain, goal, &mut trial, lim, 24);
        if r.pos_m < 0.7 * best.pos_m && best.pos_m - r.pos_m > 0.003 {
            best = r;
            found = Some(dofs.iter().map(|&d| trial[d]).collect());
        }
    }
    if let Some(v) = found {
        for (i, &d) in dofs.iter().enumerate() {
            q[d] = v[i];
        }
    }
    best
}

/// Moves arm joints so every arm capsule keeps the minimum distance from the rest of the
/// body (a few small IK steps on the closest point).
fn push_arms_clear(setup: &Setup, base: &Isometry3<f64>, q: &mut [f64], extra_m: f64) {
    let Some(col) = &setup.collider else { return };
    let m = &setup.robot.model;
    let lim = Limits {
        lo: &setup.lo,
        hi: &setup.hi,
        active_set: true,
    };
    let want = setup.min_distance + extra_m;
    for _ in 0..12 {
        let poses = m.fk(base, q);
        let at = col.at(&poses);
        let mut worst: Option<(f64, usize, usize, usize)> = None;
        for &(i, j) in &col.pairs {
            let (li, lj) = (col.caps[i].link, col.caps[j].link);
            for s in 0..2 {
                let (arm_cap, other) = if setup.arm_links[s][li] && !setup.arm_links[s][lj] {
                    (i, j)
                } else if setup.arm_links[s][lj] && !setup.arm_links[s][li] {
                    (j, i)
                } else {
                    continue;
                };
                let below = worst.map_or(want, |w| w.0);
                if let Some(d) = at.distance_below(arm_cap, other, below) {
                    worst = Some((d, s, arm_cap, other));
                }
            }
        }
        let Some((d, s, ac, oc)) = worst else { return };
        let (_, pa, po) = crate::collide::distance(&col.caps[ac], &col.caps[oc], &poses);
        let mut nrm = pa - po;
        if nrm.norm() < 1e-9 {
            nrm = Vector3::y() * if s == 0 { 1.0 } else { -1.0 };
        }
        let nrm = nrm.normalize();
        let link = col.caps[ac].link;
        let Some(at) = setup.arms[s].index_of_link(m, link) else {
            return;
        };
        let target_w = pa + nrm * (want - d + 0.002);
        let link_pose = poses[link];
        let offset = link_pose.inverse() * pa;
        let target = base.inverse() * target_w;
        let goal = Goal::Point {
            at,
            offset: offset.coords,
            pos: target,
        };
        ik::solve(m, &setup.arms[s], &goal, q, &lim, 4);
    }
}

/// How many frames have an arm capsule closer to the body than the minimum distance.
fn close_frames(setup: &Setup, qs: &[Vec<f64>]) -> usize {
    let Some(col) = &setup.collider else {
        return 0;
    };
    qs.iter()
        .filter(|q| {
            let poses = setup.robot.model.fk(&Isometry3::identity(), q);
            let at = col.at(&poses);
            col.pairs.iter().any(|&(i, j)| {
                let (li, lj) = (col.caps[i].link, col.caps[j].link);
                let arm = |l: usize| setup.arm_links[0][l] || setup.arm_links[1][l];
                (arm(li) || arm(lj)) && at.distance_below(i, j, setup.min_distance).is_some()
            })
        })
        .count()
}

fn smooth_vec2(v: &[Vector2<f64>], sigma: f64) -> Vec<Vector2<f64>> {
    let x = plan::smooth(&v.iter().map(|p| p.x).collect::<Vec<_>>(), sigma);
    let y = plan::smooth(&v.iter().map(|p| p.y).collect::<Vec<_>>(), sigma);
    x.into_iter()
        .zip(y)
        .map(|(a, b)| Vector2::new(a, b))
        .collect()
}

/// Spans where the amplitude is below the start/end fade (the fade itself is not counted).
fn spans_of(part: &str, a: &[f64], ramp: &[f64], fps: f64) -> Vec<AttenuatedSpan> {
    let mut out = Vec::new();
    let mut t = 0;
    while t < a.len() {
        if ramp[t] - a[t] >= NOTABLE {
            let s = t;
            let mut lowest: f64 = 1.0;
            while t < a.len() && ramp[t] - a[t] >= NOTABLE {
                lowest = lowest.min(a[t]);
                t += 1;
            }
            out.push(AttenuatedSpan {
                part: part.to_string(),
                start: s,
                end: t - 1,
                start_s: s as f64 / fps,
                end_s: (t - 1) as f64 / fps,
                min_amplitude: lowest,
            });
        } else {
            t += 1;
        }
    }
    out
}

/// Amplitude reduction (of the fast component, below the start/end fade) that counts as
/// attenuation in the report.
const NOTABLE: f64 = 0.02;

/// The stage-by-stage account of the tracking error (see [`report::Breakdown`]).
/// `upper` = [reachable IK, pushed IK, reduced] (arm/head columns), with [legs reachable,
/// legs final] (leg columns); `whole` = [assembled, after the safety net, final].
fn breakdown(
    robot: &Robot,
    setup: &Setup,
    h: &[human::HFrame],
    upper: [&Vec<Vec<f64>>; 5],
    whole: [&Vec<Vec<f64>>; 3],
    attenuated_by: report::AttenuationCauses,
    log: &crate::filter::DipLog,
) -> report::Breakdown {
    let n = h.len().min(whole[2].len());
    let is_leg = |d: usize| setup.legs[0].dofs.contains(&d) || setup.legs[1].dofs.contains(&d);
    let combine = |up: &Vec<Vec<f64>>, legs: &Vec<Vec<f64>>| -> Vec<Vec<f64>> {
        (0..n)
            .map(|t| {
                (0..up[t].len())
                    .map(|d| if is_leg(d) { legs[t][d] } else { up[t][d] })
                    .collect()
            })
            .collect()
    };
    let stages_q: Vec<(&str, Vec<Vec<f64>>)> = vec![
        ("reachable", combine(upper[0], upper[3])),
        ("collision push", combine(upper[1], upper[3])),
        ("amplitude reduction", combine(upper[2], upper[4])),
        ("safety net", whole[1].clone()),
        ("final", whole[2].clone()),
    ];
    let hd: Vec<_> = (0..n).map(|t| report::human_dirs(&h[t])).collect();
    let dirs: Vec<Vec<_>> = stages_q
        .iter()
        .map(|(_, q)| (0..n).map(|t| report::limb_dirs(robot, &q[t])).collect())
        .collect();
    let stages = stages_q
        .iter()
        .zip(&dirs)
        .map(|((name, _), d)| {
            let a = report::dir_error(d, &hd, 0..4);
            let l = report::dir_error(d, &hd, 4..8);
            report::StageError {
                stage: name.to_string(),
                arms_deg_mean: a.0,
                arms_deg_max: a.1,
                legs_deg_mean: l.0,
                legs_deg_max: l.1,
            }
        })
        .collect();
    let vs = report::dir_error(&dirs[4], &dirs[0], 0..8);
    let rms = |a: &Vec<Vec<f64>>, b: &Vec<Vec<f64>>, d: usize| {
        ((0..n).map(|t| (a[t][d] - b[t][d]).powi(2)).sum::<f64>() / n.max(1) as f64)
            .sqrt()
            .to_degrees()
    };
    let joints = robot
        .joints
        .iter()
        .enumerate()
        .map(|(d, j)| report::JointBreakdown {
            joint: j.name.clone(),
            collision_push_deg: rms(&stages_q[1].1, &stages_q[0].1, d),
            amplitude_reduction_deg: rms(&stages_q[2].1, &stages_q[1].1, d),
            safety_net_deg: rms(&stages_q[3].1, whole[0], d),
            arm_push_deg: rms(&stages_q[4].1, &stages_q[3].1, d),
            offending: log.offender.get(d).copied().unwrap_or(0),
        })
        .collect();
    report::Breakdown {
        stages,
        vs_reachable_deg_mean: vs.0,
        vs_reachable_deg_max: vs.1,
        attenuated_by,
        // Filled in by the caller, which has the amplitude factors.
        upper_amplitude_mean: 1.0,
        joints,
    }
}

#[cfg(test)]
mod tests {
    use super::pick_passes;

    type Pass = Vec<(Vec<f64>, [f64; 2])>;

    fn pass(q: &[f64], res: &[f64]) -> Pass {
        q.iter()
            .zip(res)
            .map(|(&q, &r)| (vec![q], [r, 0.0]))
            .collect()
    }

    #[test]
    fn passes_switch_only_where_they_agree() {
        // Forwards is stuck (residual 1) until frame 6; backwards is good (0) but far from
        // forwards except at frame 3. The pick may only change pass at frame 3 → 4.
        let fw = pass(&[0.0; 8], &[0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0]);
        let bw = pass(
            &[1.0, 1.0, 1.0, 0.01, 1.0, 1.0, 1.0, 1.0],
            &[1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0],
        );
        let pick = pick_passes(&[fw.clone(), bw.clone()], 0, &[0]);
        assert_eq!(pick, vec![0, 0, 0, 0, 1, 1, 1, 1]);
        // Nowhere close: no switch at all, the cheaper whole pass wins.
        let bw_far = pass(&[1.0; 8], &[0.6; 8]);
        let pick = pick_passes(&[fw, bw_far], 0, &[0]);
        assert!(pick.iter().all(|&k| k == pick[0]), "{pick:?}");
        assert_eq!(pick[0], 0, "forwards costs 4, backwards 4.8");
    }
}
