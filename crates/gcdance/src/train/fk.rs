//! Differentiable `SMPLX_Skeleton` forward kinematics in candle, for the FK and foot losses.
//!
//! Port of GC_Dance `vis.py` `SMPLX_Skeleton.forward` (spec §1): 55 joints, rest joints
//! `smplx_neu_J_1.npy` (spec Appendix A), chain `W_i = W_parent(i) · [R_i | J_i − J_parent(i)]`,
//! posed joint = translation of `W_i` + root. The official loss feeds it
//! `ax_from_6v(6D)` (6D → matrix → quaternion → axis-angle, then Rodrigues with
//! `angle = ‖r + 1e-8‖`). FK only needs the matrices, so here the 6D values go straight
//! through the pytorch3d Gram-Schmidt decode: the same rotation without the quaternion round
//! trip (the `+1e-8` perturbation of the official path is ≤ 1e-8 rad; the golden test
//! `fk_from_6d_matches_official_path` bounds the difference).
//!
//! The chain is evaluated one tree level at a time (11 levels), so the autograd graph has
//! about sixty nodes instead of several hundred.

use candle_core::{DType, Device, Result, Tensor, D};

/// Number of joints in the SMPL-X layout FK works in.
pub const N_FK_JOINTS: usize = 55;
/// Number of rotated joints in the 319-d frame (SMPL-X without jaw and eyes).
pub const N_POSE_JOINTS: usize = 52;

/// `smplx_parents` of GC `vis.py` and the SMPL-X neutral rest joints (spec Appendix A),
/// shared with dancebot-motion's f64 FK so both use the same skeleton.
pub use dancebot_motion::skeleton::{SMPLX_PARENTS, SMPLX_REST_JOINTS};

/// 55-joint index → index into the 52 rotations, with jaw and eyes (22, 23, 24) mapped to an
/// identity appended at 52 (the official code inserts 9 zeros of axis-angle there).
fn pose_index(j: usize) -> u32 {
    match j {
        0..=21 => j as u32,
        22..=24 => N_POSE_JOINTS as u32,
        _ => (j - 3) as u32,
    }
}

/// One tree level: its joints, their parents' positions inside the previous level, and the
/// constant parent-relative rest offsets.
struct Level {
    joints: Vec<usize>,
    pose_idx: Tensor,
    parent_in_prev: Tensor,
    rel: Tensor,
}

/// The skeleton as device constants.
pub struct SmplxFk {
    j0: Tensor,
    levels: Vec<Level>,
    /// For each joint, its position in the concatenation of all levels.
    unpermute: Tensor,
    device: Device,
}

impl SmplxFk {
    /// Builds the constants on `device` (f32).
    pub fn new(device: &Device) -> Result<Self> {
        let mut depth = [0usize; N_FK_JOINTS];
        for j in 1..N_FK_JOINTS {
            depth[j] = depth[SMPLX_PARENTS[j] as usize] + 1;
        }
        let max_depth = *depth.iter().max().unwrap_or(&0);
        let mut per_level: Vec<Vec<usize>> = vec![Vec::new(); max_depth + 1];
        for (j, &d) in depth.iter().enumerate() {
            per_level[d].push(j);
        }
        let mut levels = Vec::new();
        let mut order = Vec::new();
        for d in 1..=max_depth {
            let joints = per_level[d].clone();
            let prev = &per_level[d - 1];
            let parent_in_prev: Vec<u32> = joints
                .iter()
                .map(|&j| {
                    let p = SMPLX_PARENTS[j] as usize;
                    prev.iter()
                        .position(|&q| q == p)
                        .expect("parent is one level up") as u32
                })
                .collect();
            let rel: Vec<f32> = joints
                .iter()
                .flat_map(|&j| {
                    let p = SMPLX_PARENTS[j] as usize;
                    (0..3).map(move |k| SMPLX_REST_JOINTS[j][k] - SMPLX_REST_JOINTS[p][k])
                })
                .collect();
            let pose_idx: Vec<u32> = joints.iter().map(|&j| pose_index(j)).collect();
            levels.push(Level {
                pose_idx: Tensor::new(pose_idx.as_slice(), device)?,
                parent_in_prev: Tensor::new(parent_in_prev.as_slice(), device)?,
                rel: Tensor::from_vec(rel, (1, joints.len(), 1, 3), device)?,
                joints,
            });
        }
        order.push(0usize);
        for l in &levels {
            order.extend_from_slice(&l.joints);
        }
        let mut unpermute = vec![0u32; N_FK_JOINTS];
        for (pos, &j) in order.iter().enumerate() {
            unpermute[j] = pos as u32;
        }
        Ok(Self {
            j0: Tensor::new(&SMPLX_REST_JOINTS[0], device)?.reshape((1, 1, 3))?,
            levels,
            unpermute: Tensor::new(unpermute.as_slice(), device)?,
            device: device.clone(),
        })
    }

