//! The robot's limb chains as the IK sees them, its joint box (soft limits less the
//! margin), the legs' IK and the nominal stance (rest pose, legs solved for the crouched
//! base). Derived from the robot and two options only: the solver's [`Setup`] builds on
//! it, and the check uses its poses for the collider's pair list.
//!
//! [`Setup`]: crate::setup::Setup

use crate::error::RetargetError;
use crate::ik::{self, ChainPath, Goal, Limits, MAX_DOF, MAX_PATH};
use crate::model::Model;
use crate::plan::FootPose;
use crate::robot::Robot;
use nalgebra::{Isometry3, Point2, Point3, Translation3, UnitQuaternion, Vector3};

/// The IK chains of the legs, arms and head, and where their end links sit on them.
pub(crate) struct LimbPaths {
    pub legs: [ChainPath; 2],
    pub arms: [ChainPath; 2],
    /// The head chain and the index of the head link on it.
    pub head: Option<(ChainPath, usize)>,
    /// The spine (URDF root → chest) and the index of the chest link on it; `None` when
    /// the chest is the root.
    pub spine: Option<(ChainPath, usize)>,
    /// Per arm, its joints past the elbow (a forearm twist, a wrist) as a chain below the
    /// elbow, and the hand link's index on it; `None` for an arm that ends at its elbow.
    pub wrist: [Option<(ChainPath, usize)>; 2],
    pub foot_at: [usize; 2],
    pub elbow_at: [usize; 2],
    pub hand_at: [usize; 2],
}

impl LimbPaths {
    /// Errors where a chain is longer than the IK supports (legs, then arms, then head).
    pub fn new(robot: &Robot) -> Result<LimbPaths, RetargetError> {
        let model = &robot.model;
        let chains = &robot.chains;
        let too_long = |path: &ChainPath, chain: &'static str| {
            if path.joints.len() > MAX_PATH || path.dofs.len() > MAX_DOF {
                Err(RetargetError::ChainTooLong {
                    path: robot.profile_path.clone(),
                    chain,
                    joints: path.joints.len(),
                    movable: path.dofs.len(),
                })
            } else {
                Ok(())
            }
        };
        let legs = [
            ChainPath::to_link(model, chains.legs[0].end_link),
            ChainPath::to_link(model, chains.legs[1].end_link),
        ];
        let chest = chains.chest;
        let arms = [
            ChainPath::below(model, chains.arms[0].end_link, chest),
            ChainPath::below(model, chains.arms[1].end_link, chest),
        ];
        for path in legs.iter().chain(arms.iter()) {
            too_long(path, "limb")?;
        }
        let at = |path: &ChainPath, link: usize| {
            path.index_of_link(model, link)
                .unwrap_or(path.joints.len() - 1)
        };
        let foot_at = [
            at(&legs[0], chains.legs[0].end_link),
            at(&legs[1], chains.legs[1].end_link),
        ];
        let hand_at = [
            at(&arms[0], chains.arms[0].end_link),
            at(&arms[1], chains.arms[1].end_link),
        ];
        let elbow_at = [0, 1].map(|s| {
            arms[s]
                .joints
                .iter()
                .position(|&j| j == chains.arms[s].mid_joint)
                .unwrap_or(0)
        });
        let head = match &chains.head {
            Some((dofs, link)) if !dofs.is_empty() => {
                let path = ChainPath::below(model, *link, chest);
                too_long(&path, "head")?;
                let head_at = at(&path, *link);
                Some((path, head_at))
            }
            _ => None,
        };
        let spine = if chains.spine.is_empty() {
            None
        } else {
            let path = ChainPath::to_link(model, chest);
            too_long(&path, "spine")?;
            let chest_at = at(&path, chest);
            Some((path, chest_at))
        };
        let wrist = [0, 1].map(|s| {
            let arm = &chains.arms[s];
            let elbow_link = model.joints[arm.mid_joint].child_link;
            let path = ChainPath::below(model, arm.end_link, elbow_link);
            if path.dofs.is_empty() {
                return None;
            }
            let hand_at = at(&path, arm.end_link);
            Some((path, hand_at))
        });
        Ok(LimbPaths {
            legs,
            arms,
            head,
            spine,
            wrist,
            foot_at,
            elbow_at,
            hand_at,
        })
    }
}

