//! Trajectory fixtures built from a robot's own kinematics (no retargeter needed).
use dancebot_retarget::external::nalgebra::{Isometry3, Translation3, UnitQuaternion};
use dancebot_retarget::{Provenance, Robot, Trajectory};
use dancebot_sim::mujoco::Mujoco;

/// MuJoCo, set up the project's way if it is missing; a test that needs it fails (never
/// passes silently) when it cannot be had.
pub fn mujoco() -> Mujoco {
    dancebot_sim::mujoco::load_or_setup().unwrap_or_else(|e| {
        panic!("this test runs the MuJoCo check and MuJoCo could not be set up: {e}")
    })
}

/// A trajectory with both feet planted: frame 0 stands with the lowest sole corner on the
/// floor, and every later base pose keeps the left foot where frame 0 put it.
pub fn planted(robot: &Robot, angles: Vec<Vec<f64>>, fps: f64) -> Trajectory {
    let foot = robot.feet[0].link.clone();
    let id = Isometry3::identity();
    let q0 = &angles[0];
    let mut zmin = f64::INFINITY;
    for s in 0..2 {
        let pose = robot.link_pose(&id, q0, &robot.feet[s].link).unwrap();
        for c in robot.sole_corners(&pose, s) {
            zmin = zmin.min(c.z);
        }
    }
    let world_from_base0 = Isometry3::from_parts(
        Translation3::new(0.0, 0.0, -zmin),
        UnitQuaternion::identity(),
    );
    let world_from_foot = world_from_base0 * robot.link_pose(&id, q0, &foot).unwrap();
    let mut base_position = Vec::new();
    let mut base_orientation = Vec::new();
    for q in &angles {
        let base_from_foot = robot.link_pose(&id, q, &foot).unwrap();
        let w = world_from_foot * base_from_foot.inverse();
        let t = w.translation.vector;
        let r = w.rotation;
        base_position.push([t.x, t.y, t.z]);
        base_orientation.push([r.w, r.i, r.j, r.k]);
    }
    let n = angles.len();
    Trajectory {
        joint_names: robot.joint_names(),
        fps,
        angles,
        base_position,
        base_orientation,
        stance: vec![[true, true]; n],
        com_margin_m: vec![0.0; n],
        beats: (0..n).step_by(fps as usize / 2).collect(),
        provenance: Provenance {
            source: "fixture".into(),
            robot: robot.name.clone(),
            generator: "sim tests".into(),
            notes: vec![],
        },
    }
}

/// Standing still in the rest pose for `secs`.
pub fn rest(robot: &Robot, secs: f64) -> Trajectory {
    let n = (secs * 30.0) as usize;
    planted(robot, vec![robot.rest_pose.clone(); n], 30.0)
}

/// Both ankle pitches swing by `amp` rad at `hz` around the rest pose (feet planted).
pub fn sway(robot: &Robot, amp: f64, hz: f64, secs: f64) -> Trajectory {
    let fps = 50.0;
    let n = (secs * fps) as usize;
    let angles = (0..n)
        .map(|k| {
            let mut q = robot.rest_pose.clone();
            let a = amp * (2.0 * std::f64::consts::PI * hz * k as f64 / fps).sin();
            for (i, j) in robot.joints.iter().enumerate() {
                if j.name.contains("ank") && j.name.contains("pitch") {
                    q[i] += if robot.rest_pose[i] < 0.0 { -a } else { a };
                }
            }
            q
        })
        .collect();
    planted(robot, angles, fps)
}

/// Both ankle pitches ramp by `delta` rad (the same physical direction on both sides) over
/// `ramp_s`, then hold: the body leans over the toes (or heels).
pub fn lean(robot: &Robot, delta: f64, ramp_s: f64, secs: f64) -> Trajectory {
    let fps = 30.0;
    let n = (secs * fps) as usize;
    let ankles: Vec<(usize, f64)> = robot
        .joints
        .iter()
        .enumerate()
        .filter(|(_, j)| j.name.contains("ank") && j.name.contains("pitch"))
        .map(|(i, _)| (i, if robot.rest_pose[i] < 0.0 { -1.0 } else { 1.0 }))
        .collect();
    assert_eq!(ankles.len(), 2, "{}: two ankle pitch joints", robot.name);
    let angles = (0..n)
        .map(|k| {
            let a = (k as f64 / fps / ramp_s).min(1.0);
            let mut q = robot.rest_pose.clone();
            for &(i, s) in &ankles {
                q[i] += s * delta * a;
            }
            q
        })
        .collect();
    planted(robot, angles, fps)
}
