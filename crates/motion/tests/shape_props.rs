//! Issue 17: the shape recogniser on rigs made from the real clips. Renamed joints
//! (meaningless names), children in another order, joints' rest frames turned, units
//! scaled, the up axis swapped, twist bones and finger-like leaves inserted, helper joints
//! removed: the same roles, never a left/right swap. Hostile rigs: a clear error, no panic.
//! `cargo test -p dancebot-motion --release --test main shape_props -- --include-ignored`
//! runs the long version (20 000 cases).

use crate::common::shared;
use dancebot_motion::bvh::{Bvh, NonRootTranslation};
use dancebot_motion::rig::{
    recognise, rig_segment_view, JointMap, KeyJoint, RigClip, RigOptions, SignedAxis,
};
use nalgebra::{UnitQuaternion, Vector3};
use proptest::prelude::*;
use std::collections::BTreeMap;
use std::sync::OnceLock;

/// splitmix64: the cases' own randomness, seeded by proptest.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn rotation(&mut self) -> UnitQuaternion<f64> {
        let axis = Vector3::new(self.unit() - 0.5, self.unit() - 0.5, self.unit() - 0.5);
        let axis = nalgebra::Unit::try_new(axis, 1e-6).unwrap_or(Vector3::z_axis());
        UnitQuaternion::from_axis_angle(&axis, (self.unit() - 0.5) * 2.0 * std::f64::consts::PI)
    }
}

/// A real clip, a few frames of it, and its roles as joint indices (names hidden).
struct Base {
    name: String,
    clip: RigClip,
    roles: BTreeMap<KeyJoint, Option<usize>>,
    up: SignedAxis,
    unit: f64,
}

fn anonymous(clip: &RigClip) -> RigClip {
    let mut c = clip.clone();
    for (i, n) in c.rig.names.iter_mut().enumerate() {
        *n = format!("b{i}");
    }
    c
}

fn bases() -> &'static [Base] {
    static B: OnceLock<Vec<Base>> = OnceLock::new();
    B.get_or_init(|| {
        let root = shared().join("data/motion");
        crate::roles::expected()
            .into_iter()
            .filter(|e| e.0.to_ascii_lowercase().ends_with(".bvh"))
            .map(|(file, up, unit, _)| {
                let full = Bvh::read(&root.join(file))
                    .unwrap()
                    .rig_clip(NonRootTranslation::Auto);
                // 60 frames spread over the clip keep each case fast and still bend every
                // knee and elbow.
                let step = full.positions.len().div_ceil(60);
                let mut clip = full.clone();
                clip.positions = full.positions.iter().step_by(step).cloned().collect();
                clip.rotations = full.rotations.iter().step_by(step).cloned().collect();
                let named = recognise(&clip, &JointMap::default()).unwrap();
                let anon = recognise(&anonymous(&clip), &JointMap::default()).unwrap();
                // With names hidden the shape finds the same joints as with them, except the
                // hand tips that only names tell (a middle finger, Mixamo's HandEnd).
                for (k, j) in &anon.roles {
                    if !matches!(k, KeyJoint::LeftHandTip | KeyJoint::RightHandTip) {
                        assert_eq!(*j, named.roles[k], "{file}: {k:?}");
                    }
                }
                Base {
                    name: file.to_string(),
                    clip,
                    roles: anon.roles,
                    up,
                    unit,
                }
            })
            .collect()
    })
}

/// A mutated clip and, per joint, the original joint it is (`None`: inserted).
struct Mutant {
    clip: RigClip,
    ids: Vec<Option<usize>>,
    /// Original joints that gained an inserted leaf (their tip may change).
    leafed: Vec<usize>,
}

fn children(clip: &RigClip, j: usize) -> Vec<usize> {
    (0..clip.rig.names.len())
        .filter(|&c| clip.rig.parents[c] == Some(j))
        .collect()
}

