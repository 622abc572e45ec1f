//! Physical metrics on any motion: PFC (EDGE `eval_pfc.calc_physical_score`), foot
//! skate, the kinematic beats of the spec §7 motion side, and the beat-alignment score.
//!
//! PFC: EDGE hard-codes up = z (index 2) although SMPL-X data are y-up. [`pfc`] takes the
//! up index so both readings exist: [`PfcUp::Official`] reproduces the published numbers
//! on y-up data, [`PfcUp::Correct`] uses the data's real up axis (the default).

use crate::segments::{Segment, SegmentView};
use crate::Motion;
use nalgebra::Vector3;

/// Which axis PFC treats as up.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum PfcUp {
    /// z, as EDGE/GCDance's code does whatever the data.
    Official,
    /// The data's own up axis.
    Correct,
}

/// PFC points of one frame: root (SMPL-X joint 0) and feet [7, 10, 8, 11] (left ankle,
/// left foot, right ankle, right foot).
pub type PfcFrame = [Vector3<f64>; 5];

/// PFC of one clip (× 10000, as reported), from 30-fps points with `up` the index of the
/// vertical axis. Per EDGE: root acceleration from second differences / DT², its up
/// component clamped at ≥ 0, norm divided by the clip maximum; horizontal foot speed
/// (per frame, not divided by DT) min over each foot's two joints; mean over frames of
/// minL · minR · a. Fewer than 3 frames gives 0; a root that never accelerates gives 0
/// instead of EDGE's 0/0.
pub fn pfc(points: &[PfcFrame], up: usize) -> f64 {
    const DT: f64 = 1.0 / 30.0;
    let n = points.len();
    if n < 3 {
        return 0.0;
    }
    let flat: Vec<usize> = (0..3).filter(|&i| i != up).collect();
    let mut acc: Vec<f64> = (0..n - 2)
        .map(|t| {
            let v0 = (points[t + 1][0] - points[t][0]) / DT;
            let v1 = (points[t + 2][0] - points[t + 1][0]) / DT;
            let mut a = (v1 - v0) / DT;
            a[up] = a[up].max(0.0);
            a.norm()
        })
        .collect();
    let max = acc.iter().copied().fold(0.0, f64::max);
    if max <= 0.0 {
        return 0.0;
    }
    for a in acc.iter_mut() {
        *a /= max;
    }
    let mut sum = 0.0;
    for t in 0..n - 2 {
        // EDGE: feet[2:] - feet[1:-1], i.e. frames t+2 and t+1.
        let speed = |k: usize| {
            let d = points[t + 2][k] - points[t + 1][k];
            (d[flat[0]] * d[flat[0]] + d[flat[1]] * d[flat[1]]).sqrt()
        };
        let left = speed(1).min(speed(2));
        let right = speed(3).min(speed(4));
        sum += left * right * acc[t];
    }
    sum / (n - 2) as f64 * 10000.0
}

/// PFC points from SMPL-X joints (T, 55, 3).
pub fn pfc_points_from_joints(joints: &[[[f64; 3]; 55]]) -> Vec<PfcFrame> {
    joints
        .iter()
        .map(|j| [0, 7, 10, 8, 11].map(|k| Vector3::from(j[k])))
        .collect()
}

/// PFC points from a segment view (z-up): pelvis start, ankles and toes.
pub fn pfc_points_from_view(v: &SegmentView) -> Vec<PfcFrame> {
    v.frames
        .iter()
        .map(|f| {
            let l = f.get(Segment::LeftFoot);
            let r = f.get(Segment::RightFoot);
            [f.get(Segment::Pelvis).start, l.start, l.end, r.start, r.end].map(|p| p.coords)
        })
        .collect()
}

/// Linear resampling of point frames to 30 fps (PFC's DT).
pub fn resample_points<const N: usize>(
    points: &[[Vector3<f64>; N]],
    fps: f64,
) -> Vec<[Vector3<f64>; N]> {
    if points.is_empty() || (fps - 30.0).abs() < 1e-9 {
        return points.to_vec();
    }
    let n_out = ((points.len() as f64) * 30.0 / fps).round().max(1.0) as usize;
    let last = points.len() - 1;
    (0..n_out)
        .map(|i| {
            let x = (i as f64 * fps / 30.0).min(last as f64);
            let a = x.floor() as usize;
            let b = (a + 1).min(last);
            let w = x - a as f64;
            std::array::from_fn(|k| points[a][k] * (1.0 - w) + points[b][k] * w)
        })
        .collect()
}

impl Motion {
    /// PFC of this SMPL-X motion (resampled to 30 fps). `Official` uses z as up on this
    /// y-up data, exactly as the published code; `Correct` uses y.
    pub fn pfc(&self, up: PfcUp) -> f64 {
        let m = self.resample(30.0);
        let pts = pfc_points_from_joints(&m.joints());
        pfc(&pts, if up == PfcUp::Official { 2 } else { 1 })
    }
}

