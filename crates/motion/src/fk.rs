//! Forward kinematics exactly as GC `vis.py` `SMPLX_Skeleton.forward` (spec §1): insert
//! zero jaw/eye rotations (52 → 55 joints), official Rodrigues, rest offsets relative to
//! the parent, chain in index order, add the root translation. Output is y-up metres.

use crate::rotation::rodrigues_official;
use crate::skeleton::{gcdance_to_smplx, smplx_rest_offsets, N_GCDANCE, N_SMPLX, SMPLX_PARENTS};
use crate::Motion;
use nalgebra::{Matrix3, Vector3};
use std::sync::OnceLock;

/// Posed SMPL-X joints of one frame: world positions and world rotations (y-up).
#[derive(Debug, Clone, PartialEq)]
pub struct FkFrame {
    pub positions: [Vector3<f64>; N_SMPLX],
    /// World orientation of each joint's frame; identity at the rest (T) pose.
    pub rotations: [Matrix3<f64>; N_SMPLX],
}

fn rest_offsets() -> &'static [Vector3<f64>; N_SMPLX] {
    static OFFSETS: OnceLock<[Vector3<f64>; N_SMPLX]> = OnceLock::new();
    OFFSETS.get_or_init(|| smplx_rest_offsets().map(|o| Vector3::new(o[0], o[1], o[2])))
}

/// FK of one frame from 52 GCDance axis-angle rotations and the root translation.
pub fn fk_frame(pose: &[[f64; 3]; N_GCDANCE], trans: &[f64; 3]) -> FkFrame {
    let mut local = [Matrix3::identity(); N_SMPLX];
    for (j, aa) in pose.iter().enumerate() {
        local[gcdance_to_smplx(j)] = rodrigues_official(&Vector3::new(aa[0], aa[1], aa[2]));
    }
    // Jaw and eyes: the official code feeds zeros through Rodrigues, which gives exactly I.
    fk_from_local(&local, trans)
}

/// FK from 55 local rotation matrices (SMPL-X order).
pub fn fk_from_local(local: &[Matrix3<f64>; N_SMPLX], trans: &[f64; 3]) -> FkFrame {
    let rel = rest_offsets();
    let mut rotations = [Matrix3::identity(); N_SMPLX];
    let mut positions = [Vector3::zeros(); N_SMPLX];
    let root = Vector3::new(trans[0], trans[1], trans[2]);
    rotations[0] = local[0];
    positions[0] = rel[0];
    for i in 1..N_SMPLX {
        let p = SMPLX_PARENTS[i] as usize;
        rotations[i] = rotations[p] * local[i];
        positions[i] = rotations[p] * rel[i] + positions[p];
    }
    for p in positions.iter_mut() {
        *p += root;
    }
    FkFrame {
        positions,
        rotations,
    }
}

/// Posed joint positions of one frame as plain arrays.
pub fn fk_positions(pose: &[[f64; 3]; N_GCDANCE], trans: &[f64; 3]) -> [[f64; 3]; N_SMPLX] {
    fk_frame(pose, trans).positions.map(|p| [p.x, p.y, p.z])
}

impl Motion {
    /// SMPL-X joint positions of every frame, (T, 55, 3) y-up metres: the official
    /// `full_pose`.
    pub fn joints(&self) -> Vec<[[f64; 3]; N_SMPLX]> {
        self.poses
            .iter()
            .zip(&self.trans)
            .map(|(p, t)| fk_positions(p, t))
            .collect()
    }
}