/// Rebuilds the clip in a new joint order (parents first), `order[new] = old`.
fn permute(m: &mut Mutant, order: &[usize]) {
    let mut new_of = vec![usize::MAX; m.clip.rig.names.len()];
    for (n, &o) in order.iter().enumerate() {
        new_of[o] = n;
    }
    let c = &m.clip;
    let rig = dancebot_motion::rig::Rig {
        names: order.iter().map(|&o| c.rig.names[o].clone()).collect(),
        parents: order
            .iter()
            .map(|&o| c.rig.parents[o].map(|p| new_of[p]))
            .collect(),
        offsets: order.iter().map(|&o| c.rig.offsets[o]).collect(),
        end_site: order.iter().map(|&o| c.rig.is_end_site(o)).collect(),
    };
    let positions = c
        .positions
        .iter()
        .map(|f| order.iter().map(|&o| f[o]).collect())
        .collect();
    let rotations = c
        .rotations
        .iter()
        .map(|f| order.iter().map(|&o| f[o]).collect())
        .collect();
    m.ids = order.iter().map(|&o| m.ids[o]).collect();
    m.clip = RigClip {
        rig,
        fps: c.fps,
        positions,
        rotations,
    };
}

fn reorder_children(m: &mut Mutant, rng: &mut Rng) {
    let mut order = Vec::new();
    let mut stack = vec![0usize];
    while let Some(j) = stack.pop() {
        order.push(j);
        let mut c = children(&m.clip, j);
        for i in (1..c.len()).rev() {
            c.swap(i, rng.below(i + 1));
        }
        stack.extend(c);
    }
    permute(m, &order);
}

fn turn_rest_frames(m: &mut Mutant, rng: &mut Rng) {
    let n = m.clip.rig.names.len();
    let turn: Vec<UnitQuaternion<f64>> = (0..n).map(|_| rng.rotation()).collect();
    for j in 0..n {
        if let Some(p) = m.clip.rig.parents[j] {
            m.clip.rig.offsets[j] = turn[p].inverse() * m.clip.rig.offsets[j];
        }
    }
    for f in &mut m.clip.rotations {
        for (j, q) in f.iter_mut().enumerate() {
            *q *= turn[j];
        }
    }
}

fn scale(m: &mut Mutant, s: f64) {
    for o in &mut m.clip.rig.offsets {
        *o *= s;
    }
    for f in &mut m.clip.positions {
        for p in f.iter_mut() {
            *p *= s;
        }
    }
}

fn turn_world(m: &mut Mutant, q: UnitQuaternion<f64>) {
    m.clip.rig.offsets[0] = q * m.clip.rig.offsets[0];
    for (fp, fr) in m.clip.positions.iter_mut().zip(&mut m.clip.rotations) {
        for p in fp.iter_mut() {
            *p = q * *p;
        }
        for r in fr.iter_mut() {
            *r = q * *r;
        }
    }
}

/// Inserts a joint on the bone into `j`, `f` of the way along it, turning with its parent.
fn insert_twist(m: &mut Mutant, j: usize, f: f64) {
    let c = &mut m.clip;
    let Some(p) = c.rig.parents[j] else { return };
    let off = c.rig.offsets[j];
    let n = c.rig.names.len();
    c.rig.names.push(format!("twist{n}"));
    c.rig.parents.push(Some(p));
    c.rig.offsets.push(off * f);
    let mut es: Vec<bool> = (0..n).map(|k| c.rig.is_end_site(k)).collect();
    es.push(false);
    c.rig.end_site = es;
    c.rig.parents[j] = Some(n);
    c.rig.offsets[j] = off * (1.0 - f);
    // On the bone as it is in each frame (Perception Neuron's bones stretch).
    for (fp, fr) in c.positions.iter_mut().zip(&mut c.rotations) {
        let (pp, pj, pr) = (fp[p], fp[j], fr[p]);
        fp.push(pp + (pj - pp) * f);
        fr.push(pr);
    }
    m.ids.push(None);
    // Parents first again: the new joint just before `j`.
    let mut order: Vec<usize> = (0..n).collect();
    order.insert(j, n);
    permute(m, &order);
}

/// Adds a short leaf under `j` (a finger, a prop, an eye).
fn add_leaf(m: &mut Mutant, j: usize, len: f64, rng: &mut Rng) {
    let c = &mut m.clip;
    let n = c.rig.names.len();
    let off = rng.rotation() * Vector3::new(len, 0.0, 0.0);
    c.rig.names.push(format!("leaf{n}"));
    c.rig.parents.push(Some(j));
    c.rig.offsets.push(off);
    let mut es: Vec<bool> = (0..n).map(|k| c.rig.is_end_site(k)).collect();
    es.push(false);
    c.rig.end_site = es;
    for (fp, fr) in c.positions.iter_mut().zip(&mut c.rotations) {
        let (pp, pr) = (fp[j], fr[j]);
        fp.push(pp + pr * off);
        fr.push(pr);
    }
    m.ids.push(None);
}

