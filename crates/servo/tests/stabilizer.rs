//! The IMU in the player's cycle: the OpenCR's conversion, one read per music cycle, the
//! stabilizer's correction reaching the servos, falls, lost readings and the bus budget.
use crate::common::*;
use dancebot_retarget::balance::{ImuSample, Reference, Stabilizer};
use dancebot_retarget::{Robot, Trajectory};
use dancebot_servo::imu::{
    quaternion_from_rpy, ImuSource, OpenCrImu, OpenCrRaw, G_ACC, OPENCR_MODEL_NUMBER,
};
use dancebot_servo::player::{budget_for, sample, StopCause};
use dancebot_servo::{PlayOptions, PlayReport, Player, ServoBus, ServoError};
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex};

/// `v` rotated by the unit quaternion `[w, x, y, z]` (written out, not via the crate).
fn rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    let [w, x, y, z] = q;
    let u = [x, y, z];
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let t = cross(u, v).map(|c| 2.0 * c);
    let ut = cross(u, t);
    [0, 1, 2].map(|k| v[k] + w * t[k] + ut[k])
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

#[test]
fn opencr_block_converts_to_robot_axes_and_si_units() {
    // The board's sensor axes: gyro 100, -200, 10 °/s (16.4 LSB per °/s); accelerometer
    // 0.5, 0, 1 g (16384 LSB per g); roll 10°, pitch -30°, yaw 90° (0.1° per LSB).
    let words: [i16; 9] = [1640, -3280, 164, 8192, 0, 16384, 100, -300, 900];
    let bytes: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
    let raw = OpenCrRaw::from_bytes(&bytes).unwrap();
    assert_eq!(raw.gyro, [1640, -3280, 164]);
    assert_eq!(raw.rpy, [100, -300, 900]);
    assert!(OpenCrRaw::from_bytes(&bytes[..17]).is_none());
    let s = raw.to_sample();
    // x and y negated into the robot's axes, as open_cr_module does; z kept.
    let want_gyro = [-100f64, 200.0, 10.0].map(f64::to_radians);
    for k in 0..3 {
        assert!(close(s.gyro[k], want_gyro[k], 1e-9), "gyro {:?}", s.gyro);
    }
    let want_acc = [-0.5 * G_ACC, 0.0, G_ACC];
    for k in 0..3 {
        assert!(close(s.accel[k], want_acc[k], 1e-9), "accel {:?}", s.accel);
    }
    // Orientation: the board's roll 10° / pitch -30° are the robot's -10° / +30° (forward
    // lean): the body's x axis points 30° below the horizon, its y axis dips by
    // cos 30°·sin(-10°), and the heading is 90°.
    let q = s.orientation.unwrap();
    let norm: f64 = q.iter().map(|v| v * v).sum();
    assert!(close(norm, 1.0, 1e-12));
    let fwd = rotate(q, [1.0, 0.0, 0.0]);
    assert!(close(fwd[2], -0.5, 1e-9), "forward axis {fwd:?}");
    assert!(
        close(fwd[1].atan2(fwd[0]), 90f64.to_radians(), 1e-9),
        "{fwd:?}"
    );
    let left = rotate(q, [0.0, 1.0, 0.0]);
    assert!(
        close(
            left[2],
            30f64.to_radians().cos() * (-10f64).to_radians().sin(),
            1e-9
        ),
        "left axis {left:?}"
    );
    // A level board reads +1 g up and the identity.
    let level = OpenCrRaw {
        acc: [0, 0, 16384],
        ..Default::default()
    }
    .to_sample();
    assert_eq!(level.accel, [0.0, 0.0, G_ACC]);
    assert_eq!(level.orientation, Some([1.0, 0.0, 0.0, 0.0]));
}

