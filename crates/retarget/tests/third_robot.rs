//! A third robot that exists only here: 16 DoF (5-DoF legs without hip yaw, 3-DoF arms, no
//! head joints), other proportions, and other axis conventions (leg frames turned 90°
//! about z, negated axes). It retargets with no code change.

use crate::synth::{clip, Dance};
use dancebot_retarget::{retarget, RetargetOptions, Robot};
use std::path::{Path, PathBuf};

fn inertial(m: f64) -> String {
    format!("<inertial><origin xyz=\"0 0 0\"/><mass value=\"{m}\"/><inertia ixx=\"1e-4\" ixy=\"0\" ixz=\"0\" iyy=\"1e-4\" iyz=\"0\" izz=\"1e-4\"/></inertial>")
}

fn link(name: &str, m: f64, geom: &str, at: &str) -> String {
    format!("<link name=\"{name}\">{}<collision><origin xyz=\"{at}\"/><geometry>{geom}</geometry></collision></link>", inertial(m))
}

#[allow(clippy::too_many_arguments)] // one URDF <joint>, field by field
fn joint(
    name: &str,
    parent: &str,
    child: &str,
    xyz: &str,
    rpy: &str,
    axis: &str,
    lo: f64,
    hi: f64,
) -> String {
    format!("<joint name=\"{name}\" type=\"revolute\"><parent link=\"{parent}\"/><child link=\"{child}\"/><origin xyz=\"{xyz}\" rpy=\"{rpy}\"/><axis xyz=\"{axis}\"/><limit lower=\"{lo}\" upper=\"{hi}\" effort=\"1\" velocity=\"5\"/></joint>")
}

fn urdf() -> String {
    let mut p = vec![link(
        "pelvis",
        1.0,
        "<box size=\"0.08 0.12 0.14\"/>",
        "0 0 0.08",
    )];
    for (side, s) in [("l", 1.0), ("r", -1.0)] {
        // Leg frames turned +90° about z: local x = world y, local y = world -x.
        p.push(joint(
            &format!("{side}_hip_roll"),
            "pelvis",
            &format!("{side}_hip"),
            &format!("0 {} -0.02", s * 0.05),
            "0 0 1.5708",
            "0 -1 0",
            -0.5,
            0.5,
        ));
        p.push(link(
            &format!("{side}_hip"),
            0.15,
            "<sphere radius=\"0.02\"/>",
            "0 0 0",
        ));
        p.push(joint(
            &format!("{side}_hip_pitch"),
            &format!("{side}_hip"),
            &format!("{side}_thigh"),
            "0 0 0",
            "0 0 0",
            "1 0 0",
            -1.4,
            1.0,
        ));
        p.push(link(
            &format!("{side}_thigh"),
            0.12,
            "<cylinder radius=\"0.02\" length=\"0.12\"/>",
            "0 0 -0.06",
        ));
        p.push(joint(
            &format!("{side}_knee"),
            &format!("{side}_thigh"),
            &format!("{side}_shin"),
            "0 0 -0.12",
            "0 0 0",
            "1 0 0",
            -0.05,
            2.0,
        ));
        p.push(link(
            &format!("{side}_shin"),
            0.1,
            "<cylinder radius=\"0.02\" length=\"0.12\"/>",
            "0 0 -0.06",
        ));
        p.push(joint(
            &format!("{side}_ankle_pitch"),
            &format!("{side}_shin"),
            &format!("{side}_ankle"),
            "0 0 -0.12",
            "0 0 0",
            "-1 0 0",
            -0.9,
            0.9,
        ));
        p.push(link(
            &format!("{side}_ankle"),
            0.08,
            "<sphere radius=\"0.015\"/>",
            "0 0 0",
        ));
        p.push(joint(
            &format!("{side}_ankle_roll"),
            &format!("{side}_ankle"),
            &format!("{side}_foot"),
            "0 0 0",
            "0 0 0",
            "0 1 0",
            -0.5,
            0.5,
        ));
        p.push(link(
            &format!("{side}_foot"),
            0.06,
            "<box size=\"0.07 0.12 0.02\"/>",
            &format!("{} 0 -0.025", s * 0.01),
        ));
    }
    for (side, s) in [("l", 1.0), ("r", -1.0)] {
        p.push(joint(
            &format!("{side}_shoulder_pitch"),
            "pelvis",
            &format!("{side}_shoulder"),
            &format!("0 {} 0.15", s * 0.085),
            "0 0 0",
            "0 -1 0",
            -2.5,
            2.5,
        ));
        p.push(link(
            &format!("{side}_shoulder"),
            0.05,
            "<sphere radius=\"0.012\"/>",
            "0 0 0",
        ));
        p.push(joint(
            &format!("{side}_shoulder_roll"),
            &format!("{side}_shoulder"),
            &format!("{side}_upper"),
            &format!("0 {} 0", s * 0.02),
            "0 0 0",
            "-1 0 0",
            -1.5,
            1.5,
        ));
        p.push(link(
            &format!("{side}_upper"),
            0.08,
            "<cylinder radius=\"0.015\" length=\"0.1\"/>",
            "0 0 -0.05",
        ));
        p.push(joint(
            &format!("{side}_elbow"),
            &format!("{side}_upper"),
            &format!("{side}_fore"),
            "0 0 -0.1",
            "0 0 0",
            "0 -1 0",
            -2.0,
            2.0,
        ));
        p.push(link(
            &format!("{side}_fore"),
            0.05,
            "<cylinder radius=\"0.012\" length=\"0.1\"/>",
            "0 0 -0.05",
        ));
        p.push(format!("<joint name=\"{side}_hand_fixed\" type=\"fixed\"><parent link=\"{side}_fore\"/><child link=\"{side}_hand\"/><origin xyz=\"0 0 -0.1\"/></joint><link name=\"{side}_hand\"/>"));
    }
    format!(
        "<?xml version=\"1.0\"?><robot name=\"tri16\">{}</robot>",
        p.join("")
    )
}

