//! [`Stabilizer`]: IMU feedback onto the stance legs' joint goals, one control cycle at a time.

use nalgebra::{Isometry3, UnitQuaternion, Vector2, Vector3};

use super::gains::BalanceGains;
use super::imu::ImuSample;
use crate::error::RetargetError;
use crate::model::Model;
use crate::robot::Robot;
use crate::trajectory::Trajectory;

/// What the plan says for this cycle: the torso pose the trajectory was solved for and
/// which feet carry weight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reference {
    pub base: Isometry3<f64>,
    pub stance: [bool; 2],
}

impl Reference {
    /// The plan at time `t_s` (clamped to the clip): base pose interpolated between frames
    /// (position linearly, orientation by slerp), stance of the frame in force.
    pub fn at(traj: &Trajectory, t_s: f64) -> Reference {
        let (i, j, a) = traj.bracket(t_s);
        let (p, q) = (traj.base_pose(i), traj.base_pose(j));
        let rot = p.rotation.slerp(&q.rotation, a);
        let pos = p.translation.vector.lerp(&q.translation.vector, a);
        Reference {
            base: Isometry3::from_parts(pos.into(), rot),
            stance: traj.stance[traj.frame_at(t_s)],
        }
    }
}

/// What one cycle did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BalanceStep {
    /// Measured tilt from vertical (rad).
    pub tilt: f64,
    /// Tilt against the plan and its (low-passed) rate, heading frame: roll about forward,
    /// pitch about left (rad, rad/s).
    pub tilt_error: [f64; 2],
    pub rate_error: [f64; 2],
    /// Torso rotation commanded (heading frame; rad).
    pub correction: [f64; 2],
    /// The tilt passed the fall angle (this cycle or before): stop.
    pub fallen: bool,
    /// Goals this cycle held at a joint limit or the servo speed.
    pub clamped: usize,
}

/// The plan's torso orientation, IMU-point position and (from the cycle before) velocity.
type PlannedMotion = (UnitQuaternion<f64>, Vector3<f64>, Option<Vector3<f64>>);

/// A leg's joints that carry the correction (profile indices), found from the axes.
#[derive(Debug, Clone, Default)]
struct LegRoles {
    ankle_pitch: Option<usize>,
    knee: Option<usize>,
    ankle_roll: Option<usize>,
    hip_roll: Option<usize>,
}

/// The balance loop's state; one per run, fed every control cycle.
#[derive(Debug, Clone)]
pub struct Stabilizer {
    gains: BalanceGains,
    dt: f64,
    model: Model,
    legs: [LegRoles; 2],
    /// Model joint index per profile index (for the joint's axis).
    joint_of: Vec<usize>,
    limits: Vec<(f64, f64)>,
    speed: Vec<f64>,
    poses: Vec<Isometry3<f64>>,
    gyro_f: Vector3<f64>,
    estimate: Option<UnitQuaternion<f64>>,
    correction: Vector2<f64>,
    leg_weight: [f64; 2],
    prev_goals: Option<Vec<f64>>,
    /// Planned torso orientation and IMU-point velocity of the previous cycle.
    prev_plan: Option<PlannedMotion>,
    fallen: bool,
    /// Per profile joint: its servo's stiffness (N·m/rad) and which links hang below it.
    stiffness: Vec<f64>,
    below: Vec<Vec<bool>>,
    /// Foot link and foot-from-sole transform per side.
    soles: [(usize, Isometry3<f64>); 2],
    /// The compliance feed-forward of the last cycle (rad, profile order).
    feedforward: Vec<f64>,
}

/// Axis component a joint must have to count as a pitch or roll joint.
const AXIS_MIN: f64 = 0.7;
/// In double support each foot is fed forward as carrying at least this share of the
/// weight: a foot planned as unloaded (the COM already over the other one) is then pressed
/// down instead of hovering on its hanging-leg compensation, where it skidded (3–5 mm of
/// slip on the long shared clips, 1–2 mm with it).
const DS_MIN_LOAD: f64 = 0.2;
/// Time for a leg's share of the correction to fade in or out at lift-off / touch-down (s).
const HANDOVER_S: f64 = 0.1;