/// Removes joint `j` (one child, not a role): its child hangs from its parent.
fn remove(m: &mut Mutant, j: usize) {
    let kids = children(&m.clip, j);
    let (Some(p), &[c]) = (m.clip.rig.parents[j], &kids[..]) else {
        return;
    };
    m.clip.rig.parents[c] = Some(p);
    let off = m.clip.rig.offsets[j];
    m.clip.rig.offsets[c] += off;
    let order: Vec<usize> = (0..m.clip.rig.names.len()).filter(|&k| k != j).collect();
    permute(m, &order);
}

/// Applies a random set of the mutations; returns what was done and the scale applied.
fn mutate(base: &Base, seed: u64) -> (Mutant, Vec<&'static str>, f64, UnitQuaternion<f64>) {
    use KeyJoint::*;
    let mut rng = Rng(seed);
    let n = base.clip.rig.names.len();
    let mut m = Mutant {
        clip: base.clip.clone(),
        ids: (0..n).map(Some).collect(),
        leafed: Vec::new(),
    };
    let mut done = vec!["rename"];
    let role_joints: Vec<usize> = base.roles.values().flatten().copied().collect();
    // Helper joints that may go: one structural child, not a role, not the root.
    if rng.below(2) == 0 {
        for _ in 0..1 + rng.below(2) {
            let cands: Vec<usize> = (1..m.clip.rig.names.len())
                .filter(|&j| !m.clip.rig.is_end_site(j))
                .filter(|&j| m.ids[j].is_some_and(|o| !role_joints.contains(&o)))
                .filter(|&j| {
                    let k = children(&m.clip, j);
                    k.len() == 1 && !m.clip.rig.is_end_site(k[0])
                })
                .collect();
            if !cands.is_empty() {
                remove(&mut m, cands[rng.below(cands.len())]);
                done.push("remove");
            }
        }
    }
    // Twist bones inside thighs, shins, upper arms, forearms and the spine.
    if rng.below(2) == 0 {
        let into: Vec<usize> = [
            LeftKnee, LeftAnkle, RightKnee, RightAnkle, LeftElbow, LeftWrist, RightElbow,
            RightWrist, Chest,
        ]
        .iter()
        .filter_map(|k| base.roles[k])
        .collect();
        for _ in 0..1 + rng.below(3) {
            let o = into[rng.below(into.len())];
            if let Some(j) = m.ids.iter().position(|&x| x == Some(o)) {
                insert_twist(&mut m, j, 0.2 + 0.6 * rng.unit());
                done.push("twist");
            }
        }
    }
    // Finger-like leaves anywhere: a tenth of a thigh long.
    if rng.below(2) == 0 {
        let thigh = (base.clip.positions[0][base.roles[&LeftKnee].unwrap()]
            - base.clip.positions[0][base.roles[&LeftHip].unwrap()])
        .norm();
        for _ in 0..1 + rng.below(3) {
            let cands: Vec<usize> = (0..m.clip.rig.names.len())
                .filter(|&j| !m.clip.rig.is_end_site(j) && m.ids[j].is_some())
                .collect();
            let j = cands[rng.below(cands.len())];
            m.leafed.extend(m.ids[j]);
            // A hand gets fingers, several of them: one short leaf under a wrist that
            // never bends is indistinguishable from a longer forearm.
            let wrists = [base.roles[&LeftWrist], base.roles[&RightWrist]];
            let count = if wrists.contains(&m.ids[j]) {
                2 + rng.below(4)
            } else {
                1
            };
            for _ in 0..count {
                add_leaf(&mut m, j, 0.1 * thigh, &mut rng);
            }
            done.push("leaf");
        }
    }
    if rng.below(2) == 0 {
        reorder_children(&mut m, &mut rng);
        done.push("reorder");
    }
    if rng.below(2) == 0 {
        turn_rest_frames(&mut m, &mut rng);
        done.push("rest frames");
    }
    // Units: to another of m, cm, mm, inch.
    let units = [1.0, 0.01, 0.001, 0.0254];
    let to = units[rng.below(units.len())];
    let s = base.unit / to;
    if s != 1.0 {
        scale(&mut m, s);
        done.push("units");
    }
    // The world turned by a quarter turn about x, y or z (Y-up becomes Z-up, ...).
    let axes = [Vector3::x_axis(), Vector3::y_axis(), Vector3::z_axis()];
    let q = UnitQuaternion::from_axis_angle(
        &axes[rng.below(3)],
        std::f64::consts::FRAC_PI_2 * rng.below(4) as f64,
    );
    turn_world(&mut m, q);
    for (i, name) in m.clip.rig.names.iter_mut().enumerate() {
        *name = format!("{:x}_{i}", rng.next() >> 20);
    }
    (m, done, to, q)
}

