//! The human side: features taken from the key-segment view, resampled (with a Gaussian
//! low-pass) to the robot's frame rate, and the clip's own measures (ground height, leg
//! length, standing pelvis height) taken from the data.

use crate::error::RetargetError;
use dancebot_motion::{Segment, SegmentView};
use nalgebra::{Point3, UnitQuaternion, Vector3};

/// One resampled human frame. Directions are unit vectors in the human torso frame: the
/// frame halfway between pelvis and chest for a robot without a spine (its one torso link
/// stands for both), and after [`HFrame::for_spine`] the pelvis for the legs and the chest
/// for the arms and head, as the robot's own links carry them.
#[derive(Debug, Clone)]
pub(crate) struct HFrame {
    pub pelvis: Point3<f64>,
    /// World orientation of the frame the robot's base follows.
    pub torso: UnitQuaternion<f64>,
    pub head_in_torso: UnitQuaternion<f64>,
    /// The human chest relative to `torso`: half the spine's bend in the halfway frame, the
    /// whole of it (chest relative to pelvis) after [`HFrame::for_spine`].
    pub chest_in_torso: UnitQuaternion<f64>,
    /// [side] the hand's rotation relative to the upper arm (both relative to the T-pose,
    /// so the identity with the arm straight in the T-pose): what a forearm twist and a
    /// wrist follow. Frame-free, so [`HFrame::for_spine`] leaves it.
    pub hand_in_upper: [UnitQuaternion<f64>; 2],
    /// [side][upper, lower] arm directions in the torso frame.
    pub arm: [[Vector3<f64>; 2]; 2],
    /// [side][thigh, shin] leg directions in the torso frame.
    pub leg: [[Vector3<f64>; 2]; 2],
    pub ankle: [Point3<f64>; 2],
    pub toe: [Point3<f64>; 2],
    /// Yaw of each foot (rad, from the foot segment's rotation).
    pub foot_yaw: [f64; 2],
    /// Weighted contact (0..1).
    pub contact: [f64; 2],
}

impl HFrame {
    /// The chest relative to the pelvis, as the segment rotations give it.
    pub fn spine_turn(&self) -> UnitQuaternion<f64> {
        self.chest_in_torso * self.chest_in_torso
    }

    /// The same frame for a robot with a spine: the base follows the human pelvis, the legs
    /// are in the pelvis frame, the arms and head in the chest frame, and `chest_in_torso`
    /// is the chest relative to the pelvis (what the spine reproduces). `bias` is the clip's
    /// mean spine turn ([`spine_bias`]), taken as the pelvis's: the spine follows the
    /// dancer's bend around their own mean posture.
    pub fn for_spine(&self, bias: &UnitQuaternion<f64>) -> HFrame {
        // torso = pelvis·h and chest = torso·h, with h = chest_in_torso (the halfway slerp).
        let half = self.chest_in_torso;
        let to_chest = half.inverse();
        // The pelvis with the bias taken out: pelvis·bias.
        let pelvis_in_torso = to_chest * bias;
        let to_pelvis = pelvis_in_torso.inverse();
        HFrame {
            torso: self.torso * pelvis_in_torso,
            head_in_torso: to_chest * self.head_in_torso,
            chest_in_torso: to_pelvis * half,
            arm: self.arm.map(|limb| limb.map(|d| to_chest * d)),
            leg: self.leg.map(|limb| limb.map(|d| to_pelvis * d)),
            ..self.clone()
        }
    }
}

