//! [`Robot`]: a URDF plus a short TOML profile, validated at load so a `Robot` that exists
//! is known good. Proportions are measured from the URDF at the zero pose, never typed in.

use crate::balance::{BalanceGains, BalanceToml, ImuSpec, ImuToml};
use crate::error::RetargetError;
use crate::mesh::resolve::{LoadOptions, MeshFiles};
use crate::model::Model;
use crate::parts::{Foot, JointSpec, SafeStop};
use crate::proportions::{measure, Chains, Proportions, TipFrom};
use crate::servo::{servo_dynamics, BusKind, ServoModel};
use nalgebra::{Isometry3, Point3, Vector3};
use serde::Deserialize;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Profiles and URDFs shipped in the repo, embedded so the binary works from any cwd.
const SHIPPED: &[(&str, &str, &str)] = &[
    (
        "op3",
        include_str!("../../../robots/op3.toml"),
        include_str!("../../../urdf/op3.urdf"),
    ),
    (
        "sts18",
        include_str!("../../../robots/sts18.toml"),
        include_str!("../../../urdf/sts18.urdf"),
    ),
    (
        "sts22",
        include_str!("../../../robots/sts22.toml"),
        include_str!("../../../urdf/sts22.urdf"),
    ),
];

/// Names of the shipped robot profiles.
pub fn shipped_robots() -> Vec<&'static str> {
    SHIPPED.iter().map(|s| s.0).collect()
}

/// A robot, loaded and validated. Immutable; kinematics are pure.
#[derive(Debug, Clone)]
pub struct Robot {
    /// Profile name.
    pub name: String,
    /// One-line description from the profile (design notes for our own robots).
    pub description: String,
    /// Where the profile came from (`<shipped>/op3.toml` for embedded ones).
    pub profile_path: PathBuf,
    /// Where the URDF came from.
    pub urdf_path: PathBuf,
    /// Bus protocol family.
    pub bus: BusKind,
    /// Bus baud rate.
    pub baud: u32,
    /// Supply voltage (V); servo speeds are taken at this voltage.
    pub supply_voltage_v: f64,
    /// Actuated joints in profile order (the order of trajectory columns).
    pub joints: Vec<JointSpec>,
    /// Stop behaviour.
    pub safe_stop: SafeStop,
    /// Rest pose (rad, profile order), inside the soft limits.
    pub rest_pose: Vec<f64>,
    /// Left and right foot.
    pub feet: [Foot; 2],
    /// Left and right hand links (see [`Robot::hand_tip`] for the point on them).
    pub hands: [String; 2],
    /// Head link, if the robot has one.
    pub head: Option<String>,
    /// Torso (chest) link: the arms and the head hang off it. Usually the URDF root (the
    /// floating base); below it when the robot has a spine (the root is then the pelvis).
    pub torso: String,
    /// Measured at the zero pose.
    pub proportions: Proportions,
    /// The URDF's text (embedded for shipped robots), for whatever needs the file itself.
    pub urdf_text: Arc<str>,
    /// The whole parsed URDF: links (masses, inertias, visual and collision shapes,
    /// capsules), joints and the tree. Every stage reads the robot from here.
    pub model: Model,
    /// The IMU the profile declares; without one the robot keeps both feet planted.
    pub imu: Option<ImuSpec>,
    /// The balance stabilizer's gains: the profile's `[balance]` over derived defaults.
    pub balance: BalanceGains,
    /// How far ahead of the plan the MuJoCo check and the player command the arms and head,
    /// so their executed pose, which lags its command, is on the plan's time and its hits on
    /// the beat: the profile's `command_lead_ms` (measured in MuJoCo), else an estimate from
    /// the servo model (damping / position gain of the slowest servo, a floor). The legs
    /// stay on the plan's time: the stepping plan and the stabilizer's gains were made
    /// against legs that lag, and leading them too (with the stabilizer's feed-forward on
    /// the commanded time) kept every clip up but doubled the stance slip on most (tried,
    /// sim/README.md); see [`Robot::command_lead_s`].
    pub command_lead: CommandLead,
    /// What loaded but not as written (mesh files not found and what stands in for them; a
    /// URDF re-rooted at the pelvis or its root frame turned to the body's axes); the CLI
    /// prints them.
    pub warnings: Vec<String>,
    pub(crate) chains: Chains,
    /// Per model joint: which links hang below it (for the gravity torques, per frame).
    pub(crate) below: Vec<Vec<bool>>,
}

