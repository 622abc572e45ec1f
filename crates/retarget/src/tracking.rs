//! Tracking error: the angle between the human's and the robot's limb directions, each in
//! its torso frame.

use crate::human::HFrame;
use crate::robot::Robot;
use crate::trajectory::Trajectory;
use nalgebra::{Isometry3, Point3, Vector3};

/// The robot's limb directions in its torso frame: upper arm, forearm (left, right), then
/// thigh, shank (left, right); `None` for a zero-length limb.
pub(crate) fn limb_dirs(robot: &Robot, q: &[f64]) -> [Option<Vector3<f64>>; 8] {
    let m = &robot.model;
    let c = &robot.chains;
    let poses = m.fk(&Isometry3::identity(), q);
    let jpos = |j: usize| poses[m.joints[j].child_link] * Point3::origin();
    let mut out = [None; 8];
    for s in 0..2 {
        let arm = &c.arms[s];
        let leg = &c.legs[s];
        let (sh, el, hand) = (
            jpos(arm.root_joint),
            jpos(arm.mid_joint),
            poses[arm.end_link] * Point3::origin(),
        );
        let (hip, knee, ankle) = (
            jpos(leg.hip_joint),
            jpos(leg.mid_joint),
            jpos(leg.end_joint),
        );
        for (k, (a, b)) in [(sh, el), (el, hand), (hip, knee), (knee, ankle)]
            .into_iter()
            .enumerate()
        {
            let d = b - a;
            if d.norm() > 1e-9 {
                out[(k / 2) * 4 + s * 2 + k % 2] = Some(d.normalize());
            }
        }
    }
    out
}

/// The human's limb directions in the same order as [`limb_dirs`].
pub(crate) fn human_dirs(h: &HFrame) -> [Option<Vector3<f64>>; 8] {
    [
        Some(h.arm[0][0]),
        Some(h.arm[0][1]),
        Some(h.arm[1][0]),
        Some(h.arm[1][1]),
        Some(h.leg[0][0]),
        Some(h.leg[0][1]),
        Some(h.leg[1][0]),
        Some(h.leg[1][1]),
    ]
}

fn angle_deg(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    a.dot(b).clamp(-1.0, 1.0).acos().to_degrees()
}

/// Mean and max angle (deg) between two sets of limb directions per frame, for the limbs
/// in `limbs` (indices into the [`limb_dirs`] order).
pub(crate) fn dir_error(
    a: &[[Option<Vector3<f64>>; 8]],
    b: &[[Option<Vector3<f64>>; 8]],
    limbs: std::ops::Range<usize>,
) -> (f64, f64) {
    let (mut sum, mut max, mut cnt) = (0.0, 0.0f64, 0usize);
    for (x, y) in a.iter().zip(b) {
        for k in limbs.clone() {
            if let (Some(u), Some(v)) = (x[k], y[k]) {
                let ang = angle_deg(&u, &v);
                sum += ang;
                max = max.max(ang);
                cnt += 1;
            }
        }
    }
    (if cnt > 0 { sum / cnt as f64 } else { 0.0 }, max)
}

/// Mean and max angle (deg) between human and robot limb directions in their torso frames
/// (upper arm, forearm, thigh, shank on both sides).
pub(crate) fn tracking_error(t: &Trajectory, robot: &Robot, h: &[HFrame]) -> (f64, f64) {
    let n = t.frames().min(h.len());
    let r: Vec<_> = (0..n).map(|i| limb_dirs(robot, &t.angles[i])).collect();
    let hd: Vec<_> = (0..n).map(|i| human_dirs(&h[i])).collect();
    dir_error(&r, &hd, 0..8)
}