#[test]
fn opencr_is_read_over_the_bus_in_one_read() {
    let mut rig = Rig::virtual_time("op3", &[]);
    rig.emu
        .state()
        .opencr
        .as_mut()
        .unwrap()
        .set_tilt(0.0, 20f64.to_radians());
    assert_eq!(rig.bus.ping(200).unwrap(), Some(OPENCR_MODEL_NUMBER));
    let mut imu = OpenCrImu { id: 200 };
    imu.check(rig.bus.as_mut()).unwrap();
    let s = imu.read(rig.bus.as_mut()).unwrap();
    assert_eq!(rig.emu.state().opencr.as_ref().unwrap().imu_reads, 1);
    // Gravity's specific force leans back in the body frame when the body leans forward.
    let p = 20f64.to_radians();
    assert!(close(s.accel[0], -G_ACC * p.sin(), 0.01), "{s:?}");
    assert!(close(s.accel[2], G_ACC * p.cos(), 0.01), "{s:?}");
    let fwd = rotate(s.orientation.unwrap(), [1.0, 0.0, 0.0]);
    assert!(close(fwd[2], -p.sin(), 1e-3), "{fwd:?}");
    // A read past the table is an instruction error, not data.
    let past = rig.bus.read(200, 40, 20);
    assert!(
        matches!(past, Err(ServoError::Instruction { motor_id: 200, .. })),
        "{past:?}"
    );
    // Nothing else answers at the OpenCR's id on an OpenCR-less profile.
    let mut sts = Rig::virtual_time("sts18", &[]);
    assert!(sts.emu.state().opencr.is_none());
    assert_eq!(sts.bus.ping(200).unwrap(), None);
}

/// Clock times of the music cycles: the goals servo `motor_id` got after the music's t = 0
/// and before the stop.
fn music_cycles(rig: &Rig<dancebot_servo::VirtualClock>, r: &PlayReport, id: u8) -> Vec<f64> {
    rig.goals_of(id)
        .into_iter()
        .map(|(t, _)| t)
        .filter(|&t| t >= r.music_start_s - 1e-9 && t < r.stop_at_s - 1e-9)
        .collect()
}

/// Play a 4-s dance on the emulated OP3 leaning forward by `pitch_deg`.
fn op3_leaning(pitch_deg: f64) -> (Rig<dancebot_servo::VirtualClock>, Trajectory, PlayReport) {
    let mut rig = Rig::virtual_time("op3", &[]);
    rig.emu
        .state()
        .opencr
        .as_mut()
        .unwrap()
        .set_tilt(0.0, pitch_deg.to_radians());
    let traj = dance(&rig.robot, 4.0);
    let report = rig.play(&traj, PlayOptions::default()).report.unwrap();
    assert_eq!(report.stop, StopCause::Finished, "{:?}", report.events);
    (rig, traj, report)
}

/// What the stabilizer itself makes of `cycles` music cycles of a still forward lean at
/// 50 Hz: the corrected goals per cycle (profile order) and its last correction.
fn offline(robot: &Robot, traj: &Trajectory, pitch_deg: f64, cycles: usize) -> Vec<Vec<f64>> {
    let mut st = Stabilizer::new(robot, 50.0).unwrap();
    // The lean as a perfect IMU reports it (the board's block, encoded by the emulator and
    // decoded by the player, must come out the same).
    let p = pitch_deg.to_radians();
    let reading = ImuSample {
        gyro: [0.0; 3],
        accel: [-G_ACC * p.sin(), 0.0, G_ACC * p.cos()],
        orientation: Some(quaternion_from_rpy(0.0, p, 0.0)),
    };
    let mut out = Vec::new();
    let mut last_correction = [0.0; 2];
    for k in 0..cycles {
        let t = k as f64 / 50.0;
        let mut goals: Vec<f64> = robot
            .joints
            .iter()
            .map(|j| sample(traj, traj.joint_index(&j.name).unwrap(), t))
            .collect();
        let step = st.update(Some(&reading), &Reference::at(traj, t), &mut goals);
        last_correction = step.correction;
        out.push(goals);
    }
    // The stabilizer counters a forward lean by pitching the torso back.
    if pitch_deg > 0.0 {
        assert!(last_correction[1] < 0.0, "{last_correction:?}");
    }
    out
}

