//! The whole-clip retargeting solve: human key segments → robot joint trajectory.
//!
//! [`retarget`] is a driver over the stages in [`crate::stages`], each over the whole clip
//! (so nothing is decided frame by frame in isolation):
//! 1. human features, resampled to the robot's rate through a Gaussian low-pass
//!    ([`Clip`]);
//! 2. upper body: IK of the arm directions (warm-started forwards and backwards through
//!    the clip, per frame the better pass where switching makes no jump) and the head
//!    orientation, arms pushed clear of the body, then local amplitude reduction per joint
//!    around a 0.3 s low-passed baseline (the posture stays, only the fast part shrinks)
//!    wherever servo speed, acceleration or the two together (the torque budget) would be
//!    exceeded;
//!    Before the reduction, moves the servos cannot make at the dancer's pace are re-timed
//!    between beats (each beat's pose stays on its beat; [`crate::stages::retime`]);
//! 3. the robot's contact plan (human contacts re-detected with hysteresis), step
//!    placements scaled by the leg-length ratio, swing paths, weight-shift targets with a
//!    rest over the stance foot either side of a lift (steps are on for robots with an IMU,
//!    whose stabilizer holds single support, [`RetargetOptions::steps_for`]; without one
//!    both feet stay planted and the COM follows the human's sway, low-passed, scaled and
//!    kept well inside the feet, which is what an open-loop servo robot survives);
//!    the COM path comes from the ZMP reference by preview control ([`crate::preview`]);
//! 4. lower body: base pose from the human pelvis (scaled), the centre of mass moved over
//!    the support polygon by shifting the base, legs solved so planted soles stay flat and
//!    fixed; where a frame is infeasible (reach, balance, speed, acceleration, leg
//!    collisions) the lower-body amplitude is reduced around it and the pass repeats; a
//!    step that still cannot be made is cancelled (the foot stays planted);
//! 5. the body assembled and the safety net that bounds every joint's position, speed and
//!    acceleration by construction, then arms pushed out of self-collision in rounds, each
//!    netted again;
//! 6. the trajectory and its report.
//!
//! The report's `breakdown` says what each stage cost against the human (see
//! [`crate::Breakdown`]).

use crate::error::RetargetError;
use crate::human;
use crate::options::RetargetOptions;
use crate::report::RetargetReport;
use crate::robot::Robot;
use crate::setup::Setup;
use crate::stages::report::StageOutputs;
use crate::stages::{
    amplitude, assemble, collision_push, contact_plan, lower_body, report, retime, upper_body, Clip,
};
use crate::trajectory::Trajectory;
use dancebot_motion::SegmentView;

/// The result of [`retarget`].
#[derive(Debug, Clone)]
pub struct Retargeted {
    pub trajectory: Trajectory,
    pub report: RetargetReport,
}

/// Retargets a human clip to `robot`. Errors on unusable input (NaN, < 2 frames, bad
/// frame rate) or options; otherwise always returns a trajectory inside the joint limits,
/// speeds and accelerations, with the report saying where amplitude was reduced.
pub fn retarget(
    view: &SegmentView,
    robot: &Robot,
    opts: &RetargetOptions,
) -> Result<Retargeted, RetargetError> {
    let what = if opts.source.is_empty() {
        "motion".to_string()
    } else {
        opts.source.clone()
    };
    opts.validate()?;
    human::validate(view, &what)?;
    let setup = Setup::new(robot, opts)?;
    let mut human = human::resample(view, opts.fps, opts.smoothing_s);
    if !robot.spine_joints().is_empty() {
        let bias = human::spine_bias(&human);
        human = human.iter().map(|frame| frame.for_spine(&bias)).collect();
    }
    let clip = Clip::new(
        human,
        human::measure(view),
        opts.fps,
        robot.proportions.leg_length_m,
    );
    let upper = upper_body::solve(&setup, &clip);
    let beats = if opts.retime {
        report::beat_frames(opts, clip.n, clip.fps)
    } else {
        Vec::new()
    };
    let retimed = retime::retime(&setup, &clip, &beats, &upper.raw);
    let amplitude = amplitude::reduce(&setup, &clip, &retimed.out);
    let (steps, steps_policy) = opts.steps_for(robot);
    let contacts = contact_plan::plan(&clip, opts, steps);
    let lower = lower_body::solve(&setup, &clip, opts, &contacts, &amplitude.out);
    let assembled = assemble::assemble(&setup, &amplitude.out, &lower);
    let pushed = collision_push::push_rounds(&setup, &clip, &assembled);
    let (trajectory, report) = report::finish(
        &setup,
        &clip,
        opts,
        StageOutputs {
            upper: &upper,
            retimed: &retimed,
            amplitude: &amplitude,
            contacts: &contacts,
            lower: &lower,
            assembled: &assembled,
            pushed,
        },
    );
    let mut report = report;
    report.steps_policy = steps_policy;
    Ok(Retargeted { trajectory, report })
}
