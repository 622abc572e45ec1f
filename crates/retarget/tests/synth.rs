//! Synthetic human clips (key-segment views) for tests: a standing dancer with arm
//! waves, squats, sway, steps, and optional hostile perturbations.

use dancebot_motion::{SegmentFrame, SegmentPose, SegmentView};
use dancebot_retarget::external::nalgebra::{Point3, UnitQuaternion, Vector3};
use std::f64::consts::PI;

/// What the synthetic dancer does.
#[derive(Debug, Clone)]
pub struct Dance {
    pub fps: f64,
    pub seconds: f64,
    /// Arm wave amplitude (rad) and frequency (Hz).
    pub arm_amp: f64,
    pub arm_hz: f64,
    /// Squat depth (m) and frequency.
    pub squat_m: f64,
    pub squat_hz: f64,
    /// Lateral sway (m) and frequency.
    pub sway_m: f64,
    pub sway_hz: f64,
    /// Torso yaw / tilt amplitude (rad).
    pub twist: f64,
    /// Steps: every `step_every_s` one foot lifts for `step_s`, alternating, and lands
    /// `step_m` further along x.
    pub step_every_s: f64,
    pub step_s: f64,
    pub step_m: f64,
    /// Hostile: root (and everything) jumps by this vector at mid-clip.
    pub teleport: Vector3<f64>,
    /// Hostile: negate quaternion signs on odd frames.
    pub flip_quaternions: bool,
    /// Hostile: uniform noise (m) on every point, seeded.
    pub jitter_m: f64,
    pub seed: u64,
    /// Hostile: put a NaN at this frame.
    pub nan_at: Option<usize>,
}

impl Default for Dance {
    fn default() -> Self {
        Dance {
            fps: 30.0,
            seconds: 4.0,
            arm_amp: 0.8,
            arm_hz: 1.0,
            squat_m: 0.1,
            squat_hz: 0.5,
            sway_m: 0.05,
            sway_hz: 0.5,
            twist: 0.2,
            step_every_s: 0.0,
            step_s: 0.4,
            step_m: 0.2,
            teleport: Vector3::zeros(),
            flip_quaternions: false,
            jitter_m: 0.0,
            seed: 1,
            nan_at: None,
        }
    }
}

fn seg(start: Point3<f64>, end: Point3<f64>, rotation: UnitQuaternion<f64>) -> SegmentPose {
    SegmentPose {
        start,
        end,
        rotation,
    }
}

/// Two-link leg: knee bending forward for hip and ankle positions.
fn knee(hip: Point3<f64>, ankle: Point3<f64>, l: f64) -> Point3<f64> {
    let d = ankle - hip;
    let n = d.norm().min(2.0 * l - 1e-6);
    let mid = hip + d * 0.5;
    let h = (l * l - (n / 2.0).powi(2)).max(0.0).sqrt();
    let side = d.cross(&Vector3::y());
    let fwd = if side.norm() > 1e-9 {
        -side.normalize()
    } else {
        Vector3::x()
    };
    let fwd = if fwd.x < 0.0 { -fwd } else { fwd };
    mid + fwd * h
}

