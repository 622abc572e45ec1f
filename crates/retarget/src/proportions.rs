//! Limb chains found from the tree structure (pelvis → foot, chest → hand and head, the
//! spine pelvis → chest) and proportions
//! measured from the URDF at the zero pose.

use crate::model::Model;
use crate::parts::Foot;
use nalgebra::{Isometry3, Point3, UnitQuaternion};
use serde::Serialize;

/// Lengths measured from the URDF at the zero pose (m), plus mass (kg).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Proportions {
    /// Hip joint → knee joint.
    pub thigh_m: f64,
    /// Knee joint → ankle joint.
    pub shank_m: f64,
    /// Last ankle joint → sole.
    pub ankle_height_m: f64,
    /// Hip → sole, vertical, legs straight.
    pub leg_length_m: f64,
    /// Shoulder (last joint of the shoulder cluster) → elbow.
    pub upper_arm_m: f64,
    /// Elbow → hand link.
    pub forearm_m: f64,
    /// Between the two hip points.
    pub hip_width_m: f64,
    /// Between the two shoulder points.
    pub shoulder_width_m: f64,
    /// Hip points → shoulder points, vertical.
    pub torso_height_m: f64,
    /// Sole → highest collision shape, standing at the zero pose.
    pub height_m: f64,
    /// Sum of the URDF link masses.
    pub mass_kg: f64,
}

/// A sole as a frame on the foot link: world-aligned at the zero pose.
#[derive(Debug, Clone)]
pub(crate) struct Sole {
    pub link: usize,
    pub link_from_sole: Isometry3<f64>,
    pub half_length: f64,
    pub half_width: f64,
}

impl Sole {
    pub fn corners(&self, world_from_link: &Isometry3<f64>) -> [Point3<f64>; 4] {
        let w = world_from_link * self.link_from_sole;
        let (a, b) = (self.half_length, self.half_width);
        [
            w * Point3::new(a, b, 0.0),
            w * Point3::new(a, -b, 0.0),
            w * Point3::new(-a, -b, 0.0),
            w * Point3::new(-a, b, 0.0),
        ]
    }
}

/// A limb chain: its movable joints (profile indices, proximal first) and the
/// proximal / middle / distal points used for lengths and targets.
#[derive(Debug, Clone)]
pub(crate) struct Limb {
    /// Profile indices of the movable joints from the torso outwards.
    pub dofs: Vec<usize>,
    /// Model joint index of the first joint of the proximal cluster (hip, shoulder).
    pub root_joint: usize,
    /// Model joint index of the last joint of the proximal cluster (hip pitch).
    pub hip_joint: usize,
    /// Model joint index of the first joint of the middle cluster (knee, elbow).
    pub mid_joint: usize,
    /// Model joint index of the last movable joint (ankle for legs).
    pub end_joint: usize,
    /// The end link (foot, hand).
    pub end_link: usize,
    /// The point at the end link that the chain reaches with (the fingertips, the ankle
    /// for a foot), in the end link's frame.
    pub tip: Point3<f64>,
    pub tip_from: TipFrom,
    /// Zero-pose points in the torso frame.
    pub root0: Point3<f64>,
    pub hip0: Point3<f64>,
    pub mid0: Point3<f64>,
    pub end0: Point3<f64>,
}

/// Where a hand's tip comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TipFrom {
    /// The end link's origin (a link at the fingertips, as op3 and sts18 have).
    LinkOrigin,
    /// The profile's `tip`.
    Profile,
    /// The far end of the end link's collision shapes (a URDF whose arm ends in a forearm
    /// or wrist link with geometry and no link beyond it).
    CollisionShape,
    /// Twice the end link's centre of mass from its origin (no collision shape to go by):
    /// the end of a uniform link hung from its joint.
    Inertial,
}

