//! Retargeting synthetic clips: the constraints hold, and what the report says is true.

use crate::synth::{clip, Dance};
use dancebot_retarget::{check, retarget, RetargetOptions, Robot};

fn assert_safe(rep: &dancebot_retarget::RetargetReport, what: &str) {
    assert_eq!(rep.figures.joint_limit_violations, 0, "{what}");
    assert_eq!(rep.figures.speed_violations, 0, "{what}");
    assert_eq!(rep.figures.accel_violations, 0, "{what}");
    assert!(
        rep.figures.speed_fraction_max <= 1.0 + 1e-6
            && rep.figures.accel_fraction_max <= 1.0 + 1e-6,
        "{what}"
    );
}

#[test]
fn calm_dance_is_tracked_without_violations_on_both_robots() {
    let d = Dance {
        arm_amp: 0.4,
        arm_hz: 0.5,
        squat_m: 0.06,
        ..Default::default()
    };
    for name in ["op3", "sts18"] {
        let r = Robot::load(name).unwrap();
        let out = retarget(&clip(&d), &r, &RetargetOptions::default()).unwrap();
        let rep = &out.report;
        assert_safe(rep, name);
        assert!(rep.figures.foot_slip_mm_max <= 5.0, "{name}: {rep:?}");
        assert!(rep.figures.com_margin_mm_min >= 0.0, "{name}: {rep:?}");
        assert_eq!(rep.figures.self_collision_frames, 0, "{name}: {rep:?}");
        assert!(rep.figures.penetration_mm_max <= 1.0, "{name}: {rep:?}");
        assert_eq!(rep.frames, 201);
        assert_eq!(out.trajectory.frames(), 201);
        assert_eq!(out.trajectory.joint_names, r.joint_names());
        // The report is the check of the trajectory itself.
        let f = check(&out.trajectory, &r, &RetargetOptions::default());
        assert_eq!(f.foot_slip_mm_max, rep.figures.foot_slip_mm_max);
    }
}

#[test]
fn fast_arms_are_attenuated_locally_not_sped_up() {
    // 3 Hz full-amplitude arm waves are far beyond a 4.5 rad/s servo.
    let d = Dance {
        arm_amp: 1.2,
        arm_hz: 3.0,
        ..Default::default()
    };
    let r = Robot::load("op3").unwrap();
    let out = retarget(&clip(&d), &r, &RetargetOptions::default()).unwrap();
    assert_safe(&out.report, "fast arms");
    assert!(out.report.attenuated_frames > 0);
    assert!(
        out.report
            .attenuated_spans
            .iter()
            .any(|s| s.part.contains("arm")),
        "{:?}",
        out.report.attenuated_spans
    );
}

#[test]
fn steps_keep_planted_feet_fixed_and_balance_over_the_stance_foot() {
    // Steps are opt-in, and a weight shift takes 1 s plus a 0.3 s rest either side, so
    // the steps come every 3 s.
    let d = Dance {
        seconds: 12.0,
        step_every_s: 3.0,
        step_s: 0.45,
        step_m: 0.15,
        arm_amp: 0.3,
        arm_hz: 0.5,
        squat_m: 0.03,
        ..Default::default()
    };
    let o = RetargetOptions {
        steps: Some(true),
        ..RetargetOptions::default()
    };
    for name in ["op3", "sts18"] {
        let r = Robot::load(name).unwrap();
        let out = retarget(&clip(&d), &r, &o).unwrap();
        let rep = &out.report;
        assert_safe(rep, name);
        assert!(rep.steps_detected >= 2, "{name}: {rep:?}");
        assert!(rep.steps_kept >= 1, "{name}: {rep:?}");
        assert!(
            out.trajectory.stance.iter().any(|s| !s[0] || !s[1]),
            "{name}: the robot never lifts a foot"
        );
        assert!(rep.figures.foot_slip_mm_max <= 5.0, "{name}: {rep:?}");
        assert!(rep.figures.com_margin_mm_min >= 0.0, "{name}: {rep:?}");
        assert!(rep.figures.penetration_mm_max <= 1.0, "{name}: {rep:?}");
    }
}

#[test]
fn without_an_imu_the_feet_stay_planted_through_the_humans_steps() {
    let d = Dance {
        seconds: 12.0,
        step_every_s: 3.0,
        step_s: 0.45,
        step_m: 0.15,
        ..Default::default()
    };
    // No IMU, no balance feedback: the robot does not step by default.
    let mut r = Robot::load("op3").unwrap();
    r.imu = None;
    let out = retarget(&clip(&d), &r, &RetargetOptions::default()).unwrap();
    assert!(out.report.steps_detected >= 2, "{:?}", out.report);
    assert_eq!(out.report.steps_kept, 0);
    assert!(out.trajectory.stance.iter().all(|s| s[0] && s[1]));
    assert!(out.report.figures.foot_slip_mm_max <= 5.0);
}

#[test]
fn nan_and_bad_input_are_errors_naming_the_frame() {
    let r = Robot::load("op3").unwrap();
    let d = Dance {
        nan_at: Some(7),
        ..Default::default()
    };
    let o = RetargetOptions {
        source: "synthetic.bvh".into(),
        ..Default::default()
    };
    let e = retarget(&clip(&d), &r, &o).unwrap_err().to_string();
    assert!(e.contains("synthetic.bvh") && e.contains("frame 7"), "{e}");
    let mut v = clip(&Dance::default());
    v.frames.truncate(1);
    assert!(retarget(&v, &r, &o)
        .unwrap_err()
        .to_string()
        .contains("at least 2"));
    let mut v = clip(&Dance::default());
    v.fps = 0.0;
    assert!(retarget(&v, &r, &o).is_err());
    let bad = RetargetOptions {
        fps: -1.0,
        ..Default::default()
    };
    assert!(retarget(&clip(&Dance::default()), &r, &bad)
        .unwrap_err()
        .to_string()
        .contains("fps"));
}

#[test]
fn beats_are_marked_at_their_frames() {
    let r = Robot::load("sts18").unwrap();
    let o = RetargetOptions {
        beats_s: vec![0.5, 1.0, 1.5, 99.0],
        ..Default::default()
    };
    let out = retarget(&clip(&Dance::default()), &r, &o).unwrap();
    assert_eq!(out.trajectory.beats, vec![25, 50, 75]);
}
