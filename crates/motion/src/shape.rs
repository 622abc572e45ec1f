//! Which joints of a humanoid skeleton play the key roles, told from the skeleton's shape
//! and its motion alone (no names): the recogniser behind [`crate::rig`]'s role resolution.
//!
//! 1. **Chains.** Bone lengths are rest offsets; End Sites are left out (an Xsens prop's End
//!    Site is longer than an arm). For every joint, the reach of each branch (the longest
//!    path out through a child, or through the parent) is computed in two passes. A branch
//!    is a *limb* when it reaches at least [`LIMB_FRACTION`] of the tree's diameter (the
//!    longest path, fingertip to toe). The two joints with three or more limb branches are
//!    the pelvis (two legs and the spine) and the chest (two arms and the spine); the one
//!    nearer the tree's root is the pelvis. Fingers, toes, twist bones and props are far
//!    shorter than a limb and never count.
//! 2. **Joints along a chain.** A limb's main path (always into the child that reaches
//!    farthest) is cut into straight runs: joints where the path bends by more than
//!    [`BEND_DEG`] in some frame articulate, joints on a straight line (twist bones) and
//!    joints on top of each other (zero-length bones) do not. The thigh and shin are the two
//!    longest runs of a leg; the upper arm and forearm are the last two long runs of an arm
//!    before the hand (where the path splits into short fingers).
//! 3. **Left and right** from the motion: per frame, up is pelvis → chest and forward is
//!    where the toes point and the knees bend; left is up × forward (right-handed axes, as
//!    BVH is). The neck chain is the chest's remaining branch: the neck is its first joint,
//!    the head its last that turns against its parent (a head-top tip never turns).

use crate::rig::{is_ancestor, KeyJoint, RigClip, Roles};
use nalgebra::Vector3;
use std::collections::BTreeMap;

/// A limb branch reaches at least this fraction of the tree's diameter. Measured on the
/// shared clips: arms 0.37-0.46 and legs 0.45-0.48 of it, the head chain 0.09-0.19 (CMU ASF
/// thorax → head is the longest), a hand 0.04-0.08.
pub(crate) const LIMB_FRACTION: f64 = 0.25;
/// A joint articulates when the path bends there by more than this in some frame. Twist
/// bones stay on the bone's line (0° up to rounding); knees and elbows bend by tens of
/// degrees in any dance. An engineering choice between the two.
pub(crate) const BEND_DEG: f64 = 10.0;
/// A joint whose remaining reach is below this fraction of the diameter, and which splits,
/// is the wrist (a hand is 0.04-0.08 of it; a forearm and hand 0.15 or more). Where the
/// hand is an end site its reach does not count, and the Perfume clip's forearm alone is
/// 0.103 of the diameter, 0.0997 once leaves grow the tree (a property test's mutant with a
/// helper leaf on the elbow, taken for the wrist at 0.1): midway between 0.08 and 0.10.
const HAND_FRACTION: f64 = 0.09;
/// Frames looked at for bends and sides (evenly spaced): enough for a dance's poses.
const SAMPLE_FRAMES: usize = 240;

/// What the shape alone found.
#[derive(Debug, Clone)]
pub(crate) struct ShapeRoles {
    pub roles: Roles,
    /// 0..1 per role found.
    pub confidence: BTreeMap<KeyJoint, f64>,
    /// First joint of each limb's branch (left leg, right leg, left arm, right arm) and of
    /// the neck chain: names are only trusted inside the branch of their role.
    pub branches: Branches,
}

impl ShapeRoles {
    /// The same chains with left and right exchanged.
    pub fn mirrored(&self) -> ShapeRoles {
        let mut out = self.clone();
        for k in crate::rig::KEY_JOINTS {
            if let Some(m) = k.mirror() {
                out.roles.insert(k, self.roles.get(&m).copied().flatten());
                match self.confidence.get(&m) {
                    Some(&c) => out.confidence.insert(k, c),
                    None => out.confidence.remove(&k),
                };
            }
        }
        let b = self.branches;
        out.branches = Branches {
            left_leg: b.right_leg,
            right_leg: b.left_leg,
            left_arm: b.right_arm,
            right_arm: b.left_arm,
            neck: b.neck,
        };
        out
    }
}

