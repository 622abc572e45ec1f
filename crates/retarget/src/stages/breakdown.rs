//! The stage-by-stage account of the tracking error and of what each joint lost at each
//! stage (the report's [`Breakdown`]).

use crate::filter::DipLog;
use crate::human::HFrame;
use crate::report::{AttenuationCauses, Breakdown, JointBreakdown, StageError};
use crate::robot::Robot;
use crate::setup::Setup;
use crate::tracking::{dir_error, human_dirs, limb_dirs};

/// The stage-by-stage account of the tracking error (see [`Breakdown`]).
/// `upper` = [reachable IK, pushed IK, reduced] (arm/head columns), with [legs reachable,
/// legs final] (leg columns); `whole` = [assembled, after the safety net, final].
pub(crate) fn breakdown(
    robot: &Robot,
    setup: &Setup,
    human: &[HFrame],
    upper: [&Vec<Vec<f64>>; 5],
    whole: [&Vec<Vec<f64>>; 3],
    attenuated_by: AttenuationCauses,
    log: &DipLog,
) -> Breakdown {
    let n = human.len().min(whole[2].len());
    let is_leg = |d: usize| setup.is_leg_dof(d);
    let combine = |up: &Vec<Vec<f64>>, legs: &Vec<Vec<f64>>| -> Vec<Vec<f64>> {
        (0..n)
            .map(|t| {
                (0..up[t].len())
                    .map(|d| if is_leg(d) { legs[t][d] } else { up[t][d] })
                    .collect()
            })
            .collect()
    };
    let stages_q: Vec<(&str, Vec<Vec<f64>>)> = vec![
        ("reachable", combine(upper[0], upper[3])),
        ("collision push", combine(upper[1], upper[3])),
        ("amplitude reduction", combine(upper[2], upper[4])),
        ("safety net", whole[1].clone()),
        ("final", whole[2].clone()),
    ];
    let human_limb_dirs: Vec<_> = (0..n).map(|t| human_dirs(&human[t])).collect();
    let dirs: Vec<Vec<_>> = stages_q
        .iter()
        .map(|(_, q)| (0..n).map(|t| limb_dirs(robot, &q[t])).collect())
        .collect();
    let stages = stages_q
        .iter()
        .zip(&dirs)
        .map(|((name, _), stage_dirs)| {
            let arms = dir_error(stage_dirs, &human_limb_dirs, 0..4);
            let legs = dir_error(stage_dirs, &human_limb_dirs, 4..8);
            StageError {
                stage: name.to_string(),
                arms_deg_mean: arms.0,
                arms_deg_max: arms.1,
                legs_deg_mean: legs.0,
                legs_deg_max: legs.1,
            }
        })
        .collect();
    let vs_reachable = dir_error(&dirs[4], &dirs[0], 0..8);
    let rms = |after: &Vec<Vec<f64>>, before: &Vec<Vec<f64>>, d: usize| {
        ((0..n)
            .map(|t| (after[t][d] - before[t][d]).powi(2))
            .sum::<f64>()
            / n.max(1) as f64)
            .sqrt()
            .to_degrees()
    };
    let joints = robot
        .joints
        .iter()
        .enumerate()
        .map(|(d, joint)| JointBreakdown {
            joint: joint.name.clone(),
            collision_push_deg: rms(&stages_q[1].1, &stages_q[0].1, d),
            amplitude_reduction_deg: rms(&stages_q[2].1, &stages_q[1].1, d),
            safety_net_deg: rms(&stages_q[3].1, whole[0], d),
            arm_push_deg: rms(&stages_q[4].1, &stages_q[3].1, d),
            offending: log.offender.get(d).copied().unwrap_or(0),
        })
        .collect();
    Breakdown {
        stages,
        vs_reachable_deg_mean: vs_reachable.0,
        vs_reachable_deg_max: vs_reachable.1,
        attenuated_by,
        // Filled in by the caller, which has the amplitude factors.
        upper_amplitude_mean: 1.0,
        joints,
    }
}
