//! Upper body: the spine's orientation IK of the human's chest (relative to the pelvis),
//! arm IK of the human's arm directions in the chest frame, warm-started forwards and
//! backwards through the clip (per frame the better pass where switching makes no jump),
//! the head orientation, and the arms pushed clear of the body.

use super::collision_push::{keep_head_clear, keep_spine_clear, push_arms_clear, unfold_elbows};
use super::Clip;
use crate::human::HFrame;
use crate::ik::{self, Goal, Limits};
use crate::setup::Setup;
use nalgebra::{Isometry3, Point3};

/// The upper body's joint angles per frame (legs at the nominal stance).
pub(crate) struct UpperBody {
    /// The IK before the collision push: the reachable target the report compares with.
    pub reach_q: Vec<Vec<f64>>,
    /// After the collision push.
    pub raw: Vec<Vec<f64>>,
}

/// One IK pass through the clip: per frame, the angles and the two arms' residuals (m).
type Pass = Vec<(Vec<f64>, [f64; 2])>;

pub(crate) fn solve(setup: &Setup, clip: &Clip) -> UpperBody {
    let n = clip.n;
    let spine = spine_pass(setup, &clip.human, clip.fps);
    // Arms: warm-started IK forwards through the clip and again backwards, then per arm
    // the cheaper of the two at every frame, switching only where both agree (a greedy
    // warm start stays on whatever branch the past left it on; the backward pass comes
    // from the other side).
    let passes: [Pass; 2] = [
        arm_pass(setup, &clip.human, &spine, false),
        arm_pass(setup, &clip.human, &spine, true),
    ];
    let mut reach_q = spine;
    for s in 0..2 {
        let pick = pick_passes(&passes, s, &setup.arms[s].dofs);
        for t in 0..n {
            for &d in &setup.arms[s].dofs {
                reach_q[t][d] = passes[pick[t]][t].0[d];
            }
        }
    }
    let mut raw = vec![setup.stance.q_nominal.clone(); n];
    head_and_push(setup, &clip.human, &mut reach_q, &mut raw);
    UpperBody { reach_q, raw }
}

fn limits<'a>(setup: &'a Setup) -> Limits<'a> {
    Limits {
        lo: &setup.stance.lo,
        hi: &setup.stance.hi,
        active_set: true,
    }
}

/// The nominal pose per frame with the spine turning the chest as the human's turns
/// relative to the pelvis, warm-started through the clip. The spine's joints share the
/// turn by the damped least-squares step (the least total joint motion that reaches it),
/// each within its limits; what they cannot reach stays off. Without a spine, the nominal
/// pose.
fn spine_pass(setup: &Setup, human: &[HFrame], fps: f64) -> Vec<Vec<f64>> {
    let mut q = setup.stance.q_nominal.clone();
    let Some((path, chest_at)) = &setup.spine else {
        return vec![q; human.len()];
    };
    let lim = limits(setup);
    let mut out = Vec::with_capacity(human.len());
    for (t, frame) in human.iter().enumerate() {
        let goal = Goal::Orientation {
            at: *chest_at,
            rot: frame.chest_in_torso * setup.chest0.rotation,
        };
        ik::solve(
            &setup.robot.model,
            path,
            &goal,
            &mut q,
            &lim,
            if t == 0 { 60 } else { 10 },
        );
        out.push(q.clone());
    }
    // The spine carries the chest, the arms and the head: its quick turns push the feet
    // round on the floor (cad25's Odissi slipped 5.2 mm in MuJoCo, 3.6 with the spine held
    // still, 2.4 with this low-pass). A dancer's chest turns slower than their arms.
    let sigma = SPINE_SIGMA_S * fps;
    for &d in &path.dofs {
        let smoothed = crate::plan::smooth(&out.iter().map(|q| q[d]).collect::<Vec<_>>(), sigma);
        for (q, v) in out.iter_mut().zip(smoothed) {
            q[d] = v;
        }
    }
    for q in out.iter_mut() {
        keep_spine_clear(setup, q);
    }
    out
}

/// Low-pass of the spine's angles (Gaussian σ, s).
const SPINE_SIGMA_S: f64 = 0.1;

/// Elbow and hand targets of arm `s` from the human's arm directions in the chest frame,
/// placed on the robot's chest as the spine angles in `q` turn it.
fn arm_goal(setup: &Setup, frame: &HFrame, s: usize, q: &[f64]) -> Goal {
    let chest = setup.chest_frame(q);
    let elbow = setup.shoulder0[s] + frame.arm[s][0] * setup.upper_len[s];
    let hand = elbow + frame.arm[s][1] * setup.fore_len[s];
    Goal::Points {
        a: (setup.elbow_at[s], chest * elbow),
        b: (setup.hand_at[s], chest * hand),
        b_offset: setup.hand_tip[s],
    }
}

