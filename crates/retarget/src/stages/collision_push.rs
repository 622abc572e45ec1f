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
pub(crate) fn push_rounds(setup: &Setup, clip: &Clip, assembled: &Assembled) -> Pushed {
    let bounds = setup.bounds_with(Some(&assembled.loads));
    let mut qs = assembled.netted.clone();
    // The best result so far (fewest frames too close), kept in case a later round only
    // makes it worse.
    let mut best = (close_frames(setup, &qs), qs.clone(), assembled.net_frames);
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
            unfold_elbows(setup, row);
        }
        let moved = spread_pushes(setup, clip, &mut qs, &pushed);
        let net_frames = safety_net(&mut qs, &bounds);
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
        if delta.iter().all(|change| change.abs() < 1e-6) {
            continue;
        }
        moved = true;
        let widest: Vec<f64> = (0..n)
            .map(|t| {
                delta[t.saturating_sub(spread)..(t + spread + 1).min(n)]
                    .iter()
                    .cloned()
                    .fold(0.0, |largest: f64, change| {
                        if change.abs() > largest.abs() {
                            change
                        } else {
                            largest
                        }
                    })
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
    let Some(collider) = &setup.collider else {
        return;
    };
    let model = &setup.robot.model;
    let limits = Limits {
        lo: &setup.stance.lo,
        hi: &setup.stance.hi,
        active_set: true,
    };
    let want = setup.min_distance + extra_m;
    for _ in 0..12 {
        let poses = model.fk(base, q);
        let at = collider.at(&poses);
        let mut worst: Option<(f64, usize, usize, usize)> = None;
        for &(i, j) in &collider.pairs {
            let (link_i, link_j) = (collider.caps[i].link, collider.caps[j].link);
            for s in 0..2 {
                let (arm_cap, other) = if setup.arm_links[s][link_i] && !setup.arm_links[s][link_j]
                {
                    (i, j)
                } else if setup.arm_links[s][link_j] && !setup.arm_links[s][link_i] {
                    (j, i)
                } else {
                    continue;
                };
                let below = worst.map_or(want, |found| found.0);
                if let Some(dist) = at.distance_below(arm_cap, other, below) {
                    worst = Some((dist, s, arm_cap, other));
                }
            }
        }
        let Some((dist, s, arm_cap, other_cap)) = worst else {
            return;
        };
        let (_, on_arm, on_other) =
            collide::distance(&collider.caps[arm_cap], &collider.caps[other_cap], &poses);
        let mut normal = on_arm - on_other;
        if normal.norm() < 1e-9 {
            normal = Vector3::y() * if s == 0 { 1.0 } else { -1.0 };
        }
        let normal = normal.normalize();
        let link = collider.caps[arm_cap].link;
        let Some(at) = setup.arms[s].index_of_link(model, link) else {
            return;
        };
        let target_w = on_arm + normal * (want - dist + 0.002);
        let link_pose = poses[link];
        let offset = link_pose.inverse() * on_arm;
        let target = base.inverse() * target_w;
        let goal = Goal::Point {
            at,
            offset: offset.coords,
            pos: target,
        };
        ik::solve(model, &setup.arms[s], &goal, q, &limits, 4);
    }
}

/// How many frames have an arm capsule closer to the body than the minimum distance.
fn close_frames(setup: &Setup, qs: &[Vec<f64>]) -> usize {
    let Some(collider) = &setup.collider else {
        return 0;
    };
    qs.iter()
        .filter(|q| {
            let poses = setup.robot.model.fk(&Isometry3::identity(), q);
            let at = collider.at(&poses);
            collider.pairs.iter().any(|&(i, j)| {
                let (link_i, link_j) = (collider.caps[i].link, collider.caps[j].link);
                let arm = |link: usize| setup.arm_links[0][link] || setup.arm_links[1][link];
                (arm(link_i) || arm(link_j))
                    && at.distance_below(i, j, setup.min_distance).is_some()
            })
        })
        .count()
}

/// Shrinks the head's angles in `q` towards its nominal pose until no head capsule comes
/// closer than the minimum distance (+1 mm) to the torso or legs: the arms are pushed clear
/// afterwards, but nothing else moves a head that nods into the body (the Perfume clip
/// did on op3). Bisection on the fraction kept; the nominal head is clear.
pub(crate) fn keep_head_clear(setup: &Setup, q: &mut [f64]) {
    if let Some((path, _)) = &setup.head {
        let moved = &setup.head_links;
        keep_chain_clear(setup, q, &path.dofs, &|i, j| {
            moved[i] != moved[j] && !setup.is_arm_link(i) && !setup.is_arm_link(j)
        });
    }
}

/// The same for the spine: its bend shrinks towards the nominal pose until the chest (and
/// the head on it) keeps the minimum distance from the pelvis and the legs. A waist that
/// pitches the chest into the pelvis has nothing else to stop it (sts22's hip-hop did).
pub(crate) fn keep_spine_clear(setup: &Setup, q: &mut [f64]) {
    if let Some((path, _)) = &setup.spine {
        let moved = &setup.spine_links;
        keep_chain_clear(setup, q, &path.dofs, &|i, j| {
            moved[i] != moved[j] && !setup.is_arm_link(i) && !setup.is_arm_link(j)
        });
    }
}

/// Opens an elbow that folds its forearm (and hand) to within the minimum distance of its
/// own upper arm: a pair two or more links apart across the elbow, which the push of the
/// arms clear of the body leaves alone (cad25 with its elbow allowed past 92°).
pub(crate) fn unfold_elbows(setup: &Setup, q: &mut [f64]) {
    for s in 0..2 {
        let (below, arm) = (&setup.fold_links[s], &setup.arm_links[s]);
        keep_chain_clear(setup, q, &setup.fold_dofs[s], &|i, j| {
            arm[i] && arm[j] && below[i] != below[j]
        });
    }
}

/// Bisection on the fraction of the chain's (`dofs`) move away from the nominal pose that
/// is kept, until no pair of links that `counts` (link indices) comes closer than the
/// minimum distance (+1 mm).
fn keep_chain_clear(
    setup: &Setup,
    q: &mut [f64],
    dofs: &[usize],
    counts: &dyn Fn(usize, usize) -> bool,
) {
    let Some(collider) = &setup.collider else {
        return;
    };
    if dofs.is_empty() {
        return;
    }
    let model = &setup.robot.model;
    let want = setup.min_distance + 0.001;
    let clear = |q: &[f64]| {
        let poses = model.fk(&Isometry3::identity(), q);
        let at = collider.at(&poses);
        !collider.pairs.iter().any(|&(i, j)| {
            let (link_i, link_j) = (collider.caps[i].link, collider.caps[j].link);
            counts(link_i, link_j) && at.distance_below(i, j, want).is_some()
        })
    };
    if clear(q) {
        return;
    }
    let nominal = &setup.stance.q_nominal;
    let full: Vec<f64> = dofs.iter().map(|&d| q[d]).collect();
    let set = |q: &mut [f64], kept: f64| {
        for (k, &d) in dofs.iter().enumerate() {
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
