//! MJCF generated from a robot's URDF and profile, placed in the scene from `sim/scene.xml`.
//!
//! Bodies and joints keep their URDF names; each profile joint gets a position actuator
//! named after it with gains, force range, damping, armature and friction loss matched to
//! its servo. Feet get a thin box on the profile's sole rectangle, with sites at its centre
//! and corners so slip can be measured. Mesh collisions (CAD-exported URDFs) become mesh
//! geoms whose vertices are written inline in `<asset>`, so no file path reaches MuJoCo (and
//! a COLLADA mesh works like an STL): MuJoCo collides their convex hulls.

use std::fmt::Write as _;

use dancebot_retarget::mesh::fit::{hull_points, obb};
use dancebot_retarget::mesh::MeshData;
use dancebot_retarget::model::{Geometry, JointKind, Link, Model, Origin};
use dancebot_retarget::{servo_dynamics, Robot, ServoDynamics};
use nalgebra::{Isometry3, Point3, UnitQuaternion};

use crate::SimError;

/// The scene the robot is put in (floor, light, cameras); loadable on its own.
pub const SCENE_XML: &str = include_str!("../../../sim/scene.xml");

/// Simulation settings baked into the model.
#[derive(Debug, Clone, PartialEq)]
pub struct MjcfOptions {
    /// Physics time step (s).
    pub timestep_s: f64,
    /// Thickness of the sole boxes (m).
    pub sole_thickness_m: f64,
    /// Time constant of the soles' floor contact (MuJoCo `solref`, s); never below two time
    /// steps, the stiffest MuJoCo integrates stably. MuJoCo's default, 0.02 s, is a soft mat:
    /// under a dance's moving centre of pressure the feet creep on it about 1 mm a minute at
    /// 5 % of the friction they could use (and as much at μ = 0.5 as at 2), which hard soles
    /// on a hard floor do not. 0.004 s halves that creep (sim/README.md, "Long dances").
    pub sole_timeconst_s: f64,
    /// Links this many joints apart or closer never collide with each other (1 = parent and
    /// child only, MuJoCo's own rule; 2 also skips the tiny links of a hip or ankle cluster).
    pub adjacent_links: usize,
    /// Model mismatch for robustness runs: every link's mass and inertia times this.
    pub mass_scale: f64,
    /// Every servo's position gain times this (the servos' P gain off its identified value).
    pub servo_gain_scale: f64,
    /// Sliding friction of the floor and the soles (MuJoCo takes the larger of the two).
    pub floor_friction: f64,
}

impl Default for MjcfOptions {
    fn default() -> Self {
        MjcfOptions {
            timestep_s: 0.002,
            sole_thickness_m: 0.004,
            sole_timeconst_s: 0.004,
            adjacent_links: 2,
            mass_scale: 1.0,
            servo_gain_scale: 1.0,
            floor_friction: 1.0,
        }
    }
}

/// A generated model and the names the simulation reads back.
#[derive(Debug, Clone)]
pub struct RobotMjcf {
    pub xml: String,
    /// Root body (the URDF root link) and its free joint.
    pub root_body: String,
    pub free_joint: String,
    /// Actuators in profile joint order (named after the joints).
    pub actuators: Vec<String>,
    /// Per foot (left, right): sole centre site and 4 corner sites.
    pub sole_sites: [[String; 5]; 2],
    /// Robot geoms with the body each belongs to (for telling self-contacts apart).
    pub geoms: Vec<(String, String)>,
    pub dynamics: Vec<ServoDynamics>,
    /// Profile joint index of each hinge in model order: hinge k sits at qpos[7 + k].
    pub hinge_order: Vec<usize>,
    pub timestep_s: f64,
}

/// Shortest text that reads back as the same f64 (small inertias need every digit).
fn f(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else {
        format!("{v}")
    }
}

fn v3(v: [f64; 3]) -> String {
    format!("{} {} {}", f(v[0]), f(v[1]), f(v[2]))
}

fn quat(q: &UnitQuaternion<f64>) -> String {
    format!("{} {} {} {}", f(q.w), f(q.i), f(q.j), f(q.k))
}