/// Both arms' IK through the clip, forwards or backwards, each frame warm-started from the
/// one before it, on the spine angles of `spine`.
fn arm_pass(setup: &Setup, human: &[HFrame], spine: &[Vec<f64>], backwards: bool) -> Pass {
    let n = human.len();
    let model = &setup.robot.model;
    let lim = limits(setup);
    let mut q = setup.stance.q_nominal.clone();
    let order: Vec<usize> = if backwards {
        (0..n).rev().collect()
    } else {
        (0..n).collect()
    };
    let mut rows = vec![(Vec::new(), [0.0; 2]); n];
    let spine_dofs = setup.robot.spine_joints();
    for (i, &t) in order.iter().enumerate() {
        for &d in spine_dofs {
            q[d] = spine[t][d];
        }
        let chest = setup.chest_frame(&q);
        let mut residuals = [0.0; 2];
        for s in 0..2 {
            let iters = if i == 0 { 60 } else { 12 };
            let goal = arm_goal(setup, &human[t], s, &q);
            residuals[s] = solve_arm(setup, s, &goal, &mut q, &lim, iters, i == 0).pos_m;
            // Once more with the hand target taken from where the elbow actually got to
            // (its direction from there as the human's forearm): an upper arm the
            // robot cannot point exactly then does not also bend the forearm off its
            // direction, which is what the tracking is judged on. (Measured: arms'
            // reachable error on the op3 demo 23.4 -> 20.9 deg.)
            let elbow =
                ik::frame_at(model, &setup.arms[s], &q, setup.elbow_at[s]) * Point3::origin();
            if let Goal::Points { a: elbow_goal, .. } = goal {
                let goal = Goal::Points {
                    a: elbow_goal,
                    b: (
                        setup.hand_at[s],
                        elbow + chest.rotation * human[t].arm[s][1] * setup.fore_len[s],
                    ),
                    b_offset: setup.hand_tip[s],
                };
                residuals[s] = ik::solve(model, &setup.arms[s], &goal, &mut q, &lim, 8).pos_m;
            }
            // The joints past the elbow (a forearm twist, a wrist) turn the hand as the
            // human's turns relative to the upper arm; they barely move the hand's point.
            if let Some((wrist, hand_at)) = &setup.wrist[s] {
                let goal = Goal::Orientation {
                    at: *hand_at,
                    rot: setup.hand_goal(s, &q, &human[t].hand_in_upper[s]),
                };
                ik::solve(
                    model,
                    wrist,
                    &goal,
                    &mut q,
                    &lim,
                    if i == 0 { 40 } else { 8 },
                );
            }
        }
        rows[t] = (q.clone(), residuals);
    }
    rows
}

/// Per frame: the picked arm angles, the head's orientation IK (into `reach_q`), then the
/// arms pushed clear of the body (into `raw`).
fn head_and_push(setup: &Setup, human: &[HFrame], reach_q: &mut [Vec<f64>], raw: &mut [Vec<f64>]) {
    let lim = limits(setup);
    let mut q = setup.stance.q_nominal.clone();
    for t in 0..human.len() {
        for s in 0..2 {
            for &d in &setup.arms[s].dofs {
                q[d] = reach_q[t][d];
            }
        }
        for &d in setup.robot.spine_joints() {
            q[d] = reach_q[t][d];
        }
        if let Some((head_chain, at)) = &setup.head {
            let goal = Goal::Orientation {
                at: *at,
                rot: setup.chest_frame(&q).rotation * human[t].head_in_torso * setup.head_rot0,
            };
            ik::solve(
                &setup.robot.model,
                head_chain,
                &goal,
                &mut q,
                &lim,
                if t == 0 { 60 } else { 10 },
            );
            keep_head_clear(setup, &mut q);
        }
        reach_q[t].copy_from_slice(&q);
        push_arms_clear(setup, &Isometry3::identity(), &mut q, 0.006);
        unfold_elbows(setup, &mut q);
        raw[t].copy_from_slice(&q);
    }
}

