//! Robots of other shapes (issue 23): a spine between the pelvis and the chest (sts22, and
//! cad25 in tests/fixtures), arms past the elbow, hands without a link at the fingertips,
//! legs without an ankle roll, and the URDF features refused by name.

use crate::synth::{clip, Dance};
use dancebot_motion::{Segment, SegmentView};
use dancebot_retarget::external::nalgebra::{Unit, UnitQuaternion, Vector3};
use dancebot_retarget::{retarget, RetargetOptions, Robot, TipFrom};
use std::f64::consts::PI;
use std::path::PathBuf;

fn fixture(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/fixtures")
        .join(rel)
}

/// cad25 with its meshes, found through the package path as `--package-path` finds them.
fn cad25() -> Robot {
    let opts = dancebot_retarget::LoadOptions {
        package_paths: vec![fixture("")],
        ignore_ros_package_path: true,
    };
    let r = Robot::load_with(fixture("cad25/cad25.toml").to_str().unwrap(), &opts).unwrap();
    assert!(r.warnings.is_empty(), "{:?}", r.warnings);
    r
}

/// A dancer standing still, arms hanging a little forward, for `seconds`.
fn still(seconds: f64) -> SegmentView {
    clip(&Dance {
        seconds,
        arm_amp: 0.0,
        squat_m: 0.0,
        sway_m: 0.0,
        twist: 0.0,
        ..Dance::default()
    })
}

/// Turns segment `seg` by `turn(t)` (world frame, applied after its rotation) on every frame.
fn turn_segment(
    view: &mut SegmentView,
    seg: Segment,
    turn: impl Fn(f64, &Vector3<f64>) -> UnitQuaternion<f64>,
) {
    let fps = view.fps;
    for (t, frame) in view.frames.iter_mut().enumerate() {
        let pose = &mut frame.segments[seg as usize];
        let dir = (pose.end - pose.start).normalize();
        pose.rotation = turn(t as f64 / fps, &dir) * pose.rotation;
    }
}

fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len()) as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma) * (x - ma);
        sbb += (y - mb) * (y - mb);
    }
    sab / (saa * sbb).sqrt().max(1e-12)
}

/// The joint's angle per output frame, and the driving signal at the same times.
fn follow(
    robot: &Robot,
    view: &SegmentView,
    joint: &str,
    signal: impl Fn(f64) -> f64,
) -> (f64, f64) {
    let out = retarget(view, robot, &RetargetOptions::default()).unwrap();
    let j = robot.joint_index(joint).unwrap();
    let traj = &out.trajectory;
    // Past the half-second fades at both ends.
    let frames: Vec<usize> = (0..traj.frames())
        .filter(|&t| t as f64 / traj.fps > 0.6 && (traj.frames() - t) as f64 / traj.fps > 0.6)
        .collect();
    let q: Vec<f64> = frames.iter().map(|&t| traj.angles[t][j]).collect();
    let s: Vec<f64> = frames
        .iter()
        .map(|&t| signal(t as f64 / traj.fps))
        .collect();
    let swing =
        q.iter().cloned().fold(f64::MIN, f64::max) - q.iter().cloned().fold(f64::MAX, f64::min);
    (correlation(&q, &s), swing)
}

#[test]
fn the_waist_bends_the_chest_as_the_dancer_bends_forward() {
    // The chest pitches ±0.3 rad relative to the pelvis at 0.5 Hz.
    let bend = |s: f64| 0.3 * (2.0 * PI * 0.5 * s).sin();
    let mut view = still(6.0);
    turn_segment(&mut view, Segment::Chest, |s, _| {
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), bend(s))
    });
    for (robot, joint) in [
        (Robot::load("sts22").unwrap(), "waist_pitch"),
        (cad25(), "spine_pitch"),
    ] {
        let (corr, swing) = follow(&robot, &view, joint, bend);
        // Measured: corr 0.999 and swing 0.55 rad on both.
        eprintln!(
            "{}: {joint} corr {corr:.3}, swing {swing:.2} rad",
            robot.name
        );
        assert!(
            corr > 0.9,
            "{}: {joint} does not follow the bend (corr {corr:.3})",
            robot.name
        );
        assert!(
            swing > 0.35,
            "{}: {joint} swings {swing:.2} rad of the dancer's 0.6",
            robot.name
        );
        let out = retarget(&view, &robot, &RetargetOptions::default()).unwrap();
        let rep = &out.report;
        assert!(
            rep.chest_tracking_deg_mean < 6.0,
            "{}: chest {:.1} deg off",
            robot.name,
            rep.chest_tracking_deg_mean
        );
        assert_eq!(
            (
                rep.figures.joint_limit_violations,
                rep.figures.speed_violations,
                rep.figures.accel_violations
            ),
            (0, 0, 0)
        );
        assert_eq!(rep.figures.self_collision_frames, 0, "{}", robot.name);
    }
    // A robot without a spine cannot: its chest is off by the dancer's bend.
    let sts18 = Robot::load("sts18").unwrap();
    let rep = retarget(&view, &sts18, &RetargetOptions::default())
        .unwrap()
        .report;
    assert!(
        rep.chest_tracking_deg_mean > 8.0,
        "sts18 chest {:.1}",
        rep.chest_tracking_deg_mean
    );
}