/// PFC of a segment view (z-up, resampled to 30 fps).
pub fn view_pfc(v: &SegmentView) -> f64 {
    pfc(&resample_points(&pfc_points_from_view(v), v.fps), 2)
}

/// Foot skate of a segment view: horizontal speed of the lower foot point (ankle or toe)
/// while the view says the foot is in contact.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct FootSkate {
    /// Mean horizontal speed over contact frames, both feet, mm/s.
    pub mean_mm_s: f64,
    /// Mean horizontal travel per stance (a run of contact frames), mm.
    pub mean_mm_per_stance: f64,
    /// Number of stances, both feet.
    pub stances: usize,
    /// Fraction of frames in contact, left and right.
    pub contact_ratio: [f64; 2],
}

/// Computes [`FootSkate`].
pub fn foot_skate(v: &SegmentView) -> FootSkate {
    let n = v.frames.len();
    let mut speed_sum = 0.0;
    let mut speed_count = 0usize;
    let mut stance_sum = 0.0;
    let mut stances = 0usize;
    let mut ratio = [0.0; 2];
    for (side, seg) in [Segment::LeftFoot, Segment::RightFoot]
        .into_iter()
        .enumerate()
    {
        let low = |t: usize| {
            let p = v.frames[t].get(seg);
            if p.start.z < p.end.z {
                p.start
            } else {
                p.end
            }
        };
        let mut travel = 0.0;
        let mut in_stance = false;
        for t in 0..n {
            let c = v.frames[t].contact[side];
            if c {
                ratio[side] += 1.0;
            }
            if c && !in_stance {
                in_stance = true;
                travel = 0.0;
            }
            if c && t + 1 < n && v.frames[t + 1].contact[side] {
                let (a, b) = (low(t), low(t + 1));
                let d = ((b.x - a.x).powi(2) + (b.y - a.y).powi(2)).sqrt();
                speed_sum += d * v.fps;
                speed_count += 1;
                travel += d;
            }
            if in_stance && (!c || t + 1 == n) {
                in_stance = false;
                stance_sum += travel;
                stances += 1;
            }
        }
        ratio[side] /= n.max(1) as f64;
    }
    FootSkate {
        mean_mm_s: if speed_count > 0 {
            speed_sum / speed_count as f64 * 1000.0
        } else {
            0.0
        },
        mean_mm_per_stance: if stances > 0 {
            stance_sum / stances as f64 * 1000.0
        } else {
            0.0
        },
        stances,
        contact_ratio: ratio,
    }
}

/// Mean over joints of the frame-to-frame speed (‖p[t+1] − p[t]‖), T − 1 values.
pub fn kinetic_velocity<const J: usize>(joints: &[[[f64; 3]; J]]) -> Vec<f64> {
    joints
        .windows(2)
        .map(|w| {
            let s: f64 = (0..J)
                .map(|j| (Vector3::from(w[1][j]) - Vector3::from(w[0][j])).norm())
                .sum();
            s / J as f64
        })
        .collect()
}

/// `scipy.ndimage.gaussian_filter1d(x, sigma, mode='reflect', truncate=4.0)`.
pub fn gaussian_filter_reflect(x: &[f64], sigma: f64) -> Vec<f64> {
    let n = x.len();
    if n == 0 {
        return Vec::new();
    }
    let radius = (4.0 * sigma + 0.5) as isize;
    let mut w: Vec<f64> = (-radius..=radius)
        .map(|i| (-0.5 * (i as f64 / sigma).powi(2)).exp())
        .collect();
    let s: f64 = w.iter().sum();
    for v in w.iter_mut() {
        *v /= s;
    }
    // 'reflect' (d c b a | a b c d | d c b a): period 2n, mirrored about the edges.
    let idx = |i: isize| -> usize {
        let p = 2 * n as isize;
        let m = i.rem_euclid(p);
        if m < n as isize {
            m as usize
        } else {
            (p - 1 - m) as usize
        }
    };
    (0..n as isize)
        .map(|t| {
            (-radius..=radius)
                .map(|k| w[(k + radius) as usize] * x[idx(t + k)])
                .sum()
        })
        .collect()
}

/// Strict local minima (`scipy.signal.argrelextrema(x, np.less)`, order 1, mode 'clip':
/// the ends are never minima).
pub fn local_minima(x: &[f64]) -> Vec<usize> {
    (1..x.len().saturating_sub(1))
        .filter(|&i| x[i] < x[i - 1] && x[i] < x[i + 1])
        .collect()
}

/// Kinematic beats of posed joints (spec §7 motion side): frames where the σ=5 smoothed
/// mean joint speed has a local minimum.
pub fn kinematic_beats<const J: usize>(joints: &[[[f64; 3]; J]]) -> Vec<usize> {
    local_minima(&gaussian_filter_reflect(&kinetic_velocity(joints), 5.0))
}

