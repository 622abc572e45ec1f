//! Damped-least-squares inverse kinematics on one limb chain, in the torso frame, with the
//! joint limits enforced on every step (projected DLS). Allocation-free: a chain has at
//! most [`MAX_DOF`] movable joints and at most 6 residual rows.

use crate::model::Model;
use nalgebra::{Isometry3, Matrix6, Point3, SMatrix, UnitQuaternion, Vector3, Vector6};

pub(crate) const MAX_DOF: usize = 8;

/// The most joints (fixed ones included) on a chain's path from the URDF root: a 5-joint
/// spine, a 7-joint arm and the fixed joints a CAD export puts between them.
pub(crate) const MAX_PATH: usize = 24;

/// A chain's joints from the URDF root outwards (all of them, fixed ones included).
#[derive(Debug, Clone)]
pub(crate) struct ChainPath {
    /// Model joint indices root → end link.
    pub joints: Vec<usize>,
    /// Joints before this position on the path (a spine below an arm) place the chain but
    /// are not the chain's to move: the IK reads their angles and leaves them.
    pub free_from: usize,
    /// Profile index of each movable joint the IK moves (from `free_from` on), in path order.
    pub dofs: Vec<usize>,
}

impl ChainPath {
    pub fn to_link(model: &Model, link: usize) -> ChainPath {
        ChainPath::below(model, link, model.root)
    }

    /// The path root → `link` whose joints above `from` (a link on the path) stay as they
    /// are: the arms and the head below the chest, whose spine is solved on its own.
    pub fn below(model: &Model, link: usize, from: usize) -> ChainPath {
        let joints = model.path_to(link);
        let free_from = joints
            .iter()
            .position(|&j| model.joints[j].child_link == from)
            .map_or(0, |k| k + 1);
        let dofs = joints[free_from..]
            .iter()
            .filter_map(|&j| model.joints[j].dof)
            .collect();
        ChainPath {
            joints,
            free_from,
            dofs,
        }
    }

    /// Position in `joints` of the joint whose child is `link` (the link must be on the path).
    pub fn index_of_link(&self, model: &Model, link: usize) -> Option<usize> {
        self.joints
            .iter()
            .position(|&j| model.joints[j].child_link == link)
    }
}

/// What one chain should reach, in the torso frame.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Goal {
    /// A point on the link after path element `at` (offset in that link's frame) at `pos`,
    /// and that link's orientation at `rot` (weighted by `rot_scale_m` metres per radian).
    Pose {
        at: usize,
        offset: Vector3<f64>,
        pos: Point3<f64>,
        rot: UnitQuaternion<f64>,
        rot_scale_m: f64,
    },
    /// Two points (the origin of the link after path element `a.0`, and the point
    /// `b_offset` in the frame of the link after `b.0`) at two positions.
    Points {
        a: (usize, Point3<f64>),
        b: (usize, Point3<f64>),
        b_offset: Vector3<f64>,
    },
    /// Only the orientation of the link after `at`.
    Orientation { at: usize, rot: UnitQuaternion<f64> },
    /// Move a point on the link after `at` (offset in its frame) to `pos`, nothing else.
    Point {
        at: usize,
        offset: Vector3<f64>,
        pos: Point3<f64>,
    },
}

/// Result of a solve: remaining position error (m) and orientation error (rad).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Residual {
    pub pos_m: f64,
    pub rot_rad: f64,
}

pub(crate) struct Limits<'a> {
    pub lo: &'a [f64],
    pub hi: &'a [f64],
    /// Drop a joint that sits on a limit from a step that pushes it further out (and
    /// recompute the step), instead of clamping it afterwards (see [`solve`]).
    pub active_set: bool,
}

/// Frames of every path element for the chain's joint values in `q` (torso frame).
fn path_frames(
    model: &Model,
    path: &ChainPath,
    q: &[f64],
    out: &mut [Isometry3<f64>; MAX_PATH],
) -> usize {
    let mut t = Isometry3::identity();
    for (k, &ji) in path.joints.iter().enumerate() {
        let j = &model.joints[ji];
        t *= j.parent_from_joint;
        if let (Some(axis), Some(d)) = (j.axis, j.dof) {
            t *= UnitQuaternion::from_axis_angle(&axis, q[d]);
        }
        out[k] = t;
    }
    path.joints.len()
}

/// Position residual the solve stops at (m).
const IK_POS_TOL_M: f64 = 1e-11;
/// Orientation residual the solve stops at (rad).
const IK_ROT_TOL_RAD: f64 = 1e-10;