    /// Posed joints (N, 55, 3) from 52 local rotation matrices (N, 52, 3, 3) and root
    /// translations (N, 3).
    pub fn forward_matrices(&self, rot: &Tensor, root: &Tensor) -> Result<Tensor> {
        let n = rot.dim(0)?;
        let eye = Tensor::eye(3, DType::F32, &self.device)?
            .reshape((1, 1, 3, 3))?
            .broadcast_as((n, 1, 3, 3))?;
        // 53 rotations: the 52 of the frame plus the identity used for jaw and eyes.
        let rot53 = Tensor::cat(&[rot, &eye], 1)?;
        let mut world_rot = rot.narrow(1, 0, 1)?.contiguous()?; // (N,1,3,3)
        let mut world_pos = self.j0.broadcast_as((n, 1, 3))?.contiguous()?; // (N,1,3)
        let mut all_pos = vec![world_pos.clone()];
        for level in &self.levels {
            let local = rot53.index_select(&level.pose_idx, 1)?;
            let parent_rot = world_rot.index_select(&level.parent_in_prev, 1)?;
            let parent_pos = world_pos.index_select(&level.parent_in_prev, 1)?;
            // t_i = R_parent · rel_i + t_parent
            let offset = parent_rot.broadcast_mul(&level.rel)?.sum(D::Minus1)?;
            world_pos = (parent_pos + offset)?;
            world_rot = parent_rot.matmul(&local)?;
            all_pos.push(world_pos.clone());
        }
        let joints = Tensor::cat(&all_pos, 1)?.index_select(&self.unpermute, 1)?;
        joints.broadcast_add(&root.unsqueeze(1)?)
    }

    /// Posed joints (N, 55, 3) from 52 × 6D rotations (N, 52, 6) and root (N, 3).
    pub fn forward_6d(&self, rot6d: &Tensor, root: &Tensor) -> Result<Tensor> {
        self.forward_matrices(&rotation_6d_to_matrix(rot6d)?, root)
    }
}

/// `F.normalize(x, dim=-1)`: x / max(‖x‖, 1e-12).
fn normalize(x: &Tensor) -> Result<Tensor> {
    let norm = x.sqr()?.sum_keepdim(D::Minus1)?.sqrt()?.maximum(1e-12)?;
    x.broadcast_div(&norm)
}

/// pytorch3d `rotation_6d_to_matrix`: (..., 6) → (..., 3, 3) with ROWS b1, b2, b3.
pub fn rotation_6d_to_matrix(d6: &Tensor) -> Result<Tensor> {
    let last = d6.rank() - 1;
    let a1 = d6.narrow(last, 0, 3)?;
    let a2 = d6.narrow(last, 3, 3)?;
    let b1 = normalize(&a1)?;
    let proj = (&b1 * &a2)?.sum_keepdim(D::Minus1)?;
    let b2 = normalize(&(a2 - b1.broadcast_mul(&proj)?)?)?;
    let b3 = cross(&b1, &b2)?;
    Tensor::stack(&[b1, b2, b3], last)
}

