//! Tracking error: the angle between the human's and the robot's limb directions, the legs
//! in the pelvis frame and the arms in the chest frame (one torso frame for a robot without
//! a spine), and the chest's orientation relative to the pelvis.

use crate::human::HFrame;
use crate::robot::Robot;
use crate::trajectory::Trajectory;
use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};

/// The robot's chest relative to its pelvis (the URDF root), upright at the zero pose.
fn chest_turn(robot: &Robot, poses: &[Isometry3<f64>]) -> UnitQuaternion<f64> {
    let chains = &robot.chains;
    poses[chains.chest].rotation * chains.chest0.inverse()
}

/// The robot's limb directions: upper arm, forearm (left, right) in its chest frame, then
/// thigh, shank (left, right) in its pelvis frame; `None` for a zero-length limb.
pub(crate) fn limb_dirs(robot: &Robot, q: &[f64]) -> [Option<Vector3<f64>>; 8] {
    let model = &robot.model;
    let chains = &robot.chains;
    let poses = model.fk(&Isometry3::identity(), q);
    let to_chest = chest_turn(robot, &poses).inverse();
    let joint_pos = |j: usize| poses[model.joints[j].child_link] * Point3::origin();
    let mut out = [None; 8];
    for s in 0..2 {
        let arm = &chains.arms[s];
        let leg = &chains.legs[s];
        let (shoulder, elbow, hand) = (
            joint_pos(arm.root_joint),
            joint_pos(arm.mid_joint),
            poses[arm.end_link] * arm.tip,
        );
        let (hip, knee, ankle) = (
            joint_pos(leg.hip_joint),
            joint_pos(leg.mid_joint),
            joint_pos(leg.end_joint),
        );
        for (k, (from, to)) in [(shoulder, elbow), (elbow, hand), (hip, knee), (knee, ankle)]
            .into_iter()
            .enumerate()
        {
            let dir = if k < 2 {
                to_chest * (to - from)
            } else {
                to - from
            };
            if dir.norm() > 1e-9 {
                out[(k / 2) * 4 + s * 2 + k % 2] = Some(dir.normalize());
            }
        }
    }
    out
}

/// The human's limb directions in the same order as [`limb_dirs`].
pub(crate) fn human_dirs(frame: &HFrame) -> [Option<Vector3<f64>>; 8] {
    [
        Some(frame.arm[0][0]),
        Some(frame.arm[0][1]),
        Some(frame.arm[1][0]),
        Some(frame.arm[1][1]),
        Some(frame.leg[0][0]),
        Some(frame.leg[0][1]),
        Some(frame.leg[1][0]),
        Some(frame.leg[1][1]),
    ]
}

fn angle_deg(lhs: &Vector3<f64>, rhs: &Vector3<f64>) -> f64 {
    lhs.dot(rhs).clamp(-1.0, 1.0).acos().to_degrees()
}

/// Mean and max angle (deg) between two sets of limb directions per frame, for the limbs
/// in `limbs` (indices into the [`limb_dirs`] order).
pub(crate) fn dir_error(
    dirs_a: &[[Option<Vector3<f64>>; 8]],
    dirs_b: &[[Option<Vector3<f64>>; 8]],
    limbs: std::ops::Range<usize>,
) -> (f64, f64) {
    let (mut sum, mut max, mut count) = (0.0, 0.0f64, 0usize);
    for (frame_a, frame_b) in dirs_a.iter().zip(dirs_b) {
        for k in limbs.clone() {
            if let (Some(dir_a), Some(dir_b)) = (frame_a[k], frame_b[k]) {
                let ang = angle_deg(&dir_a, &dir_b);
                sum += ang;
                max = max.max(ang);
                count += 1;
            }
        }
    }
    (if count > 0 { sum / count as f64 } else { 0.0 }, max)
}

/// Mean and max angle (deg) between human and robot limb directions in their torso frames
/// (upper arm, forearm, thigh, shank on both sides).
pub(crate) fn tracking_error(traj: &Trajectory, robot: &Robot, human: &[HFrame]) -> (f64, f64) {
    let n = traj.frames().min(human.len());
    let robot_limbs: Vec<_> = (0..n).map(|i| limb_dirs(robot, &traj.angles[i])).collect();
    let human_limbs: Vec<_> = (0..n).map(|i| human_dirs(&human[i])).collect();
    dir_error(&robot_limbs, &human_limbs, 0..8)
}

/// Mean and max angle (deg) between the human's chest orientation relative to the pelvis
/// (around the dancer's mean posture, [`crate::human::spine_bias`]) and the robot's: what
/// the spine reproduces (for a robot without one, how far the dancer bends).
pub(crate) fn chest_error(traj: &Trajectory, robot: &Robot, human: &[HFrame]) -> (f64, f64) {
    let n = traj.frames().min(human.len());
    let spine = !robot.spine_joints().is_empty();
    // A robot with a spine has the human frames with the bias out already (HFrame::for_spine).
    let bias_out = if spine {
        UnitQuaternion::identity()
    } else {
        crate::human::spine_bias(human).inverse()
    };
    let (mut sum, mut max) = (0.0, 0.0f64);
    for t in 0..n {
        let poses = robot.model.fk(&Isometry3::identity(), &traj.angles[t]);
        let human_turn = if spine {
            human[t].chest_in_torso
        } else {
            bias_out * human[t].spine_turn()
        };
        let err = chest_turn(robot, &poses).angle_to(&human_turn).to_degrees();
        sum += err;
        max = max.max(err);
    }
    (if n > 0 { sum / n as f64 } else { 0.0 }, max)
}
