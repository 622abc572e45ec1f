//! The balance module: the stabilizer's correction turns the torso the right way on a
//! planted foot, its goals stay inside the limits and the servo speed, its gains come from
//! the robot, bad `[imu]`/`[balance]` tables are named, and stepping follows the IMU.
use dancebot_retarget::balance::{ImuSample, Reference, Stabilizer};
use dancebot_retarget::external::nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use dancebot_retarget::{retarget, RetargetError, RetargetOptions, Robot};
use std::path::Path;

fn repo() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

fn standing() -> Reference {
    Reference {
        base: Isometry3::from_parts(Translation3::new(0.0, 0.0, 0.3), UnitQuaternion::identity()),
        stance: [true, true],
    }
}

/// An IMU reading of a torso pitched forward by `pitch` rad and still.
fn pitched(pitch: f64) -> ImuSample {
    let q = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), pitch);
    let f = q.inverse() * Vector3::new(0.0, 0.0, 9.81);
    ImuSample {
        gyro: [0.0; 3],
        accel: f.into(),
        orientation: Some([q.w, q.i, q.j, q.k]),
    }
}

/// Torso orientation relative to a foot for `q` (what a planted foot makes of the goals).
fn torso_in_foot(robot: &Robot, q: &[f64], side: usize) -> UnitQuaternion<f64> {
    let base = Isometry3::identity();
    let foot = robot.link_pose(&base, q, &robot.feet[side].link).unwrap();
    foot.rotation.inverse() * base.rotation
}

#[test]
fn a_forward_lean_turns_the_torso_back_on_both_planted_feet() {
    for name in ["op3", "sts18"] {
        let mut robot = Robot::load(name).unwrap();
        robot.balance.compliance_gain = 0.0;
        robot.balance.zmp_gain = 0.0;
        let mut stab = Stabilizer::new(&robot, 125.0).unwrap();
        let plan = robot.rest_pose.clone();
        let mut goals = plan.clone();
        let mut last = Default::default();
        for _ in 0..60 {
            goals.copy_from_slice(&plan);
            last = stab.update(Some(&pitched(0.1)), &standing(), &mut goals);
        }
        assert!(last.correction[1] < -0.01, "{name}: {last:?}");
        assert!(!last.fallen);
        for side in 0..2 {
            // The goals turn the torso about the pitch axis against the lean, by the
            // commanded correction, as seen from each planted foot.
            let turn = (torso_in_foot(&robot, &goals, side)
                * torso_in_foot(&robot, &plan, side).inverse())
            .scaled_axis();
            assert!(
                (turn.y - last.correction[1]).abs() < 0.2 * last.correction[1].abs() + 1e-3,
                "{name} foot {side}: torso turned {turn:?} for a correction {:?}",
                last.correction
            );
            assert!(turn.x.abs() < 0.2 * turn.y.abs() + 1e-3, "{name}: {turn:?}");
        }
    }
}

#[test]
fn on_one_foot_the_stance_leg_turns_the_torso_twice_as_far() {
    // Both ankles hold the body in double support; on one foot the same restoring torque
    // needs twice the offset on the leg that holds it.
    for name in ["op3", "sts18"] {
        let mut robot = Robot::load(name).unwrap();
        robot.balance.compliance_gain = 0.0;
        let plan = robot.rest_pose.clone();
        let turned = |stance: [bool; 2]| {
            let mut stab = Stabilizer::new(&robot, 125.0).unwrap();
            let reference = Reference {
                stance,
                ..standing()
            };
            let mut goals = plan.clone();
            let mut last = Default::default();
            // Long enough for the stance hand-over to finish and the correction to settle.
            for _ in 0..100 {
                goals.copy_from_slice(&plan);
                last = stab.update(Some(&pitched(0.05)), &reference, &mut goals);
            }
            let turn = (torso_in_foot(&robot, &goals, 0)
                * torso_in_foot(&robot, &plan, 0).inverse())
            .scaled_axis();
            (turn.y, last.correction[1])
        };
        let (both, c_both) = turned([true, true]);
        let (one, c_one) = turned([true, false]);
        assert!(
            (c_both - c_one).abs() < 1e-9,
            "{name}: same correction asked"
        );
        assert!(both < -1e-3, "{name}: {both}");
        assert!(
            (one / both - 2.0).abs() < 0.25,
            "{name}: the left leg turns the torso {one:.4} rad on one foot, {both:.4} on two"
        );
    }
}