/// The body's chains as profile joint indices, root outwards.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BodyChains {
    /// The URDF root (the floating base; the pelvis, where the legs hang off).
    pub base: String,
    /// The link the arms and the head hang off (the profile's `torso`).
    pub chest: String,
    /// Base → chest; empty when the chest is the base.
    pub spine: Vec<usize>,
    /// Left, right.
    pub legs: [Vec<usize>; 2],
    pub arms: [Vec<usize>; 2],
    /// Chest → head; empty without a head or a neck.
    pub head: Vec<usize>,
}

/// The most a profile may command ahead (ms): a lag longer than this is not a servo's.
const MAX_COMMAND_LEAD_MS: f64 = 500.0;

/// How far ahead of the plan the servos are commanded, and where the figure came from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandLead {
    pub s: f64,
    /// From the profile (measured); else estimated from the servo model.
    pub from_profile: bool,
}

/// The servos' lag as their model predicts it, for a profile that gives none: the slowest
/// servo's low-frequency delay, damping / position gain (a position servo driven by a slow
/// command settles this far behind it). Inertia and the control tick add to it: MuJoCo
/// measures 65 ms on op3 (51 ms from the model) and 60 ms on sts18 (42 ms), so this is a
/// floor; measure with `dancebot check --check mujoco --measure-lag`.
fn estimated_lag_s(joints: &[JointSpec], supply_voltage_v: f64) -> f64 {
    joints
        .iter()
        .map(|j| {
            let d = crate::servo::servo_dynamics(j.servo, supply_voltage_v);
            d.damping / d.kp
        })
        .fold(0.0, f64::max)
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ProfileToml {
    name: String,
    #[serde(default)]
    description: String,
    urdf: String,
    bus: String,
    baud: u32,
    supply_voltage: f64,
    links: LinksToml,
    feet: FeetToml,
    safe_stop: SafeStop,
    #[serde(default)]
    rest_pose: std::collections::BTreeMap<String, f64>,
    joints: Vec<JointToml>,
    imu: Option<ImuToml>,
    #[serde(default)]
    balance: BalanceToml,
    /// How far ahead of the plan the servos are commanded (ms): their lag.
    command_lead_ms: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LinksToml {
    torso: String,
    head: Option<String>,
    left_hand: HandToml,
    right_hand: HandToml,
    left_foot: String,
    right_foot: String,
}

/// A hand: a link name, or a link and the tip's place in its frame (for a URDF whose arm
/// ends in a forearm or a wrist link with no link at the fingertips).
#[derive(Deserialize)]
#[serde(untagged)]
enum HandToml {
    Link(String),
    Tip { link: String, tip: Option<[f64; 3]> },
}

impl HandToml {
    fn link(&self) -> &str {
        match self {
            HandToml::Link(link) | HandToml::Tip { link, .. } => link,
        }
    }

    fn tip(&self) -> Option<[f64; 3]> {
        match self {
            HandToml::Link(_) => None,
            HandToml::Tip { tip, .. } => *tip,
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FeetToml {
    /// Sole centre in the left foot link frame; the right one is given separately.
    left_sole_center: [f64; 3],
    right_sole_center: [f64; 3],
    /// Length, width (m).
    sole_size: [f64; 2],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct JointToml {
    name: String,
    id: u8,
    servo: String,
    #[serde(default = "one")]
    direction: i8,
    #[serde(default)]
    zero_offset: i32,
    limits: [f64; 2],
}

fn one() -> i8 {
    1
}

impl Robot {
    /// Loads a shipped profile by name (`op3`, `sts18`) or a profile file by path (its
    /// `urdf` is resolved relative to the profile's folder).
    pub fn load(name_or_path: &str) -> Result<Robot, RetargetError> {
        Robot::load_with(name_or_path, &LoadOptions::default())
    }

    /// [`Robot::load`], with the URDF's mesh files found as `opts` says (`package://`
    /// URIs in its package paths, then `ROS_PACKAGE_PATH`).
    pub fn load_with(name_or_path: &str, opts: &LoadOptions) -> Result<Robot, RetargetError> {
        if let Some((name, profile, urdf)) = SHIPPED.iter().find(|s| s.0 == name_or_path) {
            let ppath = PathBuf::from(format!("<shipped>/robots/{name}.toml"));
            return Robot::from_strs(profile, &ppath, |rel| {
                // Shipped profiles name "../urdf/<name>.urdf"; show it without the "..".
                let file = Path::new(rel)
                    .file_name()
                    .map(PathBuf::from)
                    .unwrap_or_default();
                Ok((urdf.to_string(), PathBuf::from("<shipped>/urdf").join(file)))
            });
        }
        let path = Path::new(name_or_path);
        if path.is_file() {
            return Robot::from_file_with(path, opts);
        }
        Err(RetargetError::UnknownRobot {
            name: name_or_path.to_string(),
            known: shipped_robots().join(", "),
        })
    }

    /// Loads a profile file and the URDF it names.
    pub fn from_file(path: &Path) -> Result<Robot, RetargetError> {
        Robot::from_file_with(path, &LoadOptions::default())
    }

    /// [`Robot::from_file`] with mesh files found as `opts` says.
    pub fn from_file_with(path: &Path, opts: &LoadOptions) -> Result<Robot, RetargetError> {
        let text = std::fs::read_to_string(path).map_err(|source| RetargetError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let dir = path.parent().unwrap_or(Path::new(".")).to_path_buf();
        let read = |rel: &str| {
            let upath = dir.join(rel);
            let xml = std::fs::read_to_string(&upath).map_err(|source| RetargetError::Io {
                path: upath.clone(),
                source,
            })?;
            Ok((xml, upath))
        };
        Robot::from_strs_with(&text, path, read, |upath| {
            MeshFiles::new(Some(upath.parent().unwrap_or(Path::new("."))), opts)
        })
    }

    /// Builds a robot from profile text and a URDF resolver (given the profile's `urdf`
    /// field, returns the URDF text and its path for messages).
    /// Mesh files are looked for beside the URDF path it returns and in `ROS_PACKAGE_PATH`.
    pub fn from_strs(
        profile: &str,
        profile_path: &Path,
        urdf_for: impl FnOnce(&str) -> Result<(String, PathBuf), RetargetError>,
    ) -> Result<Robot, RetargetError> {
        Robot::from_strs_with(profile, profile_path, urdf_for, |upath| {
            MeshFiles::new(upath.parent(), &LoadOptions::default())
        })
    }

    /// [`Robot::from_strs`] with the mesh files found where `meshes_for` (given the URDF's
    /// path) says.
    pub fn from_strs_with(
        profile: &str,
        profile_path: &Path,
        urdf_for: impl FnOnce(&str) -> Result<(String, PathBuf), RetargetError>,
        meshes_for: impl FnOnce(&Path) -> MeshFiles,
    ) -> Result<Robot, RetargetError> {
        let p: ProfileToml = toml::from_str(profile).map_err(|e| RetargetError::Parse {
            path: profile_path.to_path_buf(),
            problem: e.to_string().trim_end().to_string(),
        })?;
        let perr =
            |field: String, problem: String| RetargetError::field(profile_path, field, problem);
        let bus = bus_of(&p, &perr)?;
        if p.baud == 0 {
            return Err(perr("baud".into(), "must be positive".into()));
        }
        if !(p.supply_voltage.is_finite() && p.supply_voltage > 0.0) {
            return Err(perr(
                "supply_voltage".into(),
                format!("{} is not a positive voltage", p.supply_voltage),
            ));
        }
        if p.joints.is_empty() {
            return Err(perr("joints".into(), "no joints".into()));
        }
        let joints = joint_specs(&p, bus, &perr)?;
        let rest_pose = rest_pose_of(&p, &joints, &perr)?;
        if let SafeStop::RampToRest { ramp_s } = p.safe_stop {
            if !(ramp_s.is_finite() && ramp_s > 0.0) {
                return Err(perr(
                    "safe_stop.ramp_s".into(),
                    format!("{ramp_s} must be a positive duration"),
                ));
            }
        }
        let [a, b] = p.feet.sole_size;
        if !(a > 0.0 && b > 0.0 && a.is_finite() && b.is_finite()) {
            return Err(perr(
                "feet.sole_size".into(),
                format!("[{a}, {b}] must be positive (length, width in m)"),
            ));
        }

        let (xml, urdf_path) = urdf_for(&p.urdf)?;
        let names: Vec<String> = joints.iter().map(|j| j.name.clone()).collect();
        let files = meshes_for(&urdf_path);
        let dof_of = |n: &str| names.iter().position(|m| m == n);
        let mut urdf = Model::parse_urdf(&xml, &urdf_path)?;
        let mut model = Model::from_parsed(&urdf, &urdf_path, &dof_of, &files)?;
        for (i, j) in joints.iter().enumerate() {
            if !model.joints.iter().any(|mj| mj.dof == Some(i)) {
                return Err(perr(
                    format!("joints[{i}] ({}).name", j.name),
                    format!(
                        "unknown joint: not a movable joint in {}",
                        urdf_path.display()
                    ),
                ));
            }
        }
        if let Some(u) = model.unmapped.first() {
            return Err(RetargetError::field(
                &urdf_path,
                format!("joint {u}"),
                "movable joint has no entry in the profile's [[joints]]",
            ));
        }
        // The solver wants the tree rooted where the legs part and the root's axes the
        // body's; a URDF rooted at the chest, or exported with a turned root frame, is
        // re-expressed so (crate::reframe), and says so.
        let mut reframed = Vec::new();
        let feet_names = [p.links.left_foot.as_str(), p.links.right_foot.as_str()];
        if let Some(pelvis) = crate::reframe::pelvis_of(&model, feet_names) {
            if pelvis != model.root {
                let (from, to) = (
                    model.links[model.root].name.clone(),
                    model.links[pelvis].name.clone(),
                );
                let reversed = crate::reframe::reroot(&mut urdf, &to)
                    .map_err(|m| RetargetError::field(&urdf_path, "robot", m))?;
                reframed.push(format!(
                    "rooted at {to:?} (where the legs part) instead of {from:?}: joints {} reversed, their angles unchanged; the trajectory's base pose is {to:?}'s",
                    reversed.join(", ")
                ));
                model = Model::from_parsed(&urdf, &urdf_path, &dof_of, &files)?;
            }
        }
        if let Some(turn) = crate::reframe::body_turn(&model, feet_names, &p.links.torso)
            .map_err(|m| RetargetError::field(&urdf_path, "robot", m))?
        {
            let root = model.links[model.root].name.clone();
            crate::reframe::turn_root(&mut urdf, &root, &turn);
            let (r, pi, y) = turn.inverse().euler_angles();
            reframed.push(format!(
                "the root link {root:?}'s frame is turned from the body's (x forward, y left, z up): used turned back by rpy [{:.4}, {:.4}, {:.4}]; the trajectory's base pose is that frame's",
                r, pi, y
            ));
            model = Model::from_parsed(&urdf, &urdf_path, &dof_of, &files)?;
        }
        let link_field = |field: &str, name: &str| -> Result<usize, RetargetError> {
            model.link(name).ok_or_else(|| {
                perr(
                    format!("links.{field}"),
                    format!("unknown link {name:?} (not in {})", urdf_path.display()),
                )
            })
        };
        let torso = link_field("torso", &p.links.torso)?;
        let lf = link_field("left_foot", &p.links.left_foot)?;
        let rf = link_field("right_foot", &p.links.right_foot)?;
        let lh = link_field("left_hand", p.links.left_hand.link())?;
        let rh = link_field("right_hand", p.links.right_hand.link())?;
        let mut hand_tips = [None; 2];
        for (s, (field, hand)) in [
            ("left_hand", &p.links.left_hand),
            ("right_hand", &p.links.right_hand),
        ]
        .into_iter()
        .enumerate()
        {
            if let Some(tip) = hand.tip() {
                if tip.iter().any(|v| !v.is_finite() || v.abs() > 1.0) {
                    return Err(perr(
                        format!("links.{field}.tip"),
                        format!("{tip:?} is not a point within 1 m of the link (x, y, z in m)"),
                    ));
                }
                hand_tips[s] = Some(Point3::from(tip));
            }
        }
        let head = match &p.links.head {
            Some(h) => Some(link_field("head", h)?),
            None => None,
        };
        let feet = [
            Foot {
                link: p.links.left_foot.clone(),
                sole_center_in_link: Point3::from(p.feet.left_sole_center),
                sole_size_m: (a, b),
            },
            Foot {
                link: p.links.right_foot.clone(),
                sole_center_in_link: Point3::from(p.feet.right_sole_center),
                sole_size_m: (a, b),
            },
        ];
        let chains = Chains::build(&model, torso, [lf, rf], [lh, rh], hand_tips, head, &feet)
            .map_err(|problem| perr("links".into(), problem))?;
        let proportions = measure(&model, &chains);
        let imu = match &p.imu {
            Some(t) => {
                let root_link = model.links[model.root].name.clone();
                let spec = t.spec(&root_link).map_err(|(f, m)| perr(f, m))?;
                link_field("imu.link", &spec.link).map_err(|_| {
                    perr(
                        "imu.link".into(),
                        format!(
                            "unknown link {:?} (not in {})",
                            spec.link,
                            urdf_path.display()
                        ),
                    )
                })?;
                Some(spec)
            }
            None => None,
        };
        let balance = default_gains(&model, &chains, &joints, &rest_pose, p.supply_voltage)
            .with_profile(&p.balance)
            .map_err(|(f, m)| perr(f, m))?;
        let command_lead = match p.command_lead_ms {
            Some(ms) if !(ms.is_finite() && (0.0..=MAX_COMMAND_LEAD_MS).contains(&ms)) => {
                return Err(perr(
                    "command_lead_ms".into(),
                    format!("{ms} must be between 0 and {MAX_COMMAND_LEAD_MS} ms (the servos' lag behind their commands)"),
                ))
            }
            Some(ms) => CommandLead {
                s: ms / 1e3,
                from_profile: true,
            },
            None => CommandLead {
                s: estimated_lag_s(&joints, p.supply_voltage),
                from_profile: false,
            },
        };
        let mut warnings = model.warnings.clone();
        warnings.extend(reframed);
        Ok(Robot {
            name: p.name,
            description: p.description,
            profile_path: profile_path.to_path_buf(),
            urdf_path,
            bus,
            baud: p.baud,
            supply_voltage_v: p.supply_voltage,
            joints,
            safe_stop: p.safe_stop,
            rest_pose,
            feet,
            hands: [
                p.links.left_hand.link().to_string(),
                p.links.right_hand.link().to_string(),
            ],
            head: p.links.head,
            torso: p.links.torso,
            proportions,
            urdf_text: xml.into(),
            below: model
                .joints
                .iter()
                .map(|j| model.subtree(j.child_link))
                .collect(),
            model,
            imu,
            balance,
            command_lead,
            warnings,
            chains,
        })
    }

    /// Builds a robot from a profile's text and its URDF's text alone (no file is read;
    /// the profile's `urdf` field only names the URDF in messages).
    /// A URDF with meshes loads with them missing (see [`Robot::warnings`]).
    pub fn from_texts(profile: &str, urdf: &str) -> Result<Robot, RetargetError> {
        Robot::from_strs_with(
            profile,
            Path::new("<text>/profile.toml"),
            |rel| Ok((urdf.to_string(), Path::new("<text>").join(rel))),
            |_| MeshFiles::None("the robot was built from texts, so no mesh file is read".into()),
        )
    }

    /// Joint names in trajectory column order.
    pub fn joint_names(&self) -> Vec<String> {
        self.joints.iter().map(|j| j.name.clone()).collect()
    }

    /// Index of a joint by name.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Total mass from the URDF inertials (kg).
    pub fn total_mass_kg(&self) -> f64 {
        self.model.total_mass_kg
    }

    /// Profile indices of the spine's joints, pelvis (the URDF root) → chest (the profile's
    /// `torso`); empty when the torso is the root.
    pub fn spine_joints(&self) -> &[usize] {
        &self.chains.spine
    }

    /// Hand `side`'s tip (0 left, 1 right) in its link's frame, and where it comes from.
    pub fn hand_tip(&self, side: usize) -> (Point3<f64>, TipFrom) {
        let arm = &self.chains.arms[side];
        (arm.tip, arm.tip_from)
    }

    /// Which joints (profile indices) make up each chain of the body.
    pub fn body(&self) -> BodyChains {
        let c = &self.chains;
        BodyChains {
            base: self.base_link().to_string(),
            chest: self.model.links[c.chest].name.clone(),
            spine: c.spine.clone(),
            legs: [c.legs[0].dofs.clone(), c.legs[1].dofs.clone()],
            arms: [c.arms[0].dofs.clone(), c.arms[1].dofs.clone()],
            head: c.head.as_ref().map(|(d, _)| d.clone()).unwrap_or_default(),
        }
    }

    /// Whether both legs have an ankle roll. Without one the robot keeps both feet planted,
    /// its hips over its ankles and its base upright in the frontal plane.
    pub fn legs_roll(&self) -> bool {
        self.chains.leg_roll
    }

    /// Whether joint `i` (profile order) is on a leg.
    pub fn is_leg_joint(&self, i: usize) -> bool {
        self.chains.legs.iter().any(|l| l.dofs.contains(&i))
    }

    /// How far ahead of the plan joint `i` is commanded (s): [`Robot::command_lead`] for the
    /// arms and head, 0 for the legs.
    pub fn command_lead_s(&self, i: usize) -> f64 {
        if self.is_leg_joint(i) {
            0.0
        } else {
            self.command_lead.s
        }
    }

    /// Speed limit of joint `i` at the supply voltage (rad/s): the servo's no-load speed,
    /// the lower of the datasheet's and the identified servo model's (the speed at which
    /// its joint damping alone takes the stall torque; [`crate::servo::servo_dynamics`],
    /// the model the MuJoCo check runs). For the XM430 at 12 V: (4.1 − 0.03) N·m /
    /// 1.084 N·m·s/rad = 3.75 rad/s against the datasheet's 4.82. Judged against the
    /// datasheet's, op3's arms were allowed 0.8 × 4.82 = 3.86 rad/s, more than the model's
    /// servo can hold, and MuJoCo saturated its shoulders for over 10 % of three jazz dances.
    pub fn no_load_speed_rad_s(&self, i: usize) -> f64 {
        let servo = &self.joints[i].servo;
        let model = crate::servo::servo_dynamics(servo, self.supply_voltage_v);
        let identified = if model.damping > 0.0 {
            (model.force_limit_nm - model.frictionloss).max(0.0) / model.damping
        } else {
            f64::INFINITY
        };
        servo.speed_at(self.supply_voltage_v).min(identified)
    }

    /// World poses of every link (indexed like `model.links`) for a base pose and joint
    /// angles (profile order).
    pub fn fk(&self, world_from_base: &Isometry3<f64>, q: &[f64]) -> Vec<Isometry3<f64>> {
        self.model.fk(world_from_base, q)
    }

    /// Static gravity torque (N·m, signed about each joint's axis, profile order) for link
    /// poses `poses` (from [`Robot::fk`]) with the feet in `stance` on the floor: a joint
    /// carries what hangs below it or, on a stance leg, the rest of the robot (shared
    /// between both legs in double support).
    pub fn gravity_torques(&self, poses: &[Isometry3<f64>], stance: [bool; 2]) -> Vec<f64> {
        let g = Vector3::new(0.0, 0.0, -9.81);
        let m = &self.model;
        let feet = [0, 1].map(|s| self.chains.feet[s].link);
        let n_stance = stance.iter().filter(|&&s| s).count();
        let mut out = vec![0.0; self.joints.len()];
        for (j, below) in m.joints.iter().zip(&self.below) {
            let (Some(d), Some(axis_local)) = (j.dof, j.axis) else {
                continue;
            };
            let carries_foot = (0..2).any(|s| stance[s] && below[feet[s]]);
            let pose = &poses[j.child_link];
            let origin = pose.translation.vector;
            let axis = pose.rotation * axis_local.into_inner();
            let mut tau = Vector3::zeros();
            for (l, link) in m.links.iter().enumerate() {
                if below[l] != carries_foot {
                    let p = poses[l] * Point3::from(link.inertial.origin.xyz);
                    tau += (p.coords - origin).cross(&(g * link.mass_kg));
                }
            }
            let share = if carries_foot && n_stance == 2 {
                0.5
            } else {
                1.0
            };
            out[d] = axis.dot(&tau) * share;
        }
        out
    }

    /// World poses of links for a base pose and joint angles, by link name.
    pub fn link_pose(
        &self,
        world_from_base: &Isometry3<f64>,
        q: &[f64],
        link: &str,
    ) -> Option<Isometry3<f64>> {
        let i = self.model.link(link)?;
        Some(self.model.fk(world_from_base, q)[i])
    }

    /// Centre of mass in the world for a base pose and joint angles.
    pub fn com(&self, world_from_base: &Isometry3<f64>, q: &[f64]) -> Point3<f64> {
        self.model.com(&self.model.fk(world_from_base, q))
    }

    /// Names of all URDF links.
    pub fn link_names(&self) -> Vec<String> {
        self.model.links.iter().map(|l| l.name.clone()).collect()
    }

    /// The URDF's root link (the floating base the trajectory's base pose refers to).
    pub fn base_link(&self) -> &str {
        &self.model.links[self.model.root].name
    }

    /// Sole rectangle corners of foot `side` (0 left, 1 right) in the world.
    pub fn sole_corners(
        &self,
        poses_world_from_link: &Isometry3<f64>,
        side: usize,
    ) -> [Point3<f64>; 4] {
        self.chains.feet[side].corners(poses_world_from_link)
    }
}

/// Builds a profile field error: (field, problem).
type FieldErr<'a> = dyn Fn(String, String) -> RetargetError + 'a;

/// The profile's bus protocol.
fn bus_of(p: &ProfileToml, perr: &FieldErr) -> Result<BusKind, RetargetError> {
    let bus = match p.bus.as_str() {
        "dynamixel2" => BusKind::Dynamixel2,
        "feetech-sts" => BusKind::FeetechSts,
        "feetech-scs" => BusKind::FeetechScs,
        "dynamixel1" => BusKind::Dynamixel1,
        other => {
            return Err(perr(
                "bus".into(),
                format!("unknown bus {other:?} (dynamixel2, dynamixel1, feetech-sts, feetech-scs)"),
            ))
        }
    };
    Ok(bus)
}

/// The profile's joints, each checked against its servo and the supply.
fn joint_specs(
    p: &ProfileToml,
    bus: BusKind,
    perr: &FieldErr,
) -> Result<Vec<JointSpec>, RetargetError> {
    let mut joints = Vec::with_capacity(p.joints.len());
    for (i, j) in p.joints.iter().enumerate() {
        let f = |k: &str| format!("joints[{i}] ({}).{k}", j.name);
        if p.joints[..i].iter().any(|o| o.name == j.name) {
            return Err(perr(f("name"), "joint listed twice".into()));
        }
        if let Some(o) = p.joints[..i].iter().find(|o| o.id == j.id) {
            return Err(perr(
                f("id"),
                format!("servo id {} already used by {}", j.id, o.name),
            ));
        }
        let Some(servo) = ServoModel::find(&j.servo) else {
            return Err(perr(
                f("servo"),
                format!(
                    "unknown servo model {:?} (known: {})",
                    j.servo,
                    ServoModel::known_names()
                ),
            ));
        };
        if servo.bus != bus {
            return Err(perr(
                f("servo"),
                format!(
                    "{} speaks {}, but the bus is {}",
                    servo.name,
                    servo.bus.as_str(),
                    bus.as_str()
                ),
            ));
        }
        let (lo, hi) = (servo.voltage_range_v.0, servo.voltage_range_v.1);
        if p.supply_voltage < lo || p.supply_voltage > hi {
            return Err(perr(
                "supply_voltage".into(),
                format!(
                    "{} V is outside {}'s range {lo}–{hi} V (joint {})",
                    p.supply_voltage, servo.name, j.name
                ),
            ));
        }
        if j.direction != 1 && j.direction != -1 {
            return Err(perr(
                f("direction"),
                format!("{} must be +1 or -1", j.direction),
            ));
        }
        let [l, u] = j.limits;
        if !(l.is_finite() && u.is_finite()) || l >= u {
            return Err(perr(
                f("limits"),
                format!("[{l}, {u}] is not an increasing range (lower < upper, radians)"),
            ));
        }
        let spec = JointSpec {
            name: j.name.clone(),
            motor_id: j.id,
            servo,
            direction: j.direction,
            zero_offset_ticks: j.zero_offset,
            limits_rad: (l, u),
        };
        let (t0, t1) = (spec.rad_to_ticks(l), spec.rad_to_ticks(u));
        let (pmin, pmax) = servo.position_range;
        if t0.min(t1) < pmin || t0.max(t1) > pmax {
            return Err(perr(
                f("limits"),
                format!(
                    "limits map to ticks {}..{}, outside {}'s range {pmin}..{pmax}",
                    t0.min(t1),
                    t0.max(t1),
                    servo.name
                ),
            ));
        }
        joints.push(spec);
    }
    Ok(joints)
}

/// The rest pose in profile order: listed joints inside their limits, unlisted ones at 0.
fn rest_pose_of(
    p: &ProfileToml,
    joints: &[JointSpec],
    perr: &FieldErr,
) -> Result<Vec<f64>, RetargetError> {
    let mut rest_pose = vec![0.0; joints.len()];
    for (name, v) in &p.rest_pose {
        let Some(i) = joints.iter().position(|j| &j.name == name) else {
            return Err(perr(format!("rest_pose.{name}"), "unknown joint".into()));
        };
        let (l, u) = joints[i].limits_rad;
        if !(v.is_finite() && *v >= l && *v <= u) {
            return Err(perr(
                format!("rest_pose.{name}"),
                format!("{v} is outside the soft limits [{l}, {u}]"),
            ));
        }
        rest_pose[i] = *v;
    }
    for (i, j) in joints.iter().enumerate() {
        let (l, u) = j.limits_rad;
        if !p.rest_pose.contains_key(&j.name) && (0.0 < l || 0.0 > u) {
            return Err(perr(
                format!("rest_pose.{}", j.name),
                "missing, and 0 is outside the soft limits".into(),
            ));
        }
        let _ = i;
    }
    Ok(rest_pose)
}

/// Default stabilizer gains from the robot's mass, its COM height over the soles at the
/// rest pose and its ankle servo's stiffness.
fn default_gains(
    model: &Model,
    chains: &Chains,
    joints: &[JointSpec],
    rest_pose: &[f64],
    supply_voltage_v: f64,
) -> BalanceGains {
    let poses = model.fk(&Isometry3::identity(), rest_pose);
    let com = model.com(&poses);
    let sole_z = (0..2)
        .map(|s| {
            (poses[chains.legs[s].end_link] * chains.feet[s].link_from_sole)
                .translation
                .z
        })
        .sum::<f64>()
        / 2.0;
    let ankle = chains.legs[0].dofs.last().copied().unwrap_or(0);
    let dynamics = servo_dynamics(joints[ankle].servo, supply_voltage_v);
    BalanceGains::derive(
        model.total_mass_kg,
        com.z - sole_z,
        dynamics.kp,
        dynamics.damping,
    )
}
