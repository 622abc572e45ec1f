//! The balance stabilizer in the MuJoCo loop: what the feedback and the feed-forward buy
//! against the open-loop replay, and that a fall is seen.
use crate::common::{mujoco, planted};
use dancebot_retarget::Robot;
use dancebot_sim::{check_mujoco, CheckOptions, Push};

/// `secs` of the rest pose with both feet planted.
fn rest(robot: &Robot, secs: f64) -> dancebot_retarget::Trajectory {
    let n = (secs * 50.0) as usize;
    planted(robot, vec![robot.rest_pose.clone(); n], 50.0)
}

#[test]
fn the_stabilizer_runs_where_the_profile_has_an_imu_and_removes_the_servos_sag() {
    let mj = mujoco();
    for name in ["op3", "sts18"] {
        let robot = Robot::load(name).unwrap();
        let traj = rest(&robot, 3.0);
        let on = check_mujoco(&mj, &traj, &robot, &CheckOptions::default()).unwrap();
        let off = check_mujoco(
            &mj,
            &traj,
            &robot,
            &CheckOptions {
                stabilizer: false,
                ..CheckOptions::default()
            },
        )
        .unwrap();
        assert!(on.stabilizer && !off.stabilizer, "{name}");
        assert!(
            on.balance_correction_deg_max.is_some() && off.balance_correction_deg_max.is_none()
        );
        // Standing still, the servos sag under gravity by τ/kp; the feed-forward puts the
        // joints back on the plan.
        let (a, b) = (
            on.tracking_error_deg_mean.unwrap(),
            off.tracking_error_deg_mean.unwrap(),
        );
        assert!(
            a < 0.5 * b,
            "{name}: tracking {a:.3}° with the stabilizer, {b:.3}° without"
        );
        assert!(
            on.passed && off.passed,
            "{name}: {:?} {:?}",
            on.failures,
            off.failures
        );
    }
}

#[test]
fn a_robot_without_an_imu_replays_open_loop() {
    let mj = mujoco();
    let op3 = Robot::load("op3").unwrap();
    let mut bare = op3.clone();
    bare.imu = None;
    let traj = rest(&op3, 1.0);
    let r = check_mujoco(&mj, &traj, &bare, &CheckOptions::default()).unwrap();
    assert!(!r.stabilizer && r.balance_correction_deg_max.is_none());
    let with = check_mujoco(&mj, &traj, &op3, &CheckOptions::default()).unwrap();
    assert_ne!(r.tracking_error_deg_mean, with.tracking_error_deg_mean);
}

#[test]
fn the_stabilizer_keeps_up_a_stepping_dance_that_falls_open_loop() {
    let mj = mujoco();
    let clip = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/motion/perception_neuron/Tristan.bvh");
    let view = dancebot_motion::load_segments(&clip).unwrap();
    let robot = Robot::load("op3").unwrap();
    let out = dancebot_retarget::retarget(&view, &robot, &Default::default()).unwrap();
    assert!(out.report.steps_kept >= 3, "{:#?}", out.report);
    let run = |stabilizer| {
        let o = CheckOptions {
            stabilizer,
            ..CheckOptions::default()
        };
        check_mujoco(&mj, &out.trajectory, &robot, &o).unwrap()
    };
    let (on, off) = (run(true), run(false));
    assert_eq!(on.fell, Some(false), "{on:#?}");
    assert!(on.passed, "{:?}", on.failures);
    assert_eq!(off.fell, Some(true), "open loop: {off:#?}");
}

#[test]
fn a_push_past_what_the_feet_can_hold_is_a_fall_the_stabilizer_sees() {
    let mj = mujoco();
    let robot = Robot::load("op3").unwrap();
    let traj = rest(&robot, 4.0);
    let o = CheckOptions {
        pushes: vec![Push {
            at_s: 1.0,
            dv_m_s: [1.0, 0.0],
        }],
        // Go on past the check's own fall criterion: the stabilizer reads the IMU a cycle
        // late, so it passes its fall angle just after.
        stop_on_fall: false,
        ..CheckOptions::default()
    };
    let r = check_mujoco(&mj, &traj, &robot, &o).unwrap();
    assert_eq!(r.fell, Some(true), "{r:#?}");
    let seen = r
        .balance_fall_detected_at_s
        .expect("the stabilizer saw the fall");
    let fell = r.fell_at_s.unwrap();
    assert!(seen > 1.0 && seen <= fell + 0.1, "seen {seen}, fell {fell}");
    // A small push is ridden out.
    let small = CheckOptions {
        pushes: vec![Push {
            at_s: 1.0,
            dv_m_s: [0.2, 0.0],
        }],
        ..CheckOptions::default()
    };
    let r = check_mujoco(&mj, &traj, &robot, &small).unwrap();
    assert_eq!(r.fell, Some(false), "{r:#?}");
    assert!(r.balance_fall_detected_at_s.is_none());
}

/// The servos lag their commands by the profile's `command_lead_ms` (measured in MuJoCo on
/// the demo's dances; here on a real clip the profile was not measured on), and commanding
/// the arms and head that far ahead puts their executed motion on the plan's time.
#[test]
fn the_arms_move_on_the_plans_time_when_commanded_ahead_by_the_servos_lag() {
    let mj = mujoco();
    let clip = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/motion/perception_neuron/Tristan.bvh");
    let view = dancebot_motion::load_segments(&clip).unwrap();
    for name in ["op3", "sts18"] {
        let robot = Robot::load(name).unwrap();
        assert!(robot.command_lead.from_profile, "{name}");
        let profile_ms = robot.command_lead.s * 1e3;
        let traj = dancebot_retarget::retarget(&view, &robot, &Default::default())
            .unwrap()
            .trajectory;
        let lag = |lead_ms: Option<f64>| {
            let o = CheckOptions {
                command_lead_s: lead_ms.map(|ms| ms / 1e3),
                ..CheckOptions::default()
            };
            dancebot_sim::measure_lag(&mj, &traj, &robot, &o).unwrap()
        };
        let raw = lag(Some(0.0));
        let servo_ms = raw.upper_body_ms.unwrap();
        assert!(
            (servo_ms - profile_ms).abs() < 10.0,
            "{name}: the arms lag {servo_ms:.1} ms, the profile says {profile_ms:.0}"
        );
        let led = lag(None);
        assert_eq!(led.command_lead_ms, profile_ms);
        let left = led.upper_body_ms.unwrap();
        assert!(left.abs() < 10.0, "{name}: {left:.1} ms left: {led:?}");
        // The legs are not led: they lag as before.
        let legs = (raw.legs_ms.unwrap(), led.legs_ms.unwrap());
        assert!(
            legs.0 > 40.0 && (legs.0 - legs.1).abs() < 10.0,
            "{name}: {legs:?}"
        );
    }
}