/// The clip's mean chest-relative-to-pelvis turn (a sign-aligned quaternion mean). The
/// segment rotations of the sources' pelvis and chest carry each rig's own rest twist, which
/// no data fixes: a constant 54–63° pitch on the CMU dance, 25–30° roll on the AMP clip, a
/// 20° yaw on jesse_dance, against a few degrees for the SMPL-X and Perception Neuron
/// clips (`cargo run --release -p dancebot-retarget --example chest_bend -- CLIP`). The
/// spine follows the bend around it.
pub(crate) fn spine_bias(frames: &[HFrame]) -> UnitQuaternion<f64> {
    let Some(first) = frames.first() else {
        return UnitQuaternion::identity();
    };
    let reference = first.spine_turn().coords;
    let mut sum = nalgebra::Vector4::zeros();
    for frame in frames {
        let q = frame.spine_turn().coords;
        sum += if q.dot(&reference) < 0.0 { -q } else { q };
    }
    if sum.norm() > 1e-12 {
        UnitQuaternion::from_quaternion(nalgebra::Quaternion::from(sum))
    } else {
        UnitQuaternion::identity()
    }
}

/// Measures of the clip, from the data.
#[derive(Debug, Clone)]
pub(crate) struct HMeasures {
    pub ground_z: f64,
    pub ankle_height: f64,
    pub leg_length: f64,
    pub stand_pelvis_height: f64,
    pub hip_width: f64,
}

pub(crate) fn validate(view: &SegmentView, what: &str) -> Result<(), RetargetError> {
    if !(view.fps.is_finite() && view.fps > 0.0) {
        return Err(RetargetError::MotionFrameRate {
            what: what.to_string(),
            fps: view.fps,
        });
    }
    if view.frames.len() < 2 {
        return Err(RetargetError::TooFewFrames {
            what: what.to_string(),
            frames: view.frames.len(),
        });
    }
    for (t, frame) in view.frames.iter().enumerate() {
        for (i, seg) in frame.segments.iter().enumerate() {
            let quat = seg.rotation.quaternion();
            let ok = seg
                .start
                .iter()
                .chain(seg.end.iter())
                .chain(quat.coords.iter())
                .all(|value| value.is_finite());
            if !ok {
                return Err(RetargetError::MotionNotFinite {
                    what: what.to_string(),
                    frame: t,
                    segment: dancebot_motion::SEGMENTS[i],
                });
            }
        }
    }
    Ok(())
}

fn dir(from: &Point3<f64>, to: &Point3<f64>) -> Vector3<f64> {
    let delta = to - from;
    let length = delta.norm();
    if length > 1e-9 {
        delta / length
    } else {
        -Vector3::z()
    }
}

fn yaw_of(rot: &UnitQuaternion<f64>) -> f64 {
    let forward = rot * Vector3::x();
    forward.y.atan2(forward.x)
}

/// Features of every input frame.
fn raw_features(view: &SegmentView) -> Vec<HFrame> {
    view.frames
        .iter()
        .map(|frame| {
            let segment_of = |segment: Segment| frame.get(segment);
            let pelvis_rot = segment_of(Segment::Pelvis).rotation;
            let chest_rot = segment_of(Segment::Chest).rotation;
            let torso = pelvis_rot
                .try_slerp(&chest_rot, 0.5, 1e-9)
                .unwrap_or(pelvis_rot);
            let inv = torso.inverse();
            let local =
                |segment: Segment| inv * dir(&segment_of(segment).start, &segment_of(segment).end);
            HFrame {
                pelvis: segment_of(Segment::Pelvis).start,
                torso,
                head_in_torso: inv * segment_of(Segment::Head).rotation,
                chest_in_torso: inv * chest_rot,
                hand_in_upper: [
                    segment_of(Segment::LeftUpperArm).rotation.inverse()
                        * segment_of(Segment::LeftHand).rotation,
                    segment_of(Segment::RightUpperArm).rotation.inverse()
                        * segment_of(Segment::RightHand).rotation,
                ],
                arm: [
                    [local(Segment::LeftUpperArm), local(Segment::LeftLowerArm)],
                    [local(Segment::RightUpperArm), local(Segment::RightLowerArm)],
                ],
                leg: [
                    [local(Segment::LeftThigh), local(Segment::LeftShin)],
                    [local(Segment::RightThigh), local(Segment::RightShin)],
                ],
                ankle: [
                    segment_of(Segment::LeftFoot).start,
                    segment_of(Segment::RightFoot).start,
                ],
                toe: [
                    segment_of(Segment::LeftFoot).end,
                    segment_of(Segment::RightFoot).end,
                ],
                foot_yaw: [
                    yaw_of(&segment_of(Segment::LeftFoot).rotation),
                    yaw_of(&segment_of(Segment::RightFoot).rotation),
                ],
                contact: [frame.contact[0] as u8 as f64, frame.contact[1] as u8 as f64],
            }
        })
        .collect()
}

