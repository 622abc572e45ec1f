//! The robot as the page draws it: every link's URDF visual shapes in its link frame and
//! the joint tree that places the link frames, straight from [`Robot::model`] (the parsed
//! URDF every stage reads), so the page's link frames are the retargeter's.

use dancebot_retarget::model::{Geometry, JointKind, Shape};
use dancebot_retarget::Robot;
use serde::Serialize;

/// One visual shape: `kind` box (`size` full x, y, z), cylinder (radius, length along z),
/// capsule (radius, length of the straight part along z) or sphere (radius); placed in its
/// link frame by `xyz` (m) and `quat` (x, y, z, w: three.js order).
#[derive(Debug, Clone, Serialize)]
pub struct VisualShape {
    pub kind: &'static str,
    pub size: Vec<f64>,
    pub xyz: [f64; 3],
    pub quat: [f64; 4],
}

#[derive(Debug, Clone, Serialize)]
pub struct PageLink {
    pub name: String,
    pub visuals: Vec<VisualShape>,
}

/// A joint: the child link's frame is the parent's · origin · rotation about `axis` by the
/// angle in trajectory column `dof` (fixed joints have no `dof`).
#[derive(Debug, Clone, Serialize)]
pub struct PageJoint {
    pub name: String,
    pub parent: usize,
    pub child: usize,
    pub xyz: [f64; 3],
    pub quat: [f64; 4],
    pub axis: [f64; 3],
    pub dof: Option<usize>,
}

#[derive(Debug, Clone, Serialize)]
pub struct PageRobot {
    pub name: String,
    pub root: usize,
    pub links: Vec<PageLink>,
    /// Parent before child (the model's order), so the page can build the tree in one pass.
    pub joints: Vec<PageJoint>,
    pub joint_names: Vec<String>,
    pub height_m: f64,
    /// Mesh visuals the page cannot draw (it has no mesh files): named so the page says so.
    pub meshes_skipped: Vec<String>,
}

fn shape(s: &Shape) -> Option<VisualShape> {
    let (kind, size) = match &s.geometry {
        Geometry::Box { size } => ("box", size.to_vec()),
        Geometry::Cylinder { radius, length } => ("cylinder", vec![*radius, *length]),
        Geometry::Capsule { radius, length } => ("capsule", vec![*radius, *length]),
        Geometry::Sphere { radius } => ("sphere", vec![*radius]),
        Geometry::Mesh { .. } => return None,
    };
    let q = s.origin.rotation();
    Some(VisualShape {
        kind,
        size,
        xyz: s.origin.xyz,
        quat: [q.i, q.j, q.k, q.w],
    })
}

pub fn page_robot(robot: &Robot) -> PageRobot {
    let m = &robot.model;
    let mut meshes_skipped = Vec::new();
    let links = m
        .links
        .iter()
        .map(|l| {
            for v in &l.visuals {
                if let Geometry::Mesh { filename, .. } = &v.geometry {
                    meshes_skipped.push(format!("{}: {filename}", l.name));
                }
            }
            PageLink {
                name: l.name.clone(),
                visuals: l.visuals.iter().filter_map(shape).collect(),
            }
        })
        .collect();
    let joints = m
        .joints
        .iter()
        .map(|j| {
            let t = j.parent_from_joint.translation.vector;
            let q = j.parent_from_joint.rotation;
            let axis = match (j.kind, j.axis) {
                (JointKind::Fixed, _) | (_, None) => [0.0, 0.0, 1.0],
                (_, Some(a)) => [a.x, a.y, a.z],
            };
            PageJoint {
                name: j.name.clone(),
                parent: j.parent_link,
                child: j.child_link,
                xyz: [t.x, t.y, t.z],
                quat: [q.i, q.j, q.k, q.w],
                axis,
                dof: if j.kind == JointKind::Fixed {
                    None
                } else {
                    j.dof
                },
            }
        })
        .collect();
    PageRobot {
        name: robot.name.clone(),
        root: m.root,
        links,
        joints,
        joint_names: robot.joint_names(),
        height_m: robot.proportions.height_m,
        meshes_skipped,
    }
}
