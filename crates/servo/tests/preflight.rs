//! The player refuses a bus whose servos differ from the profile, before anything moves.
use crate::common::*;
use dancebot_retarget::{Robot, ServoModel};
use dancebot_servo::preflight::Mismatch;
use dancebot_servo::{PlayOptions, ServoError};
use std::sync::atomic::AtomicBool;
use std::time::Duration;

/// `robot` with one more joint: a copy of joint 0 at `motor_id`.
fn with_extra(robot: &Robot, motor_id: u8) -> Robot {
    let mut more = robot.clone();
    let mut j = more.joints[0].clone();
    j.motor_id = motor_id;
    j.name = "stowaway".into();
    more.joints.push(j);
    more.rest_pose.push(more.rest_pose[0]);
    more
}

/// Emulate `on_bus`, play as `profile`; the refusal's mismatches, and nothing moved.
fn refused(on_bus: Robot, profile: &Robot) -> (Vec<Mismatch>, String) {
    let mut rig = Rig::with_clock(on_bus, &[], virtual_clock());
    let traj = dance(profile, 3.0);
    let opts = PlayOptions {
        // The emulator answers in microseconds; leave room for this VM's stalls.
        scan_timeout: Duration::from_millis(20),
        ..Default::default()
    };
    let run = rig.play_as(profile, &traj, opts, &AtomicBool::new(false), &mut |_| {});
    let err = run.report.expect_err("played on a bus that differs");
    let msg = err.to_string();
    let ServoError::Mismatch { problems, .. } = err else {
        panic!("not a mismatch: {msg}");
    };
    assert!(rig.emu.state().goals.is_empty(), "nothing may move: {msg}");
    assert!(
        rig.emu.state().servos.iter().all(|s| !s.torque_on()),
        "torque stays off: {msg}"
    );
    (problems, msg)
}

#[test]
fn an_extra_servo_on_either_bus_is_refused_by_id() {
    for (name, model) in [("op3", 1020), ("sts18", 777)] {
        let profile = robot(name);
        let (problems, msg) = refused(with_extra(&profile, 42), &profile);
        assert_eq!(
            problems,
            vec![Mismatch::Extra {
                motor_id: 42,
                model_number: model
            }],
            "{name}: {msg}"
        );
        assert!(
            msg.contains("servo 42") && msg.contains("not in the profile"),
            "{msg}"
        );
    }
}

#[test]
fn a_missing_servo_is_refused_by_id_and_joint() {
    for name in ["op3", "sts18"] {
        let profile = robot(name);
        let mut fewer = profile.clone();
        let gone = fewer.joints.remove(3);
        fewer.rest_pose.remove(3);
        let (problems, msg) = refused(fewer, &profile);
        assert_eq!(
            problems,
            vec![Mismatch::Missing {
                motor_id: gone.motor_id,
                joint: gone.name.clone()
            }],
            "{name}: {msg}"
        );
        assert!(
            msg.contains(&format!(
                "servo {} ({}) is missing",
                gone.motor_id, gone.name
            )),
            "{msg}"
        );
    }
}

#[test]
fn a_wrong_model_number_is_refused_naming_both_models() {
    let robot = robot("op3");
    let mut liar = robot.clone();
    // The profile now expects an XL430 on joint 0, the bus has an XM430.
    liar.joints[0].servo = ServoModel::find("XL430-W250").unwrap();
    let id = liar.joints[0].motor_id;
    let (problems, msg) = refused(robot, &liar);
    assert!(
        matches!(
            &problems[..],
            [Mismatch::WrongModel { motor_id, found: 1020, expected: 1060, .. }] if *motor_id == id
        ),
        "{msg}"
    );
    assert!(
        msg.contains(&format!("servo {id} (")) && msg.contains("XM430-W350"),
        "{msg}"
    );
    assert!(msg.contains("XL430-W250"), "{msg}");
}

#[test]
fn a_matching_bus_passes_the_check() {
    for name in ["op3", "sts18"] {
        let mut rig = Rig::virtual_time(name, &[]);
        let robot = rig.robot.clone();
        let problems = dancebot_servo::preflight::check_bus(
            rig.bus.as_mut(),
            &robot,
            Duration::from_millis(20),
        )
        .unwrap();
        assert!(problems.is_empty(), "{name}: {problems:?}");
    }
}