#[test]
fn op3_reads_the_imu_every_music_cycle_and_counters_a_forward_lean() {
    let (level, traj, r0) = op3_leaning(0.0);
    let robot = level.robot.clone();
    let cycles = music_cycles(&level, &r0, robot.joints[0].motor_id);
    assert!(cycles.len() > 150, "{} music cycles", cycles.len());
    let b0 = r0.balance.clone().expect("the stabilizer ran");
    assert_eq!(b0.imu, "OpenCR id 200");
    {
        let st = level.emu.state();
        let cr = st.opencr.as_ref().unwrap();
        // One read per music cycle, at the cycle's time, none during the ramp or the stop.
        assert_eq!(cr.imu_reads as usize, cycles.len());
        let times: Vec<f64> = cr.imu_read_times.iter().map(|t| t.as_secs_f64()).collect();
        assert_eq!(times, cycles);
    }
    assert_eq!(b0.reads as usize, cycles.len());
    assert_eq!((b0.read_errors, b0.missed_cycles), (0, 0));
    assert!(b0.correction_max_deg < 1e-6, "level: {b0:?}");

    let pitch = 10.0;
    let (leaning, _, r1) = op3_leaning(pitch);
    let b1 = r1.balance.clone().unwrap();
    assert!(close(b1.tilt_max_deg, pitch, 0.05), "{b1:?}");
    assert!(b1.correction_max_deg > 0.0, "{b1:?}");
    let want = offline(&robot, &traj, pitch, cycles.len());
    // Level, the stabilizer still moves the goals: its compliance feed-forward puts back
    // the servos' sag under gravity. The lean's correction comes on top of that.
    let want_level = offline(&robot, &traj, 0.0, cycles.len());
    let last = want.last().unwrap();
    let level_last = want_level.last().unwrap();
    // The joints the lean's correction moves: both ankle pitches among them.
    let moved: Vec<usize> = (0..robot.joints.len())
        .filter(|&i| (last[i] - level_last[i]).abs() > 1e-3)
        .collect();
    for name in ["l_ank_pitch", "r_ank_pitch"] {
        let i = robot.joint_index(name).unwrap();
        assert!(moved.contains(&i), "{name} not corrected; moved {moved:?}");
    }
    for &i in &moved {
        let j = &robot.joints[i];
        let a = level.goals_of(j.motor_id);
        let b = leaning.goals_of(j.motor_id);
        let (mut agree, mut eligible, mut countered) = (0, 0, 0);
        for (k, &t) in cycles.iter().enumerate() {
            let ga = a.iter().find(|g| close(g.0, t, 1e-9)).unwrap().1;
            let gb = b.iter().find(|g| close(g.0, t, 1e-9)).unwrap().1;
            // Both runs are the stabilizer's goals for what their IMU reads.
            let plan = j.rad_to_ticks(want_level[k][i]);
            assert!(
                (ga - plan).abs() <= 2,
                "{} at {t}: level {ga}, stabilizer level {plan}",
                j.name
            );
            let expect = j.rad_to_ticks(want[k][i]);
            assert!(
                (gb - expect).abs() <= 2,
                "{} at {t}: leaning {gb}, stabilizer {expect}",
                j.name
            );
            agree += 1;
            // Once the correction has built up (0.5 s), the goal sits off the plan on the
            // side the stabilizer puts it, to counter the lean.
            let side = (expect - plan).signum();
            if k >= 25 && side != 0 {
                eligible += 1;
                if (gb - ga).signum() == side {
                    countered += 1;
                }
            }
        }
        assert_eq!(agree, cycles.len());
        assert!(
            eligible >= (cycles.len() - 25) * 8 / 10,
            "{}: {eligible}",
            j.name
        );
        assert_eq!(countered, eligible, "{}", j.name);
    }
}

#[test]
fn a_tilt_past_the_fall_angle_stops_with_fell_and_the_safe_stop() {
    let mut rig = Rig::virtual_time("op3", &["tilt=60@3"]);
    let robot = rig.robot.clone();
    let traj = dance(&robot, 8.0);
    let r = rig.play(&traj, PlayOptions::default()).report.unwrap();
    let StopCause::Fell { tilt_deg } = r.stop else {
        panic!("{:?}", r.stop);
    };
    let fall = robot.balance.fall_tilt.to_degrees();
    assert!(tilt_deg > fall && close(tilt_deg, 60.0, 0.1), "{tilt_deg}");
    let onset = rig.emu.state().onsets[0].unwrap().as_secs_f64();
    // Caught in the first music cycle that reads the tilted board.
    let caught_from = onset.max(r.music_start_s);
    assert!(
        r.stop_at_s >= caught_from - 1e-9 && r.stop_at_s <= caught_from + 2.0 / 50.0 + 1e-9,
        "onset {onset}, music {}, stop {}",
        r.music_start_s,
        r.stop_at_s
    );
    assert!(
        r.events.iter().any(|e| e.text.starts_with("stop: fell")),
        "{:?}",
        r.events
    );
    // The profile's safe stop: ramp to rest, torque off.
    let st = rig.emu.state();
    assert!(st.servos.iter().all(|s| !s.torque_on()));
    for (i, j) in robot.joints.iter().enumerate() {
        let last = st.goals_of(j.motor_id).last().unwrap().1;
        assert!(
            (last - j.rad_to_ticks(robot.rest_pose[i])).abs() <= 1,
            "{}",
            j.name
        );
    }
    // No IMU reads once stopping.
    let cr = st.opencr.as_ref().unwrap();
    assert!(cr
        .imu_read_times
        .iter()
        .all(|t| t.as_secs_f64() <= r.stop_at_s + 1e-9));
}

