//! The player: streams a [`Trajectory`] to a [`ServoBus`] on absolute deadlines.
//!
//! It owns time and safety, never bytes. Order of business: check the bus budget, check
//! the servos on the bus against the profile (ids, model numbers), read present positions,
//! torque on, ramp slowly (≥ 2 s) to the first frame, start the music clock, then one cycle
//! per deadline: sample the 30 fps trajectory by linear interpolation at the cycle's
//! scheduled time, clamp every goal to the joint limits, the speed limit and a max step,
//! sync-write the goals, read the servos' state and watch it. A fault, the end of the
//! dance or Ctrl-C leads to the profile's safe stop, logged with its cause.

use crate::bus::{cycle_bytes, wire_time, ServoBus};
use crate::clock::Clock;
use crate::table::{self, ControlTable, HwFault, Protocol};
use crate::ServoError;
use dancebot_retarget::{BusKind, JointSpec, Robot, SafeStop, Trajectory};
use serde::Serialize;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// Highest control rate accepted (the OP3's 8 ms cycle).
pub const MAX_RATE_HZ: f64 = 125.0;

#[derive(Debug, Clone, PartialEq)]
pub struct PlayOptions {
    /// Control rate (Hz), 1..=125.
    pub rate_hz: f64,
    /// Shortest ramp from the present pose to the first frame (s).
    pub ramp_min_s: f64,
    /// Fraction of each joint's speed limit used while ramping in.
    pub ramp_speed_fraction: f64,
    /// Fraction of the servo's no-load speed a goal may move at.
    pub speed_fraction: f64,
    /// Largest goal change per cycle (rad), whatever the speed limit allows.
    pub max_step_rad: f64,
    /// Consecutive cycles without a good status from one servo before stopping.
    pub max_failures: u32,
    /// Re-reads of a servo within a cycle after a missing or bad status.
    pub retries: u32,
    /// Stop when a servo reports more than this (°C).
    pub max_temperature_c: f64,
    /// Delay between the end of the ramp and the music's t = 0 (s), for starting audio.
    pub start_delay_s: f64,
    /// Servo lag compensation: command the pose this far ahead of the music (s).
    pub latency_s: f64,
    /// Share of the cycle the bus may take; a rate needing more is refused.
    pub budget_fraction: f64,
    /// How far outside its soft limits a joint may be at start (rad); more is refused.
    pub start_tolerance_rad: f64,
    /// Wait per absent id while scanning for servos the profile lacks (Feetech pings ids
    /// one by one: 253 ids × this at start-up).
    pub scan_timeout: Duration,
}

impl Default for PlayOptions {
    fn default() -> Self {
        Self {
            rate_hz: 50.0,
            ramp_min_s: 2.0,
            ramp_speed_fraction: 0.25,
            speed_fraction: 1.0,
            max_step_rad: 0.1,
            max_failures: 2,
            retries: 1,
            max_temperature_c: 70.0,
            start_delay_s: 0.0,
            latency_s: 0.0,
            budget_fraction: 0.8,
            start_tolerance_rad: 0.05,
            scan_timeout: Duration::from_millis(5),
        }
    }
}

/// Why the player stopped.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "cause", rename_all = "snake_case")]
pub enum StopCause {
    Finished,
    Interrupted,
    /// `cycles` consecutive cycles without a status from this servo.
    NoResponse {
        motor_id: u8,
        cycles: u32,
        last_error: String,
    },
    /// `cycles` consecutive cycles of garbled status packets from this servo.
    CorruptStatus {
        motor_id: u8,
        cycles: u32,
        last_error: String,
    },
    HardwareError {
        motor_id: u8,
        faults: Vec<HwFault>,
        bits: u8,
    },
    OverTemperature {
        motor_id: u8,
        temperature_c: f64,
        limit_c: f64,
    },
    /// The serial port failed (adapter unplugged).
    PortLost {
        detail: String,
    },
}

