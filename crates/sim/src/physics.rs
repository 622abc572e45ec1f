//! The MuJoCo check: settle on the first frame, then feed actuator targets at the player's
//! control rate and measure falls, slip, tracking, torque saturation and self-contacts.

use std::collections::HashSet;
use std::time::Instant;

use dancebot_retarget::{Robot, Trajectory};

use dancebot_retarget::balance::{BalanceStep, Reference, Stabilizer};

use crate::imu::{ImuNoise, SimImu};
use crate::interp::{frame_at, sample_ahead, sample_into};
use crate::mjcf::{robot_mjcf, MjcfOptions, RobotMjcf};
use crate::mujoco::{Contact, Mujoco, Simulation};
use crate::report::{Backend, Report, Thresholds};
use crate::slip::StanceSlip;
use crate::SimError;

/// How a check runs.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckOptions {
    pub thresholds: Thresholds,
    /// Rate at which new targets reach the servos (Hz); between ticks targets hold.
    pub control_rate_hz: f64,
    /// Time to settle on the first frame before the dance starts (s).
    pub settle_s: f64,
    pub mjcf: MjcfOptions,
    /// Record the simulated pose at this rate for previews (0 = don't).
    pub record_fps: f64,
    /// Stop at the first fall (true) or simulate the whole clip (benchmarks, previews).
    pub stop_on_fall: bool,
    /// Run the balance stabilizer in the loop (robots whose profile has an IMU); off for
    /// the open-loop ablation.
    pub stabilizer: bool,
    /// Noise and bias of the simulated IMU.
    pub imu_noise: ImuNoise,
    /// Latency added to the profile's IMU latency (s), for robustness runs.
    pub extra_latency_s: f64,
    /// Pushes on the robot during the dance.
    pub pushes: Vec<Push>,
    /// Record a [`TraceRow`] per control tick in the [`Recording`].
    pub trace: bool,
    /// Command the servos this far ahead of the plan (s); `None`: the robot's
    /// [`Robot::command_lead`]. Tracking is judged against the plan at the simulated time.
    pub command_lead_s: Option<f64>,
}

/// A push: at `at_s` into the dance, the whole robot's velocity changes by `dv_m_s`
/// (horizontal, world frame), as an impulse of total mass × Δv on it would do (the
/// torso carries most of the mass; the joints' velocities are left as they are).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Push {
    pub at_s: f64,
    pub dv_m_s: [f64; 2],
}

impl Default for CheckOptions {
    fn default() -> Self {
        CheckOptions {
            thresholds: Thresholds::default(),
            // The OP3's 8 ms cycle: the rate the stabilizer runs at on the real robot.
            control_rate_hz: 125.0,
            settle_s: 1.0,
            mjcf: MjcfOptions::default(),
            record_fps: 0.0,
            stop_on_fall: true,
            stabilizer: true,
            imu_noise: ImuNoise::default(),
            extra_latency_s: 0.0,
            pushes: Vec::new(),
            trace: false,
            command_lead_s: None,
        }
    }
}

/// Simulated poses for a preview, at `fps`: MuJoCo `qpos` rows, the same as base pose +
/// profile-order angles, and the model they belong to.
#[derive(Debug, Clone, Default)]
pub struct Recording {
    pub fps: f64,
    pub qpos: Vec<Vec<f64>>,
    pub poses: Vec<crate::Pose>,
    pub xml: String,
    /// Per control tick when [`CheckOptions::trace`] is on.
    pub trace: Vec<TraceRow>,
}

/// One control tick of a traced run: what the stabilizer saw and did, and where the feet
/// are against where their stance began.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct TraceRow {
    pub t_s: f64,
    pub stance: [bool; 2],
    pub tilt_error_deg: [f64; 2],
    pub rate_error_deg_s: [f64; 2],
    pub correction_deg: [f64; 2],
    /// Each stance foot's slip since its stance began (mm).
    pub slip_mm: [f64; 2],
    /// The same as world x, y vectors (mm): the direction tells creep from a rocking foot.
    pub slip_xy_mm: [[f64; 2]; 2],
    /// Root position minus the planned base position (mm, world x, y).
    pub base_error_mm: [f64; 2],
    /// The floor's force on each foot (world x, y, z; N).
    pub foot_force_n: [[f64; 3]; 2],
    /// Each foot's centre of pressure from its sole centre (world x, y; mm).
    pub cop_from_centre_mm: [[f64; 2]; 2],
    /// Each foot's floor contact points.
    pub foot_contacts: [usize; 2],
}

