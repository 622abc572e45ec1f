//! Upper-body amplitude reduction: each joint gets its own amplitude factor, lowered only
//! where the joint would break its speed, acceleration or torque bound, and only on its
//! fast part (around a baseline low-passed at 0.3 s, so the posture stays). A chain's
//! reported amplitude is its lowest joint's. (Measured on the real clips: 0.1-0.4 deg less
//! mean tracking error than one factor per chain.)

use super::{Clip, HEADROOM};
use crate::dynamics;
use crate::filter::{attenuate_chain, DipLog};
use crate::setup::Setup;
use nalgebra::Isometry3;

/// The upper body after amplitude reduction.
pub(crate) struct Amplitude {
    /// Joint angles per frame.
    pub out: Vec<Vec<f64>>,
    /// Per chain (`left arm`, `right arm`, `head`, `spine`), its amplitude factor per frame.
    pub upper_alpha: Vec<(String, Vec<f64>)>,
    /// Which bound asked for each reduction.
    pub dip_log: DipLog,
}

/// Baseline (Gaussian σ, s) of the second, slower reduction.
const SLOW_BASELINE_S: f64 = 1.0;

pub(crate) fn reduce(setup: &Setup, clip: &Clip, raw: &[Vec<f64>]) -> Amplitude {
    let n = clip.n;
    // The arms' and head's loads with the torso held upright: the base's own motion is
    // not solved yet (the safety net after the lower body has it).
    let poses = dynamics::clip_poses(setup.robot, &vec![Isometry3::identity(); n], raw);
    let loads = dynamics::loads(setup.robot, &poses, &vec![[true, true]; n], raw, setup.dt);
    let bounds = setup.bounds_with(Some(&loads));
    let mut out = raw.to_vec();
    let mut upper_alpha: Vec<(String, Vec<f64>)> = Vec::new();
    let mut chains_upper: Vec<(String, Vec<usize>)> = vec![
        ("left arm".into(), setup.arms[0].dofs.clone()),
        ("right arm".into(), setup.arms[1].dofs.clone()),
    ];
    if let Some((head, _)) = &setup.head {
        chains_upper.push(("head".into(), head.dofs.clone()));
    }
    if let Some((spine, _)) = &setup.spine {
        chains_upper.push(("spine".into(), spine.dofs.clone()));
    }
    let mut dip_log = DipLog::new(n, setup.robot.joints.len());
    for (name, dofs) in &chains_upper {
        let mut chain_alpha = vec![f64::INFINITY; n];
        for &d in dofs {
            let fast = attenuate_chain(
                raw,
                &mut out,
                &[d],
                &bounds,
                0.3 * clip.fps,
                clip.frames(0.25).max(2),
                HEADROOM,
                &clip.ramp,
                &mut dip_log,
            );
            // Where the 0.3 s baseline itself is too fast (a jazz arm swung from side to
            // side), the first reduction cannot help and left the joint to the safety
            // net, which clips it at the speed and acceleration bounds: op3's shoulders
            // ran there 9 % of the time and MuJoCo's servos saturated. Reduce that
            // slower part too, around a 1 s baseline.
            let once = out.clone();
            let slow = attenuate_chain(
                &once,
                &mut out,
                &[d],
                &bounds,
                SLOW_BASELINE_S * clip.fps,
                clip.frames(0.5).max(2),
                HEADROOM,
                &vec![1.0; n],
                &mut dip_log,
            );
            for t in 0..n {
                chain_alpha[t] = chain_alpha[t].min(fast[t]).min(slow[t]);
            }
        }
        if dofs.is_empty() {
            chain_alpha = clip.ramp.clone();
        }
        upper_alpha.push((name.clone(), chain_alpha));
    }
    Amplitude {
        out,
        upper_alpha,
        dip_log,
    }
}