impl std::fmt::Display for StopCause {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StopCause::Finished => write!(f, "trajectory finished"),
            StopCause::Interrupted => write!(f, "interrupted (Ctrl-C)"),
            StopCause::NoResponse {
                motor_id,
                cycles,
                last_error,
            } => {
                write!(f, "servo {motor_id}: no good status for {cycles} consecutive cycles ({last_error})")
            }
            StopCause::CorruptStatus {
                motor_id,
                cycles,
                last_error,
            } => {
                write!(f, "servo {motor_id}: corrupt status packets for {cycles} consecutive cycles ({last_error})")
            }
            StopCause::HardwareError {
                motor_id,
                faults,
                bits,
            } => {
                let names: Vec<String> = faults.iter().map(|x| x.to_string()).collect();
                write!(
                    f,
                    "servo {motor_id}: hardware error {bits:#04x} ({})",
                    names.join(", ")
                )
            }
            StopCause::OverTemperature {
                motor_id,
                temperature_c,
                limit_c,
            } => {
                write!(f, "servo {motor_id}: temperature {temperature_c:.0} °C over the {limit_c:.0} °C limit")
            }
            StopCause::PortLost { detail } => write!(f, "serial port lost: {detail}"),
        }
    }
}

/// Bytes and time one control cycle needs on the bus.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Budget {
    pub servos: usize,
    pub baud: u32,
    pub bytes_sent: usize,
    pub bytes_received: usize,
    pub bus_ms: f64,
    pub period_ms: f64,
    /// Highest rate whose cycle fits within `budget_fraction` of the period.
    pub max_rate_hz: f64,
}

impl std::fmt::Display for Budget {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "bus budget: {} servos at {} baud: {} bytes out + {} bytes in per cycle = {:.2} ms of a {:.2} ms cycle (max {:.0} Hz)",
            self.servos, self.baud, self.bytes_sent, self.bytes_received, self.bus_ms, self.period_ms, self.max_rate_hz
        )
    }
}

/// One line of the player's log.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Event {
    pub t_s: f64,
    pub cycle: u64,
    pub text: String,
}

/// What happened during a run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlayReport {
    pub budget: Budget,
    pub stop: StopCause,
    /// Cycle (counted from the first ramp cycle) and clock time at which the stop began.
    pub stop_cycle: u64,
    pub stop_at_s: f64,
    /// Clock time of music t = 0.
    pub music_start_s: f64,
    pub cycles: u64,
    /// Deadlines missed by more than a period (their cycles were skipped, not bunched).
    pub skipped_cycles: u64,
    /// Lateness of each cycle's start after its deadline (s): p50, p99, max.
    pub jitter_s: [f64; 3],
    /// Goals changed by the limit, speed or step clamp during playback.
    pub clamped_goals: u64,
    pub retries: u64,
    pub events: Vec<Event>,
}

/// A joint as the player drives it.
struct Drive<'r> {
    spec: &'r JointSpec,
    column: usize,
    speed_rad_s: f64,
}

/// Map the profile's bus kind to a protocol.
pub fn protocol_of(bus: BusKind) -> Protocol {
    match bus {
        BusKind::Dynamixel2 => Protocol::Dynamixel,
        BusKind::FeetechSts => Protocol::Feetech,
        BusKind::FeetechScs => Protocol::FeetechScs,
    }
}

/// The control table of a profile joint.
pub fn table_of(robot: &Robot, spec: &JointSpec) -> Result<ControlTable, ServoError> {
    table::by_model(protocol_of(robot.bus), spec.servo.model_number).ok_or_else(|| {
        ServoError::Model {
            robot: robot.name.clone(),
            problem: format!(
                "joint {}: no control table for {} (model {})",
                spec.name, spec.servo.name, spec.servo.model_number
            ),
        }
    })
}

/// Servos grouped by control table: one sync write and one group read per group.
fn groups(robot: &Robot) -> Result<Vec<(ControlTable, Vec<usize>)>, ServoError> {
    let mut out: Vec<(ControlTable, Vec<usize>)> = Vec::new();
    for (i, j) in robot.joints.iter().enumerate() {
        let t = table_of(robot, j)?;
        match out
            .iter_mut()
            .find(|(g, _)| g.model_number == t.model_number)
        {
            Some((_, v)) => v.push(i),
            None => out.push((t, vec![i])),
        }
    }
    Ok(out)
}