/// A stance foot counts as loaded for `friction_use_max` from this share of the weight on:
/// a foot touching down or lifting off carries less, and its friction is not the stance's.
const LOADED_FOOT_SHARE: f64 = 0.25;

/// Self-contact events listed by name in the report (the count covers them all).
const MAX_CONTACT_EVENTS: usize = 5;

/// The trajectory's columns must be the robot's joints, in profile order.
pub(crate) fn check_columns(traj: &Trajectory, robot: &Robot) -> Result<(), SimError> {
    traj.validate("trajectory")
        .map_err(|e| SimError::Mismatch {
            robot: robot.name.clone(),
            problem: e.to_string(),
        })?;
    let names = robot.joint_names();
    if traj.joint_names != names {
        return Err(SimError::Mismatch {
            robot: robot.name.clone(),
            problem: format!(
                "joint columns {:?} are not the robot's joints {:?}",
                traj.joint_names, names
            ),
        });
    }
    Ok(())
}

/// Run the MuJoCo check.
pub fn check_mujoco(
    mj: &Mujoco,
    traj: &Trajectory,
    robot: &Robot,
    opts: &CheckOptions,
) -> Result<Report, SimError> {
    run_mujoco(mj, traj, robot, opts).map(|(r, _)| r)
}

/// Tilt of the base from vertical (deg) from a `[w, x, y, z]` quaternion.
fn tilt_deg(q: &[f64]) -> f64 {
    let n2: f64 = q.iter().map(|v| v * v).sum();
    let (x, y) = (q[1], q[2]);
    let up_z = 1.0 - 2.0 * (x * x + y * y) / n2.max(1e-12);
    up_z.clamp(-1.0, 1.0).acos().to_degrees()
}

/// Build the model and set it on the first frame, without stepping.
pub(crate) fn start_state(
    mj: &Mujoco,
    traj: &Trajectory,
    robot: &Robot,
    opts: &MjcfOptions,
) -> Result<(Simulation, RobotMjcf, Vec<f64>), SimError> {
    let m = robot_mjcf(robot, opts)?;
    let mut sim = Simulation::from_xml(mj, &m.xml, std::path::Path::new(""), &robot.name)?;
    let q0 = qpos_for(&m, traj, 0, 0.0005);
    sim.set_qpos(&q0);
    sim.set_qvel(&vec![0.0; sim.nv]);
    sim.set_ctrl(&traj.angles[0]);
    sim.forward();
    Ok((sim, m, q0))
}

/// MuJoCo qpos for frame `i`: the trajectory's base pose (lifted by `lift_m`) and angles.
pub(crate) fn qpos_for(m: &RobotMjcf, traj: &Trajectory, i: usize, lift_m: f64) -> Vec<f64> {
    let p = traj.base_position[i];
    let q = traj.base_orientation[i];
    let mut out = vec![p[0], p[1], p[2] + lift_m, q[0], q[1], q[2], q[3]];
    out.extend(m.hinge_order.iter().map(|&d| traj.angles[i][d]));
    out
}

/// Base pose and profile-order angles from a qpos row.
fn pose_of(m: &RobotMjcf, qpos: &[f64]) -> crate::Pose {
    use dancebot_retarget::external::nalgebra::{
        Isometry3, Quaternion, Translation3, UnitQuaternion,
    };
    let rot = UnitQuaternion::from_quaternion(Quaternion::new(qpos[3], qpos[4], qpos[5], qpos[6]));
    let base = Isometry3::from_parts(Translation3::new(qpos[0], qpos[1], qpos[2]), rot);
    let mut q = vec![0.0; m.hinge_order.len()];
    for (k, &d) in m.hinge_order.iter().enumerate() {
        q[d] = qpos[7 + k];
    }
    (base, q)
}