#[test]
fn a_timed_out_imu_read_is_counted_and_the_dance_goes_on() {
    let mut rig = Rig::virtual_time("op3", &[]);
    // Three reads unanswered: the first cycle's read and its retry (a missed cycle), then
    // the next cycle's first read (its retry succeeds).
    rig.emu.state().opencr.as_mut().unwrap().drop_reads = 3;
    let traj = dance(&rig.robot, 3.0);
    let r = rig.play(&traj, PlayOptions::default()).report.unwrap();
    assert_eq!(r.stop, StopCause::Finished, "{:?}", r.events);
    let b = r.balance.clone().unwrap();
    assert_eq!((b.read_errors, b.missed_cycles), (3, 1), "{b:?}");
    let cycles = music_cycles(&rig, &r, rig.robot.joints[0].motor_id).len() as u64;
    assert_eq!(b.reads, cycles - 1);
    assert_eq!(
        rig.emu.state().opencr.as_ref().unwrap().imu_reads,
        b.reads + 3
    );
    assert!(r.retries >= 2);
    assert!(
        r.events
            .iter()
            .any(|e| e.text.starts_with("IMU: no reading")),
        "{:?}",
        r.events
    );
}

#[test]
fn an_imu_that_stays_silent_stops_the_dance() {
    let mut rig = Rig::virtual_time("op3", &["drop:200@3"]);
    let traj = dance(&rig.robot, 8.0);
    let r = rig.play(&traj, PlayOptions::default()).report.unwrap();
    assert!(
        matches!(r.stop, StopCause::ImuLost { cycles: 2, .. }),
        "{:?}",
        r.stop
    );
    let onset = rig.emu.state().onsets[0].unwrap().as_secs_f64();
    assert!(r.stop_at_s - onset.max(r.music_start_s) <= 2.0 / 50.0 + 1e-9);
    assert!(rig.emu.state().servos.iter().all(|s| !s.torque_on()));
}

#[test]
fn a_missing_opencr_is_refused_before_anything_moves() {
    let mut rig = Rig::virtual_time("op3", &[]);
    rig.emu.state().opencr = None;
    let traj = dance(&rig.robot, 2.0);
    let err = rig.play(&traj, PlayOptions::default()).report.unwrap_err();
    assert!(
        matches!(&err, ServoError::Imu(m) if m.contains("does not answer")),
        "{err}"
    );
    assert!(rig.emu.state().goals.is_empty());
    // With the stabilizer off the board is not needed.
    let opts = PlayOptions {
        stabilizer: false,
        ..Default::default()
    };
    let r = rig.play(&traj, opts).report.unwrap();
    assert_eq!(r.stop, StopCause::Finished);
    assert!(r.balance.is_none());
}

#[test]
fn stabilizer_off_plays_the_plan_and_leaves_the_imu_alone() {
    let mut rig = Rig::virtual_time("op3", &[]);
    rig.emu
        .state()
        .opencr
        .as_mut()
        .unwrap()
        .set_tilt(0.0, 5f64.to_radians());
    let robot = rig.robot.clone();
    let traj = dance(&robot, 3.0);
    let opts = PlayOptions {
        stabilizer: false,
        ..Default::default()
    };
    let r = rig.play(&traj, opts).report.unwrap();
    assert_eq!(r.stop, StopCause::Finished);
    assert!(r.balance.is_none());
    assert!(r
        .events
        .iter()
        .any(|e| e.text.starts_with("stabilizer off")));
    assert_eq!(r.budget.imu_bytes, 0);
    assert_eq!(rig.emu.state().opencr.as_ref().unwrap().imu_reads, 0);
    let j = &robot.joints[robot.joint_index("l_ank_pitch").unwrap()];
    let col = traj.joint_index(&j.name).unwrap();
    for (t, ticks) in rig.goals_of(j.motor_id) {
        if t >= r.music_start_s && t < r.stop_at_s - 1e-9 {
            assert!((ticks - j.rad_to_ticks(sample(&traj, col, t - r.music_start_s))).abs() <= 1);
        }
    }
}

