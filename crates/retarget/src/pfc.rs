//! PFC (physical foot contact score, EDGE) of the human input and of the robot, both
//! through the motion crate's one implementation (`dancebot_motion::metrics::pfc`, z-up,
//! points resampled to its 30 fps), so the two numbers are comparable.

use crate::human::HFrame;
use crate::robot::Robot;
use crate::trajectory::Trajectory;
use dancebot_motion::metrics::{pfc, resample_points, PfcFrame};
use nalgebra::Point3;

/// PFC of the (resampled, low-passed) human input at `fps`.
pub(crate) fn pfc_human(human: &[HFrame], fps: f64) -> f64 {
    let pts: Vec<PfcFrame> = human
        .iter()
        .map(|frame| {
            [
                frame.pelvis.coords,
                frame.ankle[0].coords,
                frame.toe[0].coords,
                frame.ankle[1].coords,
                frame.toe[1].coords,
            ]
        })
        .collect();
    pfc(&resample_points(&pts, fps), 2)
}

/// PFC of the robot trajectory: base as root, ankle and sole front per foot, positions
/// divided by the leg-length ratio so the robot is judged at human size (foot speeds would
/// otherwise shrink with the robot and flatter it).
pub(crate) fn pfc_robot(traj: &Trajectory, robot: &Robot, leg_scale: f64) -> f64 {
    let model = &robot.model;
    let chains = &robot.chains;
    let to_human = 1.0 / leg_scale;
    let pts: Vec<PfcFrame> = (0..traj.frames())
        .map(|i| {
            let base = traj.base_pose(i);
            let poses = model.fk(&base, &traj.angles[i]);
            let foot = |s: usize| {
                let ankle = poses[chains.feet[s].link] * Point3::origin();
                let toe = poses[chains.feet[s].link]
                    * chains.feet[s].link_from_sole
                    * Point3::new(chains.feet[s].half_length, 0.0, 0.0);
                (ankle.coords * to_human, toe.coords * to_human)
            };
            let (left_ankle, left_toe) = foot(0);
            let (right_ankle, right_toe) = foot(1);
            [
                base.translation.vector * to_human,
                left_ankle,
                left_toe,
                right_ankle,
                right_toe,
            ]
        })
        .collect();
    pfc(&resample_points(&pts, traj.fps), 2)
}
