//! The skeleton-independent key-segment view the retargeter consumes.
//!
//! Every human source (SMPL-X, SMPL, any BVH) is reduced to the same 15 segments with
//! world positions (segment start and end joints) and orientations, in an explicit frame:
//! **z-up, metres, x forward, y left; z = 0 is the floor** (the 10th percentile over the
//! clip of the lowest foot point, ankle or toe joint centre). The source's forward axis
//! becomes x (SMPL-X: +z; BVH: detected), the dancer's actual facing is not normalised.
//! Robots are z-up, so the retargeter never has to guess axes.
//!
//! Rotations are relative to the SMPL-X T-pose: for every source,
//! `rotation * (SMPL-X rest direction of the bone) = the bone's direction now`
//! (see [`crate::rig`] for how a BVH's own zero pose is brought to that T-pose).

use crate::fk::fk_frame;
use crate::Motion;
use nalgebra::{Matrix3, Point3, Rotation3, UnitQuaternion};

/// The key segments, each from a proximal joint (`start`) to a distal one (`end`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Segment {
    Pelvis,
    Chest,
    Head,
    LeftUpperArm,
    LeftLowerArm,
    LeftHand,
    RightUpperArm,
    RightLowerArm,
    RightHand,
    LeftThigh,
    LeftShin,
    LeftFoot,
    RightThigh,
    RightShin,
    RightFoot,
}

/// All segments in index order (`Segment as usize` indexes [`SegmentFrame::segments`]).
pub const SEGMENTS: [Segment; 15] = [
    Segment::Pelvis,
    Segment::Chest,
    Segment::Head,
    Segment::LeftUpperArm,
    Segment::LeftLowerArm,
    Segment::LeftHand,
    Segment::RightUpperArm,
    Segment::RightLowerArm,
    Segment::RightHand,
    Segment::LeftThigh,
    Segment::LeftShin,
    Segment::LeftFoot,
    Segment::RightThigh,
    Segment::RightShin,
    Segment::RightFoot,
];

/// One segment at one frame, in the view's world frame (z-up, metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentPose {
    /// Proximal joint position (e.g. the shoulder for an upper arm; the pelvis joint for
    /// the pelvis; the ankle for a foot).
    pub start: Point3<f64>,
    /// Distal joint position (e.g. the elbow; the spine top for the pelvis; the toe for a
    /// foot).
    pub end: Point3<f64>,
    /// World orientation of the segment relative to the SMPL-X T-pose (identity when the
    /// dancer stands in the SMPL-X rest pose facing +x). Taken from the proximal joint's
    /// world rotation, except the head, which uses the head joint (end of the neck bone).
    pub rotation: UnitQuaternion<f64>,
}

/// All segments at one frame plus foot contacts.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentFrame {
    pub segments: [SegmentPose; 15],
    /// Left, right foot in contact with the ground: the source's flags when it has them
    /// (GCDance contacts: ankle or toe flag set), else detected: over the next 1/30 s the
    /// slower of ankle and toe moves under [`CONTACT_SPEED_M_S`], and the lower is within
    /// [`CONTACT_HEIGHT_M`] of the floor.
    pub contact: [bool; 2],
}

/// Contact detection: foot speed limit (0.3 m/s = GCDance's 0.01 m/frame at 30 fps).
pub const CONTACT_SPEED_M_S: f64 = 0.3;
/// Contact detection: height of the lowest foot point above the floor.
pub const CONTACT_HEIGHT_M: f64 = 0.1;

impl SegmentFrame {
    pub fn get(&self, s: Segment) -> &SegmentPose {
        &self.segments[s as usize]
    }
}

/// A whole clip in key-segment form.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentView {
    pub fps: f64,
    pub frames: Vec<SegmentFrame>,
}

/// Rotation taking SMPL-X y-up coordinates (x left, y up, z forward) to the view frame
/// (x forward, y left, z up).
pub fn view_from_yup_smplx() -> Matrix3<f64> {
    Matrix3::new(0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0)
}

/// Lowest foot point of a frame (view z).
fn lowest_foot(f: &[SegmentPose; 15]) -> f64 {
    let l = f[Segment::LeftFoot as usize];
    let r = f[Segment::RightFoot as usize];
    l.start.z.min(l.end.z).min(r.start.z).min(r.end.z)
}