/// The tip of a child-less end link with geometry, in its frame: along the link's own
/// direction (from its origin, the joint, to the middle of its collision capsules) as far
/// as the capsules reach, radius included, so a box-shaped hand ends at the middle of its
/// far face; without capsules, twice its centre of mass. A link without geometry or with
/// children: its origin.
fn inferred_tip(model: &Model, link: usize) -> (Point3<f64>, TipFrom) {
    let l = &model.links[link];
    let has_child = model.joints.iter().any(|j| j.parent_link == link);
    if has_child {
        return (Point3::origin(), TipFrom::LinkOrigin);
    }
    let middle = l
        .capsules
        .iter()
        .map(|c| (c.a.coords + c.b.coords) / 2.0)
        .sum::<nalgebra::Vector3<f64>>();
    if let Some(dir) = middle.try_normalize(1e-9) {
        let reach = l
            .capsules
            .iter()
            .flat_map(|c| [c.a, c.b].map(|end| end.coords.dot(&dir) + c.radius))
            .fold(0.0, f64::max);
        if reach > 1e-6 {
            return (Point3::from(dir * reach), TipFrom::CollisionShape);
        }
    }
    if l.mass_kg > 0.0 && l.com_in_link.coords.norm() > 1e-6 {
        return (Point3::from(l.com_in_link.coords * 2.0), TipFrom::Inertial);
    }
    (Point3::origin(), TipFrom::LinkOrigin)
}

#[derive(Debug, Clone)]
pub(crate) struct Chains {
    pub legs: [Limb; 2],
    /// Arms below the chest: their `dofs` leave the spine out.
    pub arms: [Limb; 2],
    /// Movable joints chest → head (may be empty) and the head link.
    pub head: Option<(Vec<usize>, usize)>,
    pub feet: [Sole; 2],
    /// The chest: the link the arms and the head hang off (the profile's `torso`); the URDF
    /// root (the pelvis, where the legs hang off) when the robot has no spine.
    pub chest: usize,
    /// Profile indices of the spine's movable joints, pelvis (URDF root) → chest; empty
    /// when the chest is the root.
    pub spine: Vec<usize>,
    /// The chest link's orientation in the root frame at the zero pose.
    pub chest0: UnitQuaternion<f64>,
    /// Both legs have an ankle roll (a joint past the knee with its axis along x at the zero
    /// pose). Without one a foot stays flat only with its leg upright in the frontal plane
    /// (a hip roll alone tilts the foot with the leg): the base neither sways sideways nor
    /// rolls, and the feet stay planted.
    pub leg_roll: bool,
}