/// Bytes and time per cycle for this robot at `rate_hz`.
pub fn budget(robot: &Robot, rate_hz: f64, budget_fraction: f64) -> Result<Budget, ServoError> {
    let (mut sent, mut recv) = (0, 0);
    for (t, idx) in groups(robot)? {
        let (s, r) = cycle_bytes(&t, idx.len());
        sent += s;
        recv += r;
    }
    let bus_s = wire_time(sent + recv, robot.baud).as_secs_f64();
    Ok(Budget {
        servos: robot.joints.len(),
        baud: robot.baud,
        bytes_sent: sent,
        bytes_received: recv,
        bus_ms: bus_s * 1e3,
        period_ms: 1e3 / rate_hz,
        max_rate_hz: (budget_fraction / bus_s).min(MAX_RATE_HZ),
    })
}

/// Linear interpolation of one trajectory column at time `t_s` (clamped to its ends).
pub fn sample(traj: &Trajectory, column: usize, t_s: f64) -> f64 {
    let n = traj.angles.len();
    let f = (t_s * traj.fps).max(0.0);
    let i = f.floor() as usize;
    if i + 1 >= n {
        return traj.angles[n - 1][column];
    }
    let a = f - i as f64;
    traj.angles[i][column] * (1.0 - a) + traj.angles[i + 1][column] * a
}

/// The safety clamp: limits, then at most `max_step` from the previous goal, then limits
/// again (a previous goal is always inside them once the ramp has started inside).
pub fn clamp_goal(target: f64, prev: f64, limits: (f64, f64), max_step: f64) -> f64 {
    let t = target.clamp(limits.0, limits.1);
    t.clamp(prev - max_step, prev + max_step)
}

/// Consecutive failed cycles per joint.
struct Monitor {
    failures: Vec<u32>,
}

pub struct Player<'a> {
    bus: &'a mut dyn ServoBus,
    robot: &'a Robot,
    opts: PlayOptions,
    clock: &'a dyn Clock,
    groups: Vec<(ControlTable, Vec<usize>)>,
    drives: Vec<Drive<'a>>,
    period: Duration,
    /// Scheduled time of cycle 0.
    origin: Duration,
    cycle: u64,
    goals_rad: Vec<f64>,
    lateness: Vec<f64>,
    skipped: u64,
    retries: u64,
    clamped: u64,
    events: Vec<Event>,
}