fn joint_of_dof(model: &Model, d: usize) -> usize {
    model
        .joints
        .iter()
        .position(|j| j.dof == Some(d))
        .expect("every profile joint is a model joint")
}

fn yaw_of(q: &UnitQuaternion<f64>) -> f64 {
    let fwd = q * Vector3::x();
    fwd.y.atan2(fwd.x)
}

impl Stabilizer {
    /// A stabilizer for `robot` at `rate_hz`, with the robot's gains. Fails on a robot
    /// whose legs have no ankle pitch joint (nothing to act with).
    pub fn new(robot: &Robot, rate_hz: f64) -> Result<Stabilizer, RetargetError> {
        Self::with_gains(robot, rate_hz, robot.balance.clone())
    }

    /// As [`Stabilizer::new`] with other gains (ablations, tuning).
    pub fn with_gains(
        robot: &Robot,
        rate_hz: f64,
        gains: BalanceGains,
    ) -> Result<Stabilizer, RetargetError> {
        if let Some(spec) = &robot.imu {
            // The plan gives the root link's pose: that is what the IMU's tilt is compared with.
            if spec.link != robot.base_link() {
                return Err(RetargetError::field(
                    &robot.profile_path,
                    "imu.link",
                    format!(
                        "the balance stabilizer needs the IMU on the root link {:?} (the torso), not {:?}",
                        robot.base_link(),
                        spec.link
                    ),
                ));
            }
        }
        let model = robot.model.clone();
        let n = robot.joints.len();
        let mut joint_of = vec![0; n];
        for (j, joint) in model.joints.iter().enumerate() {
            if let Some(d) = joint.dof {
                joint_of[d] = j;
            }
        }
        let poses = model.fk(&Isometry3::identity(), &robot.rest_pose);
        let axis_in_torso = |d: usize| -> Vector3<f64> {
            let j = &model.joints[joint_of[d]];
            let frame = poses[j.parent_link] * j.parent_from_joint;
            frame.rotation * j.axis.map(|a| a.into_inner()).unwrap_or_default()
        };
        let mut legs: [LegRoles; 2] = Default::default();
        for (s, leg) in robot.chains.legs.iter().enumerate() {
            let roles = &mut legs[s];
            let pitch: Vec<usize> = leg
                .dofs
                .iter()
                .copied()
                .filter(|&d| axis_in_torso(d).y.abs() > AXIS_MIN)
                .collect();
            let roll: Vec<usize> = leg
                .dofs
                .iter()
                .copied()
                .filter(|&d| axis_in_torso(d).x.abs() > AXIS_MIN)
                .collect();
            roles.ankle_pitch = pitch.last().copied();
            roles.knee = model.joints[leg.mid_joint]
                .dof
                .filter(|d| pitch.contains(d) && Some(*d) != roles.ankle_pitch);
            // Roll joints past the knee roll the ankle; one above it is the hip's. A leg
            // without an ankle roll gets no roll correction: its hip roll would tilt the
            // foot off the floor (such a robot keeps both feet planted, on a wide support).
            let knee_at = model.joints[leg.mid_joint]
                .dof
                .and_then(|k| leg.dofs.iter().position(|&d| d == k))
                .unwrap_or(0);
            let past_knee = |d: &usize| leg.dofs.iter().position(|x| x == d).unwrap_or(0) > knee_at;
            roles.ankle_roll = roll.iter().copied().rfind(past_knee);
            roles.hip_roll = roll
                .first()
                .copied()
                .filter(|d| Some(*d) != roles.ankle_roll && roles.ankle_roll.is_some());
            if roles.ankle_pitch.is_none() {
                return Err(RetargetError::field(
                    &robot.profile_path,
                    "imu",
                    format!("leg {s} has no pitch joint for the balance stabilizer to act with"),
                ));
            }
        }
        Ok(Stabilizer {
            gains,
            dt: 1.0 / rate_hz.max(1.0),
            legs,
            joint_of,
            limits: robot.joints.iter().map(|j| j.limits_rad).collect(),
            speed: (0..n).map(|i| robot.no_load_speed_rad_s(i)).collect(),
            poses: vec![Isometry3::identity(); model.links.len()],
            model,
            gyro_f: Vector3::zeros(),
            estimate: None,
            correction: Vector2::zeros(),
            leg_weight: [1.0, 1.0],
            prev_goals: None,
            prev_plan: None,
            fallen: false,
            stiffness: robot
                .joints
                .iter()
                .map(|j| crate::servo::servo_dynamics(j.servo, robot.supply_voltage_v).kp)
                .collect(),
            below: (0..n)
                .map(|d| {
                    robot
                        .model
                        .subtree(robot.model.joints[joint_of_dof(&robot.model, d)].child_link)
                })
                .collect(),
            soles: [0, 1].map(|s| {
                (
                    robot.chains.feet[s].link,
                    robot.chains.feet[s].link_from_sole,
                )
            }),
            feedforward: vec![0.0; n],
        })
    }