/// First joints of the limb branches and the neck chain.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Branches {
    pub left_leg: usize,
    pub right_leg: usize,
    pub left_arm: usize,
    pub right_arm: usize,
    pub neck: usize,
}

/// One limb's main path, reduced to its articulated joints.
struct Chain {
    /// Representative joints (the deepest of joints on top of each other), hub first.
    reps: Vec<usize>,
    /// Rest path length from the hub to each representative.
    dist: Vec<f64>,
    /// Whether each representative articulates (first and last: true).
    joint: Vec<bool>,
    /// Largest bend at each representative over the sampled frames, degrees.
    bend: Vec<f64>,
}

impl Chain {
    /// Runs between articulating joints: (first rep index, last rep index, length).
    fn runs(&self) -> Vec<(usize, usize, f64)> {
        let mut out = Vec::new();
        let mut start = 0;
        for i in 1..self.reps.len() {
            if self.joint[i] {
                out.push((start, i, self.dist[i] - self.dist[start]));
                start = i;
            }
        }
        out
    }

    /// When the clip never bends a joint past [`BEND_DEG`] (a T-pose frame, arms that
    /// swing straight in a walk), splits the longest run where it bends most; at a joint
    /// that never bends at all, nearest its middle.
    fn split_longest(&mut self) -> bool {
        let runs = self.runs();
        let Some(&(a, b, _)) = runs.iter().max_by(|x, y| x.2.total_cmp(&y.2)) else {
            return false;
        };
        let mid = 0.5 * (self.dist[a] + self.dist[b]);
        let most_bent = (a + 1..b).max_by(|&i, &j| self.bend[i].total_cmp(&self.bend[j]));
        let best = match most_bent {
            Some(i) if self.bend[i] > 0.5 => Some(i),
            _ => (a + 1..b).min_by(|&i, &j| {
                (self.dist[i] - mid)
                    .abs()
                    .total_cmp(&(self.dist[j] - mid).abs())
            }),
        };
        match best {
            Some(i) => {
                self.joint[i] = true;
                true
            }
            None => false,
        }
    }
}

/// The tree with branch reaches (End Sites left out).
struct Tree<'a> {
    clip: &'a RigClip,
    /// Structural (non-End-Site) children.
    children: Vec<Vec<usize>>,
    len: Vec<f64>,
    /// Longest path down from each joint.
    down: Vec<f64>,
    /// Longest path out through the parent (None at the root).
    up: Vec<Option<f64>>,
    diameter: f64,
    frames: Vec<usize>,
}