impl Chains {
    pub fn build(
        model: &Model,
        torso: usize,
        feet: [usize; 2],
        hands: [usize; 2],
        hand_tips: [Option<Point3<f64>>; 2],
        head: Option<usize>,
        foot_specs: &[Foot; 2],
    ) -> Result<Chains, String> {
        let q0 = vec![0.0; model.joints.iter().filter(|j| j.dof.is_some()).count()];
        let poses = model.fk(&Isometry3::identity(), &q0);
        let movable_on = |path: &[usize]| -> Vec<usize> {
            path.iter()
                .copied()
                .filter(|&j| model.joints[j].dof.is_some())
                .collect()
        };
        let spine_joints = movable_on(&model.path_to(torso));
        let below_chest = model.subtree(torso);
        let name = |l: usize| model.links[l].name.as_str();
        let joint_name = |j: usize| model.joints[j].name.as_str();
        // The legs hang off the pelvis (the URDF root), the arms and the head off the chest.
        // A URDF rooted at the chest with the waist above the legs would move both legs with
        // one joint, which the leg solve cannot plan.
        for (side, &foot) in ["left_foot", "right_foot"].iter().zip(&feet) {
            if torso != model.root && below_chest[foot] {
                return Err(format!(
                    "{side} {:?} hangs below the torso {:?}: with a spine the legs must hang off the URDF root (the pelvis) and the arms off the torso (the chest)",
                    name(foot),
                    name(torso)
                ));
            }
        }
        for (side, &hand) in ["left_hand", "right_hand"].iter().zip(&hands) {
            if !below_chest[hand] {
                return Err(format!(
                    "{side} {:?} does not hang below the torso {:?}: name as torso the chest link both arms hang off",
                    name(hand),
                    name(torso)
                ));
            }
        }
        if let Some(h) = head {
            if !below_chest[h] {
                return Err(format!(
                    "head {:?} does not hang below the torso {:?}",
                    name(h),
                    name(torso)
                ));
            }
        }
        let shared = |a: &[usize], b: &[usize]| a.iter().copied().find(|j| b.contains(j));
        let leg_paths = feet.map(|f| movable_on(&model.path_to(f)));
        if let Some(j) = shared(&leg_paths[0], &leg_paths[1]) {
            return Err(format!(
                "the left and right legs share joint {:?}: a joint above both hips (a waist below a chest-rooted URDF, a shared hip as on NAO) is not supported; root the URDF at the pelvis so the legs start at it",
                joint_name(j)
            ));
        }
        let limb = |end: usize, from: usize, what: &str| -> Result<Limb, String> {
            let all = movable_on(&model.path_to(end));
            let skip = movable_on(&model.path_to(from)).len();
            let movable = all[skip..].to_vec();
            if movable.len() < 2 {
                return Err(format!(
                    "{what} {:?}: needs at least 2 movable joints from {:?}, found {}",
                    name(end),
                    name(from),
                    movable.len()
                ));
            }
            let pos = |j: usize| poses[model.joints[j].child_link] * Point3::origin();
            // Clusters: consecutive joints closer than 30 % of the chain's reach belong to
            // one anatomical joint (hip yaw/roll/pitch; ankle pitch/roll).
            let reach = (pos(movable[0]) - poses[end] * Point3::origin())
                .norm()
                .max(1e-6);
            let mut clusters: Vec<Vec<usize>> = vec![vec![movable[0]]];
            for w in movable.windows(2) {
                if (pos(w[1]) - pos(w[0])).norm() < 0.3 * reach {
                    clusters.last_mut().unwrap().push(w[1]);
                } else {
                    clusters.push(vec![w[1]]);
                }
            }
            let root_joint = clusters[0][0];
            let hip_joint = *clusters[0].last().unwrap();
            // The middle joint (knee, elbow) bends the limb: the first joint past the
            // proximal cluster whose axis is not along the limb (an upper-arm yaw or a
            // forearm twist turns the limb about itself and bends nothing).
            let along_limb = |j: usize| {
                let joint = &model.joints[j];
                let axis = poses[joint.child_link].rotation * joint.axis.unwrap().into_inner();
                let limb = pos(j) - pos(hip_joint);
                limb.norm() > 1e-6 && axis.dot(&limb).abs() > 0.9 * limb.norm()
            };
            let mid_joint = clusters[1..]
                .iter()
                .flatten()
                .copied()
                .find(|&j| !along_limb(j))
                .unwrap_or(if clusters.len() >= 2 {
                    clusters[1][0]
                } else {
                    movable[movable.len() / 2]
                });
            Ok(Limb {
                tip: Point3::origin(),
                tip_from: TipFrom::LinkOrigin,
                dofs: movable
                    .iter()
                    .map(|&j| model.joints[j].dof.unwrap())
                    .collect(),
                root_joint,
                hip_joint,
                mid_joint,
                end_joint: *movable.last().unwrap(),
                end_link: end,
                root0: pos(root_joint),
                hip0: pos(hip_joint),
                mid0: pos(mid_joint),
                end0: pos(*movable.last().unwrap()),
            })
        };
        let root = model.root;
        let legs = [
            limb(feet[0], root, "left_foot")?,
            limb(feet[1], root, "right_foot")?,
        ];
        let mut arms = [
            limb(hands[0], torso, "left_hand")?,
            limb(hands[1], torso, "right_hand")?,
        ];
        for (s, arm) in arms.iter_mut().enumerate() {
            (arm.tip, arm.tip_from) = match hand_tips[s] {
                Some(tip) => (tip, TipFrom::Profile),
                None => inferred_tip(model, hands[s]),
            };
        }
        let arm_joints =
            |s: usize| movable_on(&model.path_to(hands[s]))[spine_joints.len()..].to_vec();
        if let Some(j) = shared(&arm_joints(0), &arm_joints(1)) {
            return Err(format!(
                "the left and right arms share joint {:?} below the torso {:?}: name as torso the link where the arms part",
                joint_name(j),
                name(torso)
            ));
        }
        let head = head.map(|h| {
            let dofs = movable_on(&model.path_to(h))[spine_joints.len()..]
                .iter()
                .map(|&j| model.joints[j].dof.unwrap())
                .collect();
            (dofs, h)
        });
        let sole = |side: usize| -> Sole {
            let link = feet[side];
            let rot0 = poses[link].rotation;
            Sole {
                link,
                link_from_sole: Isometry3::from_parts(
                    foot_specs[side].sole_center_in_link.coords.into(),
                    rot0.inverse(),
                ),
                half_length: foot_specs[side].sole_size_m.0 / 2.0,
                half_width: foot_specs[side].sole_size_m.1 / 2.0,
            }
        };
        let rolls = |leg: &Limb| {
            let knee = model.joints[leg.mid_joint].dof.unwrap();
            let past_knee = leg.dofs.iter().skip_while(|&&d| d != knee).skip(1);
            past_knee.into_iter().any(|&d| {
                model.joints.iter().any(|j| {
                    j.dof == Some(d)
                        && (poses[j.child_link].rotation * j.axis.unwrap().into_inner())
                            .x
                            .abs()
                            > 0.9
                })
            })
        };
        let leg_roll = legs.iter().all(rolls);
        Ok(Chains {
            leg_roll,
            legs,
            arms,
            head,
            feet: [sole(0), sole(1)],
            chest: torso,
            chest0: poses[torso].rotation,
            spine: spine_joints
                .iter()
                .map(|&j| model.joints[j].dof.unwrap())
                .collect(),
        })
    }
}

