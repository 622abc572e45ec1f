//! The robot as the page draws it: every link's URDF visual shapes in its link frame and
//! the joint tree that places the link frames, straight from [`Robot::model`] (the parsed
//! URDF every stage reads), so the page's link frames are the retargeter's.

use dancebot_retarget::model::{Geometry, JointKind, Shape};
use dancebot_retarget::Robot;
use serde::Serialize;

/// One visual shape: `kind` box (`size` full x, y, z), cylinder (radius, length along z),
/// capsule (radius, length of the straight part along z), sphere (radius) or mesh
/// (`vertices` x, y, z flattened, scale applied; `triangles` three indices each); placed in
/// its link frame by `xyz` (m) and `quat` (x, y, z, w: three.js order).
#[derive(Debug, Clone, Serialize)]
pub struct VisualShape {
    pub kind: &'static str,
    pub size: Vec<f64>,
    pub xyz: [f64; 3],
    pub quat: [f64; 4],
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub vertices: Vec<f32>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub triangles: Vec<u32>,
}

/// The most triangles of one mesh visual the page draws, and of all of them together: a
/// CAD part can have a million, which would make the page tens of megabytes. Larger ones
/// are listed in `meshes_skipped` with the reason.
const MAX_MESH_TRIANGLES: usize = 20_000;
const MAX_PAGE_TRIANGLES: usize = 200_000;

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
    /// Mesh visuals the page does not draw (file not found, or too many triangles): named,
    /// with the reason, so the page says so.
    pub meshes_skipped: Vec<String>,
}

/// A visual as the page draws it, or why it is not drawn. `budget`: triangles the page may
/// still take.
fn shape(s: &Shape, budget: &mut usize) -> Result<VisualShape, String> {
    let (mut vertices, mut triangles) = (Vec::new(), Vec::new());
    let (kind, size) = match &s.geometry {
        Geometry::Box { size } => ("box", size.to_vec()),
        Geometry::Cylinder { radius, length } => ("cylinder", vec![*radius, *length]),
        Geometry::Capsule { radius, length } => ("capsule", vec![*radius, *length]),
        Geometry::Sphere { radius } => ("sphere", vec![*radius]),
        Geometry::Mesh { mesh: None, .. } => return Err("not found".into()),
        Geometry::Mesh {
            mesh: Some(mesh), ..
        } => {
            let n = mesh.triangles.len();
            if n > MAX_MESH_TRIANGLES || n > *budget {
                return Err(format!(
                    "{n} triangles, more than the page draws ({MAX_MESH_TRIANGLES} a mesh, {MAX_PAGE_TRIANGLES} in all)"
                ));
            }
            *budget -= n;
            // f32: what three.js draws with.
            vertices = mesh.vertices.iter().flatten().map(|&c| c as f32).collect();
            triangles = mesh.triangles.iter().flatten().copied().collect();
            ("mesh", Vec::new())
        }
    };
    let q = s.origin.rotation();
    Ok(VisualShape {
        kind,
        size,
        xyz: s.origin.xyz,
        quat: [q.i, q.j, q.k, q.w],
        vertices,
        triangles,
    })
}

pub fn page_robot(robot: &Robot) -> PageRobot {
    let m = &robot.model;
    let mut meshes_skipped = Vec::new();
    let mut budget = MAX_PAGE_TRIANGLES;
    let links = m
        .links
        .iter()
        .map(|l| {
            let mut visuals = Vec::new();
            for v in &l.visuals {
                match shape(v, &mut budget) {
                    Ok(s) => visuals.push(s),
                    Err(why) => {
                        let file = match &v.geometry {
                            Geometry::Mesh { filename, .. } => filename.as_str(),
                            _ => "?",
                        };
                        meshes_skipped.push(format!("{}: {file} ({why})", l.name));
                    }
                }
            }
            PageLink {
                name: l.name.clone(),
                visuals,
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
