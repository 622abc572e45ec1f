//! [`Setup`]: everything about the robot the solve needs, derived once from the robot and
//! the options.

use crate::collide::{self, Collider};
use crate::dynamics::Loads;
use crate::error::RetargetError;
use crate::filter::{accel_bounds, torque_model, Bounds};
use crate::ik::{self, ChainPath};
use crate::model::Model;
use crate::options::RetargetOptions;
use crate::plan::FootPose;
use crate::robot::Robot;
use crate::stance::{LimbPaths, Stance};
use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};

/// What the hand's orientation goal is relative to (see [`Setup::wrist_rest`]).
#[derive(Debug, Clone, Copy)]
pub(crate) struct WristRest {
    pub upper_link: usize,
    pub upper0: UnitQuaternion<f64>,
    pub hand0: UnitQuaternion<f64>,
    pub tpose_to_zero: UnitQuaternion<f64>,
}

/// Everything about the robot the solve needs, derived once.
pub(crate) struct Setup<'r> {
    pub robot: &'r Robot,
    /// Joint box, leg chains, nominal stance.
    pub stance: Stance,
    pub arms: [ChainPath; 2],
    pub head: Option<(ChainPath, usize)>,
    /// The spine (URDF root → chest) and the chest link's index on it; `None` when the
    /// chest is the root.
    pub spine: Option<(ChainPath, usize)>,
    /// The chest link's pose in the root frame at the zero pose.
    pub chest0: Isometry3<f64>,
    /// Per arm, the joints past its elbow and the hand's index on them (see [`LimbPaths`]).
    pub wrist: [Option<(ChainPath, usize)>; 2],
    /// Per arm: the upper-arm link (the elbow's parent), its and the hand link's rotations
    /// at the zero pose, and the rotation taking the human's T-pose arm direction to the
    /// robot's zero-pose upper arm, for the hand's orientation relative to the upper arm.
    pub wrist_rest: [WristRest; 2],
    pub elbow_at: [usize; 2],
    pub hand_at: [usize; 2],
    /// The hands' tips in their links' frames.
    pub hand_tip: [nalgebra::Vector3<f64>; 2],
    pub vmax: Vec<f64>,
    pub amax: Vec<f64>,
    pub v_noload: Vec<f64>,
    pub a_stall: Vec<f64>,
    pub stall_nm: Vec<f64>,
    pub torque_budget: f64,
    pub dt: f64,
    pub hip0: [Point3<f64>; 2],
    pub ankle_in_foot: [Point3<f64>; 2],
    pub reach: [f64; 2],
    pub has_yaw: bool,
    /// The legs can roll the feet (see [`crate::Robot::legs_roll`]).
    pub has_roll: bool,
    /// The shoulders in the upright chest frame ([`Setup::chest_frame`]) at the zero pose.
    pub shoulder0: [Point3<f64>; 2],
    pub upper_len: [f64; 2],
    pub fore_len: [f64; 2],
    pub head_rot0: UnitQuaternion<f64>,
    pub collider: Option<Collider>,
    pub leg_links: Vec<bool>,
    pub arm_links: [Vec<bool>; 2],
    /// Links the head chain moves.
    pub head_links: Vec<bool>,
    /// Links the spine moves (the chest and all that hangs off it).
    pub spine_links: Vec<bool>,
    /// Per arm: the links its elbow moves (the forearm and the hand) and the joints from
    /// the elbow on, for keeping a folded forearm clear of its own upper arm.
    pub fold_links: [Vec<bool>; 2],
    pub fold_dofs: [Vec<usize>; 2],
    pub min_distance: f64,
}