/// The check, also returning the recorded poses when `opts.record_fps > 0`.
pub fn run_mujoco(
    mj: &Mujoco,
    traj: &Trajectory,
    robot: &Robot,
    opts: &CheckOptions,
) -> Result<(Report, Recording), SimError> {
    let wall = Instant::now();
    check_columns(traj, robot)?;
    let t = &opts.thresholds;
    let (mut sim, m, _) = start_state(mj, traj, robot, &opts.mjcf)?;
    let nj = robot.joints.len();
    let steps_per_tick = ((1.0 / opts.control_rate_hz) / m.timestep_s)
        .round()
        .max(1.0) as usize;
    let tick_s = steps_per_tick as f64 * m.timestep_s;
    let bodies = GeomBodies::of(&sim, &m, robot)?;
    let sole_c = [
        sim.site_id(&m.sole_sites[0][0])?,
        sim.site_id(&m.sole_sites[1][0])?,
    ];

    let mut report = Report::new(
        Backend::Mujoco,
        &robot.name,
        traj.frames(),
        traj.duration_s(),
        t,
    );
    report.mujoco_version = Some(mj.version());
    let mut rec = Recording {
        fps: opts.record_fps,
        xml: m.xml.clone(),
        ..Recording::default()
    };
    let mut qpos = vec![0.0; sim.nq];

    // The servos lag their commands: the arms and head are commanded ahead so their
    // executed pose is on time (the legs stay on the plan's time, see `Robot::command_lead`).
    let lead = opts.command_lead_s.unwrap_or(robot.command_lead.s);
    report.command_lead_ms = Some(lead * 1e3);
    let leads: Vec<f64> = (0..nj)
        .map(|i| if robot.is_leg_joint(i) { 0.0 } else { lead })
        // (= `robot.command_lead_s(i)` unless the options override the lead)
        .collect();
    let mut target = vec![0.0; nj];
    sample_ahead(traj, 0.0, &leads, &mut target);
    sim.set_ctrl(&target);
    // Settle on the first commanded pose, held.
    let settle_steps = (opts.settle_s / m.timestep_s).round() as usize;
    for _ in 0..settle_steps {
        sim.step();
    }
    sim.qpos_into(&mut qpos);
    let standing_z = qpos[2];

    // The plan's goals before the stabilizer: tracking is judged against the dance.
    let mut planned = vec![0.0; nj];
    let mut fig = Figures {
        feet: [0, 1].map(|_| StanceSlip::new(t.foot_slip_window_s)),
        ..Figures::default()
    };
    let weight_n = robot.total_mass_kg() * opts.mjcf.mass_scale * 9.81;
    let mut balance = Balance::start(robot, opts, tick_s)?;
    report.stabilizer = balance.is_some();
    let mut qvel = vec![0.0; sim.nv];
    let mut pushes: Vec<Push> = opts.pushes.clone();
    pushes.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
    let mut pushes = pushes.into_iter().peekable();
    let mut fell_at = None;
    let end_s = (traj.frames() - 1) as f64 / traj.fps;
    let n_ticks = (end_s / tick_s).floor() as usize + 1;
    let mut next_rec = 0.0;
    let bad0 = sim.bad_qacc_count();

    for k in 0..n_ticks {
        let t_s = k as f64 * tick_s;
        sample_into(traj, t_s, &mut planned);
        sample_ahead(traj, t_s, &leads, &mut target);

        let step = match &mut balance {
            Some(b) => b.cycle(&mut sim, &qpos, &mut qvel, traj, t_s, &mut target),
            None => Default::default(),
        };
        while let Some(push) = pushes.next_if(|p| p.at_s <= t_s) {
            sim.qvel_into(&mut qvel);
            qvel[0] += push.dv_m_s[0];
            qvel[1] += push.dv_m_s[1];
            sim.set_qvel(&qvel);
        }
        sim.set_ctrl(&target);
        for _ in 0..steps_per_tick {
            sim.step();
        }
        fig.ticks += 1;
        let t_after = t_s + tick_s;
        sim.qpos_into(&mut qpos);
        if opts.record_fps > 0.0 && t_s + 1e-9 >= next_rec {
            rec.qpos.push(qpos.clone());
            rec.poses.push(pose_of(&m, &qpos));
            next_rec += 1.0 / opts.record_fps;
        }

        // Fall: base too low or tilted too far, or the physics blew up.
        let tilt = tilt_deg(&qpos[3..7]);
        fig.max_tilt = fig.max_tilt.max(tilt);
        let blew_up = qpos.iter().any(|v| !v.is_finite()) || sim.bad_qacc_count() > bad0;
        if blew_up || qpos[2] < t.fall_height_fraction * standing_z || tilt > t.fall_tilt_deg {
            fell_at = fell_at.or(Some(t_after));
            if opts.stop_on_fall || blew_up {
                break;
            }
        }
        if fell_at.is_some() {
            // Keep simulating for the picture only; figures stop at the fall.
            continue;
        }
        fig.track(&m, &qpos, &planned, sim.actuator_force());
        fig.self_contacts(&mut sim, &bodies, t_after, &mut report);
        let stance = traj.stance[frame_at(traj, t_after.min(end_s))];
        let slips = fig.slip(&mut sim, sole_c, stance, t_after);
        fig.friction_use(opts.mjcf.floor_friction, weight_n, stance);
        if opts.trace {
            let plan = traj.base_pose(frame_at(traj, t_after.min(end_s)));
            let deg = |v: [f64; 2]| [v[0].to_degrees(), v[1].to_degrees()];
            rec.trace.push(TraceRow {
                t_s: t_after,
                stance,
                tilt_error_deg: deg(step.tilt_error),
                rate_error_deg_s: deg(step.rate_error),
                correction_deg: deg(step.correction),
                slip_mm: slips.map(|v| (v[0] * v[0] + v[1] * v[1]).sqrt() * 1000.0),
                slip_xy_mm: slips.map(|v| v.map(|c| c * 1000.0)),
                base_error_mm: [
                    (qpos[0] - plan.translation.x) * 1000.0,
                    (qpos[1] - plan.translation.y) * 1000.0,
                ],
                foot_force_n: fig.foot_force,
                cop_from_centre_mm: std::array::from_fn(|s| {
                    let p = sim.site_xpos(sole_c[s]);
                    let n = fig.foot_force[s][2].max(1e-9);
                    [
                        (fig.foot_cop[s][0] / n - p[0]) * 1000.0,
                        (fig.foot_cop[s][1] / n - p[1]) * 1000.0,
                    ]
                }),
                foot_contacts: fig.foot_contacts,
            });
        }
    }

    report.fell = Some(fell_at.is_some());
    report.fell_at_s = fell_at;
    if let Some(b) = &balance {
        b.write_into(&mut report);
    }
    for s in 0..2 {
        fig.end_stance(s);
    }
    fig.write_into(&mut report, &m.actuators);
    let simulated = (fig.ticks as f64 * tick_s).max(tick_s);
    report.realtime_factor = simulated / wall.elapsed().as_secs_f64().max(1e-9);
    report.judge();
    Ok((report, rec))
}