/// For arm `s`, which of the two IK passes (0 forwards, 1 backwards) each frame takes:
/// the least total residual, changing pass only at frames where the two agree within
/// 0.05 rad on every joint of the arm (so the choice never makes a jump).
fn pick_passes(passes: &[Pass; 2], s: usize, dofs: &[usize]) -> Vec<usize> {
    let n = passes[0].len();
    if n == 0 {
        return Vec::new();
    }
    let close = |t: usize| {
        dofs.iter()
            .all(|&d| (passes[0][t].0[d] - passes[1][t].0[d]).abs() < 0.05)
    };
    // cost[k]: least residual sum of frames 0..=t ending in pass k; from[t][k]: pass at t-1.
    let mut cost = [passes[0][0].1[s], passes[1][0].1[s]];
    let mut from = vec![[0usize, 1usize]; n];
    for t in 1..n {
        let mut next = [0.0; 2];
        for k in 0..2 {
            let (stay, other) = (cost[k], cost[1 - k]);
            // Switching at t-1 → t needs the passes to agree at t-1.
            if close(t - 1) && other < stay {
                next[k] = other;
                from[t][k] = 1 - k;
            } else {
                next[k] = stay;
                from[t][k] = k;
            }
            next[k] += passes[k][t].1[s];
        }
        cost = next;
    }
    let mut pick = vec![0; n];
    pick[n - 1] = if cost[1] < cost[0] { 1 } else { 0 };
    for t in (1..n).rev() {
        pick[t - 1] = from[t][pick[t]];
    }
    pick
}

/// Arm IK warm-started from the previous frame. On the first frame (no previous frame to
/// follow) a few seeds spread over the joint box are tried as well where the warm start ends
/// more than 1 cm off, and a clearly better one is kept: a start against the joint limits
/// otherwise stays stuck in that local minimum for the whole clip. Later frames never
/// switch branch (measured: switches mid-clip are jumps the servo cannot follow, and the
/// tracking lost while the safety net catches up outweighs what the better branch gains).
fn solve_arm(
    setup: &Setup,
    s: usize,
    goal: &Goal,
    q: &mut [f64],
    lim: &Limits,
    iters: usize,
    first: bool,
) -> ik::Residual {
    let model = &setup.robot.model;
    let chain = &setup.arms[s];
    let mut best = ik::solve(model, chain, goal, q, lim, iters);
    if !first || best.pos_m <= 0.01 {
        return best;
    }
    let dofs = &chain.dofs;
    let seeded = dofs.len().min(4);
    let mut trial = q.to_vec();
    let mut found: Option<Vec<f64>> = None;
    for code in 0..(1usize << seeded) {
        for (i, &d) in dofs.iter().enumerate() {
            let fraction = if i < seeded && code & (1 << i) != 0 {
                0.75
            } else {
                0.25
            };
            trial[d] = setup.stance.lo[d] + fraction * (setup.stance.hi[d] - setup.stance.lo[d]);
        }
        let residual = ik::solve(model, chain, goal, &mut trial, lim, 24);
        if residual.pos_m < 0.7 * best.pos_m && best.pos_m - residual.pos_m > 0.003 {
            best = residual;
            found = Some(dofs.iter().map(|&d| trial[d]).collect());
        }
    }
    if let Some(seed) = found {
        for (i, &d) in dofs.iter().enumerate() {
            q[d] = seed[i];
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::pick_passes;

    type Pass = Vec<(Vec<f64>, [f64; 2])>;

    fn pass(q: &[f64], res: &[f64]) -> Pass {
        q.iter()
            .zip(res)
            .map(|(&q, &residual)| (vec![q], [residual, 0.0]))
            .collect()
    }

    #[test]
    fn passes_switch_only_where_they_agree() {
        // Forwards is stuck (residual 1) until frame 6; backwards is good (0) but far from
        // forwards except at frame 3. The pick may only change pass at frame 3 → 4.
        let forwards = pass(&[0.0; 8], &[0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0]);
        let backwards = pass(
            &[1.0, 1.0, 1.0, 0.01, 1.0, 1.0, 1.0, 1.0],
            &[1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0],
        );
        let pick = pick_passes(&[forwards.clone(), backwards.clone()], 0, &[0]);
        assert_eq!(pick, vec![0, 0, 0, 0, 1, 1, 1, 1]);
        // Nowhere close: no switch at all, the cheaper whole pass wins.
        let backwards_far = pass(&[1.0; 8], &[0.6; 8]);
        let pick = pick_passes(&[forwards, backwards_far], 0, &[0]);
        assert!(pick.iter().all(|&k| k == pick[0]), "{pick:?}");
        assert_eq!(pick[0], 0, "forwards costs 4, backwards 4.8");
    }
}