/// Solves in place; `q` holds all of the robot's joints (profile order), only this
/// chain's entries change. Returns the residual after at most `iters` steps.
pub(crate) fn solve(
    model: &Model,
    path: &ChainPath,
    goal: &Goal,
    q: &mut [f64],
    lim: &Limits,
    iters: usize,
) -> Residual {
    let mut frames = [Isometry3::identity(); MAX_PATH];
    let n = path.dofs.len().min(MAX_DOF);
    let lambda2 = 1e-6;
    let mut res = Residual::default();
    for it in 0..=iters {
        path_frames(model, path, q, &mut frames);
        let mut r = Vector6::zeros();
        let mut jac: SMatrix<f64, 6, MAX_DOF> = SMatrix::zeros();
        // Fill one 3-row block: positional error of a point attached after element `at`.
        let point_rows = |row: usize,
                          at: usize,
                          x: Point3<f64>,
                          target: Point3<f64>,
                          r: &mut Vector6<f64>,
                          jac: &mut SMatrix<f64, 6, MAX_DOF>| {
            let e = target - x;
            r.fixed_rows_mut::<3>(row).copy_from(&e);
            let mut col = 0;
            for (k, &ji) in path.joints.iter().enumerate().skip(path.free_from) {
                let j = &model.joints[ji];
                if let (Some(axis), Some(_)) = (j.axis, j.dof) {
                    if col < MAX_DOF && k <= at {
                        let a = frames[k].rotation * axis.into_inner();
                        let p = Point3::from(frames[k].translation.vector);
                        jac.fixed_slice_mut::<3, 1>(row, col)
                            .copy_from(&a.cross(&(x - p)));
                    }
                    col += 1;
                }
            }
            e.norm()
        };
        let rot_rows = |row: usize,
                        at: usize,
                        target: &UnitQuaternion<f64>,
                        scale: f64,
                        r: &mut Vector6<f64>,
                        jac: &mut SMatrix<f64, 6, MAX_DOF>| {
            let e = (target * frames[at].rotation.inverse()).scaled_axis();
            r.fixed_rows_mut::<3>(row).copy_from(&(e * scale));
            let mut col = 0;
            for (k, &ji) in path.joints.iter().enumerate().skip(path.free_from) {
                let j = &model.joints[ji];
                if let (Some(axis), Some(_)) = (j.axis, j.dof) {
                    if col < MAX_DOF && k <= at {
                        let a = frames[k].rotation * axis.into_inner();
                        jac.fixed_slice_mut::<3, 1>(row, col)
                            .copy_from(&(a * scale));
                    }
                    col += 1;
                }
            }
            e.norm()
        };
        match *goal {
            Goal::Pose {
                at,
                offset,
                pos,
                rot,
                rot_scale_m,
            } => {
                let x = frames[at] * Point3::from(offset);
                res.pos_m = point_rows(0, at, x, pos, &mut r, &mut jac);
                res.rot_rad = rot_rows(3, at, &rot, rot_scale_m, &mut r, &mut jac);
            }
            Goal::Points { a, b, b_offset } => {
                let xa = frames[a.0] * Point3::origin();
                let xb = frames[b.0] * Point3::from(b_offset);
                let ea = point_rows(0, a.0, xa, a.1, &mut r, &mut jac);
                let eb = point_rows(3, b.0, xb, b.1, &mut r, &mut jac);
                res.pos_m = ea.max(eb);
            }
            Goal::Orientation { at, rot } => {
                res.rot_rad = rot_rows(0, at, &rot, 1.0, &mut r, &mut jac);
            }
            Goal::Point { at, offset, pos } => {
                let x = frames[at] * Point3::from(offset);
                res.pos_m = point_rows(0, at, x, pos, &mut r, &mut jac);
            }
        }
        // Converged to a nanometre: a planted foot solved to a micrometre moved by that
        // much from frame to frame, which was the whole of the robot's PFC (foot sliding
        // under load) on the choreographer's dances, whose feet stand exactly still.
        if it == iters || (res.pos_m < IK_POS_TOL_M && res.rot_rad < IK_ROT_TOL_RAD) {
            break;
        }
        let step = |jac: &SMatrix<f64, 6, MAX_DOF>| {
            let jjt: Matrix6<f64> = jac * jac.transpose() + Matrix6::identity() * lambda2;
            jjt.cholesky().map(|ch| jac.transpose() * ch.solve(&r))
        };
        let Some(mut dq) = step(&jac) else { break };
        // A joint on a limit that the step pushes further out takes no part in the step
        // (its column is dropped and the step recomputed): clamping it afterwards instead
        // wastes the step and leaves the chain stuck against the limit.
        let mut blocked = false;
        for (c, &d) in path
            .dofs
            .iter()
            .enumerate()
            .take(n)
            .filter(|_| lim.active_set)
        {
            if (q[d] <= lim.lo[d] + 1e-9 && dq[c] < 0.0)
                || (q[d] >= lim.hi[d] - 1e-9 && dq[c] > 0.0)
            {
                jac.column_mut(c).fill(0.0);
                blocked = true;
            }
        }
        if blocked {
            match step(&jac) {
                Some(d) => dq = d,
                None => break,
            }
        }
        let big = dq.amax();
        let scale = if big > 0.4 { 0.4 / big } else { 1.0 };
        for (c, &d) in path.dofs.iter().enumerate().take(n) {
            q[d] = (q[d] + dq[c] * scale).clamp(lim.lo[d], lim.hi[d]);
        }
    }
    res
}

/// Torso-frame pose of the link after path element `at`, for the chain's values in `q`.
pub(crate) fn frame_at(model: &Model, path: &ChainPath, q: &[f64], at: usize) -> Isometry3<f64> {
    let mut frames = [Isometry3::identity(); MAX_PATH];
    path_frames(model, path, q, &mut frames);
    frames[at]
}