/// The stabilizer in the loop and the IMU it reads.
struct Balance {
    stabilizer: Stabilizer,
    imu: SimImu,
    correction_max: f64,
    clamped: usize,
    fall_detected_at: Option<f64>,
}

impl Balance {
    fn start(robot: &Robot, opts: &CheckOptions, tick_s: f64) -> Result<Option<Balance>, SimError> {
        let Some(spec) = robot.imu.as_ref().filter(|_| opts.stabilizer) else {
            return Ok(None);
        };
        let stabilizer = Stabilizer::new(robot, 1.0 / tick_s).map_err(|e| SimError::Mismatch {
            robot: robot.name.clone(),
            problem: e.to_string(),
        })?;
        Ok(Some(Balance {
            stabilizer,
            imu: SimImu::new(spec, &opts.imu_noise, tick_s, opts.extra_latency_s),
            correction_max: 0.0,
            clamped: 0,
            fall_detected_at: None,
        }))
    }

    /// One control cycle: read the IMU from the state the last tick left, correct the
    /// plan's goals in `target`.
    fn cycle(
        &mut self,
        sim: &mut Simulation,
        qpos: &[f64],
        qvel: &mut [f64],
        traj: &Trajectory,
        t_s: f64,
        target: &mut [f64],
    ) -> BalanceStep {
        sim.qvel_into(qvel);
        let sample = self.imu.sense(qpos, qvel);
        let reference = Reference::at(traj, t_s);
        let step = self.stabilizer.update(Some(&sample), &reference, target);
        self.correction_max = self
            .correction_max
            .max(step.correction[0].hypot(step.correction[1]));
        self.clamped += step.clamped;
        if step.fallen && self.fall_detected_at.is_none() {
            self.fall_detected_at = Some(t_s);
        }
        step
    }

    fn write_into(&self, report: &mut Report) {
        report.balance_correction_deg_max = Some(self.correction_max.to_degrees());
        report.balance_clamped_goals = Some(self.clamped);
        report.balance_fall_detected_at_s = self.fall_detected_at;
    }
}

