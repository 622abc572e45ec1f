//! The GCDance 319-d frame (spec §1): 4 foot contacts (SMPL-X joints 7, 8, 10, 11), root
//! translation (3), 22 body joints × 6D, 30 hand joints × 6D; and foot-contact detection
//! (`pre_motion.py`: speed < 0.01 m/frame, last frame counts as still).

use crate::rotation::{ax_from_6v, ax_to_6v};
use crate::{Motion, MotionError, MotionFormat, N_JOINTS};
use nalgebra::Vector3;

/// Width of a GCDance frame.
pub const FRAME_DIM: usize = 319;
/// SMPL-X joints whose speed gives the four contact flags, in frame order.
pub const CONTACT_JOINTS: [usize; 4] = [7, 8, 10, 11];
/// Contact threshold of `pre_motion.py` (metres per frame at 30 fps).
pub const CONTACT_SPEED: f64 = 0.01;

/// Contact flags from posed joints (T, 55, 3): 1 where ‖p[t+1] − p[t]‖ < 0.01, the last
/// frame's speed being 0.
pub fn detect_contacts(joints: &[[[f64; 3]; 55]]) -> Vec<[f32; 4]> {
    (0..joints.len())
        .map(|t| {
            std::array::from_fn(|c| {
                let j = CONTACT_JOINTS[c];
                let v = match joints.get(t + 1) {
                    Some(next) => {
                        let a = Vector3::from(joints[t][j]);
                        let b = Vector3::from(next[j]);
                        (b - a).norm()
                    }
                    None => 0.0,
                };
                if v < CONTACT_SPEED {
                    1.0
                } else {
                    0.0
                }
            })
        })
        .collect()
}

impl Motion {
    /// Fills `contacts` by [`detect_contacts`] when the source had none.
    pub fn ensure_contacts(&mut self) {
        if self.contacts.len() != self.poses.len() {
            self.contacts = detect_contacts(&self.joints());
        }
    }

    /// Packs every frame into the 319-d layout (contacts detected if absent).
    pub fn to_frames319(&self) -> Vec<[f32; FRAME_DIM]> {
        let contacts = if self.contacts.len() == self.poses.len() {
            self.contacts.clone()
        } else {
            detect_contacts(&self.joints())
        };
        self.poses
            .iter()
            .zip(&self.trans)
            .zip(&contacts)
            .map(|((pose, tr), c)| pack_frame(pose, tr, c))
            .collect()
    }

    /// Unpacks 319-d frames (rotations through Gram-Schmidt and axis-angle with angle <= π).
    /// `what` names the source for errors.
    pub fn from_frames319(
        frames: &[[f32; FRAME_DIM]],
        fps: f64,
        format: MotionFormat,
        what: &str,
    ) -> Result<Motion, MotionError> {
        let mut poses = Vec::with_capacity(frames.len());
        let mut trans = Vec::with_capacity(frames.len());
        let mut contacts = Vec::with_capacity(frames.len());
        for (t, f) in frames.iter().enumerate() {
            if f.iter().any(|v| !v.is_finite()) {
                return Err(MotionError::NonFinite {
                    what: what.to_string(),
                    frame: t,
                });
            }
            let (pose, tr, c) =
                unpack_frame(f).map_err(|joint| MotionError::DegenerateRotation {
                    what: what.to_string(),
                    frame: t,
                    joint,
                })?;
            poses.push(pose);
            trans.push(tr);
            contacts.push(c);
        }
        let m = Motion {
            fps,
            poses,
            trans,
            contacts,
            format,
        };
        m.validate(what)?;
        Ok(m)
    }
}

/// Packs one frame.
pub fn pack_frame(
    pose: &[[f64; 3]; N_JOINTS],
    trans: &[f64; 3],
    contacts: &[f32; 4],
) -> [f32; 319] {
    let mut f = [0f32; FRAME_DIM];
    f[..4].copy_from_slice(contacts);
    for k in 0..3 {
        f[4 + k] = trans[k] as f32;
    }
    for (j, aa) in pose.iter().enumerate() {
        let d = ax_to_6v(&Vector3::from(*aa));
        for k in 0..6 {
            f[7 + 6 * j + k] = d[k] as f32;
        }
    }
    f
}

/// Unpacks one frame; on a degenerate 6D block returns the joint index.
#[allow(clippy::type_complexity)]
pub fn unpack_frame(
    f: &[f32; FRAME_DIM],
) -> Result<([[f64; 3]; N_JOINTS], [f64; 3], [f32; 4]), usize> {
    let mut pose = [[0.0; 3]; N_JOINTS];
    for (j, p) in pose.iter_mut().enumerate() {
        let d: [f64; 6] = std::array::from_fn(|k| f64::from(f[7 + 6 * j + k]));
        let aa = ax_from_6v(&d);
        if !aa.iter().all(|v| v.is_finite()) {
            return Err(j);
        }
        *p = [aa.x, aa.y, aa.z];
    }
    let trans = [f64::from(f[4]), f64::from(f[5]), f64::from(f[6])];
    let contacts = [f[0], f[1], f[2], f[3]];
    Ok((pose, trans, contacts))
}