#[test]
fn a_forearm_twist_follows_the_dancers_hand() {
    // The left hand turns ±0.6 rad about the forearm at 0.4 Hz.
    let twist = |s: f64| 0.6 * (2.0 * PI * 0.4 * s).sin();
    let mut view = still(6.0);
    turn_segment(&mut view, Segment::LeftHand, |s, dir| {
        UnitQuaternion::from_axis_angle(&Unit::new_normalize(*dir), twist(s))
    });
    let robot = cad25();
    let (corr, swing) = follow(&robot, &view, "l_wrist_yaw", twist);
    eprintln!("cad25: l_wrist_yaw corr {corr:.3}, swing {swing:.2} rad");
    assert!(
        corr.abs() > 0.9,
        "l_wrist_yaw does not follow the twist (corr {corr:.3})"
    );
    assert!(
        swing > 0.6,
        "l_wrist_yaw swings {swing:.2} rad of the dancer's 1.2"
    );
    // The right hand does not turn, nor does its twist.
    let (_, still_swing) = follow(&robot, &view, "r_wrist_yaw", twist);
    assert!(still_swing < 0.1, "r_wrist_yaw swings {still_swing:.2} rad");
}

#[test]
fn a_hand_without_a_link_at_the_fingertips_gets_a_tip() {
    let robot = cad25();
    for side in 0..2 {
        let (tip, from) = robot.hand_tip(side);
        assert_eq!(from, TipFrom::CollisionShape, "side {side}");
        // The forearm link starts at the wrist twist, 30 mm below the elbow; the hand's end
        // is 130 mm below the elbow.
        let from_elbow = tip.coords.norm() + 0.03;
        assert!(
            (from_elbow - 0.13).abs() < 0.002,
            "side {side}: tip {from_elbow:.3} m from the elbow"
        );
    }
    assert!(
        (robot.proportions.forearm_m - 0.13).abs() < 0.002,
        "{}",
        robot.proportions.forearm_m
    );
    // op3 and sts18 have links at the fingertips.
    for name in ["op3", "sts18"] {
        assert_eq!(
            Robot::load(name).unwrap().hand_tip(0).1,
            TipFrom::LinkOrigin,
            "{name}"
        );
    }
    // A profile's tip wins, and a tip far from the link is refused.
    let profile = std::fs::read_to_string(fixture("cad25/cad25.toml")).unwrap();
    let urdf = std::fs::read_to_string(fixture("cad25/cad25.urdf")).unwrap();
    let with_tip = profile.replace(
        r#"left_hand = "l_forearm""#,
        r#"left_hand = { link = "l_forearm", tip = [0.0, 0.0, -0.1] }"#,
    );
    let r = Robot::from_texts(&with_tip, &urdf).unwrap();
    assert_eq!(r.hand_tip(0).1, TipFrom::Profile);
    assert!((r.hand_tip(0).0.coords - Vector3::new(0.0, 0.0, -0.1)).norm() < 1e-12);
    let far = profile.replace(
        r#"left_hand = "l_forearm""#,
        r#"left_hand = { link = "l_forearm", tip = [0.0, 0.0, -3.0] }"#,
    );
    let e = Robot::from_texts(&far, &urdf).unwrap_err().to_string();
    assert!(e.contains("links.left_hand.tip"), "{e}");
}

#[test]
fn legs_without_an_ankle_roll_keep_the_feet_planted_and_flat() {
    let robot = cad25();
    assert!(!robot.legs_roll());
    assert!(Robot::load("sts18").unwrap().legs_roll());
    let view = clip(&Dance {
        seconds: 5.0,
        sway_m: 0.08,
        step_every_s: 1.0,
        ..Dance::default()
    });
    let rep = retarget(&view, &robot, &RetargetOptions::default())
        .unwrap()
        .report;
    assert_eq!(rep.steps_kept, 0);
    assert!(
        rep.steps_policy.contains("no ankle roll"),
        "{}",
        rep.steps_policy
    );
    // The hips stay over the ankles sideways: the 5-DoF legs reach their flat feet.
    assert!(rep.leg_ik_error_mm_max < 0.5, "{}", rep.leg_ik_error_mm_max);
    assert!(
        rep.figures.stance_height_mm_max < 0.5,
        "{}",
        rep.figures.stance_height_mm_max
    );
    assert!(
        rep.figures.com_margin_mm_min > 10.0,
        "{}",
        rep.figures.com_margin_mm_min
    );
}