/// Which robot body each geom belongs to, for telling self-contacts apart.
struct GeomBodies {
    floor: usize,
    /// Index into `names` of each foot's body (left, right).
    feet: [Option<usize>; 2],
    names: Vec<String>,
    /// Geom id → index into `names`.
    of_geom: Vec<Option<usize>>,
}

impl GeomBodies {
    fn of(sim: &Simulation, m: &RobotMjcf, robot: &Robot) -> Result<GeomBodies, SimError> {
        let floor = sim.geom_id("floor")?;
        let mut names: Vec<String> = Vec::new();
        let mut of_geom: Vec<Option<usize>> = Vec::new();
        for (g, b) in &m.geoms {
            let id = sim.geom_id(g)?;
            let bi = match names.iter().position(|x| x == b) {
                Some(i) => i,
                None => {
                    names.push(b.clone());
                    names.len() - 1
                }
            };
            if of_geom.len() <= id {
                of_geom.resize(id + 1, None);
            }
            of_geom[id] = Some(bi);
        }
        let feet = [0, 1].map(|s| names.iter().position(|b| *b == robot.feet[s].link));
        Ok(GeomBodies {
            floor,
            feet,
            names,
            of_geom,
        })
    }

    fn body(&self, g: i32) -> Option<usize> {
        usize::try_from(g)
            .ok()
            .and_then(|g| self.of_geom.get(g).copied().flatten())
    }
}

/// The figures a MuJoCo run accumulates tick by tick until the end or a fall.
#[derive(Default)]
struct Figures {
    err_sum: f64,
    err_n: usize,
    err_max: f64,
    sat_ticks: usize,
    /// Ticks each actuator (profile order) spent at its force limit.
    sat_by_joint: Vec<usize>,
    ticks: usize,
    max_tilt: f64,
    slip_max: f64,
    /// Each foot's slip in its stance.
    feet: [StanceSlip; 2],
    creep_max: Option<f64>,
    friction_use_max: f64,
    /// Whether each foot touches the floor now.
    on_floor: [bool; 2],
    /// The floor's force on each foot now (world, N).
    foot_force: [[f64; 3]; 2],
    /// Each foot's centre of pressure now (world x, y; m) and its floor contact count.
    foot_cop: [[f64; 2]; 2],
    foot_contacts: [usize; 2],
    contacts: Vec<Contact>,
    touching: HashSet<(usize, usize)>,
    now_touching: HashSet<(usize, usize)>,
}

impl Figures {
    /// Tracking against the plan's goals (before the stabilizer), and torque saturation.
    fn track(&mut self, m: &RobotMjcf, qpos: &[f64], target: &[f64], forces: &[f64]) {
        for (k, &d) in m.hinge_order.iter().enumerate() {
            let e = (qpos[7 + k] - target[d]).abs().to_degrees();
            self.err_sum += e;
            self.err_n += 1;
            self.err_max = self.err_max.max(e);
        }
        self.sat_by_joint.resize(forces.len(), 0);
        let mut any = false;
        for (j, (f, d)) in forces.iter().zip(&m.dynamics).enumerate() {
            if f.abs() >= 0.999 * d.force_limit_nm {
                self.sat_by_joint[j] += 1;
                any = true;
            }
        }
        if any {
            self.sat_ticks += 1;
        }
    }

    /// Self-contacts: each robot body pair counts when it starts touching.
    fn self_contacts(
        &mut self,
        sim: &mut Simulation,
        bodies: &GeomBodies,
        t_after: f64,
        report: &mut Report,
    ) {
        sim.contacts(&mut self.contacts);
        self.now_touching.clear();
        self.on_floor = [false; 2];
        self.foot_force = [[0.0; 3]; 2];
        self.foot_cop = [[0.0; 2]; 2];
        self.foot_contacts = [0; 2];
        for c in &self.contacts {
            let floor = [0, 1].map(|k| c.geom[k] as usize == bodies.floor);
            if floor[0] || floor[1] {
                let other = bodies.body(c.geom[if floor[0] { 1 } else { 0 }]);
                for s in 0..2 {
                    if other.is_some() && other == bodies.feet[s] {
                        self.on_floor[s] = true;
                        // MuJoCo's force acts on the second geom: flip it when the foot is first.
                        let f = sim.contact_force(c);
                        let sign = if floor[0] { 1.0 } else { -1.0 };
                        for k in 0..3 {
                            self.foot_force[s][k] += sign * f[k];
                        }
                        let fz = (sign * f[2]).max(0.0);
                        self.foot_cop[s][0] += fz * c.pos[0];
                        self.foot_cop[s][1] += fz * c.pos[1];
                        self.foot_contacts[s] += 1;
                    }
                }
                continue;
            }
            if let (Some(a), Some(b)) = (bodies.body(c.geom[0]), bodies.body(c.geom[1])) {
                if a != b {
                    self.now_touching.insert((a.min(b), a.max(b)));
                }
            }
        }
        for &(a, b) in self.now_touching.difference(&self.touching) {
            report.self_collision_contacts += 1;
            // Which links touched and when: what a user needs to fix the dance or the limits.
            if report.self_collision_events.len() < MAX_CONTACT_EVENTS {
                report.self_collision_events.push(format!(
                    "{} / {} at {:.2} s",
                    bodies.names[a], bodies.names[b], t_after
                ));
            }
        }
        std::mem::swap(&mut self.touching, &mut self.now_touching);
    }