impl<'a> Player<'a> {
    /// Check options, trajectory and bus budget; touches no servo yet.
    pub fn new(
        bus: &'a mut dyn ServoBus,
        robot: &'a Robot,
        traj: &Trajectory,
        opts: PlayOptions,
        clock: &'a dyn Clock,
    ) -> Result<Self, ServoError> {
        if !(opts.rate_hz.is_finite() && opts.rate_hz >= 1.0 && opts.rate_hz <= MAX_RATE_HZ) {
            return Err(ServoError::Options(format!(
                "rate {} Hz is outside 1..={MAX_RATE_HZ} Hz",
                opts.rate_hz
            )));
        }
        // `contains` is false for NaN, so these reject it too.
        let fraction = |v: f64| v > 0.0 && v <= 1.0;
        if !fraction(opts.speed_fraction) || !fraction(opts.ramp_speed_fraction) {
            return Err(ServoError::Options(
                "speed fractions must be in (0, 1]".into(),
            ));
        }
        if !(2.0..=f64::MAX).contains(&opts.ramp_min_s) {
            return Err(ServoError::Options(format!(
                "ramp of {} s is shorter than the 2 s minimum",
                opts.ramp_min_s
            )));
        }
        if opts.max_failures == 0
            || !(f64::MIN_POSITIVE..=f64::MAX).contains(&opts.max_step_rad)
            || !opts.latency_s.is_finite()
            || !(0.0..=f64::MAX).contains(&opts.start_delay_s)
        {
            return Err(ServoError::Options(
                "max_failures, max_step_rad must be positive; latency finite; start delay ≥ 0"
                    .into(),
            ));
        }
        let bus_proto = bus.protocol();
        if bus_proto != protocol_of(robot.bus) {
            return Err(ServoError::Options(format!(
                "robot {} uses {}, the bus speaks {bus_proto:?}",
                robot.name,
                robot.bus.as_str()
            )));
        }
        if traj.angles.is_empty() || !(f64::MIN_POSITIVE..=f64::MAX).contains(&traj.fps) {
            return Err(ServoError::Trajectory {
                robot: robot.name.clone(),
                problem: "no frames or no frame rate".into(),
            });
        }
        let mut drives = Vec::with_capacity(robot.joints.len());
        for (i, spec) in robot.joints.iter().enumerate() {
            let column = traj
                .joint_index(&spec.name)
                .ok_or_else(|| ServoError::Trajectory {
                    robot: robot.name.clone(),
                    problem: format!("no column for joint {}", spec.name),
                })?;
            if let Some(row) = traj
                .angles
                .iter()
                .position(|r| r.get(column).is_none_or(|v| !v.is_finite()))
            {
                return Err(ServoError::Trajectory {
                    robot: robot.name.clone(),
                    problem: format!("frame {row}: joint {} is missing or not finite", spec.name),
                });
            }
            drives.push(Drive {
                spec,
                column,
                speed_rad_s: robot.no_load_speed_rad_s(i) * opts.speed_fraction,
            });
        }
        let b = budget(robot, opts.rate_hz, opts.budget_fraction)?;
        if b.bus_ms > b.period_ms * opts.budget_fraction {
            return Err(ServoError::OverBudget {
                budget: b,
                rate_hz: opts.rate_hz,
                budget_fraction: opts.budget_fraction,
            });
        }
        let n = drives.len();
        Ok(Self {
            bus,
            robot,
            period: Duration::from_secs_f64(1.0 / opts.rate_hz),
            opts,
            clock,
            groups: groups(robot)?,
            drives,
            origin: Duration::ZERO,
            cycle: 0,
            goals_rad: vec![0.0; n],
            lateness: Vec::new(),
            skipped: 0,
            retries: 0,
            clamped: 0,
            events: Vec::new(),
        })
    }

    fn log(&mut self, text: String) {
        let t_s = self.clock.now().as_secs_f64();
        self.events.push(Event {
            t_s,
            cycle: self.cycle,
            text,
        });
    }

    /// Check the bus against the profile ([`crate::preflight::check_bus`]): every profile
    /// servo answers with its model number and no other id answers. [`Player::run`] calls
    /// it before anything moves.
    pub fn preflight(&mut self) -> Result<(), ServoError> {
        let problems =
            crate::preflight::check_bus(&mut *self.bus, self.robot, self.opts.scan_timeout)?;
        if problems.is_empty() {
            Ok(())
        } else {
            Err(ServoError::Mismatch {
                robot: self.robot.name.clone(),
                problems,
            })
        }
    }

    /// Present positions (rad) of all joints, with retries.
    fn present_rad(&mut self) -> Result<Vec<f64>, ServoError> {
        let mut out = vec![f64::NAN; self.drives.len()];
        for (t, idx) in self.groups.clone() {
            let reg = t.present_position;
            for &i in &idx {
                let spec = self.drives[i].spec;
                let mut last = None;
                for _ in 0..=self.opts.retries.max(2) {
                    match self.bus.read(spec.motor_id, reg.addr, u16::from(reg.size)) {
                        Ok(r) => {
                            out[i] = spec.ticks_to_rad(t.decode(reg, &r.data));
                            last = None;
                            break;
                        }
                        Err(e) if e.is_port() => return Err(e),
                        Err(e) => last = Some(e),
                    }
                }
                if let Some(e) = last {
                    return Err(ServoError::Servo {
                        motor_id: spec.motor_id,
                        joint: spec.name.clone(),
                        problem: format!("cannot read present position: {e}"),
                    });
                }
            }
        }
        Ok(out)
    }

