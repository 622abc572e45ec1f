//! Physical foot contact score (PFC, EDGE, Tseng et al. 2023): centre-of-mass (root)
//! acceleration is only plausible while a foot is planted, so the score averages
//! `min-speed(left foot) × min-speed(right foot) × normalised root acceleration` over the
//! clip (×10⁴, as EDGE reports it). Lower is better.
//!
//! The motion crate's metrics are meant to own PFC; until `dancebot_motion` exports it,
//! this module computes it here with the same formula for human and robot (one function,
//! [`pfc`]), so the two are comparable. Switch both callers to the motion crate's function
//! when it lands.

use crate::human::HFrame;
use crate::robot::Robot;
use crate::trajectory::Trajectory;
use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion};

/// PFC of a clip: per frame root position and two points per foot (ankle, toe), z-up.
/// Foot speeds are horizontal displacements per frame (as EDGE), the root acceleration's
/// upward part is clipped at zero and the acceleration is normalised by its maximum.
pub fn pfc(root: &[Point3<f64>], feet: &[[[Point3<f64>; 2]; 2]]) -> f64 {
    let n = root.len().min(feet.len());
    if n < 3 {
        return 0.0;
    }
    let mut acc = Vec::with_capacity(n - 2);
    for t in 1..n - 1 {
        let mut a = root[t + 1].coords - 2.0 * root[t].coords + root[t - 1].coords;
        a.z = a.z.max(0.0);
        acc.push(a.norm());
    }
    let max = acc.iter().cloned().fold(0.0, f64::max);
    if max <= 0.0 {
        return 0.0;
    }
    let mut sum = 0.0;
    for t in 1..n - 1 {
        let speed = |side: usize| {
            (0..2)
                .map(|k| {
                    let d = feet[t + 1][side][k] - feet[t][side][k];
                    (d.x * d.x + d.y * d.y).sqrt()
                })
                .fold(f64::INFINITY, f64::min)
        };
        sum += speed(0) * speed(1) * acc[t - 1] / max;
    }
    sum / (n - 2) as f64 * 1e4
}

/// PFC of the (resampled) human input.
pub(crate) fn pfc_human(h: &[HFrame], _fps: f64) -> f64 {
    let root: Vec<Point3<f64>> = h.iter().map(|f| f.pelvis).collect();
    let feet: Vec<[[Point3<f64>; 2]; 2]> = h
        .iter()
        .map(|f| [[f.ankle[0], f.toe[0]], [f.ankle[1], f.toe[1]]])
        .collect();
    pfc(&root, &feet)
}

/// PFC of the robot trajectory, positions divided by the leg-length ratio so the robot is
/// judged at human size (foot speeds would otherwise shrink with the robot).
pub(crate) fn pfc_robot(t: &Trajectory, robot: &Robot, leg_scale: f64) -> f64 {
    let m = &robot.model;
    let c = &robot.chains;
    let k = 1.0 / leg_scale;
    let mut root = Vec::with_capacity(t.frames());
    let mut feet = Vec::with_capacity(t.frames());
    for i in 0..t.frames() {
        let p = t.base_position[i];
        let q = t.base_orientation[i];
        let base = Isometry3::from_parts(
            Translation3::new(p[0], p[1], p[2]),
            UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3])),
        );
        let poses = m.fk(&base, &t.angles[i]);
        root.push(Point3::from(base.translation.vector * k));
        let foot = |s: usize| {
            let sole = poses[c.feet[s].link] * c.feet[s].link_from_sole;
            let ankle = poses[c.feet[s].link] * Point3::origin();
            let toe = sole * Point3::new(c.feet[s].half_length, 0.0, 0.0);
            [Point3::from(ankle.coords * k), Point3::from(toe.coords * k)]
        };
        feet.push([foot(0), foot(1)]);
    }
    pfc(&root, &feet)
}