#[test]
fn goals_stay_inside_the_limits_and_the_servo_speed_and_a_big_tilt_is_a_fall() {
    let robot = Robot::load("op3").unwrap();
    let rate = 125.0;
    let mut stab = Stabilizer::new(&robot, rate).unwrap();
    let mut prev = robot.rest_pose.clone();
    for k in 0..200 {
        // A plan that slams every joint to its upper limit, and a tilt growing to 60°.
        let mut goals: Vec<f64> = robot.joints.iter().map(|j| j.limits_rad.1 + 0.5).collect();
        let tilt = ((k as f64 + 0.5) / 200.0) * 60f64.to_radians();
        let step = stab.update(Some(&pitched(tilt)), &standing(), &mut goals);
        for (i, j) in robot.joints.iter().enumerate() {
            assert!(goals[i] <= j.limits_rad.1 + 1e-12 && goals[i] >= j.limits_rad.0 - 1e-12);
            if k > 0 {
                let max = robot.no_load_speed_rad_s(i) / rate;
                assert!(
                    (goals[i] - prev[i]).abs() <= max + 1e-12,
                    "{} jumped",
                    j.name
                );
            }
        }
        assert_eq!(step.fallen, tilt > robot.balance.fall_tilt, "tilt {tilt}");
        prev = goals;
    }
    // A garbled reading is ignored, not acted on.
    let mut goals = robot.rest_pose.clone();
    let bad = ImuSample {
        gyro: [f64::NAN, 0.0, 0.0],
        ..pitched(0.0)
    };
    let s = stab.update(Some(&bad), &standing(), &mut goals);
    assert!(s.correction.iter().all(|c| c.is_finite()));
}

#[test]
fn default_gains_come_from_the_robot_and_the_profile_overrides_them() {
    let op3 = Robot::load("op3").unwrap();
    let sts18 = Robot::load("sts18").unwrap();
    let (a, b) = (&op3.balance.derived_from, &sts18.balance.derived_from);
    assert!((a.mass_kg - op3.total_mass_kg()).abs() < 1e-9);
    assert!(a.com_height_m > 0.15 && a.com_height_m < 0.35, "{a:?}");
    assert!(
        b.com_height_m < a.com_height_m,
        "the smaller robot has the lower COM"
    );
    assert!((a.servo_kp - 21.1).abs() < 1e-9 && (b.servo_kp - 13.37).abs() < 1e-9);
    // Both robots rock on their ankles under-damped without feedback; the gyro gain is
    // what brings them to the target damping.
    assert!(a.open_loop_zeta < a.target_zeta && op3.balance.gyro_gain > 0.0);

    let profile = std::fs::read_to_string(repo().join("robots/op3.toml")).unwrap();
    let urdf = std::fs::read_to_string(repo().join("urdf/op3.urdf")).unwrap();
    let tuned = profile.replace(
        "[rest_pose]",
        "[balance]\ngyro_gain = 0.02\nfall_tilt_deg = 30\n\n[rest_pose]",
    );
    let r = Robot::from_texts(&tuned, &urdf).unwrap();
    assert_eq!(r.balance.gyro_gain, 0.02);
    assert!((r.balance.fall_tilt - 30f64.to_radians()).abs() < 1e-12);
    assert_eq!(r.balance.tilt_gain, op3.balance.tilt_gain);

    for (bad, field) in [
        ("[balance]\ngyro_gain = -1\n", "balance.gyro_gain"),
        ("[balance]\nwobble = 1\n", "wobble"),
    ] {
        let text = profile.replace("[rest_pose]", &format!("{bad}\n[rest_pose]"));
        let e = Robot::from_texts(&text, &urdf).unwrap_err().to_string();
        assert!(e.contains(field), "{e}");
    }
    let no_id = profile.replace("id = 200\n", "");
    let e = Robot::from_texts(&no_id, &urdf).unwrap_err();
    assert!(
        matches!(e, RetargetError::Field { .. }) && e.to_string().contains("imu.id"),
        "{e}"
    );
    let board = profile.replace("board = \"opencr\"", "board = \"wii\"");
    assert!(Robot::from_texts(&board, &urdf)
        .unwrap_err()
        .to_string()
        .contains("imu.board"));
}

#[test]
fn the_robot_steps_when_its_profile_has_an_imu_and_says_why_not_otherwise() {
    let clip = repo().join("../shared/data/motion/xsens_gaittoolbox/S02-Trial-Walk-1.bvh");
    let view = dancebot_motion::load_segments(&clip).unwrap();
    let profile = std::fs::read_to_string(repo().join("robots/op3.toml")).unwrap();
    let urdf = std::fs::read_to_string(repo().join("urdf/op3.urdf")).unwrap();
    let start = profile.find("[imu]").unwrap();
    let end = start + profile[start..].find("\n\n").unwrap();
    let without = format!("{}{}", &profile[..start], &profile[end..]);
    let bare = Robot::from_texts(&without, &urdf).unwrap();
    assert!(bare.imu.is_none());
    let with = Robot::load("op3").unwrap();
    let o = RetargetOptions::default();
    let a = retarget(&view, &with, &o).unwrap().report;
    let b = retarget(&view, &bare, &o).unwrap().report;
    assert!(
        a.steps_detected >= 5 && a.steps_kept * 10 >= a.steps_detected * 8,
        "{a:#?}"
    );
    assert!(a.steps_policy.starts_with("on"), "{}", a.steps_policy);
    assert_eq!(b.steps_kept, 0);
    assert!(b.steps_policy.contains("no [imu]"), "{}", b.steps_policy);
    // Asked for explicitly, the options win either way.
    let forced = RetargetOptions {
        steps: Some(true),
        ..RetargetOptions::default()
    };
    assert!(retarget(&view, &bare, &forced).unwrap().report.steps_kept > 0);
    let planted = RetargetOptions {
        steps: Some(false),
        ..RetargetOptions::default()
    };
    assert_eq!(
        retarget(&view, &with, &planted).unwrap().report.steps_kept,
        0
    );
}