impl<'r> Setup<'r> {
    pub fn new(robot: &'r Robot, opts: &RetargetOptions) -> Result<Setup<'r>, RetargetError> {
        let model = &robot.model;
        let chains = &robot.chains;
        let paths = LimbPaths::new(robot)?;
        let stance = Stance::new(robot, &paths, opts.limit_margin_rad, opts.crouch);
        let n = robot.joints.len();
        let (v_noload, a_stall, stall_nm) = torque_model(robot);
        let vmax = (0..n)
            .map(|i| robot.no_load_speed_rad_s(i) * opts.speed_fraction)
            .collect();
        let amax = accel_bounds(robot, opts);
        let q0 = vec![0.0; n];
        let poses0 = model.fk(&Isometry3::identity(), &q0);
        let legs = &paths.legs;
        let has_yaw = legs.iter().all(|leg| {
            leg.joints.iter().any(|&j| {
                let joint = &model.joints[j];
                joint
                    .axis
                    .map(|axis| {
                        (poses0[joint.child_link].rotation * axis.into_inner())
                            .z
                            .abs()
                            > 0.9
                    })
                    .unwrap_or(false)
            })
        });
        let hand0 = [0, 1].map(|s| poses0[chains.arms[s].end_link] * chains.arms[s].tip);
        let chest0 = poses0[chains.chest];
        let wrist_rest = [0, 1].map(|s| {
            let arm = &chains.arms[s];
            let upper_link = model.joints[arm.mid_joint].parent_link;
            // The SMPL-X T-pose holds the arms straight out sideways.
            let tpose = if s == 0 { Vector3::y() } else { -Vector3::y() };
            let zero = arm.mid0 - arm.root0;
            WristRest {
                upper_link,
                upper0: poses0[upper_link].rotation,
                hand0: poses0[arm.end_link].rotation,
                tpose_to_zero: UnitQuaternion::rotation_between(&tpose, &zero).unwrap_or_else(
                    || UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI),
                ),
            }
        });
        let head_rot0 = (paths.head.as_ref())
            .map(|(head, at)| ik::frame_at(model, head, &q0, *at).rotation)
            .unwrap_or_default();
        let leg_links = links_moved_by(model, legs.iter().flat_map(|leg| &leg.joints));
        let arm_links =
            [0, 1].map(|s| links_moved_by(model, &paths.arms[s].joints[paths.arms[s].free_from..]));
        let head_links = links_moved_by(
            model,
            paths
                .head
                .iter()
                .flat_map(|(head, _)| &head.joints[head.free_from..]),
        );
        let spine_links = if paths.spine.is_some() {
            model.subtree(chains.chest)
        } else {
            vec![false; model.links.len()]
        };
        let collider = opts.self_collision.then(|| {
            let [zero_poses, nominal_poses] = stance.pose_samples(model);
            collide::robot_collider(
                robot,
                &[&zero_poses, &nominal_poses],
                opts.min_link_distance_m,
            )
        });
        Ok(Setup {
            robot,
            stance,
            arms: paths.arms,
            head: paths.head,
            spine: paths.spine,
            chest0,
            wrist: paths.wrist,
            wrist_rest,
            elbow_at: paths.elbow_at,
            hand_at: paths.hand_at,
            hand_tip: [0, 1].map(|s| chains.arms[s].tip.coords),
            vmax,
            amax,
            v_noload,
            a_stall,
            stall_nm,
            torque_budget: opts.torque_budget,
            dt: 1.0 / opts.fps,
            hip0: [chains.legs[0].hip0, chains.legs[1].hip0],
            ankle_in_foot: [0, 1]
                .map(|s| poses0[chains.legs[s].end_link].inverse() * chains.legs[s].end0),
            reach: [0, 1].map(|s| 0.97 * (chains.legs[s].end0 - chains.legs[s].hip0).norm()),
            has_yaw,
            has_roll: robot.legs_roll(),
            shoulder0: [0, 1].map(|s| chains.arms[s].root0 - chest0.translation.vector),
            upper_len: [0, 1].map(|s| (chains.arms[s].mid0 - chains.arms[s].root0).norm()),
            fore_len: [0, 1].map(|s| (hand0[s] - chains.arms[s].mid0).norm()),
            head_rot0,
            collider,
            leg_links,
            arm_links,
            head_links,
            spine_links,
            fold_links: [0, 1]
                .map(|s| model.subtree(model.joints[chains.arms[s].mid_joint].child_link)),
            fold_dofs: [0, 1].map(|s| {
                let elbow = model.joints[chains.arms[s].mid_joint].dof;
                let dofs = &chains.arms[s].dofs;
                let from = dofs
                    .iter()
                    .position(|&d| Some(d) == elbow)
                    .unwrap_or(dofs.len());
                dofs[from..].to_vec()
            }),
            min_distance: opts.min_link_distance_m,
        })
    }