fn check_case(case: usize, seed: u64) -> Result<(), TestCaseError> {
    use KeyJoint::*;
    let base = &bases()[case % bases().len()];
    let (m, done, unit, q) = mutate(base, seed);
    let got = recognise(&m.clip, &JointMap::default())
        .map_err(|e| TestCaseError::fail(format!("{} {done:?}: {e}", base.name)))?;
    for (k, want) in &base.roles {
        let tip_of = |b: KeyJoint| base.roles[&b].is_some_and(|j| m.leafed.contains(&j));
        let skip = match k {
            LeftHandTip => tip_of(LeftWrist),
            RightHandTip => tip_of(RightWrist),
            LeftToe => tip_of(LeftAnkle),
            RightToe => tip_of(RightAnkle),
            _ => false,
        };
        if skip {
            continue;
        }
        let have = got.roles[k].and_then(|j| m.ids[j]);
        prop_assert_eq!(
            have,
            *want,
            "{} {:?}: {:?} (seed {})",
            &base.name,
            &done,
            k,
            seed
        );
    }
    // Units and up follow the change.
    let (_, report) = rig_segment_view(&m.clip, &RigOptions::default())
        .map_err(|e| TestCaseError::fail(format!("{} {done:?}: {e}", base.name)))?;
    prop_assert!(
        (report.scale_to_m - unit).abs() < 1e-12,
        "{}: unit",
        &base.name
    );
    let up = q * base.up.vector();
    prop_assert!(
        (report.up.vector() - up).norm() < 1e-9,
        "{}: up",
        &base.name
    );
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1000))]
    #[test]
    fn mutated_real_rigs_keep_their_roles(case in 0usize..1000, seed in any::<u64>()) {
        check_case(case, seed)?;
    }
}

#[test]
#[ignore = "long: 20 000 cases"]
fn mutated_real_rigs_keep_their_roles_long() {
    let mut runner = proptest::test_runner::TestRunner::new(ProptestConfig::with_cases(20_000));
    runner
        .run(&(0usize..1000, any::<u64>()), |(c, s)| check_case(c, s))
        .unwrap();
}

/// A rig clip from parents and offsets, posed at rest for a few frames.
fn rest_clip(parents: Vec<Option<usize>>, offsets: Vec<Vector3<f64>>) -> RigClip {
    let n = parents.len();
    let mut pos: Vec<Vector3<f64>> = Vec::with_capacity(n);
    for j in 0..n {
        pos.push(match parents[j] {
            Some(p) => pos[p] + offsets[j],
            None => offsets[j],
        });
    }
    RigClip {
        rig: dancebot_motion::rig::Rig {
            names: (0..n).map(|i| format!("j{i}")).collect(),
            parents,
            offsets,
            end_site: Vec::new(),
        },
        fps: 30.0,
        positions: vec![pos; 3],
        rotations: vec![vec![UnitQuaternion::identity(); n]; 3],
    }
}

/// Joints of `clip` without the subtree of `cut`.
fn without(clip: &RigClip, cut: &[usize]) -> RigClip {
    let n = clip.rig.names.len();
    let gone = |j: usize| {
        let mut k = Some(j);
        while let Some(x) = k {
            if cut.contains(&x) {
                return true;
            }
            k = clip.rig.parents[x];
        }
        false
    };
    let keep: Vec<usize> = (0..n).filter(|&j| !gone(j)).collect();
    let mut m = Mutant {
        clip: clip.clone(),
        ids: (0..n).map(Some).collect(),
        leafed: Vec::new(),
    };
    permute(&mut m, &keep);
    m.clip
}