fn percentile(mut values: Vec<f64>, fraction: f64) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    values.sort_by(f64::total_cmp);
    let i = ((values.len() - 1) as f64 * fraction).round() as usize;
    values[i.min(values.len() - 1)]
}

pub(crate) fn measure(view: &SegmentView) -> HMeasures {
    let mut lows = Vec::new();
    let mut all_lows = Vec::new();
    for frame in &view.frames {
        for (side, seg) in [Segment::LeftFoot, Segment::RightFoot]
            .into_iter()
            .enumerate()
        {
            let foot = frame.get(seg);
            let low = foot.start.z.min(foot.end.z);
            all_lows.push(low);
            if frame.contact[side] {
                lows.push(low);
            }
        }
    }
    let ground_z = if lows.len() >= 4 {
        percentile(lows, 0.5)
    } else {
        percentile(all_lows, 0.02)
    };
    let mut ankle = Vec::new();
    for frame in &view.frames {
        for (side, seg) in [Segment::LeftFoot, Segment::RightFoot]
            .into_iter()
            .enumerate()
        {
            if frame.contact[side] {
                ankle.push(frame.get(seg).start.z - ground_z);
            }
        }
    }
    let ankle_height = if ankle.is_empty() {
        0.05
    } else {
        percentile(ankle, 0.5).max(0.0)
    };
    let len = |segment: Segment| {
        percentile(
            view.frames
                .iter()
                .map(|frame| (frame.get(segment).end - frame.get(segment).start).norm())
                .collect(),
            0.5,
        )
    };
    let leg_length = (len(Segment::LeftThigh)
        + len(Segment::LeftShin)
        + len(Segment::RightThigh)
        + len(Segment::RightShin))
        / 2.0
        + ankle_height;
    let stand = percentile(
        view.frames
            .iter()
            .map(|frame| frame.get(Segment::Pelvis).start.z - ground_z)
            .collect(),
        0.9,
    );
    let hip_width = percentile(
        view.frames
            .iter()
            .map(|frame| {
                (frame.get(Segment::LeftThigh).start - frame.get(Segment::RightThigh).start).norm()
            })
            .collect(),
        0.5,
    );
    HMeasures {
        ground_z,
        ankle_height,
        leg_length: leg_length.max(1e-3),
        stand_pelvis_height: stand,
        hip_width,
    }
}