    /// Run a setup transaction, retrying missing or garbled replies.
    fn retry<T>(
        &mut self,
        mut f: impl FnMut(&mut dyn ServoBus) -> Result<T, ServoError>,
    ) -> Result<T, ServoError> {
        let mut tries = 0;
        loop {
            match f(&mut *self.bus) {
                Err(e) if !e.is_port() && tries < self.opts.retries.max(2) => {
                    tries += 1;
                    self.retries += 1;
                }
                r => return r,
            }
        }
    }

    /// Put every servo in position mode and switch torque on.
    fn torque_on(&mut self) -> Result<(), ServoError> {
        for (t, idx) in self.groups.clone() {
            for &i in &idx {
                let id = self.drives[i].spec.motor_id;
                let mode = self.retry(|b| b.read(id, t.operating_mode.addr, 1))?;
                if mode.data.first() != Some(&t.position_mode) {
                    self.retry(|b| b.write(id, t.torque_enable.addr, &[0]))?;
                    self.retry(|b| b.write(id, t.operating_mode.addr, &[t.position_mode]))?;
                }
                self.retry(|b| b.set_torque(&t, &[id], true))?;
            }
        }
        Ok(())
    }

    /// Sleep to the next deadline; returns its scheduled time. Missed deadlines are skipped
    /// so a stall never produces a burst of catch-up cycles.
    fn next_deadline(&mut self) -> (Duration, u32) {
        self.cycle += 1;
        let mut steps = 1;
        let mut due = self.origin + self.period * self.cycle as u32;
        let now = self.clock.now();
        if now > due + self.period {
            let behind = ((now - due).as_secs_f64() / self.period.as_secs_f64()).floor() as u64;
            self.cycle += behind;
            self.skipped += behind;
            steps += behind as u32;
            due = self.origin + self.period * self.cycle as u32;
        }
        self.clock.sleep_until(due);
        self.lateness
            .push(self.clock.now().saturating_sub(due).as_secs_f64());
        (due, steps)
    }

    /// Clamp targets against the previous goals and send them.
    fn send(
        &mut self,
        targets: &[f64],
        steps: u32,
        speed_scale: f64,
        count_clamps: bool,
    ) -> Result<(), ServoError> {
        let dt = self.period.as_secs_f64() * f64::from(steps);
        for (i, d) in self.drives.iter().enumerate() {
            let max_step =
                (d.speed_rad_s * speed_scale * dt).min(self.opts.max_step_rad * f64::from(steps));
            let g = clamp_goal(targets[i], self.goals_rad[i], d.spec.limits_rad, max_step);
            if count_clamps && (g - targets[i]).abs() > 1e-9 {
                self.clamped += 1;
            }
            self.goals_rad[i] = g;
        }
        for (t, idx) in &self.groups {
            let goals: Vec<(u8, i32)> = idx
                .iter()
                .map(|&i| {
                    let s = self.drives[i].spec;
                    (
                        s.motor_id,
                        s.rad_to_ticks(self.goals_rad[i])
                            .clamp(t.position_range.0, t.position_range.1),
                    )
                })
                .collect();
            self.bus.write_goals(t, &goals)?;
        }
        Ok(())
    }