/// Measures the proportions at the zero pose.
pub(crate) fn measure(model: &Model, c: &Chains) -> Proportions {
    let q0 = vec![0.0; model.joints.iter().filter(|j| j.dof.is_some()).count()];
    let poses = model.fk(&Isometry3::identity(), &q0);
    let leg = &c.legs[0];
    let arm = &c.arms[0];
    let sole_z = |s: usize| {
        let w = poses[c.feet[s].link] * c.feet[s].link_from_sole;
        w.translation.z
    };
    let sole_z0 = sole_z(0).min(sole_z(1));
    let end_point = |l: &crate::proportions::Limb| poses[l.end_link] * l.tip;
    let mut top = f64::MIN;
    for (l, p) in model.links.iter().zip(&poses) {
        for cap in &l.capsules {
            top = top
                .max((p * cap.a).z + cap.radius)
                .max((p * cap.b).z + cap.radius);
        }
    }
    let mid = |a: &Point3<f64>, b: &Point3<f64>| Point3::from((a.coords + b.coords) / 2.0);
    let hips = mid(&c.legs[0].hip0, &c.legs[1].hip0);
    let shoulders = mid(&c.arms[0].root0, &c.arms[1].root0);
    Proportions {
        thigh_m: (leg.mid0 - leg.hip0).norm(),
        shank_m: (leg.end0 - leg.mid0).norm(),
        ankle_height_m: leg.end0.z - sole_z(0),
        leg_length_m: hips.z - sole_z0,
        upper_arm_m: (arm.mid0 - arm.hip0).norm(),
        forearm_m: (end_point(arm) - arm.mid0).norm(),
        hip_width_m: (c.legs[0].hip0 - c.legs[1].hip0).norm(),
        shoulder_width_m: (c.arms[0].root0 - c.arms[1].root0).norm(),
        torso_height_m: shoulders.z - hips.z,
        height_m: if top > f64::MIN { top - sole_z0 } else { 0.0 },
        mass_kg: model.total_mass_kg,
    }
}