pub fn clip(d: &Dance) -> SegmentView {
    let n = (d.seconds * d.fps).round() as usize + 1;
    let mut state = d
        .seed
        .wrapping_mul(2862933555777941757)
        .wrapping_add(3037000493);
    let mut rnd = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    let leg_l = 0.42;
    let mut feet = [Point3::new(0.0, 0.1, 0.08), Point3::new(0.0, -0.1, 0.08)];
    let mut frames = Vec::with_capacity(n);
    for t in 0..n {
        let s = t as f64 / d.fps;
        let w = |hz: f64| (2.0 * PI * hz * s).sin();
        let off = if s >= d.seconds / 2.0 {
            d.teleport
        } else {
            Vector3::zeros()
        };
        // Steps: alternate feet; the lifted foot rises 8 cm and moves forward.
        let mut contact = [true, true];
        let mut lifted = feet;
        if d.step_every_s > 0.0 {
            let k = (s / d.step_every_s).floor() as usize;
            let phase = s - k as f64 * d.step_every_s;
            let side = k % 2;
            if k >= 1 && phase < d.step_s {
                let u = phase / d.step_s;
                contact[side] = false;
                lifted[side] = feet[side] + Vector3::new(d.step_m * u, 0.0, 0.08 * (PI * u).sin());
            } else if k >= 1 && phase >= d.step_s && phase < d.step_s + 1.0 / d.fps {
                feet[side].x += d.step_m;
                lifted = feet;
            }
        }
        let mean_x = (lifted[0].x + lifted[1].x) / 2.0;
        let yaw = d.twist * w(0.3);
        let torso =
            UnitQuaternion::from_euler_angles(0.5 * d.twist * w(0.7), 0.5 * d.twist * w(0.4), yaw);
        let pelvis = Point3::new(
            mean_x,
            d.sway_m * w(d.sway_hz),
            0.95 - d.squat_m * (0.5 - 0.5 * (2.0 * PI * d.squat_hz * s).cos()),
        );
        let chest = pelvis + torso * Vector3::new(0.0, 0.0, 0.5);
        let head_top = chest + torso * Vector3::new(0.0, 0.0, 0.25);
        let hips = [
            pelvis + torso * Vector3::new(0.0, 0.1, -0.05),
            pelvis + torso * Vector3::new(0.0, -0.1, -0.05),
        ];
        let mut segs = Vec::with_capacity(15);
        segs.push(seg(pelvis, chest, torso));
        segs.push(seg(
            chest,
            chest + torso * Vector3::new(0.0, 0.0, 0.1),
            torso,
        ));
        segs.push(seg(
            chest + torso * Vector3::new(0.0, 0.0, 0.1),
            head_top,
            torso * UnitQuaternion::from_euler_angles(0.0, 0.3 * w(0.5), 0.0),
        ));
        for side in 0..2 {
            let sy = if side == 0 { 1.0 } else { -1.0 };
            let sh = chest + torso * Vector3::new(0.0, 0.18 * sy, 0.0);
            // Arms from hanging down, waved forward/up and out.
            let a = d.arm_amp * w(d.arm_hz) + 0.3;
            let up = torso
                * Vector3::new(a.sin() * 0.7, sy * (0.3 + 0.5 * a.abs().sin()), -a.cos())
                    .normalize();
            let el = sh + up * 0.28;
            let fore =
                torso * Vector3::new(0.6, sy * 0.2, -0.5 + 0.6 * w(d.arm_hz * 2.0)).normalize();
            let wr = el + fore * 0.25;
            segs.push(seg(sh, el, torso));
            segs.push(seg(el, wr, torso));
            segs.push(seg(wr, wr + fore * 0.08, torso));
        }
        for side in 0..2 {
            let ankle = lifted[side];
            let k = knee(hips[side], ankle, leg_l);
            let toe = ankle + Vector3::new(0.15, 0.0, -0.06);
            let rot = UnitQuaternion::from_euler_angles(0.0, 0.0, 0.0);
            segs.push(seg(hips[side], k, torso));
            segs.push(seg(k, ankle, torso));
            segs.push(seg(ankle, toe, rot));
        }
        let mut arr: [SegmentPose; 15] = std::array::from_fn(|i| segs[i]);
        for p in arr.iter_mut() {
            p.start += off;
            p.end += off;
            if d.jitter_m > 0.0 {
                p.start += Vector3::new(rnd(), rnd(), rnd()) * d.jitter_m;
                p.end += Vector3::new(rnd(), rnd(), rnd()) * d.jitter_m;
            }
            if d.flip_quaternions && t % 2 == 1 {
                p.rotation = UnitQuaternion::new_unchecked(-p.rotation.into_inner());
            }
        }
        if d.nan_at == Some(t) {
            arr[4].end.x = f64::NAN;
        }
        frames.push(SegmentFrame {
            segments: arr,
            contact,
        });
    }
    SegmentView { fps: d.fps, frames }
}
