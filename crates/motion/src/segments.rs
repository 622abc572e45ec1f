//! The skeleton-independent key-segment view the retargeter consumes.
//!
//! Every human source (SMPL-X, SMPL, any BVH) is reduced to the same 15 segments with
//! world positions (segment start and end joints) and orientations, in an explicit frame:
//! **z-up, metres, x forward (the dancer's facing at frame 0 is not normalised)**. Robots
//! are z-up, so the retargeter never has to guess axes.

use nalgebra::{Point3, UnitQuaternion};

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
    /// World orientation of the segment's frame. The segment frame at the source's rest
    /// pose is the world frame, so this is the rotation away from a T/A-pose rest.
    pub rotation: UnitQuaternion<f64>,
}

/// All segments at one frame plus foot contacts.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentFrame {
    pub segments: [SegmentPose; 15],
    /// Left, right foot in contact with the ground.
    pub contact: [bool; 2],
}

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