/// The joint box, the legs' IK and the nominal stance.
pub(crate) struct Stance {
    /// Soft limits less the margin (at most a quarter of the range).
    pub lo: Vec<f64>,
    pub hi: Vec<f64>,
    pub legs: [ChainPath; 2],
    pub foot_at: [usize; 2],
    pub sole_to_link: [Isometry3<f64>; 2],
    /// The soles in the zero pose, on the ground.
    pub nominal_feet: [FootPose; 2],
    /// Base height with straight legs and with the nominal crouch.
    pub z_straight: f64,
    pub z_nominal: f64,
    /// The rest pose with the legs solved for the crouched base.
    pub q_nominal: Vec<f64>,
}

impl Stance {
    pub fn new(robot: &Robot, paths: &LimbPaths, limit_margin_rad: f64, crouch: f64) -> Stance {
        let model = &robot.model;
        let chains = &robot.chains;
        let n = robot.joints.len();
        let mut lo = vec![0.0; n];
        let mut hi = vec![0.0; n];
        for (i, joint) in robot.joints.iter().enumerate() {
            let (lower, upper) = joint.limits_rad;
            let margin = limit_margin_rad.min((upper - lower) / 4.0);
            lo[i] = lower + margin;
            hi[i] = upper - margin;
        }
        let q0 = vec![0.0; n];
        let poses0 = model.fk(&Isometry3::identity(), &q0);
        let sole_to_link = [0, 1].map(|s| chains.feet[s].link_from_sole.inverse());
        let sole0 = [0, 1].map(|s| poses0[chains.feet[s].link] * chains.feet[s].link_from_sole);
        let z_straight = -(sole0[0].translation.z + sole0[1].translation.z) / 2.0;
        let z_nominal = z_straight - crouch * robot.proportions.leg_length_m;
        let nominal_feet = [0, 1].map(|s| FootPose {
            xy: Point2::new(sole0[s].translation.x, sole0[s].translation.y),
            z: 0.0,
            yaw: 0.0,
        });
        let mut stance = Stance {
            lo,
            hi,
            legs: paths.legs.clone(),
            foot_at: paths.foot_at,
            sole_to_link,
            nominal_feet,
            z_straight,
            z_nominal,
            q_nominal: vec![0.0; n],
        };
        // Rest pose as the seed, then the legs solved for the crouched base.
        let mut q = robot.rest_pose.clone();
        for (i, angle) in q.iter_mut().enumerate() {
            *angle = angle.clamp(stance.lo[i], stance.hi[i]);
        }
        let base = stance.nominal_base();
        for s in 0..2 {
            stance.solve_leg(model, s, &base, &nominal_feet[s], &mut q, 200);
        }
        stance.q_nominal = q;
        stance
    }

    /// The base pose of the nominal stance.
    pub fn nominal_base(&self) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(0.0, 0.0, self.z_nominal),
            UnitQuaternion::identity(),
        )
    }

    /// Link poses of the zero pose (base at the origin) and of the nominal stance: the
    /// poses in which touching capsule pairs are touching by design.
    pub fn pose_samples(&self, model: &Model) -> [Vec<Isometry3<f64>>; 2] {
        let q0 = vec![0.0; self.q_nominal.len()];
        [
            model.fk(&Isometry3::identity(), &q0),
            model.fk(&self.nominal_base(), &self.q_nominal),
        ]
    }

    /// Pose of foot `s`'s link for a sole placed at `foot`.
    pub fn foot_link_pose(&self, s: usize, foot: &FootPose) -> Isometry3<f64> {
        let sole = Isometry3::from_parts(
            Translation3::new(foot.xy.x, foot.xy.y, foot.z),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), foot.yaw),
        );
        sole * self.sole_to_link[s]
    }

    /// Solves leg `s` (in `q`) for its sole flat at `foot` with the base at `base`.
    pub fn solve_leg(
        &self,
        model: &Model,
        s: usize,
        base: &Isometry3<f64>,
        foot: &FootPose,
        q: &mut [f64],
        iters: usize,
    ) -> ik::Residual {
        let target = base.inverse() * self.foot_link_pose(s, foot);
        let goal = Goal::Pose {
            at: self.foot_at[s],
            offset: Vector3::zeros(),
            pos: Point3::from(target.translation.vector),
            rot: target.rotation,
            rot_scale_m: 0.05,
        };
        ik::solve(
            model,
            &self.legs[s],
            &goal,
            q,
            &Limits {
                lo: &self.lo,
                hi: &self.hi,
                active_set: false,
            },
            iters,
        )
    }
}