    /// The chest's upright frame in the root frame for joint angles `q`: at the chest link's
    /// origin, turned by what the spine turns (the identity at the zero pose, whatever the
    /// chest link's own axes), so the human's directions in their chest frame map into it.
    /// The root frame itself for a robot without a spine.
    pub fn chest_frame(&self, q: &[f64]) -> Isometry3<f64> {
        match &self.spine {
            Some((path, at)) => {
                let chest = ik::frame_at(&self.robot.model, path, q, *at);
                Isometry3::from_parts(
                    chest.translation,
                    chest.rotation * self.chest0.rotation.inverse(),
                )
            }
            None => Isometry3::identity(),
        }
    }

    /// The hand's orientation (root frame) that puts it relative to arm `s`'s upper arm, at
    /// the angles in `q`, as the human's hand is relative to theirs (`hand_in_upper`,
    /// relative to the T-pose, turned into the robot's zero-pose axes): with the robot's
    /// upper arm at `U` now, `U · U0⁻¹ · A·rel·A⁻¹ · K0`.
    pub fn hand_goal(
        &self,
        s: usize,
        q: &[f64],
        hand_in_upper: &UnitQuaternion<f64>,
    ) -> UnitQuaternion<f64> {
        let rest = &self.wrist_rest[s];
        let upper = self.robot.model.fk(&Isometry3::identity(), q)[rest.upper_link].rotation;
        let rel = rest.tpose_to_zero * hand_in_upper * rest.tpose_to_zero.inverse();
        upper * rest.upper0.inverse() * rel * rest.hand0
    }

    /// Whether link `l` is on either arm.
    pub fn is_arm_link(&self, l: usize) -> bool {
        self.arm_links[0][l] || self.arm_links[1][l]
    }

    /// The leg chains.
    pub fn legs(&self) -> &[ChainPath; 2] {
        &self.stance.legs
    }

    /// Whether joint `d` is on either leg.
    pub fn is_leg_dof(&self, d: usize) -> bool {
        self.stance.legs[0].dofs.contains(&d) || self.stance.legs[1].dofs.contains(&d)
    }

    /// Pose of foot `s`'s link for a sole placed at `foot`.
    pub fn foot_link_pose(&self, s: usize, foot: &FootPose) -> Isometry3<f64> {
        self.stance.foot_link_pose(s, foot)
    }

    /// Solves leg `s` (in `q`) for its sole flat at `foot` with the base at `base`.
    pub fn solve_leg(
        &self,
        s: usize,
        base: &Isometry3<f64>,
        foot: &FootPose,
        q: &mut [f64],
        iters: usize,
    ) -> ik::Residual {
        self.stance
            .solve_leg(&self.robot.model, s, base, foot, q, iters)
    }

    /// The joint bounds the filters enforce.
    /// The bounds without inverse dynamics (the armature as each joint's whole load).
    pub fn bounds(&self) -> Bounds<'_> {
        self.bounds_with(None)
    }

    /// The bounds with the motion's joint loads in the torque line.
    pub fn bounds_with<'a>(&'a self, loads: Option<&'a Loads>) -> Bounds<'a> {
        Bounds {
            lo: &self.stance.lo,
            hi: &self.stance.hi,
            vmax: &self.vmax,
            amax: &self.amax,
            dt: self.dt,
            v_noload: &self.v_noload,
            a_stall: &self.a_stall,
            stall_nm: &self.stall_nm,
            loads,
            torque_budget: self.torque_budget,
        }
    }
}

/// `out[l]`: link `l` is the child of one of `joints` (model joint indices).
fn links_moved_by<'a>(model: &Model, joints: impl IntoIterator<Item = &'a usize>) -> Vec<bool> {
    let mut out = vec![false; model.links.len()];
    for &j in joints {
        out[model.joints[j].child_link] = true;
    }
    out
}