impl<'a> Tree<'a> {
    fn new(clip: &'a RigClip) -> Tree<'a> {
        let rig = &clip.rig;
        let n = rig.names.len();
        let structural: Vec<bool> = (0..n).map(|j| !rig.is_end_site(j)).collect();
        let mut children = vec![Vec::new(); n];
        for j in 0..n {
            if let (Some(p), true) = (rig.parents[j], structural[j]) {
                children[p].push(j);
            }
        }
        let len: Vec<f64> = rig.offsets.iter().map(|o| o.norm()).collect();
        // Parents precede children, so one backward and one forward pass suffice (no
        // recursion: a 2000-joint chain must not overflow the stack).
        let mut down = vec![0.0; n];
        for j in (0..n).rev() {
            down[j] = children[j]
                .iter()
                .map(|&c| len[c] + down[c])
                .fold(0.0, f64::max);
        }
        let mut up: Vec<Option<f64>> = vec![None; n];
        for j in 0..n {
            let Some(p) = rig.parents[j] else { continue };
            if !structural[j] {
                continue;
            }
            let sibling = children[p]
                .iter()
                .filter(|&&c| c != j)
                .map(|&c| len[c] + down[c])
                .fold(0.0, f64::max);
            up[j] = Some(len[j] + up[p].unwrap_or(0.0).max(sibling));
        }
        let mut diameter: f64 = 0.0;
        for j in (0..n).filter(|&j| structural[j]) {
            let mut r: Vec<f64> = children[j].iter().map(|&c| len[c] + down[c]).collect();
            r.extend(up[j]);
            r.sort_by(|a, b| b.total_cmp(a));
            diameter = diameter.max(r.iter().take(2).sum());
        }
        let t = clip.positions.len();
        let step = t.div_ceil(SAMPLE_FRAMES).max(1);
        Tree {
            clip,
            children,
            len,
            down,
            up,
            diameter,
            frames: (0..t).step_by(step).collect(),
        }
    }

    fn name(&self, j: usize) -> &str {
        &self.clip.rig.names[j]
    }

    /// Reaches of every branch at `j`: `Some(child)` or `None` for the parent side.
    fn branches(&self, j: usize) -> Vec<(Option<usize>, f64)> {
        let mut out: Vec<(Option<usize>, f64)> = self.children[j]
            .iter()
            .map(|&c| (Some(c), self.len[c] + self.down[c]))
            .collect();
        if let Some(u) = self.up[j] {
            out.push((None, u));
        }
        out
    }

    fn limb(&self, reach: f64) -> bool {
        reach >= LIMB_FRACTION * self.diameter
    }

    /// From `start` down, always into the child that reaches farthest; stops after a joint
    /// for which `stop` holds.
    fn main_path(&self, start: usize, stop: impl Fn(usize) -> bool) -> Vec<usize> {
        let mut path = vec![start];
        let mut j = start;
        while !stop(j) {
            let next = self.children[j].iter().copied().max_by(|&a, &b| {
                (self.len[a] + self.down[a]).total_cmp(&(self.len[b] + self.down[b]))
            });
            match next {
                Some(c) => {
                    path.push(c);
                    j = c;
                }
                None => break,
            }
        }
        path
    }

    /// Whether joint `j` turns against its parent in some sampled frame (by over 0.5°).
    fn turns(&self, j: usize) -> bool {
        let rig = &self.clip.rig;
        let Some(p) = rig.parents[j] else {
            return true;
        };
        let rot = &self.clip.rotations;
        let local = |t: usize| rot[t][p].inverse() * rot[t][j];
        let Some(&t0) = self.frames.first() else {
            return false;
        };
        let first = local(t0);
        self.frames
            .iter()
            .any(|&t| local(t).angle_to(&first) > 0.5f64.to_radians())
    }

    fn pos(&self, t: usize, j: usize) -> Vector3<f64> {
        self.clip.positions[t][j]
    }

    /// The hub followed by a limb's path, reduced to articulating joints.
    fn chain(&self, hub: usize, path: &[usize]) -> Chain {
        let eps = 1e-4 * self.diameter;
        let mut reps = vec![hub];
        let mut dist = vec![0.0];
        let mut total = 0.0;
        for &j in path {
            total += self.len[j];
            if self.len[j] < eps {
                // On top of its parent: the deeper joint carries the next bone.
                let last = reps.len() - 1;
                reps[last] = j;
                continue;
            }
            reps.push(j);
            dist.push(total);
        }
        let mut joint = vec![true; reps.len()];
        let mut bend = vec![0.0; reps.len()];
        for i in 1..reps.len().saturating_sub(1) {
            let worst = self
                .frames
                .iter()
                .map(|&t| {
                    let a = self.pos(t, reps[i]) - self.pos(t, reps[i - 1]);
                    let b = self.pos(t, reps[i + 1]) - self.pos(t, reps[i]);
                    if a.norm() < eps || b.norm() < eps {
                        0.0
                    } else {
                        a.angle(&b).to_degrees()
                    }
                })
                .fold(0.0, f64::max);
            joint[i] = worst > BEND_DEG;
            bend[i] = worst;
        }
        Chain {
            reps,
            dist,
            joint,
            bend,
        }
    }
}

/// Hip, knee, ankle and toe of one leg branch.
struct Leg {
    hip: usize,
    knee: usize,
    ankle: usize,
    toe: Option<usize>,
    confident: bool,
}

/// Shoulder (upper-arm root), elbow, wrist and hand tip of one arm branch.
struct Arm {
    shoulder: usize,
    elbow: usize,
    wrist: usize,
    tip: Option<usize>,
    confident: bool,
}

fn leg(tree: &Tree, pelvis: usize, first: usize) -> Result<Leg, String> {
    let path = tree.main_path(first, |_| false);
    let mut chain = tree.chain(pelvis, &path);
    let mut confident = true;
    let pick = |chain: &Chain| -> Option<(usize, usize)> {
        // The two longest runs, which must follow each other: thigh then shin.
        let runs = chain.runs();
        let mut order: Vec<usize> = (0..runs.len()).collect();
        order.sort_by(|&a, &b| runs[b].2.total_cmp(&runs[a].2));
        let (a, b) = (*order.first()?, *order.get(1)?);
        let (a, b) = (a.min(b), a.max(b));
        (b == a + 1 && runs[b].2 >= 0.4 * runs[a].2).then_some((runs[a].0, runs[b].0))
    };
    let found = match pick(&chain) {
        Some(x) => Some(x),
        None => {
            confident = false;
            chain.split_longest();
            pick(&chain)
        }
    };
    let Some((hip_i, knee_i)) = found else {
        return Err(format!(
            "cannot find a thigh and a shin along the leg from {} to {}",
            tree.name(first),
            tree.name(*path.last().unwrap_or(&first))
        ));
    };
    let runs = chain.runs();
    let ankle_i = runs
        .iter()
        .find(|r| r.0 == knee_i)
        .map(|r| r.1)
        .unwrap_or(knee_i);
    let ankle = chain.reps[ankle_i];
    let toe = toe_of(tree, &path, ankle);
    Ok(Leg {
        hip: chain.reps[hip_i],
        knee: chain.reps[knee_i],
        ankle,
        toe,
        confident,
    })
}

/// The joint after the ankle on the leg's path; else its only child (an End Site).
fn toe_of(tree: &Tree, path: &[usize], ankle: usize) -> Option<usize> {
    if let Some(i) = path.iter().position(|&j| j == ankle) {
        if let Some(&t) = path.get(i + 1) {
            return Some(t);
        }
    }
    only_child(tree, ankle)
}

fn only_child(tree: &Tree, j: usize) -> Option<usize> {
    let rig = &tree.clip.rig;
    let mut kids = (0..rig.names.len()).filter(|&c| rig.parents[c] == Some(j));
    match (kids.next(), kids.next()) {
        (Some(c), None) => Some(c),
        _ => None,
    }
}

fn arm(tree: &Tree, chest: usize, first: usize) -> Result<Arm, String> {
    // The wrist is where the path splits into short branches (fingers, props).
    let hand = HAND_FRACTION * tree.diameter;
    // Also shorter than half the arm so far: an elbow with a helper leaf still has the
    // forearm ahead, about as long as collar and upper arm behind it; a hand is a third
    // of collar, upper arm and forearm or less.
    let so_far = |j: usize| {
        let mut d = 0.0;
        let mut k = j;
        while k != first {
            d += tree.len[k];
            match tree.clip.rig.parents[k] {
                Some(p) => k = p,
                None => break,
            }
        }
        d + tree.len[first]
    };
    let path = tree.main_path(first, |j| {
        tree.children[j].len() >= 2 && tree.down[j] < hand && tree.down[j] < 0.5 * so_far(j)
    });
    let mut chain = tree.chain(chest, &path);
    let mut confident = true;
    let pick = |chain: &Chain| -> Option<(usize, usize, usize)> {
        // The last two long runs: the collar and the hand's joints come before and after.
        let runs = chain.runs();
        let longest = runs.iter().map(|r| r.2).fold(0.0, f64::max);
        let long: Vec<&(usize, usize, f64)> =
            runs.iter().filter(|r| r.2 >= 0.35 * longest).collect();
        let n = long.len();
        if n < 2 || long[n - 2].1 != long[n - 1].0 {
            return None;
        }
        Some((long[n - 2].0, long[n - 1].0, long[n - 1].1))
    };
    let found = match pick(&chain) {
        Some(x) => Some(x),
        None => {
            confident = false;
            chain.split_longest();
            pick(&chain)
        }
    };
    let Some((s, e, w)) = found else {
        return Err(format!(
            "cannot find an upper arm and a forearm along the arm from {} to {}",
            tree.name(first),
            tree.name(*path.last().unwrap_or(&first))
        ));
    };
    let wrist = chain.reps[w];
    Ok(Arm {
        shoulder: chain.reps[s],
        elbow: chain.reps[e],
        wrist,
        tip: only_child(tree, wrist),
        confident,
    })
}

/// Finds the key roles from the shape and the motion (see the module doc).
pub(crate) fn shape_roles(clip: &RigClip) -> Result<ShapeRoles, String> {
    use KeyJoint::*;
    let rig = &clip.rig;
    let n = rig.names.len();
    if n == 0 || clip.positions.is_empty() {
        return Err("the skeleton has no joints or the clip no frames".into());
    }
    let tree = Tree::new(clip);
    if !(tree.diameter.is_finite() && tree.diameter > 0.0) {
        return Err("every bone has zero length: the skeleton has no shape to recognise".into());
    }
    let hubs: Vec<usize> = (0..n)
        .filter(|&j| !rig.is_end_site(j))
        .filter(|&j| tree.branches(j).iter().filter(|b| tree.limb(b.1)).count() >= 3)
        .collect();
    let names = |js: &[usize]| {
        js.iter()
            .map(|&j| tree.name(j).to_string())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let (pelvis, chest) = match hubs[..] {
        [a, b] if is_ancestor(rig, a, b) => (a, b),
        [a, b] if is_ancestor(rig, b, a) => (b, a),
        [a, b] => {
            return Err(format!(
                "the limbs branch at {} and {}, but neither is above the other in the tree",
                tree.name(a),
                tree.name(b)
            ))
        }
        [] => {
            return Err(
                "no joint where two legs or two arms branch off (is it a whole humanoid?)".into(),
            )
        }
        [a] => {
            return Err(format!(
                "only {} branches into three or more limb-long chains: a humanoid has two such \
                 joints (pelvis: two legs and the spine; chest: two arms and the spine)",
                tree.name(a)
            ))
        }
        _ => {
            return Err(format!(
                "{} joints branch into limb-long chains ({}): cannot tell which is the pelvis \
                 and which the chest",
                hubs.len(),
                names(&hubs)
            ))
        }
    };
    // The branch of each hub that leads to the other.
    let toward = |hub: usize, other: usize| {
        tree.children[hub]
            .iter()
            .copied()
            .find(|&c| is_ancestor(rig, c, other))
    };
    let spine_child = toward(pelvis, chest);
    let limb_pair =
        |hub: usize, skip: Option<usize>, what: &str| -> Result<(usize, usize), String> {
            let mut limbs: Vec<(usize, f64)> = tree
                .branches(hub)
                .into_iter()
                .filter_map(|(c, r)| Some((c?, r)))
                .filter(|&(c, r)| Some(c) != skip && tree.limb(r))
                .collect();
            if limbs.len() < 2 {
                return Err(format!(
                    "{} has {} {what}-long chain(s) below it, expected two",
                    tree.name(hub),
                    limbs.len()
                ));
            }
            // The two most alike in reach: limbs come in mirrored pairs.
            limbs.sort_by(|a, b| b.1.total_cmp(&a.1));
            let best = limbs
                .windows(2)
                .min_by(|x, y| (x[0].1 - x[1].1).total_cmp(&(y[0].1 - y[1].1)))
                .map(|w| (w[0].0, w[1].0));
            best.ok_or_else(|| format!("{}: no pair of {what}s", tree.name(hub)))
        };
    let (leg_a, leg_b) = limb_pair(pelvis, spine_child, "leg")?;
    let (arm_a, arm_b) = limb_pair(chest, None, "arm")?;
    let legs = [leg(&tree, pelvis, leg_a)?, leg(&tree, pelvis, leg_b)?];
    let arms = [arm(&tree, chest, arm_a)?, arm(&tree, chest, arm_b)?];

    // Neck chain: the chest's longest remaining branch.
    let neck_first = tree.children[chest]
        .iter()
        .copied()
        .filter(|&c| c != arm_a && c != arm_b)
        .max_by(|&a, &b| (tree.len[a] + tree.down[a]).total_cmp(&(tree.len[b] + tree.down[b])))
        .ok_or_else(|| {
            format!(
                "the chest {} has no neck or head chain besides the two arms",
                tree.name(chest)
            )
        })?;
    let neck_path = tree.main_path(neck_first, |_| false);
    // The neck is the chain's first joint, the head its last that turns against its parent
    // (a head-top tip such as Rokoko's HeadTip never does; some exporters leave the neck
    // itself still, so the neck is not asked to turn).
    let head = neck_path
        .iter()
        .rev()
        .copied()
        .find(|&j| tree.turns(j))
        .unwrap_or(neck_path[neck_path.len() - 1]);
    let neck = (head != neck_path[0]).then_some(neck_path[0]);
    // Left and right from the motion. The foot points along the ankle's longest child,
    // End Sites included (Perception Neuron's toe is one), weighed by its length.
    let foot_tips: Vec<Option<usize>> = legs
        .iter()
        .map(|l| {
            (0..n)
                .filter(|&c| rig.parents[c] == Some(l.ankle))
                .max_by(|&a, &b| tree.len[a].total_cmp(&tree.len[b]))
        })
        .collect();
    let mut side_legs = 0.0;
    let mut side_arms = 0.0;
    let mut norm_legs = 0.0;
    for &t in &tree.frames {
        let p = |j: usize| tree.pos(t, j);
        let up = p(chest) - p(pelvis);
        let Some(up) = up.try_normalize(1e-12) else {
            continue;
        };
        let flat = |v: Vector3<f64>| v - up * up.dot(&v);
        let mut fwd = Vector3::zeros();
        for (l, &tip) in legs.iter().zip(&foot_tips) {
            let span = (p(l.ankle) - p(l.hip)).norm().max(1e-12);
            if let Some(tip) = tip {
                fwd += flat(p(tip) - p(l.ankle)) / span;
            }
            fwd += 2.0 * flat(p(l.knee) - (p(l.hip) + p(l.ankle)) * 0.5) / span;
        }
        let left = up.cross(&fwd);
        let hips = p(legs[0].hip) - p(legs[1].hip);
        side_legs += hips.dot(&left);
        norm_legs += hips.norm() * left.norm();
        side_arms += (p(arms[0].shoulder) - p(arms[1].shoulder)).dot(&left);
    }
    if side_legs == 0.0 || side_arms == 0.0 || norm_legs == 0.0 {
        return Err(
            "cannot tell left from right: the feet have no toes and the knees never bend".into(),
        );
    }
    let side_conf = (side_legs.abs() / norm_legs).clamp(0.0, 1.0);
    let [l0, l1] = legs;
    let (left_leg, right_leg, ll, rl) = if side_legs > 0.0 {
        (leg_a, leg_b, l0, l1)
    } else {
        (leg_b, leg_a, l1, l0)
    };
    let [a0, a1] = arms;
    let (left_arm, right_arm, la, ra) = if side_arms > 0.0 {
        (arm_a, arm_b, a0, a1)
    } else {
        (arm_b, arm_a, a1, a0)
    };

    let mut roles: Roles = BTreeMap::new();
    let mut confidence = BTreeMap::new();
    let mut set = |k: KeyJoint, j: Option<usize>, c: f64| {
        roles.insert(k, j);
        if j.is_some() {
            confidence.insert(k, c);
        }
    };
    set(Pelvis, Some(pelvis), 1.0);
    set(Chest, Some(chest), 1.0);
    set(Neck, neck, 0.9);
    set(Head, Some(head), 0.9);
    let chain_conf = |ok: bool| if ok { side_conf } else { 0.5 * side_conf };
    for (leg, [h, k, a, t]) in [
        (&ll, [LeftHip, LeftKnee, LeftAnkle, LeftToe]),
        (&rl, [RightHip, RightKnee, RightAnkle, RightToe]),
    ] {
        let c = chain_conf(leg.confident);
        set(h, Some(leg.hip), c);
        set(k, Some(leg.knee), c);
        set(a, Some(leg.ankle), c);
        set(t, leg.toe, c);
    }
    for (arm, [s, e, w, t]) in [
        (&la, [LeftShoulder, LeftElbow, LeftWrist, LeftHandTip]),
        (&ra, [RightShoulder, RightElbow, RightWrist, RightHandTip]),
    ] {
        let c = chain_conf(arm.confident);
        set(s, Some(arm.shoulder), c);
        set(e, Some(arm.elbow), c);
        set(w, Some(arm.wrist), c);
        set(t, arm.tip, c);
    }
    Ok(ShapeRoles {
        roles,
        confidence,
        branches: Branches {
            left_leg,
            right_leg,
            left_arm,
            right_arm,
            neck: neck_first,
        },
    })
}
