//! The human side: features taken from the key-segment view, resampled (with a Gaussian
//! low-pass) to the robot's frame rate, and the clip's own measures (ground height, leg
//! length, standing pelvis height) taken from the data.

use crate::error::RetargetError;
use dancebot_motion::{Segment, SegmentView};
use nalgebra::{Point3, UnitQuaternion, Vector3};

/// One resampled human frame. Directions are unit vectors in the human torso frame.
#[derive(Debug, Clone)]
pub(crate) struct HFrame {
    pub pelvis: Point3<f64>,
    pub torso: UnitQuaternion<f64>,
    pub head_in_torso: UnitQuaternion<f64>,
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
    for (t, f) in view.frames.iter().enumerate() {
        for (s, seg) in f.segments.iter().enumerate() {
            let q = seg.rotation.quaternion();
            let ok = seg
                .start
                .iter()
                .chain(seg.end.iter())
                .chain(q.coords.iter())
                .all(|v| v.is_finite());
            if !ok {
                return Err(RetargetError::MotionNotFinite {
                    what: what.to_string(),
                    frame: t,
                    segment: dancebot_motion::SEGMENTS[s],
                });
            }
        }
    }
    Ok(())
}

fn dir(a: &Point3<f64>, b: &Point3<f64>) -> Vector3<f64> {
    let d = b - a;
    let n = d.norm();
    if n > 1e-9 {
        d / n
    } else {
        -Vector3::z()
    }
}

fn yaw_of(q: &UnitQuaternion<f64>) -> f64 {
    let x = q * Vector3::x();
    x.y.atan2(x.x)
}

/// Features of every input frame.
fn raw_features(view: &SegmentView) -> Vec<HFrame> {
    view.frames
        .iter()
        .map(|f| {
            let g = |s: Segment| f.get(s);
            let pelvis_rot = g(Segment::Pelvis).rotation;
            let chest_rot = g(Segment::Chest).rotation;
            let torso = pelvis_rot
                .try_slerp(&chest_rot, 0.5, 1e-9)
                .unwrap_or(pelvis_rot);
            let inv = torso.inverse();
            let local = |s: Segment| inv * dir(&g(s).start, &g(s).end);
            HFrame {
                pelvis: g(Segment::Pelvis).start,
                torso,
                head_in_torso: inv * g(Segment::Head).rotation,
                arm: [
                    [local(Segment::LeftUpperArm), local(Segment::LeftLowerArm)],
                    [local(Segment::RightUpperArm), local(Segment::RightLowerArm)],
                ],
                leg: [
                    [local(Segment::LeftThigh), local(Segment::LeftShin)],
                    [local(Segment::RightThigh), local(Segment::RightShin)],
                ],
                ankle: [g(Segment::LeftFoot).start, g(Segment::RightFoot).start],
                toe: [g(Segment::LeftFoot).end, g(Segment::RightFoot).end],
                foot_yaw: [
                    yaw_of(&g(Segment::LeftFoot).rotation),
                    yaw_of(&g(Segment::RightFoot).rotation),
                ],
                contact: [f.contact[0] as u8 as f64, f.contact[1] as u8 as f64],
            }
        })
        .collect()
}

fn percentile(mut v: Vec<f64>, p: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    let i = ((v.len() - 1) as f64 * p).round() as usize;
    v[i.min(v.len() - 1)]
}