#[test]
fn hostile_rigs_are_clear_errors() {
    use KeyJoint::*;
    let base = &bases()[0];
    let role = |k: KeyJoint| base.roles[&k].unwrap();
    let refuse = |clip: &RigClip, needle: &str| {
        let e = recognise(clip, &JointMap::default()).unwrap_err();
        assert!(e.contains(needle), "{e}");
        assert!(e.contains("give a joint mapping"), "{e}");
    };
    // No legs; one arm; no arms.
    refuse(
        &without(&base.clip, &[role(LeftHip), role(RightHip)]),
        "humanoid",
    );
    refuse(&without(&base.clip, &[role(RightShoulder)]), "branches");
    // Every bone zero-length.
    let n = 30;
    let zero = rest_clip(
        (0..n).map(|j| (j > 0).then(|| (j - 1) / 2)).collect(),
        vec![Vector3::zeros(); n],
    );
    refuse(&zero, "zero length");
    // A 2000-joint chain and a 2000-joint random tree: no stack overflow, an error.
    let mut rng = Rng(7);
    let chain = rest_clip(
        (0..2000usize).map(|j| j.checked_sub(1)).collect(),
        (0..2000).map(|_| rng.rotation() * Vector3::x()).collect(),
    );
    assert!(recognise(&chain, &JointMap::default()).is_err());
    let tree = rest_clip(
        (0..2000).map(|j| (j > 0).then(|| rng.below(j))).collect(),
        (0..2000).map(|_| rng.rotation() * Vector3::x()).collect(),
    );
    let _ = recognise(&tree, &JointMap::default());
    // NaN in a position and a parent after its child are refused, not panics.
    let mut nan = base.clip.clone();
    nan.positions[1][3].x = f64::NAN;
    let e = recognise(&nan, &JointMap::default()).unwrap_err();
    assert!(e.contains("NaN"), "{e}");
    let mut loopy = base.clip.clone();
    loopy.rig.parents[1] = Some(5);
    let e = recognise(&loopy, &JointMap::default()).unwrap_err();
    assert!(e.contains("before its parent"), "{e}");
    // Some zero-length bones (a knee on top of its hip) in a real rig: no panic.
    let mut squashed = base.clip.clone();
    squashed.rig.offsets[role(LeftKnee)] = Vector3::zeros();
    let _ = recognise(&squashed, &JointMap::default());
}

#[test]
fn a_2000_joint_bvh_file_is_an_error_naming_the_file() {
    let mut text = String::from(
        "HIERARCHY\nROOT j0\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n",
    );
    for j in 1..2000 {
        text.push_str(&format!(
            "JOINT j{j}\n{{\nOFFSET 0 1 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n"
        ));
    }
    text.push_str(&"}\n".repeat(2000));
    text.push_str("MOTION\nFrames: 2\nFrame Time: 0.033333\n");
    for _ in 0..2 {
        text.push_str(&vec!["0"; 6000].join(" "));
        text.push('\n');
    }
    let path = std::env::temp_dir().join(format!("dancebot-deep-{}.bvh", std::process::id()));
    std::fs::write(&path, text).unwrap();
    let e = dancebot_motion::load_segments(&path)
        .unwrap_err()
        .to_string();
    std::fs::remove_file(&path).ok();
    assert!(
        e.contains("dancebot-deep") && e.contains("give a joint mapping"),
        "{e}"
    );
}

#[test]
fn rotation_of_the_rest_pose_frames_is_invisible_to_the_fit() {
    // The SMPL-X fit reads world rotations relative to a T-pose built from the rest
    // offsets, so turning every joint's rest frame leaves the fitted segments unchanged.
    let base = &bases()[0];
    let mut m = Mutant {
        clip: base.clip.clone(),
        ids: (0..base.clip.rig.names.len()).map(Some).collect(),
        leafed: Vec::new(),
    };
    turn_rest_frames(&mut m, &mut Rng(3));
    let (a, _) = rig_segment_view(&base.clip, &RigOptions::default()).unwrap();
    let (b, _) = rig_segment_view(&m.clip, &RigOptions::default()).unwrap();
    for (fa, fb) in a.frames.iter().zip(&b.frames) {
        for s in dancebot_motion::SEGMENTS {
            assert!((fa.get(s).end - fb.get(s).end).norm() < 1e-9);
        }
    }
}

