//! Limb chains found from the tree structure (torso → foot, hand, head) and proportions
//! measured from the URDF at the zero pose.

use crate::model::Model;
use crate::parts::Foot;
use nalgebra::{Isometry3, Point3};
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
    /// Zero-pose points in the torso frame.
    pub root0: Point3<f64>,
    pub hip0: Point3<f64>,
    pub mid0: Point3<f64>,
    pub end0: Point3<f64>,
}

#[derive(Debug, Clone)]
pub(crate) struct Chains {
    pub legs: [Limb; 2],
    pub arms: [Limb; 2],
    /// Movable joints torso → head (may be empty) and the head link.
    pub head: Option<(Vec<usize>, usize)>,
    pub feet: [Sole; 2],
}

impl Chains {
    pub fn build(
        model: &Model,
        torso: usize,
        feet: [usize; 2],
        hands: [usize; 2],
        head: Option<usize>,
        foot_specs: &[Foot; 2],
    ) -> Result<Chains, String> {
        if torso != model.root {
            return Err(format!(
                "torso {:?} must be the URDF root link (the floating base), which is {:?}",
                model.links[torso].name, model.links[model.root].name
            ));
        }
        let q0 = vec![0.0; model.joints.iter().filter(|j| j.dof.is_some()).count()];
        let poses = model.fk(&Isometry3::identity(), &q0);
        let limb = |end: usize, what: &str| -> Result<Limb, String> {
            let path = model.path_to(end);
            let movable: Vec<usize> = path
                .iter()
                .copied()
                .filter(|&j| model.joints[j].dof.is_some())
                .collect();
            if movable.len() < 2 {
                return Err(format!(
                    "{what} {:?}: needs at least 2 movable joints from the torso, found {}",
                    model.links[end].name,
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
            let mid_joint = if clusters.len() >= 2 {
                clusters[1][0]
            } else {
                movable[movable.len() / 2]
            };
            Ok(Limb {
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
        let legs = [limb(feet[0], "left_foot")?, limb(feet[1], "right_foot")?];
        let arms = [limb(hands[0], "left_hand")?, limb(hands[1], "right_hand")?];
        for (a, b) in [(&legs[0], &legs[1]), (&arms[0], &arms[1])] {
            if a.dofs.iter().any(|d| b.dofs.contains(d)) {
                return Err("left and right chains share a joint".into());
            }
        }
        let head = match head {
            Some(h) => {
                let path = model.path_to(h);
                Some((
                    path.iter().filter_map(|&j| model.joints[j].dof).collect(),
                    h,
                ))
            }
            None => None,
        };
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
        Ok(Chains {
            legs,
            arms,
            head,
            feet: [sole(0), sole(1)],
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
    let end_point = |l: &crate::proportions::Limb| poses[l.end_link] * Point3::origin();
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