pub(crate) fn measure(view: &SegmentView) -> HMeasures {
    let mut lows = Vec::new();
    let mut all_lows = Vec::new();
    for f in &view.frames {
        for (side, seg) in [Segment::LeftFoot, Segment::RightFoot]
            .into_iter()
            .enumerate()
        {
            let p = f.get(seg);
            let low = p.start.z.min(p.end.z);
            all_lows.push(low);
            if f.contact[side] {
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
    for f in &view.frames {
        for (side, seg) in [Segment::LeftFoot, Segment::RightFoot]
            .into_iter()
            .enumerate()
        {
            if f.contact[side] {
                ankle.push(f.get(seg).start.z - ground_z);
            }
        }
    }
    let ankle_height = if ankle.is_empty() {
        0.05
    } else {
        percentile(ankle, 0.5).max(0.0)
    };
    let len = |s: Segment| {
        percentile(
            view.frames
                .iter()
                .map(|f| (f.get(s).end - f.get(s).start).norm())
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
            .map(|f| f.get(Segment::Pelvis).start.z - ground_z)
            .collect(),
        0.9,
    );
    let hip_width = percentile(
        view.frames
            .iter()
            .map(|f| (f.get(Segment::LeftThigh).start - f.get(Segment::RightThigh).start).norm())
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
        .map(|k| {
            let c = k as f64 / fps * view.fps;
            let ci = c.round() as isize;
            let lo = (ci - half).max(0) as usize;
            let hi = ((ci + half) as usize).min(n_in - 1);
            let mut wsum = 0.0;
            let mut pelvis = Vector3::zeros();
            let mut ankle = [Vector3::zeros(); 2];
            let mut toe = [Vector3::zeros(); 2];
            let mut arm = [[Vector3::zeros(); 2]; 2];
            let mut leg = [[Vector3::zeros(); 2]; 2];
            let mut contact = [0.0; 2];
            let mut qt = nalgebra::Vector4::zeros();
            let mut qh = nalgebra::Vector4::zeros();
            let mut yaw = [nalgebra::Vector2::zeros(); 2];
            let ref_t = raw[ci.clamp(0, n_in as isize - 1) as usize].torso.coords;
            let ref_h = raw[ci.clamp(0, n_in as isize - 1) as usize]
                .head_in_torso
                .coords;
            for (i, f) in raw.iter().enumerate().take(hi + 1).skip(lo) {
                let w = (-0.5 * ((i as f64 - c) / sigma).powi(2)).exp();
                wsum += w;
                pelvis += f.pelvis.coords * w;
                for s in 0..2 {
                    ankle[s] += f.ankle[s].coords * w;
                    toe[s] += f.toe[s].coords * w;
                    for k in 0..2 {
                        arm[s][k] += f.arm[s][k] * w;
                        leg[s][k] += f.leg[s][k] * w;
                    }
                    contact[s] += f.contact[s] * w;
                    yaw[s] += nalgebra::Vector2::new(f.foot_yaw[s].cos(), f.foot_yaw[s].sin()) * w;
                }
                // Quaternion average with signs aligned to the window centre (q and -q are
                // the same rotation; flipped signs in the data must not cancel).
                let a = f.torso.coords;
                qt += if a.dot(&ref_t) < 0.0 { -a } else { a } * w;
                let b = f.head_in_torso.coords;
                qh += if b.dot(&ref_h) < 0.0 { -b } else { b } * w;
            }
            let unit = |v: Vector3<f64>| {
                if v.norm() > 1e-9 {
                    v.normalize()
                } else {
                    -Vector3::z()
                }
            };
            let quat = |v: nalgebra::Vector4<f64>| {
                if v.norm() > 1e-12 {
                    UnitQuaternion::from_quaternion(nalgebra::Quaternion::from(v))
                } else {
                    UnitQuaternion::identity()
                }
            };
            HFrame {
                pelvis: Point3::from(pelvis / wsum),
                torso: quat(qt),
                head_in_torso: quat(qh),
                arm: [
                    [unit(arm[0][0]), unit(arm[0][1])],
                    [unit(arm[1][0]), unit(arm[1][1])],
                ],
                leg: [
                    [unit(leg[0][0]), unit(leg[0][1])],
                    [unit(leg[1][0]), unit(leg[1][1])],
                ],
                ankle: [Point3::from(ankle[0] / wsum), Point3::from(ankle[1] / wsum)],
                toe: [Point3::from(toe[0] / wsum), Point3::from(toe[1] / wsum)],
                foot_yaw: [yaw[0].y.atan2(yaw[0].x), yaw[1].y.atan2(yaw[1].x)],
                contact: [contact[0] / wsum, contact[1] / wsum],
            }
        })
        .collect()
}
