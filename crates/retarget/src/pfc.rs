//! PFC (physical foot contact score, EDGE) of the human input and of the robot, both
//! through the motion crate's one implementation (`dancebot_motion::metrics::pfc`, z-up,
//! points resampled to its 30 fps), so the two numbers are comparable.

use crate::human::HFrame;
use crate::robot::Robot;
use crate::trajectory::Trajectory;
use dancebot_motion::metrics::{pfc, resample_points, PfcFrame};
use nalgebra::Point3;

/// PFC of the (resampled, low-passed) human input at `fps`.
pub(crate) fn pfc_human(h: &[HFrame], fps: f64) -> f64 {
    let pts: Vec<PfcFrame> = h
        .iter()
        .map(|f| {
            [
                f.pelvis.coords,
                f.ankle[0].coords,
                f.toe[0].coords,
                f.ankle[1].coords,
                f.toe[1].coords,
            ]
        })
        .collect();
    pfc(&resample_points(&pts, fps), 2)
}

/// PFC of the robot trajectory: base as root, ankle and sole front per foot, positions
/// divided by the leg-length ratio so the robot is judged at human size (foot speeds would
/// otherwise shrink with the robot and flatter it).
pub(crate) fn pfc_robot(t: &Trajectory, robot: &Robot, leg_scale: f64) -> f64 {
    let m = &robot.model;
    let c = &robot.chains;
    let k = 1.0 / leg_scale;
    let pts: Vec<PfcFrame> = (0..t.frames())
        .map(|i| {
            let base = t.base_pose(i);
            let poses = m.fk(&base, &t.angles[i]);
            let foot = |s: usize| {
                let ankle = poses[c.feet[s].link] * Point3::origin();
                let toe = poses[c.feet[s].link]
                    * c.feet[s].link_from_sole
                    * Point3::new(c.feet[s].half_length, 0.0, 0.0);
                (ankle.coords * k, toe.coords * k)
            };
            let (la, lt) = foot(0);
            let (ra, rt) = foot(1);
            [base.translation.vector * k, la, lt, ra, rt]
        })
        .collect();
    pfc(&resample_points(&pts, t.fps), 2)
}