    /// Read all states and apply the watchdog; `Some(cause)` means stop now.
    fn watch(&mut self, mon: &mut Monitor) -> Option<StopCause> {
        for (t, idx) in self.groups.clone() {
            let ids: Vec<u8> = idx.iter().map(|&i| self.drives[i].spec.motor_id).collect();
            let states = match self.bus.read_states(&t, &ids) {
                Ok(s) => s,
                Err(e) => {
                    return Some(StopCause::PortLost {
                        detail: e.to_string(),
                    })
                }
            };
            for ((k, &i), st) in idx.iter().enumerate().zip(states) {
                let id = ids[k];
                let mut st = st;
                let mut tries = 0;
                while st.is_err() && tries < self.opts.retries {
                    tries += 1;
                    self.retries += 1;
                    st = self
                        .bus
                        .read_states(&t, &[id])
                        .and_then(|mut v| v.pop().ok_or(ServoError::NoResponse { motor_id: id }))
                        .and_then(|r| r);
                }
                match st {
                    Ok(s) => {
                        mon.failures[i] = 0;
                        if s.fault_bits != 0 {
                            return Some(StopCause::HardwareError {
                                motor_id: id,
                                faults: t.faults(s.fault_bits),
                                bits: s.fault_bits,
                            });
                        }
                        if s.temperature_c > self.opts.max_temperature_c {
                            return Some(StopCause::OverTemperature {
                                motor_id: id,
                                temperature_c: s.temperature_c,
                                limit_c: self.opts.max_temperature_c,
                            });
                        }
                    }
                    Err(e) if e.is_port() => {
                        return Some(StopCause::PortLost {
                            detail: e.to_string(),
                        })
                    }
                    Err(e) => {
                        mon.failures[i] += 1;
                        if mon.failures[i] >= self.opts.max_failures {
                            let (cycles, last_error) = (mon.failures[i], e.to_string());
                            return Some(match e {
                                ServoError::Corrupt { .. } => StopCause::CorruptStatus {
                                    motor_id: id,
                                    cycles,
                                    last_error,
                                },
                                _ => StopCause::NoResponse {
                                    motor_id: id,
                                    cycles,
                                    last_error,
                                },
                            });
                        }
                    }
                }
            }
        }
        None
    }

    /// Run the whole show. `on_music_start(t)` is called once with the clock time of the
    /// music's t = 0, just after the ramp. Faults after torque-on end in a report, not an
    /// error.
    pub fn run(
        mut self,
        traj: &Trajectory,
        stop: &AtomicBool,
        on_music_start: &mut dyn FnMut(Duration),
    ) -> Result<PlayReport, ServoError> {
        let b = budget(self.robot, self.opts.rate_hz, self.opts.budget_fraction)?;
        self.preflight()?;
        let present = self.present_rad()?;
        for (i, d) in self.drives.iter().enumerate() {
            let (lo, hi) = d.spec.limits_rad;
            let tol = self.opts.start_tolerance_rad;
            if present[i] < lo - tol || present[i] > hi + tol {
                return Err(ServoError::Servo {
                    motor_id: d.spec.motor_id,
                    joint: d.spec.name.clone(),
                    problem: format!("present position {:.3} rad is outside the soft limits [{lo}, {hi}]; move it by hand or recalibrate", present[i]),
                });
            }
        }
        self.goals_rad = present.clone();
        self.torque_on()?;
        self.origin = self.clock.now();
        self.cycle = 0;
        self.log(format!("torque on; {b}"));
        let mut mon = Monitor {
            failures: vec![0; self.drives.len()],
        };

        // Ramp-in: cosine blend from the present pose to the first frame.
        let lead = self.opts.latency_s.max(0.0);
        let first: Vec<f64> = self
            .drives
            .iter()
            .map(|d| sample(traj, d.column, lead))
            .collect();
        let ramp_s = self
            .drives
            .iter()
            .enumerate()
            .fold(self.opts.ramp_min_s, |acc, (i, d)| {
                let dist =
                    (first[i].clamp(d.spec.limits_rad.0, d.spec.limits_rad.1) - present[i]).abs();
                acc.max(dist / (d.speed_rad_s * self.opts.ramp_speed_fraction))
            });
        self.log(format!("ramping to the first frame over {ramp_s:.2} s"));
        let ramp_start = self.origin;
        let mut music_start = None;
        let duration = traj.angles.len() as f64 / traj.fps;
        let cause = loop {
            let (due, steps) = self.next_deadline();
            if stop.load(Ordering::SeqCst) {
                break StopCause::Interrupted;
            }
            let t_ramp = (due - ramp_start).as_secs_f64();
            let targets: Vec<f64> = if t_ramp <= ramp_s {
                let a = 0.5 - 0.5 * (std::f64::consts::PI * t_ramp / ramp_s).cos();
                present
                    .iter()
                    .zip(&first)
                    .map(|(p, f)| p + (f - p) * a)
                    .collect()
            } else {
                let t0 = *music_start.get_or_insert_with(|| {
                    let t0 = due + Duration::from_secs_f64(self.opts.start_delay_s);
                    on_music_start(t0);
                    t0
                });
                let t_music = due.as_secs_f64() - t0.as_secs_f64();
                if t_music + lead >= duration {
                    break StopCause::Finished;
                }
                self.drives
                    .iter()
                    .map(|d| sample(traj, d.column, (t_music + lead).max(lead)))
                    .collect()
            };
            // During the ramp the cosine profile already respects the slower ramp speed.
            if let Err(e) = self.send(&targets, steps, 1.0, music_start.is_some()) {
                break StopCause::PortLost {
                    detail: e.to_string(),
                };
            }
            if let Some(c) = self.watch(&mut mon) {
                break c;
            }
        };
        let stop_cycle = self.cycle;
        let stop_at = self.clock.now().as_secs_f64();
        self.log(format!("stop: {cause}"));
        self.safe_stop(&cause);
        let mut sorted = self.lateness.clone();
        sorted.sort_by(f64::total_cmp);
        let pct = |p: f64| {
            sorted
                .get(((sorted.len() as f64 - 1.0) * p).round() as usize)
                .copied()
                .unwrap_or(0.0)
        };
        Ok(PlayReport {
            budget: b,
            stop: cause,
            stop_cycle,
            stop_at_s: stop_at,
            music_start_s: music_start.map_or(f64::NAN, |t| t.as_secs_f64()),
            cycles: self.cycle,
            skipped_cycles: self.skipped,
            jitter_s: [pct(0.5), pct(0.99), sorted.last().copied().unwrap_or(0.0)],
            clamped_goals: self.clamped,
            retries: self.retries,
            events: self.events,
        })
    }