    /// Each stance foot's slip now (see [`StanceSlip::update`]; 0 in swing), and the creep
    /// rate of each stance that ends.
    fn slip(
        &mut self,
        sim: &mut Simulation,
        sole_c: [usize; 2],
        stance: [bool; 2],
        t_s: f64,
    ) -> [[f64; 2]; 2] {
        let mut now = [[0.0; 2]; 2];
        for s in 0..2 {
            if !stance[s] {
                self.end_stance(s);
                continue;
            }
            let p = sim.site_xpos(sole_c[s]);
            now[s] = self.feet[s].update(t_s, [p[0], p[1]], self.on_floor[s]);
            self.slip_max = self.slip_max.max(now[s][0].hypot(now[s][1]));
        }
        now
    }

    fn end_stance(&mut self, s: usize) {
        if let Some(rate) = self.feet[s].end() {
            self.creep_max = Some(self.creep_max.map_or(rate, |c: f64| c.max(rate)));
        }
    }

    /// Friction the loaded feet use now (see `Report::friction_use_max`).
    fn friction_use(&mut self, mu: f64, weight_n: f64, stance: [bool; 2]) {
        for (f, _) in self.foot_force.iter().zip(stance).filter(|(_, s)| *s) {
            if f[2] >= LOADED_FOOT_SHARE * weight_n {
                let used = f[0].hypot(f[1]) / (mu * f[2]);
                self.friction_use_max = self.friction_use_max.max(used);
            }
        }
    }

    fn write_into(&self, report: &mut Report, actuators: &[String]) {
        report.max_tilt_deg = Some(self.max_tilt);
        report.foot_slip_mm_max = self.slip_max * 1000.0;
        report.foot_creep_mm_per_min = self.creep_max;
        report.friction_use_max = Some(self.friction_use_max);
        report.tracking_error_deg_mean = Some(if self.err_n > 0 {
            self.err_sum / self.err_n as f64
        } else {
            0.0
        });
        report.tracking_error_deg_max = Some(self.err_max);
        report.torque_saturation_fraction = Some(self.sat_ticks as f64 / self.ticks.max(1) as f64);
        // Which servos ran out of torque, most first: what a user changes (the dance's
        // speed, the servo) when the check fails on saturation.
        let mut saturated: Vec<(usize, usize)> = (self.sat_by_joint.iter().copied().enumerate())
            .filter(|&(_, ticks)| ticks > 0)
            .collect();
        saturated.sort_by_key(|&(_, ticks)| std::cmp::Reverse(ticks));
        for (j, ticks) in saturated.into_iter().take(3) {
            report.worst_joints.push(format!(
                "torque saturated: {} ({:.1} % of the time)",
                actuators[j],
                100.0 * ticks as f64 / self.ticks.max(1) as f64
            ));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::tilt_deg;

    #[test]
    fn tilt_of_a_quarter_turn_about_x_is_90_degrees() {
        let h = std::f64::consts::FRAC_1_SQRT_2;
        assert!((tilt_deg(&[h, h, 0.0, 0.0]) - 90.0).abs() < 1e-9);
        assert!(tilt_deg(&[1.0, 0.0, 0.0, 0.0]).abs() < 1e-6);
        // Yaw alone is no tilt.
        assert!(tilt_deg(&[h, 0.0, 0.0, h]).abs() < 1e-6);
    }
}
