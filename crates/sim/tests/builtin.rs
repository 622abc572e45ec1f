use crate::common::{lean, planted, rest, sway};
use dancebot_retarget::Robot;
use dancebot_sim::{check_builtin, Backend, Thresholds};

#[test]
fn standing_in_the_rest_pose_passes_the_builtin_check() {
    for name in ["op3", "sts18"] {
        let robot = Robot::load(name).unwrap();
        let r = check_builtin(&rest(&robot, 2.0), &robot, &Thresholds::default()).unwrap();
        assert_eq!(r.backend, Backend::Builtin);
        assert!(r.passed, "{name}: {:?}\n{r:#?}", r.failures);
        assert!(r.com_margin_mm_min.unwrap() > 10.0, "{name}: {r:#?}");
        assert!(
            r.foot_slip_mm_max < 1e-6 && r.penetration_mm_max.unwrap() < 1e-6,
            "{name}: {r:#?}"
        );
        assert!(
            r.gravity_torque_fraction_max.unwrap() > 0.01,
            "{name}: a crouch loads the knees"
        );
        assert_eq!(r.speed_fraction_max, Some(0.0));
    }
}

#[test]
fn leaning_past_the_support_polygon_fails_the_com_check() {
    for name in ["op3", "sts18"] {
        let robot = Robot::load(name).unwrap();
        for delta in [0.6, -0.6] {
            let r = check_builtin(
                &lean(&robot, delta, 1.5, 3.0),
                &robot,
                &Thresholds::default(),
            )
            .unwrap();
            assert!(!r.passed, "{name} {delta}");
            assert!(r.com_margin_mm_min.unwrap() < 0.0, "{name} {delta}: {r:#?}");
            assert!(
                r.failures.iter().any(|f| f.contains("centre of mass")),
                "{:?}",
                r.failures
            );
            // Small leans stay inside.
            let ok = check_builtin(
                &lean(&robot, delta * 0.1, 1.5, 3.0),
                &robot,
                &Thresholds::default(),
            )
            .unwrap();
            assert!(ok.passed, "{name} small lean {delta}: {:?}", ok.failures);
        }
    }
}

#[test]
fn a_joint_past_its_limit_fails() {
    let robot = Robot::load("op3").unwrap();
    let j = robot.joint_index("l_el").unwrap();
    let hi = robot.joints[j].limits_rad.1;
    // Creep slowly past the upper limit (speed stays far below the servo's).
    let angles: Vec<Vec<f64>> = (0..90)
        .map(|k| {
            let mut q = robot.rest_pose.clone();
            q[j] = hi - 0.05 + 0.1 * k as f64 / 89.0;
            q
        })
        .collect();
    let r = check_builtin(
        &planted(&robot, angles, 30.0),
        &robot,
        &Thresholds::default(),
    )
    .unwrap();
    assert!(!r.passed);
    assert!(r.joint_limit_violations.unwrap() > 0);
    assert!(
        (r.joint_limit_excess_deg_max.unwrap() - 0.05f64.to_degrees()).abs() < 0.01,
        "{r:#?}"
    );
    assert!(
        r.worst_joints.iter().any(|w| w == "limit: l_el"),
        "{:?}",
        r.worst_joints
    );
    assert!(r.speed_fraction_max.unwrap() < 0.1);
}

#[test]
fn a_joint_over_servo_speed_fails() {
    let robot = Robot::load("sts18").unwrap();
    let j = robot
        .joint_index("left_elbow")
        .or_else(|| robot.joints.iter().position(|s| s.name.contains("elbow")))
        .unwrap();
    let v = robot.no_load_speed_rad_s(j);
    let (lo, hi) = robot.joints[j].limits_rad;
    let mid = 0.5 * (lo + hi);
    // A 1.2 x no-load step between two frames in the middle of the range.
    let angles: Vec<Vec<f64>> = (0..30)
        .map(|k| {
            let mut q = robot.rest_pose.clone();
            q[j] = if k < 15 { mid } else { mid + 1.2 * v / 30.0 };
            q
        })
        .collect();
    let r = check_builtin(
        &planted(&robot, angles, 30.0),
        &robot,
        &Thresholds::default(),
    )
    .unwrap();
    assert!(!r.passed);
    assert!((r.speed_fraction_max.unwrap() - 1.2).abs() < 1e-9, "{r:#?}");
    assert!(
        r.failures.iter().any(|f| f.contains("speed")),
        "{:?}",
        r.failures
    );
}

#[test]
fn wrong_joint_columns_are_an_error_naming_the_robot() {
    let op3 = Robot::load("op3").unwrap();
    let sts = Robot::load("sts18").unwrap();
    let e = check_builtin(&rest(&op3, 1.0), &sts, &Thresholds::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("sts18") && e.contains("joint columns"), "{e}");
}

#[test]
fn a_fast_sway_with_the_com_inside_the_feet_fails_the_zmp_check() {
    let robot = Robot::load("op3").unwrap();
    let slow = check_builtin(
        &sway(&robot, 0.06, 0.3, 4.0),
        &robot,
        &Thresholds::default(),
    )
    .unwrap();
    assert!(slow.passed, "{:?}", slow.failures);
    let fast = check_builtin(
        &sway(&robot, 0.06, 3.0, 4.0),
        &robot,
        &Thresholds::default(),
    )
    .unwrap();
    assert!(
        fast.com_margin_mm_min.unwrap() > 0.0,
        "COM stays inside: {fast:#?}"
    );
    assert!(
        fast.speed_fraction_max.unwrap() < 1.0 && fast.accel_fraction_max.unwrap() < 1.0,
        "{fast:#?}"
    );
    assert!(fast.zmp_margin_mm_min.unwrap() < 0.0, "{fast:#?}");
    assert!(
        !fast.passed
            && fast
                .failures
                .iter()
                .any(|f| f.contains("zero-moment point")),
        "{:?}",
        fast.failures
    );
}