    pub fn gains(&self) -> &BalanceGains {
        &self.gains
    }

    /// The orientation to act on: the board's own, or gyro integrated and pulled towards
    /// the accelerometer's gravity direction (a complementary filter).
    /// Its heading is replaced by the plan's: a board's yaw is relative to where it was
    /// switched on (and drifts), and only the tilt is the IMU's to tell.
    fn orientation(
        &mut self,
        imu: &ImuSample,
        planned: &UnitQuaternion<f64>,
    ) -> UnitQuaternion<f64> {
        let q = self.board_or_estimate(imu, planned);
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw_of(planned) - yaw_of(&q)) * q
    }

    fn board_or_estimate(
        &mut self,
        imu: &ImuSample,
        planned: &UnitQuaternion<f64>,
    ) -> UnitQuaternion<f64> {
        if let Some([w, x, y, z]) = imu.orientation {
            return UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
        }
        let mut q = self.estimate.unwrap_or(*planned);
        q *= UnitQuaternion::from_scaled_axis(Vector3::from(imu.gyro) * self.dt);
        let f = q * Vector3::from(imu.accel);
        if f.norm() > 1e-6 {
            if let Some(fix) = UnitQuaternion::rotation_between(&f, &Vector3::z()) {
                q = UnitQuaternion::from_scaled_axis(fix.scaled_axis() * 0.02) * q;
            }
        }
        self.estimate = Some(q);
        q
    }

    /// One cycle: reads `imu` (None when the reading is missing or garbled: the last
    /// correction is held and decays), adds the correction to the stance legs' `goals`
    /// (the plan's, profile order) and bounds every goal by the joint limits and the
    /// servo speed from the previous cycle's goals.
    pub fn update(
        &mut self,
        imu: Option<&ImuSample>,
        reference: &Reference,
        goals: &mut [f64],
    ) -> BalanceStep {
        let planned = reference.base.rotation;
        let heading = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -yaw_of(&planned));
        // The plan's angular velocity and the IMU point's acceleration, by differences.
        let plan_pos = reference.base.translation.vector;
        let (plan_omega, plan_acc, plan_vel) = match self.prev_plan {
            Some((q0, p0, v0)) => {
                let w = (planned * q0.inverse()).scaled_axis() / self.dt;
                let v = (plan_pos - p0) / self.dt;
                let a = v0.map(|v0| (v - v0) / self.dt).unwrap_or_default();
                (w, a, Some(v))
            }
            None => (Vector3::zeros(), Vector3::zeros(), None),
        };
        self.prev_plan = Some((planned, plan_pos, plan_vel));

        let mut step = BalanceStep::default();
        let target = match imu.filter(|s| s.is_finite()) {
            Some(sample) => {
                let sample = *sample;
                let q = self.orientation(&sample, &planned);
                let up = q * Vector3::z();
                step.tilt = up.z.clamp(-1.0, 1.0).acos();
                if step.tilt > self.gains.fall_tilt {
                    self.fallen = true;
                }
                let g = &self.gains;
                let omega = q * Vector3::from(sample.gyro) - plan_omega;
                self.gyro_f += (heading * omega - self.gyro_f) * g.gyro_lowpass;
                let tilt = heading * (q * planned.inverse()).scaled_axis();
                step.tilt_error = [tilt.x, tilt.y];
                step.rate_error = [self.gyro_f.x, self.gyro_f.y];
                let acc = q * Vector3::from(sample.accel) - Vector3::new(0.0, 0.0, 9.81);
                let acc_err = heading * (acc - plan_acc);
                // A forward acceleration beyond the plan tips the body forward (positive
                // pitch about y), a leftward one rolls it negative about x.
                let zmp = Vector2::new(-acc_err.y, acc_err.x) / 9.81;
                -(Vector2::new(tilt.x, tilt.y) * g.tilt_gain
                    + Vector2::new(self.gyro_f.x, self.gyro_f.y) * g.gyro_gain
                    + zmp * g.zmp_gain)
            }
            // No reading: let the correction fade rather than act on stale data.
            None => self.correction * 0.9,
        };
        let g = &self.gains;
        let target = if target.norm() > g.max_correction {
            target * (g.max_correction / target.norm())
        } else {
            target
        };
        let delta = target - self.correction;
        let max_step = g.max_rate * self.dt;
        self.correction += if delta.norm() > max_step {
            delta * (max_step / delta.norm())
        } else {
            delta
        };
        step.correction = [self.correction.x, self.correction.y];
        step.fallen = self.fallen;

        self.model.fk_into(&reference.base, goals, &mut self.poses);
        if self.gains.compliance_gain > 0.0 {
            self.compliance(reference.stance, goals);
        }
        self.apply(reference, &heading, goals);
        step.clamped = self.bound(goals);
        step
    }

    /// Turns the torso correction into offsets on each stance leg's joints: a joint turning
    /// by δ about world axis a rotates what stands on a planted foot by −δ·a.
    fn apply(&mut self, reference: &Reference, heading: &UnitQuaternion<f64>, goals: &mut [f64]) {
        let fade = self.dt / HANDOVER_S;
        for s in 0..2 {
            let want = if reference.stance[s] { 1.0 } else { 0.0 };
            let w = &mut self.leg_weight[s];
            *w += (want - *w).clamp(-fade, fade);
        }
        if self.correction.norm() == 0.0 {
            return;
        }
        self.model.fk_into(&reference.base, goals, &mut self.poses);
        let g = &self.gains;
        // The gains are derived for the body on both ankles: an offset δ on each stance
        // leg is a restoring torque 2·kp·δ. On one foot the same torque needs twice the
        // offset on the one leg that holds the body (the gravity term to cancel and the
        // damping to add are the same), so the correction is shared out, not copied.
        let support = (self.leg_weight[0] + self.leg_weight[1]).clamp(1.0, 2.0);
        let per_leg = 2.0 / support;
        let mut offsets: Vec<(usize, f64)> = Vec::with_capacity(8);
        for (s, roles) in self.legs.iter().enumerate() {
            let weight = self.leg_weight[s] * per_leg;
            if weight <= 0.0 {
                continue;
            }
            let axis = |d: usize| -> Vector3<f64> {
                let j = &self.model.joints[self.joint_of[d]];
                let frame = self.poses[j.parent_link] * j.parent_from_joint;
                heading * (frame.rotation * j.axis.map(|a| a.into_inner()).unwrap_or_default())
            };
            let mut push = |dof: Option<usize>, share: f64, component: usize, want: f64| {
                if let Some(d) = dof {
                    let a = axis(d)[component];
                    if a.abs() > 0.5 && share > 0.0 {
                        offsets.push((d, -weight * share * want / a));
                    }
                }
            };
            let (roll, pitch) = (self.correction.x, self.correction.y);
            push(roles.ankle_pitch, g.ankle_pitch_share, 1, pitch);
            push(roles.knee, g.knee_share, 1, pitch);
            push(roles.ankle_roll, g.ankle_roll_share, 0, roll);
            push(roles.hip_roll, g.hip_roll_share, 0, roll);
        }
        for (d, offset) in offsets {
            goals[d] += offset;
        }
    }

    /// Compliance feed-forward: a position servo of stiffness kp sags by τ/kp under a load
    /// torque τ, so each goal is moved by the sag the planned pose's gravity load would
    /// cause. The load on a joint is the weight of what hangs below it plus, on a leg, the
    /// share of the robot's weight its foot carries: all of it in single support, in double
    /// support split by where the COM sits between the feet, each foot's reaction placed so
    /// that together they stand under the COM. Rate-limited like the feedback.
    fn compliance(&mut self, stance: [bool; 2], goals: &mut [f64]) {
        let gravity = Vector3::new(0.0, 0.0, -9.81);
        let poses = &self.poses;
        let com = self.model.com(poses);
        let total = self.model.total_mass_kg;
        let feet = self
            .soles
            .map(|(link, sole)| (poses[link] * sole).translation.vector);
        let load = match stance {
            [true, true] => {
                let span = feet[0] - feet[1];
                let along = ((com.coords - feet[1]).xy().dot(&span.xy())
                    / span.xy().norm_squared().max(1e-9))
                .clamp(DS_MIN_LOAD, 1.0 - DS_MIN_LOAD);
                [along, 1.0 - along]
            }
            [true, false] => [1.0, 0.0],
            [false, true] => [0.0, 1.0],
            [false, false] => [0.0, 0.0],
        };
        let centre = feet[0] * load[0] + feet[1] * load[1];
        let shift = Vector3::new(com.x - centre.x, com.y - centre.y, 0.0);
        let max_step = self.gains.max_rate * self.dt;
        for d in 0..goals.len() {
            let j = &self.model.joints[self.joint_of[d]];
            let Some(axis_local) = j.axis else { continue };
            let frame = poses[j.parent_link] * j.parent_from_joint;
            let origin = frame.translation.vector;
            let axis = frame.rotation * axis_local.into_inner();
            let below = &self.below[d];
            let mut tau = Vector3::zeros();
            for (l, link) in self.model.links.iter().enumerate() {
                if below[l] && link.mass_kg > 0.0 {
                    let p = poses[l] * link.com_in_link;
                    tau += (p.coords - origin).cross(&(gravity * link.mass_kg));
                }
            }
            for s in 0..2 {
                if load[s] > 0.0 && below[self.soles[s].0] {
                    let cop = feet[s] + shift;
                    tau -= (cop - origin).cross(&(gravity * (total * load[s])));
                }
            }
            let want = -self.gains.compliance_gain * axis.dot(&tau) / self.stiffness[d].max(1e-6);
            let ff = &mut self.feedforward[d];
            *ff += (want - *ff).clamp(-max_step, max_step);
            goals[d] += *ff;
        }
    }

    /// Joint limits, then the servo's speed from the last cycle's goals.
    fn bound(&mut self, goals: &mut [f64]) -> usize {
        let mut clamped = 0;
        for (i, goal) in goals.iter_mut().enumerate() {
            let (lo, hi) = self.limits[i];
            let mut v = goal.clamp(lo, hi);
            if let Some(prev) = &self.prev_goals {
                let max = self.speed[i] * self.dt;
                v = v.clamp(prev[i] - max, prev[i] + max);
            }
            if v != *goal {
                clamped += 1;
                *goal = v;
            }
        }
        match &mut self.prev_goals {
            Some(prev) => prev.copy_from_slice(goals),
            None => self.prev_goals = Some(goals.to_vec()),
        }
        clamped
    }
}
