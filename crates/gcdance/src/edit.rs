//! Editing constraints (spec §5 "Inpainting"): a mask over the 120 × 319 frame grid,
//! 1 = known (kept from the given motion), 0 = generated.
//!
//! The official mask indexes joints as `9*6:11*6, ...` without the 7 contact + root dims
//! in front (spec §9.8), so it lands between joints. [`EditMask::official`] reproduces it;
//! every other constructor is joint-aligned: joint j occupies dims 7 + 6j .. 7 + 6j + 6.

use crate::config::NFEATS;
use candle_core::{Device, Result, Tensor};

/// Body joints of the legs (hips, knees, ankles, feet) in the 52-joint order.
pub const LEG_JOINTS: [usize; 8] = [1, 2, 4, 5, 7, 8, 10, 11];
/// Joints the official edit intends to regenerate (its index ranges, offset-corrected).
pub const OFFICIAL_EDIT_JOINTS: [usize; 8] = [9, 10, 12, 13, 15, 16, 18, 19];

/// A known/generated mask over (frames, 319).
#[derive(Debug, Clone, PartialEq)]
pub struct EditMask {
    frames: usize,
    /// Row-major (frames × 319), 1.0 = known.
    known: Vec<f32>,
}

fn joint_dims(j: usize) -> std::ops::Range<usize> {
    7 + 6 * j..7 + 6 * j + 6
}

impl EditMask {
    /// Everything generated.
    pub fn none(frames: usize) -> Self {
        EditMask {
            frames,
            known: vec![0.0; frames * NFEATS],
        }
    }

    /// Everything known except the given feature dims (in every frame).
    fn all_but(frames: usize, generated: &[std::ops::Range<usize>]) -> Self {
        let mut row = vec![1f32; NFEATS];
        for r in generated {
            row[r.clone()].iter_mut().for_each(|v| *v = 0.0);
        }
        EditMask {
            frames,
            known: row.repeat(frames),
        }
    }

    /// The official `inpaint_loop` mask, bug included: generated dims 0–7, 54–65, 72–83,
    /// 90–101, 108–119 (not joint-aligned).
    pub fn official(frames: usize) -> Self {
        Self::all_but(frames, &[0..8, 54..66, 72..84, 90..102, 108..120])
    }

    /// What the official mask means, joint-aligned: contacts + root and joints
    /// 9, 10, 12, 13, 15, 16, 18, 19 generated.
    pub fn official_fixed(frames: usize) -> Self {
        let mut g: Vec<std::ops::Range<usize>> = Vec::with_capacity(9);
        g.push(0..7);
        g.extend(OFFICIAL_EDIT_JOINTS.iter().map(|&j| joint_dims(j)));
        Self::all_but(frames, &g)
    }

    /// Generate the listed joints (52-joint order), optionally also contacts + root.
    pub fn generate_joints(frames: usize, joints: &[usize], with_root: bool) -> Self {
        let mut g: Vec<_> = joints
            .iter()
            .filter(|&&j| j < 52)
            .map(|&j| joint_dims(j))
            .collect();
        if with_root {
            g.push(0..7);
        }
        Self::all_but(frames, &g)
    }

    /// Body given → hands generated (joints 22..51).
    pub fn hands_from_body(frames: usize) -> Self {
        Self::all_but(frames, std::slice::from_ref(&(139..NFEATS)))
    }

    /// Upper body given → legs generated (with contacts and root translation, which the
    /// legs drive; the global orientation stays given).
    pub fn legs_from_upper_body(frames: usize) -> Self {
        let mut g: Vec<_> = LEG_JOINTS.iter().map(|&j| joint_dims(j)).collect();
        g.push(0..7);
        Self::all_but(frames, &g)
    }

    /// Temporal: the first `k` frames given, the rest generated.
    pub fn first_frames(frames: usize, k: usize) -> Self {
        let mut known = vec![0f32; frames * NFEATS];
        known[..k.min(frames) * NFEATS]
            .iter_mut()
            .for_each(|v| *v = 1.0);
        EditMask { frames, known }
    }

    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Is (frame, dim) known?
    pub fn is_known(&self, frame: usize, dim: usize) -> bool {
        self.known[frame * NFEATS + dim] > 0.5
    }

    /// (1, frames, 319) tensor.
    pub fn to_tensor(&self, dev: &Device) -> Result<Tensor> {
        Tensor::from_vec(self.known.clone(), (1, self.frames, NFEATS), dev)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn official_mask_is_off_by_the_seven_dim_offset() {
        let off = EditMask::official(2);
        let fixed = EditMask::official_fixed(2);
        // Joint 9 starts at dim 7 + 54 = 61 in the real layout; the official mask starts
        // generating at 54, which is inside joint 7 (dims 49..55).
        assert!(!off.is_known(0, 54) && off.is_known(0, 66));
        assert!(fixed.is_known(0, 54) && !fixed.is_known(0, 61) && !fixed.is_known(0, 66));
        assert!(!fixed.is_known(1, 6) && fixed.is_known(1, 7));
        let generated = |m: &EditMask| (0..NFEATS).filter(|&d| !m.is_known(0, d)).count();
        assert_eq!(generated(&off), 8 + 4 * 12);
        assert_eq!(generated(&fixed), 7 + 8 * 6);
    }

    #[test]
    fn joint_wise_and_temporal_masks() {
        let h = EditMask::hands_from_body(3);
        assert!(h.is_known(2, 138) && !h.is_known(2, 139) && !h.is_known(0, 318));
        let l = EditMask::legs_from_upper_body(1);
        assert!(!l.is_known(0, 7 + 6) && l.is_known(0, 7) && l.is_known(0, 7 + 6 * 3));
        let t = EditMask::first_frames(4, 2);
        assert!(t.is_known(1, 318) && !t.is_known(2, 0));
    }
}
