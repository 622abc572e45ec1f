//! Arms pushed clear of the rest of the body, frame by frame for the upper-body IK and
//! in rounds over the assembled trajectory. Pushing arms clear frame by frame makes them
//! jerk, and the safety net then pulls them back into contact. So each round pushes every
//! frame, spreads each arm joint's push over its neighbourhood (the largest push within
//! ±0.12 s, then a Gaussian of half that, which keeps the peak), adds it, and lets the net
//! bound the result; rounds repeat while any frame is still too close, each asking 1 mm
//! more clearance (the net takes back part of a push where the arm is already at its speed
//! limit).

use super::assemble::Assembled;
use super::Clip;
use crate::collide;
use crate::filter::safety_net;
use crate::ik::{self, Goal, Limits};
use crate::plan;
use crate::setup::Setup;
use nalgebra::{Isometry3, Vector3};

/// The final joint angles.
pub(crate) struct Pushed {
    pub qs: Vec<Vec<f64>>,
    /// Frames the last safety net applied changed.
    pub net_frames: usize,
}

/// Push rounds over the assembled (and netted) trajectory; keeps the round with the
/// fewest frames too close.
pub(crate) fn push_rounds(setup: &Setup, clip: &Clip, a: &Assembled) -> Pushed {
    let b = setup.bounds();
    let mut qs = a.netted.clone();
    // The best result so far (fewest frames too close), kept in case a later round only
    // makes it worse.
    let mut best = (close_frames(setup, &qs), qs.clone(), a.net_frames);
    for round in 0..16 {
        if best.0 == 0 {
            break;
        }
        let mut pushed = qs.clone();
        for row in pushed.iter_mut() {
            push_arms_clear(
                setup,
                &Isometry3::identity(),
                row,
                0.006 + 0.001 * round as f64,
            );
        }
        let moved = spread_pushes(setup, clip, &mut qs, &pushed);
        let net_frames = safety_net(&mut qs, &b);
        let close = close_frames(setup, &qs);
        if close < best.0 {
            best = (close, qs.clone(), net_frames);
        }
        if !moved {
            break;
        }
    }
    let (_, qs, net_frames) = best;
    Pushed { qs, net_frames }
}

/// Adds each arm joint's push (`pushed − qs`), spread over ±0.12 s, to `qs`; whether any
/// joint moved.
fn spread_pushes(setup: &Setup, clip: &Clip, qs: &mut [Vec<f64>], pushed: &[Vec<f64>]) -> bool {
    let n = qs.len();
    let spread = clip.frames(0.12).max(1);
    let arm_dofs: Vec<usize> = setup.arms[0]
        .dofs
        .iter()
        .chain(&setup.arms[1].dofs)
        .copied()
        .collect();
    let mut moved = false;
    for &d in &arm_dofs {
        let delta: Vec<f64> = (0..n).map(|t| pushed[t][d] - qs[t][d]).collect();
        if delta.iter().all(|v| v.abs() < 1e-6) {
            continue;
        }
        moved = true;
        let widest: Vec<f64> = (0..n)
            .map(|t| {
                delta[t.saturating_sub(spread)..(t + spread + 1).min(n)]
                    .iter()
                    .cloned()
                    .fold(0.0, |a: f64, v| if v.abs() > a.abs() { v } else { a })
            })
            .collect();
        let smooth = plan::smooth(&widest, spread as f64 / 2.0);
        for t in 0..n {
            qs[t][d] = (qs[t][d] + smooth[t]).clamp(setup.stance.lo[d], setup.stance.hi[d]);
        }
    }
    moved
}