#[test]
fn the_opencr_read_is_in_the_bus_budget() {
    let mut slow = robot("op3");
    slow.baud = 57_600;
    let on = budget_for(&slow, &PlayOptions::default()).unwrap();
    let off = budget_for(
        &slow,
        &PlayOptions {
            stabilizer: false,
            ..Default::default()
        },
    )
    .unwrap();
    // One READ instruction (10 + 4 bytes) and its status (11 + 18 bytes).
    assert_eq!(on.imu_bytes, 14 + 29);
    assert_eq!(on.bytes_sent - off.bytes_sent, 14);
    assert_eq!(on.bytes_received - off.bytes_received, 29);
    assert!(on.to_string().contains("IMU read 43"), "{on}");
    // A rate between the two maxima fits only without the IMU read.
    let rate = 0.5 * (on.max_rate_hz + off.max_rate_hz);
    assert!(rate < 125.0 && on.max_rate_hz < off.max_rate_hz);
    let Rig {
        robot,
        clock,
        emu: _emu,
        mut bus,
    } = Rig::with_clock(slow, &[], virtual_clock());
    let traj = dance(&robot, 1.0);
    let with = PlayOptions {
        rate_hz: rate,
        ..Default::default()
    };
    let err = Player::new(bus.as_mut(), &robot, &traj, with.clone(), clock.as_ref())
        .err()
        .expect("refused");
    assert!(matches!(err, ServoError::OverBudget { .. }), "{err}");
    let without = PlayOptions {
        stabilizer: false,
        ..with
    };
    assert!(Player::new(bus.as_mut(), &robot, &traj, without, clock.as_ref()).is_ok());
}

/// A host-read IMU: a still body leaning `pitch` rad, counting its reads.
struct HostImu {
    pitch: f64,
    reads: Arc<Mutex<u64>>,
}

impl ImuSource for HostImu {
    fn describe(&self) -> String {
        "test board".into()
    }
    fn read(&mut self, _bus: &mut dyn ServoBus) -> Result<ImuSample, ServoError> {
        *self.reads.lock().unwrap() += 1;
        Ok(ImuSample {
            gyro: [0.0; 3],
            accel: [-G_ACC * self.pitch.sin(), 0.0, G_ACC * self.pitch.cos()],
            orientation: Some(quaternion_from_rpy(0.0, self.pitch, 0.0)),
        })
    }
}

#[test]
fn a_host_imu_source_runs_the_stabilizer_on_sts18() {
    // Without a source the host-read profile plays open-loop and says why.
    let mut rig = Rig::virtual_time("sts18", &[]);
    let traj = dance(&rig.robot, 3.0);
    let r = rig.play(&traj, PlayOptions::default()).report.unwrap();
    assert!(r.balance.is_none());
    assert!(
        r.events
            .iter()
            .any(|e| e.text.contains("no ImuSource was given")),
        "{:?}",
        r.events
    );

    let mut rig = Rig::virtual_time("sts18", &[]);
    let robot = rig.robot.clone();
    let reads = Arc::new(Mutex::new(0));
    let source = HostImu {
        pitch: 4f64.to_radians(),
        reads: reads.clone(),
    };
    let player = Player::new(
        rig.bus.as_mut(),
        &robot,
        &traj,
        PlayOptions::default(),
        rig.clock.as_ref(),
    )
    .unwrap()
    .with_imu(Box::new(source))
    .unwrap();
    let r = player
        .run(&traj, &AtomicBool::new(false), &mut |_| {})
        .unwrap();
    assert_eq!(r.stop, StopCause::Finished, "{:?}", r.events);
    let b = r.balance.unwrap();
    assert_eq!(b.imu, "test board");
    assert_eq!(b.reads, *reads.lock().unwrap());
    assert!(b.reads > 100 && b.correction_max_deg > 0.0, "{b:?}");
    assert_eq!(r.budget.imu_bytes, 0);
}