/// Shifts the clip so the floor is z = 0 and fills contacts; shared by every source.
pub(crate) fn finish_view(
    fps: f64,
    mut raw: Vec<[SegmentPose; 15]>,
    contacts: Option<Vec<[bool; 2]>>,
) -> SegmentView {
    let mut lows: Vec<f64> = raw.iter().map(lowest_foot).collect();
    lows.sort_by(f64::total_cmp);
    let floor = lows.get(lows.len() / 10).copied().unwrap_or(0.0);
    for f in raw.iter_mut() {
        for s in f.iter_mut() {
            s.start.z -= floor;
            s.end.z -= floor;
        }
    }
    let detected = contacts.filter(|c| c.len() == raw.len());
    // Speeds over 1/30 s, GCDance's frame, so high-rate mocap jitter does not decide.
    let k = ((fps / 30.0).round() as usize).max(1);
    let frames = (0..raw.len())
        .map(|t| {
            let contact = match &detected {
                Some(c) => c[t],
                None => {
                    let (a, b) = if t + k < raw.len() {
                        (t, t + k)
                    } else {
                        (raw.len().saturating_sub(k + 1), raw.len() - 1)
                    };
                    let dt = (b - a).max(1) as f64 / fps;
                    let foot = |seg: Segment| {
                        let (pa, pb) = (raw[a][seg as usize], raw[b][seg as usize]);
                        let speed = (pb.start - pa.start).norm().min((pb.end - pa.end).norm()) / dt;
                        let now = raw[t][seg as usize];
                        speed < CONTACT_SPEED_M_S && now.start.z.min(now.end.z) < CONTACT_HEIGHT_M
                    };
                    [foot(Segment::LeftFoot), foot(Segment::RightFoot)]
                }
            };
            SegmentFrame {
                segments: raw[t],
                contact,
            }
        })
        .collect();
    SegmentView { fps, frames }
}

impl Motion {
    /// The key-segment view of this SMPL-X motion (z-up, metres, floor at z = 0).
    pub fn segment_view(&self) -> SegmentView {
        let c = view_from_yup_smplx();
        let cq = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(c));
        let raw = self
            .poses
            .iter()
            .zip(&self.trans)
            .map(|(pose, tr)| {
                let f = fk_frame(pose, tr);
                let p = |j: usize| -> Point3<f64> { Point3::from(c * f.positions[j]) };
                let seg = |a: usize, b: usize, r: usize| {
                    let rot = UnitQuaternion::from_rotation_matrix(
                        &Rotation3::from_matrix_unchecked(f.rotations[r]),
                    );
                    SegmentPose {
                        start: p(a),
                        end: p(b),
                        rotation: cq * rot * cq.inverse(),
                    }
                };
                // SMPL-X indices: the roles of crate::rig::KeyJoint::smplx_index.
                [
                    seg(0, 9, 0),
                    seg(9, 12, 9),
                    seg(12, 15, 15),
                    seg(16, 18, 16),
                    seg(18, 20, 18),
                    seg(20, 28, 20),
                    seg(17, 19, 17),
                    seg(19, 21, 19),
                    seg(21, 43, 21),
                    seg(1, 4, 1),
                    seg(4, 7, 4),
                    seg(7, 10, 7),
                    seg(2, 5, 2),
                    seg(5, 8, 5),
                    seg(8, 11, 8),
                ]
            })
            .collect();
        let contacts = (self.contacts.len() == self.poses.len()).then(|| {
            self.contacts
                .iter()
                .map(|c| [c[0] > 0.5 || c[2] > 0.5, c[1] > 0.5 || c[3] > 0.5])
                .collect()
        });
        finish_view(self.fps, raw, contacts)
    }
}

impl SegmentView {
    /// Number of frames.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// True when there are no frames.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// Mean length of a segment over the clip (metres).
    pub fn mean_length(&self, s: Segment) -> f64 {
        if self.frames.is_empty() {
            return 0.0;
        }
        let sum: f64 = self
            .frames
            .iter()
            .map(|f| {
                let p = f.get(s);
                (p.end - p.start).norm()
            })
            .sum();
        sum / self.frames.len() as f64
    }
}