#[test]
fn spines_report_their_chains_and_unsupported_shapes_are_refused_by_name() {
    let b = Robot::load("sts22").unwrap().body();
    assert_eq!((b.base.as_str(), b.chest.as_str()), ("pelvis", "chest"));
    assert_eq!(b.spine.len(), 2);
    assert_eq!((b.arms[0].len(), b.head.len(), b.legs[0].len()), (3, 2, 6));
    let c = cad25().body();
    assert_eq!(
        (
            c.spine.len(),
            c.arms[0].len(),
            c.legs[0].len(),
            c.head.len()
        ),
        (3, 5, 5, 2)
    );
    let op3 = Robot::load("op3").unwrap().body();
    assert!(op3.spine.is_empty());
    assert_eq!(op3.base, op3.chest);

    let profile = std::fs::read_to_string(fixture("cad25/cad25.toml")).unwrap();
    let urdf = std::fs::read_to_string(fixture("cad25/cad25.urdf")).unwrap();
    // A <mimic> joint.
    let mimic = urdf.replacen(
        r#"<child link="r_forearm_1"/>"#,
        r#"<child link="r_forearm_1"/><mimic joint="l_elbow"/>"#,
        1,
    );
    let e = Robot::from_texts(&profile, &mimic).unwrap_err().to_string();
    assert!(e.contains("r_elbow") && e.contains("mimic"), "{e}");
    // The torso named below where the arms part: both arms would hang off the rest of the
    // spine.
    let low = profile.replace(r#"torso = "chest""#, r#"torso = "spine_1""#);
    let e = Robot::from_texts(&low, &urdf).unwrap_err().to_string();
    assert!(e.contains("share joint \"spine_roll\""), "{e}");
    // The legs hanging below the torso.
    let legs_below = profile.replace(r#"torso = "chest""#, r#"torso = "l_hip_yaw_link""#);
    let e = Robot::from_texts(&legs_below, &urdf)
        .unwrap_err()
        .to_string();
    assert!(e.contains("left_hand") || e.contains("left_foot"), "{e}");
}

#[test]
fn an_elbow_that_folds_the_forearm_onto_the_upper_arm_is_opened() {
    // cad25 with its elbows allowed to 126° (its own stop at 92° keeps the forearm off the
    // upper arm by itself): the forearm, two links past the upper arm, came within 1.8 mm
    // of it on 341 frames of the MCPM clip before folded elbows were opened; now 11.0 mm.
    let opts = dancebot_retarget::LoadOptions {
        package_paths: vec![fixture("")],
        ignore_ros_package_path: true,
    };
    let profile = std::fs::read_to_string(fixture("cad25/cad25.toml"))
        .unwrap()
        .replace("limits = [-1.6, 0.05]", "limits = [-2.2, 0.05]");
    let urdf = std::fs::read_to_string(fixture("cad25/cad25.urdf"))
        .unwrap()
        .replace(
            r#"lower="-1.6" upper="0.05""#,
            r#"lower="-2.2" upper="0.05""#,
        );
    let dir = std::env::temp_dir().join(format!("dancebot-fold-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("cad25.toml"), profile).unwrap();
    std::fs::write(dir.join("cad25.urdf"), urdf).unwrap();
    let robot = Robot::load_with(dir.join("cad25.toml").to_str().unwrap(), &opts).unwrap();
    assert!(robot.warnings.is_empty(), "{:?}", robot.warnings);
    let elbow = robot.joint_index("l_elbow").unwrap();
    assert_eq!(robot.joints[elbow].limits_rad.0, -2.2);
    let clip = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/motion/mocopi/MCPM_20230806_154429.BVH");
    let view = dancebot_motion::load_segments(&clip).unwrap();
    let rep = retarget(&view, &robot, &RetargetOptions::default())
        .unwrap()
        .report;
    std::fs::remove_dir_all(&dir).ok();
    eprintln!(
        "folding cad25 on MCPM: {} frames too close, nearest {:.1} mm {:?}",
        rep.figures.self_collision_frames,
        rep.figures.link_distance_mm_min,
        rep.figures.closest_links
    );
    assert_eq!(
        rep.figures.self_collision_frames, 0,
        "{:?}",
        rep.figures.closest_links
    );
    assert!(rep.figures.link_distance_mm_min >= 9.9);
}