/// Moves arm joints so every arm capsule keeps the minimum distance from the rest of the
/// body (a few small IK steps on the closest point).
pub(crate) fn push_arms_clear(setup: &Setup, base: &Isometry3<f64>, q: &mut [f64], extra_m: f64) {
    let Some(col) = &setup.collider else { return };
    let m = &setup.robot.model;
    let lim = Limits {
        lo: &setup.stance.lo,
        hi: &setup.stance.hi,
        active_set: true,
    };
    let want = setup.min_distance + extra_m;
    for _ in 0..12 {
        let poses = m.fk(base, q);
        let at = col.at(&poses);
        let mut worst: Option<(f64, usize, usize, usize)> = None;
        for &(i, j) in &col.pairs {
            let (li, lj) = (col.caps[i].link, col.caps[j].link);
            for s in 0..2 {
                let (arm_cap, other) = if setup.arm_links[s][li] && !setup.arm_links[s][lj] {
                    (i, j)
                } else if setup.arm_links[s][lj] && !setup.arm_links[s][li] {
                    (j, i)
                } else {
                    continue;
                };
                let below = worst.map_or(want, |w| w.0);
                if let Some(d) = at.distance_below(arm_cap, other, below) {
                    worst = Some((d, s, arm_cap, other));
                }
            }
        }
        let Some((d, s, ac, oc)) = worst else { return };
        let (_, pa, po) = collide::distance(&col.caps[ac], &col.caps[oc], &poses);
        let mut nrm = pa - po;
        if nrm.norm() < 1e-9 {
            nrm = Vector3::y() * if s == 0 { 1.0 } else { -1.0 };
        }
        let nrm = nrm.normalize();
        let link = col.caps[ac].link;
        let Some(at) = setup.arms[s].index_of_link(m, link) else {
            return;
        };
        let target_w = pa + nrm * (want - d + 0.002);
        let link_pose = poses[link];
        let offset = link_pose.inverse() * pa;
        let target = base.inverse() * target_w;
        let goal = Goal::Point {
            at,
            offset: offset.coords,
            pos: target,
        };
        ik::solve(m, &setup.arms[s], &goal, q, &lim, 4);
    }
}

/// How many frames have an arm capsule closer to the body than the minimum distance.
fn close_frames(setup: &Setup, qs: &[Vec<f64>]) -> usize {
    let Some(col) = &setup.collider else {
        return 0;
    };
    qs.iter()
        .filter(|q| {
            let poses = setup.robot.model.fk(&Isometry3::identity(), q);
            let at = col.at(&poses);
            col.pairs.iter().any(|&(i, j)| {
                let (li, lj) = (col.caps[i].link, col.caps[j].link);
                let arm = |l: usize| setup.arm_links[0][l] || setup.arm_links[1][l];
                (arm(li) || arm(lj)) && at.distance_below(i, j, setup.min_distance).is_some()
            })
        })
        .count()
}

/// Shrinks the head's angles in `q` towards its nominal pose until no head capsule comes
/// closer than the minimum distance (+1 mm) to the torso or legs: the arms are pushed clear
/// afterwards, but nothing else moves a head that nods into the body (the Perfume clip
/// did on op3). Bisection on the fraction kept; the nominal head is clear.
pub(crate) fn keep_head_clear(setup: &Setup, q: &mut [f64]) {
    let (Some(col), Some((path, _))) = (&setup.collider, &setup.head) else {
        return;
    };
    let m = &setup.robot.model;
    let mut head_link = vec![false; m.links.len()];
    for &j in &path.joints {
        head_link[m.joints[j].child_link] = true;
    }
    let arm = |l: usize| setup.arm_links[0][l] || setup.arm_links[1][l];
    let want = setup.min_distance + 0.001;
    let clear = |q: &[f64]| {
        let poses = m.fk(&Isometry3::identity(), q);
        let at = col.at(&poses);
        !col.pairs.iter().any(|&(i, j)| {
            let (li, lj) = (col.caps[i].link, col.caps[j].link);
            head_link[li] != head_link[lj]
                && !arm(li)
                && !arm(lj)
                && at.distance_below(i, j, want).is_some()
        })
    };
    if clear(q) {
        return;
    }
    let nominal = &setup.stance.q_nominal;
    let full: Vec<f64> = path.dofs.iter().map(|&d| q[d]).collect();
    let set = |q: &mut [f64], kept: f64| {
        for (k, &d) in path.dofs.iter().enumerate() {
            q[d] = nominal[d] + kept * (full[k] - nominal[d]);
        }
    };
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..12 {
        let mid = 0.5 * (lo + hi);
        set(q, mid);
        if clear(q) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    set(q, lo);
}