#[test]
fn a_mirrored_file_keeps_its_named_sides_and_says_so() {
    use KeyJoint::*;
    // Mirror the world (x → -x): the geometry now sees the dancer's left on the right.
    let path = shared().join("data/motion/perfume_dev/A_test.bvh");
    let mut clip = Bvh::read(&path).unwrap().rig_clip(NonRootTranslation::Auto);
    let named = recognise(&clip, &JointMap::default()).unwrap();
    for f in &mut clip.positions {
        for p in f.iter_mut() {
            p.x = -p.x;
        }
    }
    for o in &mut clip.rig.offsets {
        o.x = -o.x;
    }
    let got = recognise(&clip, &JointMap::default()).unwrap();
    assert_eq!(got.roles, named.roles);
    assert!(
        got.notes.iter().any(|n| n.contains("mirrored")),
        "{:?}",
        got.notes
    );
    // With names hidden the geometry decides: the mirror image's left is the named right.
    let anon = recognise(&anonymous(&clip), &JointMap::default()).unwrap();
    assert_eq!(anon.roles[&LeftKnee], named.roles[&RightKnee]);
    assert_eq!(anon.roles[&LeftShoulder], named.roles[&RightShoulder]);
}

#[test]
fn a_fixed_root_above_the_hips_and_a_missing_head_are_handled() {
    use KeyJoint::*;
    for base in bases() {
        // A game-studio root: a still joint on the floor above which the real hips move.
        let n = base.clip.rig.names.len();
        let mut m = Mutant {
            clip: base.clip.clone(),
            ids: (0..n).map(Some).collect(),
            leafed: Vec::new(),
        };
        let c = &mut m.clip;
        c.rig.names.push("root".into());
        c.rig.parents.push(None);
        c.rig.offsets.push(Vector3::zeros());
        c.rig.end_site = (0..=n).map(|k| k < n && c.rig.is_end_site(k)).collect();
        c.rig.parents[0] = Some(n);
        for (fp, fr) in c.positions.iter_mut().zip(&mut c.rotations) {
            fp.push(Vector3::zeros());
            fr.push(UnitQuaternion::identity());
        }
        m.ids.push(None);
        let mut order = vec![n];
        order.extend(0..n);
        permute(&mut m, &order);
        let got = recognise(&anonymous(&m.clip), &JointMap::default())
            .unwrap_or_else(|e| panic!("{}: {e}", base.name));
        for (k, want) in &base.roles {
            assert_eq!(
                got.roles[k].and_then(|j| m.ids[j]),
                *want,
                "{}: {k:?}",
                base.name
            );
        }
        // A video rig's neck chain with no head joint: the chain's end is the head.
        let (Some(head), Some(neck)) = (base.roles[&Head], base.roles[&Neck]) else {
            continue;
        };
        let headless = without(&base.clip, &[head]);
        let got = recognise(&anonymous(&headless), &JointMap::default())
            .unwrap_or_else(|e| panic!("{} without a head: {e}", base.name));
        let kept: Vec<usize> = (0..n).filter(|&j| !is_below(&base.clip, j, head)).collect();
        let now = |o: usize| kept.iter().position(|&j| j == o);
        // The head's parent ends the chain now; the neck stays unless that is the neck.
        let end = base.clip.rig.parents[head].unwrap();
        assert_eq!(got.roles[&Head], now(end), "{}: head", base.name);
        let neck_now = if end == neck { None } else { now(neck) };
        assert_eq!(got.roles[&Neck], neck_now, "{}: neck", base.name);
        let (v, _) = rig_segment_view(&headless, &RigOptions::default()).unwrap();
        // The synthesised head stands on the neck, above the chest, in an upright dance.
        use dancebot_motion::Segment;
        let above = v
            .frames
            .iter()
            .filter(|f| f.get(Segment::Head).end.z > f.get(Segment::Chest).start.z)
            .count();
        assert!(
            above * 10 >= v.len() * 9,
            "{}: head above chest in {above} of {}",
            base.name,
            v.len()
        );
    }
}

/// Whether `j` is `top` or below it.
fn is_below(clip: &RigClip, j: usize, top: usize) -> bool {
    let mut k = Some(j);
    while let Some(x) = k {
        if x == top {
            return true;
        }
        k = clip.rig.parents[x];
    }
    false
}

/// A case the property test found in CI: Perfume's rig without its left collar, with a
/// helper leaf on the left elbow (the forearm alone was 0.0997 of the grown tree, under the
/// wrist threshold then).
#[test]
fn perfume_without_a_collar_and_a_leaf_on_the_elbow_keeps_its_left_arm() {
    check_case(857, 6783932448842118082).unwrap();
}