fn pose_attrs(p: &Origin) -> String {
    format!(r#"pos="{}" quat="{}""#, v3(p.xyz), quat(&p.rotation()))
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('"', "&quot;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// Build the MJCF for `robot`.
pub fn robot_mjcf(robot: &Robot, opts: &MjcfOptions) -> Result<RobotMjcf, SimError> {
    let model = &robot.model;
    let root = robot.base_link().to_string();
    let foot_side = |link: &str| robot.feet.iter().position(|ft| ft.link == link);
    let dynamics: Vec<ServoDynamics> = robot
        .joints
        .iter()
        .map(|j| {
            let mut dy = servo_dynamics(j.servo, robot.supply_voltage_v);
            dy.kp *= opts.servo_gain_scale;
            dy
        })
        .collect();

    // Parent link of every link, for the adjacency rule.
    let parent_of = |link: &str| {
        let l = model.link(link)?;
        let j = model.links[l].parent_joint?;
        Some(model.links[model.joints[j].parent_link].name.clone())
    };
    let ancestors = |link: &str| {
        let mut out = vec![link.to_string()];
        let mut cur = link.to_string();
        while let Some(p) = parent_of(&cur) {
            out.push(p.clone());
            cur = p;
        }
        out
    };

    let mut body = String::new();
    let mut geoms = Vec::new();
    let mut sole_sites: [[String; 5]; 2] = Default::default();
    let free_joint = format!("{root}_free");

    let mut hinge_order = Vec::new();
    let mut assets = String::new();
    {
        let mut ctx = Ctx {
            out: &mut body,
            model,
            robot,
            opts,
            dynamics: &dynamics,
            geoms: &mut geoms,
            sole_sites: &mut sole_sites,
            foot_side: &foot_side,
            hinges: &mut hinge_order,
            assets: &mut assets,
            what: robot.urdf_path.display().to_string(),
        };
        let free = format!(r#"<freejoint name="{}"/>"#, esc(&free_joint));
        let cam = r#"pos="0 0 0""#;
        write_link(&mut ctx, &root, 0, cam, &free)?;
    }
    // A camera that follows the robot's centre of mass, for previews.
    let track = format!(
        r#"    <camera name="track" mode="targetbodycom" target="{}" pos="0.9 -0.9 0.55"/>"#,
        esc(&root)
    );

    // Exclusions: link pairs within `adjacent_links` joints of each other.
    let links: Vec<String> = geoms
        .iter()
        .map(|(_, b)| b.clone())
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .collect();
    let mut excludes = String::new();
    for (i, a) in links.iter().enumerate() {
        let aa = ancestors(a);
        for b in &links[i + 1..] {
            let bb = ancestors(b);
            let common = aa.iter().find(|x| bb.contains(x));
            let dist = match common {
                Some(c) => {
                    aa.iter().position(|x| x == c).unwrap_or(0)
                        + bb.iter().position(|x| x == c).unwrap_or(0)
                }
                None => usize::MAX,
            };
            if dist <= opts.adjacent_links {
                let _ = writeln!(
                    excludes,
                    r#"    <exclude body1="{}" body2="{}"/>"#,
                    esc(a),
                    esc(b)
                );
            }
        }
    }

    let mut actuators = String::new();
    for (j, dy) in robot.joints.iter().zip(&dynamics) {
        let (lo, hi) = j.limits_rad;
        let _ = writeln!(
            actuators,
            r#"    <position name="{}" joint="{}" kp="{}" ctrlrange="{} {}" forcerange="{} {}"/>"#,
            esc(&j.name),
            esc(&j.name),
            f(dy.kp),
            f(lo),
            f(hi),
            f(-dy.force_limit_nm),
            f(dy.force_limit_nm)
        );
    }

    let assets = if assets.is_empty() {
        String::new()
    } else {
        format!("  <asset>\n{assets}  </asset>\n")
    };
    let robot_xml = format!(
        "{assets}  <default>\n    <default class=\"link\"><geom contype=\"1\" conaffinity=\"1\" condim=\"3\" friction=\"0.8 0.02 0.001\" rgba=\"0.55 0.6 0.7 1\"/></default>\n    <default class=\"sole\"><geom contype=\"1\" conaffinity=\"1\" condim=\"3\" friction=\"{} 0.02 0.001\" solref=\"{} 1\" rgba=\"0.2 0.2 0.25 1\"/></default>\n  </default>\n  <worldbody>\n{track}\n{body}  </worldbody>\n  <contact>\n{excludes}  </contact>\n  <actuator>\n{actuators}  </actuator>\n",
        sole_friction(opts.floor_friction),
        f(opts.sole_timeconst_s.max(2.0 * opts.timestep_s))
    );
    let header = format!(
        "  <compiler angle=\"radian\" inertiafromgeom=\"false\" boundmass=\"0.001\" boundinertia=\"1e-7\"/>\n  <option timestep=\"{}\" integrator=\"implicitfast\"/>\n",
        f(opts.timestep_s)
    );
    let mut xml = splice_scene(SCENE_XML, &robot.name, &header, &robot_xml)?;
    if opts.floor_friction != 1.0 {
        // MuJoCo uses the larger friction of the two geoms in contact: lower both.
        let floor = r#"material="grid" friction="1.0 0.02 0.001""#;
        if !xml.contains(floor) {
            return Err(SimError::Model {
                what: "sim/scene.xml".into(),
                problem: "the floor geom's friction is not the expected \"1.0 0.02 0.001\"".into(),
            });
        }
        xml = xml.replace(
            floor,
            &format!(
                r#"material="grid" friction="{} 0.02 0.001""#,
                f(opts.floor_friction)
            ),
        );
    }
    for (s, sites) in sole_sites.iter().enumerate() {
        if sites[0].is_empty() {
            return Err(SimError::Model {
                what: robot.urdf_path.display().to_string(),
                problem: format!("foot link {:?} is not in the URDF tree", robot.feet[s].link),
            });
        }
    }
    Ok(RobotMjcf {
        xml,
        root_body: root,
        free_joint,
        actuators: robot.joint_names(),
        sole_sites,
        geoms,
        dynamics,
        hinge_order,
        timestep_s: opts.timestep_s,
    })
}

/// What the body writer carries down the link tree.
struct Ctx<'a> {
    out: &'a mut String,
    model: &'a Model,
    robot: &'a Robot,
    opts: &'a MjcfOptions,
    dynamics: &'a [ServoDynamics],
    geoms: &'a mut Vec<(String, String)>,
    sole_sites: &'a mut [[String; 5]; 2],
    foot_side: &'a dyn Fn(&str) -> Option<usize>,
    hinges: &'a mut Vec<usize>,
    /// `<mesh>` assets of the mesh collisions.
    assets: &'a mut String,
    what: String,
}

fn write_link(
    ctx: &mut Ctx,
    link_name: &str,
    depth: usize,
    body_attrs: &str,
    joint_xml: &str,
) -> Result<(), SimError> {
    let ind = "  ".repeat(depth + 2);
    let _ = writeln!(
        ctx.out,
        r#"{ind}<body name="{}" {body_attrs}>"#,
        esc(link_name)
    );
    if !joint_xml.is_empty() {
        let _ = writeln!(ctx.out, "{ind}  {joint_xml}");
    }
    let model = ctx.model;
    let li = model.link(link_name).ok_or_else(|| SimError::Model {
        what: ctx.what.clone(),
        problem: format!("link {link_name:?} is not defined"),
    })?;
    let link = &model.links[li];
    write_inertial(ctx, link, &ind);
    match (ctx.foot_side)(link_name) {
        Some(s) => write_sole(ctx, link_name, s, &ind),
        None => write_collisions(ctx, link, link_name, &ind),
    }
    write_children(ctx, li, depth)?;
    let _ = writeln!(ctx.out, "{ind}</body>");
    Ok(())
}

/// The link's `<inertial>` (nothing for a massless link).
/// The sole's friction text: "1.0" as always written at the default, else the value.
fn sole_friction(mu: f64) -> String {
    if mu == 1.0 {
        "1.0".into()
    } else {
        f(mu)
    }
}

fn write_inertial(ctx: &mut Ctx, link: &Link, ind: &str) {
    let scale = ctx.opts.mass_scale;
    let m = link.inertial.mass_kg * scale;
    if m > 0.0 {
        // MJCF takes fullinertia only without an orientation: rotate the tensor into
        // the body frame (R I Rᵀ).
        let o = &link.inertial.origin;
        let r = o.rotation().to_rotation_matrix();
        let b = r.matrix() * link.inertial.inertia * r.matrix().transpose() * scale;
        let _ = writeln!(
            ctx.out,
            r#"{ind}  <inertial pos="{}" mass="{}" fullinertia="{} {} {} {} {} {}"/>"#,
            v3(o.xyz),
            f(m),
            f(b[(0, 0)]),
            f(b[(1, 1)]),
            f(b[(2, 2)]),
            f(b[(0, 1)]),
            f(b[(0, 2)]),
            f(b[(1, 2)])
        );
    }
}

/// A foot: the sole box (it replaces the foot's own collision shapes so floor contact
/// happens exactly on the profile's sole rectangle) and sites at its centre and corners.
fn write_sole(ctx: &mut Ctx, link_name: &str, s: usize, ind: &str) {
    let c = ctx.robot.sole_corners(&Isometry3::identity(), s);
    let center = Point3::from((c[0].coords + c[1].coords + c[2].coords + c[3].coords) / 4.0);
    let ex = (c[0] - c[3]).normalize();
    let ey = (c[0] - c[1]).normalize();
    let mut ez = ex.cross(&ey).normalize();
    // The box grows from the sole towards the foot link, never below the sole.
    if ez.dot(&(Point3::origin() - center)) < 0.0 {
        ez = -ez;
    }
    let ey = ez.cross(&ex);
    let (hl, hw) = ((c[0] - c[3]).norm() / 2.0, (c[0] - c[1]).norm() / 2.0);
    let h = ctx.opts.sole_thickness_m / 2.0;
    let box_c = center + ez * h;
    let name = format!("{link_name}_sole");
    let _ = writeln!(
        ctx.out,
        r#"{ind}  <geom name="{}" type="box" size="{} {} {}" pos="{}" xyaxes="{} {}" class="sole"/>"#,
        esc(&name),
        f(hl),
        f(hw),
        f(h),
        v3([box_c.x, box_c.y, box_c.z]),
        v3([ex.x, ex.y, ex.z]),
        v3([ey.x, ey.y, ey.z])
    );
    ctx.geoms.push((name, link_name.to_string()));
    let mut names: [String; 5] = Default::default();
    let pts = [center, c[0], c[1], c[2], c[3]];
    for (k, p) in pts.iter().enumerate() {
        let n = if k == 0 {
            format!("{link_name}_sole_c")
        } else {
            format!("{link_name}_sole_{}", k - 1)
        };
        let _ = writeln!(
            ctx.out,
            r#"{ind}  <site name="{}" pos="{}" size="0.003"/>"#,
            esc(&n),
            v3([p.x, p.y, p.z])
        );
        names[k] = n;
    }
    ctx.sole_sites[s] = names;
}

/// A mesh with more vertices than this goes to MuJoCo as the farthest vertex along each of
/// [`HULL_DIRECTIONS`] directions: MuJoCo only uses the convex hull, and a CAD part's
/// 100 000 vertices would make the model text megabytes long and slow to compile.
const MAX_MESH_VERTICES: usize = 2000;
const HULL_DIRECTIONS: usize = 1024;

/// A mesh thinner than this (m) is a sheet MuJoCo cannot take the hull of (qhull needs a
/// volume); it goes as its bounding box, this thick.
const MIN_MESH_THICKNESS_M: f64 = 1e-4;

/// A mesh collision as MuJoCo takes it: a `<mesh>` asset of its (hull) vertices, or the
/// box around a flat one. Returns the geom's shape attributes and, for the box, its pose in
/// the shape frame.
fn mesh_shape(ctx: &mut Ctx, name: &str, mesh: &MeshData) -> (String, Option<Isometry3<f64>>) {
    let (frame, size) = obb(&mesh.vertices);
    if size.iter().any(|&s| s < MIN_MESH_THICKNESS_M) {
        let half = size.map(|s| s.max(MIN_MESH_THICKNESS_M) / 2.0);
        return (format!(r#"type="box" size="{}""#, v3(half)), Some(frame));
    }
    let pts = if mesh.vertices.len() > MAX_MESH_VERTICES {
        hull_points(&mesh.vertices, HULL_DIRECTIONS)
    } else {
        mesh.vertices.clone()
    };
    let mut vertex = String::with_capacity(pts.len() * 30);
    for (i, p) in pts.iter().enumerate() {
        if i > 0 {
            vertex.push(' ');
        }
        // f32 digits: a mesh file's own precision (STL stores f32), micrometres at 1 m.
        let _ = write!(vertex, "{} {} {}", p[0] as f32, p[1] as f32, p[2] as f32);
    }
    let asset = format!("{name}_mesh");
    let _ = writeln!(
        ctx.assets,
        r#"    <mesh name="{}" vertex="{vertex}"/>"#,
        esc(&asset)
    );
    (format!(r#"type="mesh" mesh="{}""#, esc(&asset)), None)
}

/// The link's collision shapes; a mesh not found was replaced at load by its inertial box.
fn write_collisions(ctx: &mut Ctx, link: &Link, link_name: &str, ind: &str) {
    for (k, col) in link.collisions.iter().enumerate() {
        let name = format!("{link_name}_col{k}");
        let mut origin = col.origin;
        let shape = match &col.geometry {
            Geometry::Box { size } => {
                format!(
                    r#"type="box" size="{} {} {}""#,
                    f(size[0] / 2.0),
                    f(size[1] / 2.0),
                    f(size[2] / 2.0)
                )
            }
            Geometry::Cylinder { radius, length } => {
                format!(
                    r#"type="cylinder" size="{} {}""#,
                    f(*radius),
                    f(length / 2.0)
                )
            }
            Geometry::Capsule { radius, length } => {
                format!(
                    r#"type="capsule" size="{} {}""#,
                    f(*radius),
                    f(length / 2.0)
                )
            }
            Geometry::Sphere { radius } => {
                format!(r#"type="sphere" size="{}""#, f(*radius))
            }
            Geometry::Mesh {
                mesh: Some(mesh), ..
            } => {
                let (shape, box_frame) = mesh_shape(ctx, &name, mesh);
                if let Some(b) = box_frame {
                    let w = col.origin.iso() * b;
                    let t = w.translation.vector;
                    let (roll, pitch, yaw) = w.rotation.euler_angles();
                    origin = Origin {
                        xyz: [t.x, t.y, t.z],
                        rpy: [roll, pitch, yaw],
                    };
                }
                shape
            }
            // Not found: the model put the inertial box among the collisions instead.
            Geometry::Mesh { mesh: None, .. } => continue,
        };
        let _ = writeln!(
            ctx.out,
            r#"{ind}  <geom name="{}" {shape} {} class="link"/>"#,
            esc(&name),
            pose_attrs(&origin)
        );
        ctx.geoms.push((name, link_name.to_string()));
    }
}

/// The child bodies, with their hinges, in URDF order.
fn write_children(ctx: &mut Ctx, li: usize, depth: usize) -> Result<(), SimError> {
    let model = ctx.model;
    for ji in model.child_joints(li) {
        let j = &model.joints[ji];
        let attrs = pose_attrs(&j.origin);
        let jx = match (j.kind, j.axis) {
            (JointKind::Revolute | JointKind::Continuous, Some(axis)) => {
                let Some(d) = ctx.robot.joint_index(&j.name) else {
                    return Err(SimError::Model {
                        what: ctx.what.clone(),
                        problem: format!("movable joint {:?} is not in the profile", j.name),
                    });
                };
                ctx.hinges.push(d);
                let dy = ctx.dynamics[d];
                let (lo, hi) = ctx.robot.joints[d].limits_rad;
                let a = axis.into_inner();
                format!(
                    r#"<joint name="{}" type="hinge" axis="{}" range="{} {}" damping="{}" armature="{}" frictionloss="{}"/>"#,
                    esc(&j.name),
                    v3([a.x, a.y, a.z]),
                    f(lo),
                    f(hi),
                    f(dy.damping),
                    f(dy.armature),
                    f(dy.frictionloss)
                )
            }
            _ => String::new(),
        };
        let child = &model.links[j.child_link].name;
        write_link(ctx, child, depth + 1, &attrs, &jx)?;
    }
    Ok(())
}

/// Put the robot into the scene: settings after `<mujoco ...>`, robot sections before
/// `</mujoco>` (MuJoCo merges repeated `<worldbody>` sections).
fn splice_scene(scene: &str, model: &str, header: &str, robot: &str) -> Result<String, SimError> {
    let bad = |p: &str| SimError::Model {
        what: "sim/scene.xml".into(),
        problem: p.into(),
    };
    let open = scene
        .find("<mujoco")
        .ok_or_else(|| bad("no <mujoco> element"))?;
    let open_end = open
        + scene[open..]
            .find('>')
            .ok_or_else(|| bad("unterminated <mujoco>"))?
        + 1;
    let close = scene
        .rfind("</mujoco>")
        .ok_or_else(|| bad("no </mujoco>"))?;
    Ok(format!(
        "<mujoco model=\"{}\">\n{header}{}{robot}</mujoco>\n",
        esc(model),
        &scene[open_end..close]
    ))
}