/// Cross product over the last axis (length 3).
fn cross(a: &Tensor, b: &Tensor) -> Result<Tensor> {
    let last = a.rank() - 1;
    let c = |t: &Tensor, i| t.narrow(last, i, 1);
    let (a0, a1, a2) = (c(a, 0)?, c(a, 1)?, c(a, 2)?);
    let (b0, b1, b2) = (c(b, 0)?, c(b, 1)?, c(b, 2)?);
    let x = ((&a1 * &b2)? - (&a2 * &b1)?)?;
    let y = ((&a2 * &b0)? - (&a0 * &b2)?)?;
    let z = ((&a0 * &b1)? - (&a1 * &b0)?)?;
    Tensor::cat(&[x, y, z], last)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::train::testutil::{golden, max_abs_diff};

    #[test]
    fn gram_schmidt_matches_pytorch3d() {
        let dev = Device::Cpu;
        let d6 = Tensor::read_npy(golden("rotations/rand6d.npy"))
            .unwrap()
            .to_dtype(DType::F32)
            .unwrap();
        let want = Tensor::read_npy(golden("rotations/rand6d_matrix.npy")).unwrap();
        let got = rotation_6d_to_matrix(&d6.to_device(&dev).unwrap()).unwrap();
        // rows 0..3 are near-degenerate (a2 ≈ c·a1): f32 loses digits there, so they get
        // the looser bound; the rest must meet the README's f32 tolerance (2e-6).
        let rest = max_abs_diff(
            &got.narrow(0, 4, 60).unwrap(),
            &want.narrow(0, 4, 60).unwrap(),
        );
        assert!(rest < 2e-6, "6D decode off by {rest}");
        let degenerate = max_abs_diff(
            &got.narrow(0, 0, 4).unwrap(),
            &want.narrow(0, 0, 4).unwrap(),
        );
        assert!(degenerate < 1e-3, "degenerate rows off by {degenerate}");
    }

    #[test]
    fn fk_from_6d_matches_official_path() {
        let dev = Device::Cpu;
        let fk = SmplxFk::new(&dev).unwrap();
        let rot6d = Tensor::read_npy(golden("fk/rot6d_52.npy")).unwrap();
        let root = Tensor::read_npy(golden("fk/root.npy")).unwrap();
        let got = fk.forward_6d(&rot6d, &root).unwrap();
        assert_eq!(got.dims(), &[8, 55, 3]);
        let want = Tensor::read_npy(golden("fk/joints55_from_6d.npy")).unwrap();
        let d = max_abs_diff(&got, &want);
        assert!(d < 1e-5, "FK(6D) vs official ax_from_6v path: {d}");
        // and against FK of the original axis-angle poses (f64 reference)
        let want64 = Tensor::read_npy(golden("fk/joints55_f64.npy")).unwrap();
        let d64 = max_abs_diff(&got, &want64);
        assert!(
            d64 < 1e-5,
            "FK(6D) vs f64 FK of the axis-angle poses: {d64}"
        );
    }

    #[test]
    fn fk_rest_pose_is_rest_joints_plus_root() {
        let dev = Device::Cpu;
        let fk = SmplxFk::new(&dev).unwrap();
        let eye6 = Tensor::new(&[1f32, 0., 0., 0., 1., 0.], &dev)
            .unwrap()
            .reshape((1, 1, 6))
            .unwrap()
            .broadcast_as((1, 52, 6))
            .unwrap();
        let root = Tensor::new(&[[0.5f32, -1.0, 2.0]], &dev).unwrap();
        let got: Vec<Vec<f32>> = fk
            .forward_6d(&eye6, &root)
            .unwrap()
            .squeeze(0)
            .unwrap()
            .to_vec2()
            .unwrap();
        for (j, p) in got.iter().enumerate() {
            for k in 0..3 {
                let want = SMPLX_REST_JOINTS[j][k] + [0.5, -1.0, 2.0][k];
                assert!(
                    (p[k] - want).abs() < 1e-6,
                    "joint {j} axis {k}: {} vs {want}",
                    p[k]
                );
            }
        }
    }

    #[test]
    fn fk_is_differentiable() {
        let dev = Device::Cpu;
        let fk = SmplxFk::new(&dev).unwrap();
        let rot6d = Tensor::read_npy(golden("fk/rot6d_52.npy"))
            .unwrap()
            .narrow(0, 1, 2)
            .unwrap();
        let var = candle_core::Var::from_tensor(&rot6d).unwrap();
        let root = Tensor::zeros((2, 3), DType::F32, &dev).unwrap();
        let joints = fk.forward_6d(var.as_tensor(), &root).unwrap();
        // d/dθ of the left wrist height w.r.t. the 6D of the left shoulder is non-zero,
        // and finite differences agree with autograd.
        let pick = |j: &Tensor| {
            j.narrow(1, 20, 1)
                .unwrap()
                .narrow(2, 1, 1)
                .unwrap()
                .sum_all()
                .unwrap()
        };
        let grads = pick(&joints).backward().unwrap();
        let g = grads.get(var.as_tensor()).unwrap();
        let g_shoulder: Vec<f32> = g
            .narrow(0, 0, 1)
            .unwrap()
            .narrow(1, 16, 1)
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1()
            .unwrap();
        let h = 1e-2f32;
        for k in 0..6 {
            let mut bump = vec![0f32; 2 * 52 * 6];
            bump[16 * 6 + k] = h;
            let b = Tensor::from_vec(bump, (2, 52, 6), &dev).unwrap();
            let up = pick(&fk.forward_6d(&(&rot6d + &b).unwrap(), &root).unwrap())
                .to_scalar::<f32>()
                .unwrap();
            let dn = pick(&fk.forward_6d(&(&rot6d - &b).unwrap(), &root).unwrap())
                .to_scalar::<f32>()
                .unwrap();
            let fd = (up - dn) / (2.0 * h);
            assert!(
                (fd - g_shoulder[k]).abs() < 2e-3 + 0.02 * fd.abs(),
                "6D comp {k}: fd {fd} vs autograd {}",
                g_shoulder[k]
            );
        }
        assert!(g_shoulder.iter().any(|v| v.abs() > 1e-3));
    }
}