fn profile() -> String {
    let mut s = String::from(
        "name = \"tri16\"\nurdf = \"tri16.urdf\"\nbus = \"dynamixel2\"\nbaud = 1000000\nsupply_voltage = 11.1\n\
         [links]\ntorso = \"pelvis\"\nleft_hand = \"l_hand\"\nright_hand = \"r_hand\"\nleft_foot = \"l_foot\"\nright_foot = \"r_foot\"\n\
         [feet]\nleft_sole_center = [0.01, 0.0, -0.035]\nright_sole_center = [-0.01, 0.0, -0.035]\nsole_size = [0.12, 0.07]\n\
         [safe_stop]\nkind = \"hold\"\n[rest_pose]\nl_hip_pitch = -0.3\nl_knee = 0.6\nl_ankle_pitch = 0.3\nr_hip_pitch = -0.3\nr_knee = 0.6\nr_ankle_pitch = 0.3\n",
    );
    let joints = [
        ("l_hip_roll", -0.5, 0.5),
        ("l_hip_pitch", -1.4, 1.0),
        ("l_knee", -0.05, 2.0),
        ("l_ankle_pitch", -0.9, 0.9),
        ("l_ankle_roll", -0.5, 0.5),
        ("r_hip_roll", -0.5, 0.5),
        ("r_hip_pitch", -1.4, 1.0),
        ("r_knee", -0.05, 2.0),
        ("r_ankle_pitch", -0.9, 0.9),
        ("r_ankle_roll", -0.5, 0.5),
        ("l_shoulder_pitch", -2.5, 2.5),
        ("l_shoulder_roll", -1.5, 1.5),
        ("l_elbow", -2.0, 2.0),
        ("r_shoulder_pitch", -2.5, 2.5),
        ("r_shoulder_roll", -1.5, 1.5),
        ("r_elbow", -2.0, 2.0),
    ];
    for (i, (n, lo, hi)) in joints.iter().enumerate() {
        s.push_str(&format!(
            "[[joints]]\nname = \"{n}\"\nid = {}\nservo = \"XL430-W250\"\nlimits = [{lo}, {hi}]\n",
            i + 1
        ));
    }
    s
}

#[test]
fn a_16_dof_robot_with_other_conventions_retargets_unchanged() {
    let r = Robot::from_strs(&profile(), Path::new("tri16.toml"), |_| {
        Ok((urdf(), PathBuf::from("tri16.urdf")))
    })
    .unwrap();
    assert_eq!(r.joints.len(), 16);
    let p = &r.proportions;
    assert!(
        (p.thigh_m - 0.12).abs() < 1e-9 && (p.shank_m - 0.12).abs() < 1e-9,
        "{p:?}"
    );
    assert!(
        (p.hip_width_m - 0.10).abs() < 1e-9 && (p.upper_arm_m - 0.1).abs() < 1e-9,
        "{p:?}"
    );
    assert!((p.leg_length_m - 0.275).abs() < 1e-9, "{p:?}");
    let d = Dance {
        arm_amp: 0.6,
        arm_hz: 0.8,
        squat_m: 0.08,
        step_every_s: 1.3,
        step_s: 0.45,
        step_m: 0.1,
        ..Default::default()
    };
    let out = retarget(&clip(&d), &r, &RetargetOptions::default()).unwrap();
    let rep = &out.report;
    assert_eq!(
        rep.figures.joint_limit_violations
            + rep.figures.speed_violations
            + rep.figures.accel_violations,
        0,
        "{rep:?}"
    );
    assert!(
        rep.figures.foot_slip_mm_max <= 5.0
            && rep.figures.com_margin_mm_min >= 0.0
            && rep.figures.penetration_mm_max <= 1.0,
        "{rep:?}"
    );
    // It really moves: the knees bend with the squat and the arms follow the waves.
    let k = out.trajectory.joint_index("l_knee").unwrap();
    let e = out.trajectory.joint_index("l_shoulder_pitch").unwrap();
    let range = |j: usize| {
        let v: Vec<f64> = out.trajectory.angles.iter().map(|a| a[j]).collect();
        v.iter().cloned().fold(f64::MIN, f64::max) - v.iter().cloned().fold(f64::MAX, f64::min)
    };
    assert!(
        range(k) > 0.05 && range(e) > 0.1,
        "knee {} shoulder {}",
        range(k),
        range(e)
    );
}