/// Resamples to `fps` with a Gaussian of `sigma_s` seconds (never narrower than 0.7 input
/// frames, so upsampling interpolates).
pub(crate) fn resample(view: &SegmentView, fps: f64, sigma_s: f64) -> Vec<HFrame> {
    let raw = raw_features(view);
    let n_in = raw.len();
    let dur = (n_in - 1) as f64 / view.fps;
    let n_out = (dur * fps).floor() as usize + 1;
    let sigma = (sigma_s * view.fps).max(0.7);
    let half = (3.0 * sigma).ceil() as isize;
    (0..n_out)
        .map(|t| {
            let centre = t as f64 / fps * view.fps;
            let nearest = centre.round() as isize;
            let lo = (nearest - half).max(0) as usize;
            let hi = ((nearest + half) as usize).min(n_in - 1);
            let mut weight_sum = 0.0;
            let mut pelvis = Vector3::zeros();
            let mut ankle = [Vector3::zeros(); 2];
            let mut toe = [Vector3::zeros(); 2];
            let mut arm = [[Vector3::zeros(); 2]; 2];
            let mut leg = [[Vector3::zeros(); 2]; 2];
            let mut contact = [0.0; 2];
            let mut torso_sum = nalgebra::Vector4::zeros();
            let mut head_sum = nalgebra::Vector4::zeros();
            let mut chest_sum = nalgebra::Vector4::zeros();
            let mut hand_sum = [nalgebra::Vector4::zeros(); 2];
            let mut yaw = [nalgebra::Vector2::zeros(); 2];
            let ref_torso = raw[nearest.clamp(0, n_in as isize - 1) as usize]
                .torso
                .coords;
            let ref_head = raw[nearest.clamp(0, n_in as isize - 1) as usize]
                .head_in_torso
                .coords;
            let ref_chest = raw[nearest.clamp(0, n_in as isize - 1) as usize]
                .chest_in_torso
                .coords;
            let ref_hand = raw[nearest.clamp(0, n_in as isize - 1) as usize]
                .hand_in_upper
                .map(|q| q.coords);
            for (i, frame) in raw.iter().enumerate().take(hi + 1).skip(lo) {
                let weight = (-0.5 * ((i as f64 - centre) / sigma).powi(2)).exp();
                weight_sum += weight;
                pelvis += frame.pelvis.coords * weight;
                for s in 0..2 {
                    ankle[s] += frame.ankle[s].coords * weight;
                    toe[s] += frame.toe[s].coords * weight;
                    for k in 0..2 {
                        arm[s][k] += frame.arm[s][k] * weight;
                        leg[s][k] += frame.leg[s][k] * weight;
                    }
                    contact[s] += frame.contact[s] * weight;
                    yaw[s] +=
                        nalgebra::Vector2::new(frame.foot_yaw[s].cos(), frame.foot_yaw[s].sin())
                            * weight;
                }
                // Quaternion average with signs aligned to the window centre (q and -q are
                // the same rotation; flipped signs in the data must not cancel).
                let torso = frame.torso.coords;
                torso_sum += if torso.dot(&ref_torso) < 0.0 {
                    -torso
                } else {
                    torso
                } * weight;
                let head = frame.head_in_torso.coords;
                head_sum += if head.dot(&ref_head) < 0.0 {
                    -head
                } else {
                    head
                } * weight;
                for side in 0..2 {
                    let hand = frame.hand_in_upper[side].coords;
                    hand_sum[side] += if hand.dot(&ref_hand[side]) < 0.0 {
                        -hand
                    } else {
                        hand
                    } * weight;
                }
                let chest = frame.chest_in_torso.coords;
                chest_sum += if chest.dot(&ref_chest) < 0.0 {
                    -chest
                } else {
                    chest
                } * weight;
            }
            let unit = |vec: Vector3<f64>| {
                if vec.norm() > 1e-9 {
                    vec.normalize()
                } else {
                    -Vector3::z()
                }
            };
            let quat = |sum: nalgebra::Vector4<f64>| {
                if sum.norm() > 1e-12 {
                    UnitQuaternion::from_quaternion(nalgebra::Quaternion::from(sum))
                } else {
                    UnitQuaternion::identity()
                }
            };
            HFrame {
                pelvis: Point3::from(pelvis / weight_sum),
                torso: quat(torso_sum),
                head_in_torso: quat(head_sum),
                chest_in_torso: quat(chest_sum),
                hand_in_upper: hand_sum.map(quat),
                arm: [
                    [unit(arm[0][0]), unit(arm[0][1])],
                    [unit(arm[1][0]), unit(arm[1][1])],
                ],
                leg: [
                    [unit(leg[0][0]), unit(leg[0][1])],
                    [unit(leg[1][0]), unit(leg[1][1])],
                ],
                ankle: [
                    Point3::from(ankle[0] / weight_sum),
                    Point3::from(ankle[1] / weight_sum),
                ],
                toe: [
                    Point3::from(toe[0] / weight_sum),
                    Point3::from(toe[1] / weight_sum),
                ],
                foot_yaw: [yaw[0].y.atan2(yaw[0].x), yaw[1].y.atan2(yaw[1].x)],
                contact: [contact[0] / weight_sum, contact[1] / weight_sum],
            }
        })
        .collect()
}