    /// The profile's safe stop. Best effort: every failure is logged, none is raised.
    fn safe_stop(&mut self, cause: &StopCause) {
        let port_gone = matches!(cause, StopCause::PortLost { .. });
        if port_gone {
            self.log(
                "port lost: cannot hold, ramp or switch torque off; servos keep their last goal"
                    .into(),
            );
            return;
        }
        match self.robot.safe_stop {
            SafeStop::Hold => {
                self.log("holding the last pose, torque stays on".into());
            }
            SafeStop::RampToRest { ramp_s } => {
                let start = self.goals_rad.clone();
                let rest = self.robot.rest_pose.clone();
                let ramp_s = self.drives.iter().enumerate().fold(ramp_s, |acc, (i, d)| {
                    acc.max(
                        (rest[i] - start[i]).abs()
                            / (d.speed_rad_s * self.opts.ramp_speed_fraction),
                    )
                });
                self.log(format!("ramping to the rest pose over {ramp_s:.2} s"));
                let t_start = self.origin + self.period * self.cycle as u32;
                loop {
                    let (due, steps) = self.next_deadline();
                    let t = (due - t_start).as_secs_f64();
                    let a = 0.5 - 0.5 * (std::f64::consts::PI * (t / ramp_s).min(1.0)).cos();
                    let targets: Vec<f64> = start
                        .iter()
                        .zip(&rest)
                        .map(|(s, r)| s + (r - s) * a)
                        .collect();
                    if let Err(e) = self.send(&targets, steps, 1.0, false) {
                        self.log(format!("ramp to rest aborted: {e}"));
                        break;
                    }
                    if t >= ramp_s {
                        break;
                    }
                }
                for (t, idx) in self.groups.clone() {
                    let ids: Vec<u8> = idx.iter().map(|&i| self.drives[i].spec.motor_id).collect();
                    for id in ids {
                        if let Err(e) = self.bus.set_torque(&t, &[id], false) {
                            self.log(format!("servo {id}: torque off failed: {e}"));
                        }
                    }
                }
                self.log("torque off".into());
            }
        }
    }
}