/// Beat alignment score (GC `eval_beat.BA`): mean over music beats of
/// exp(−min_d (d − b)² / (2·9)) with d the motion beats (σ = 3 frames). No music beats
/// gives 0; no motion beats gives 0.
pub fn beat_alignment(music_beats: &[usize], motion_beats: &[usize]) -> f64 {
    if music_beats.is_empty() || motion_beats.is_empty() {
        return 0.0;
    }
    let s: f64 = music_beats
        .iter()
        .map(|&b| {
            let d2 = motion_beats
                .iter()
                .map(|&d| (d as f64 - b as f64).powi(2))
                .fold(f64::INFINITY, f64::min);
            (-d2 / 18.0).exp()
        })
        .sum();
    s / music_beats.len() as f64
}

impl Motion {
    /// Kinematic beats of this motion's SMPL-X joints (frame indices at its own rate).
    pub fn kinematic_beats(&self) -> Vec<usize> {
        kinematic_beats(&self.joints())
    }
}

/// AIST++/Bailando `extract_kinetic_features` (frame_time 1/60, up = y, sliding window
/// 2): per joint [mean horizontal KE, mean vertical KE, mean energy expenditure], in
/// joint order. `positions` is (T, J) points, as GC feeds it: body joints 0..21 (or hands
/// 25..54) minus the set's first joint at frame 0. Reproduces the upstream precedence bug
/// in the acceleration term (`v1 = p[k] - p[k-1] / frame_time`), which the published
/// FID_k numbers carry. Fewer than 3 frames give zeros.
// Index loops mirror the upstream window arithmetic (frames i+k-1, i+k, i+k+1).
#[allow(clippy::needless_range_loop)]
pub fn kinetic_features(positions: &[Vec<Vector3<f64>>]) -> Vec<f64> {
    const FRAME_TIME: f64 = 1.0 / 60.0;
    const WINDOW: isize = 2;
    let n = positions.len();
    let joints = positions.first().map_or(0, Vec::len);
    if n < 3 {
        return vec![0.0; 3 * joints];
    }
    let mut out = Vec::with_capacity(3 * joints);
    for j in 0..joints {
        let (mut hor, mut ver, mut energy) = (0.0, 0.0, 0.0);
        for i in 1..n as isize {
            // Mean velocity over the window (frames i+k-1 → i+k).
            let mut v = Vector3::zeros();
            let mut count = 0.0;
            for k in -WINDOW..=WINDOW {
                let (a, b) = (i + k - 1, i + k);
                if a < 0 || b >= n as isize {
                    continue;
                }
                v += positions[b as usize][j] - positions[a as usize][j];
                count += 1.0;
            }
            let v = v / (count * FRAME_TIME);
            hor += v.x * v.x + v.z * v.z;
            ver += v.y * v.y;
            let mut acc = Vector3::zeros();
            let mut count = 0.0;
            for k in -WINDOW..=WINDOW {
                let (a, b, c) = (i + k - 1, i + k, i + k + 1);
                if a < 0 || c >= n as isize {
                    continue;
                }
                let (pa, pb, pc) = (
                    positions[a as usize][j],
                    positions[b as usize][j],
                    positions[c as usize][j],
                );
                let v2 = (pc - pb) / FRAME_TIME;
                let v1 = pb - pa / FRAME_TIME; // sic (upstream)
                acc += (v2 - v1) / FRAME_TIME;
                count += 1.0;
            }
            energy += (acc / count).norm();
        }
        let m = (n - 1) as f64;
        out.extend([hor / m, ver / m, energy / m]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaussian_filter_preserves_constants_and_mass() {
        let x = vec![2.5; 50];
        assert!(gaussian_filter_reflect(&x, 5.0)
            .iter()
            .all(|v| (v - 2.5).abs() < 1e-12));
        // Reflect mode keeps the sum of an interior impulse.
        let mut imp = vec![0.0; 101];
        imp[50] = 1.0;
        let y = gaussian_filter_reflect(&imp, 5.0);
        assert!((y.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!(local_minima(&y).is_empty());
        assert_eq!(local_minima(&[3.0, 1.0, 2.0, 0.5, 0.5, 4.0]), vec![1]);
    }

    #[test]
    fn still_feet_give_zero_pfc_and_sliding_feet_do_not() {
        let mut pts: Vec<PfcFrame> = (0..30)
            .map(|t| {
                let y = 0.9 + 0.05 * (t as f64 * 0.7).sin();
                [
                    Vector3::new(0.0, y, 0.0),
                    Vector3::zeros(),
                    Vector3::zeros(),
                    Vector3::zeros(),
                    Vector3::zeros(),
                ]
            })
            .collect();
        assert_eq!(pfc(&pts, 1), 0.0);
        for (t, p) in pts.iter_mut().enumerate() {
            for foot in p.iter_mut().skip(1) {
                foot.x = 0.01 * t as f64;
            }
        }
        assert!(pfc(&pts, 1) > 0.0);
        assert_eq!(beat_alignment(&[10, 20], &[10, 20]), 1.0);
        assert!((beat_alignment(&[10], &[13]) - (-0.5f64).exp()).abs() < 1e-12);
    }
}
