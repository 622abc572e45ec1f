//! Frame-rate conversion of a [`Motion`]: slerp for rotations, linear for translation,
//! nearest frame for contacts.

use crate::rotation::{axis_angle_to_quaternion, quaternion_to_axis_angle, slerp};
use crate::Motion;
use nalgebra::{UnitQuaternion, Vector3};

impl Motion {
    /// The same motion sampled at `fps` (same duration; frame 0 stays frame 0). Returns
    /// a clone when the rate already matches or the motion is empty.
    pub fn resample(&self, fps: f64) -> Motion {
        if self.is_empty() || !(fps.is_finite() && fps > 0.0) || (fps - self.fps).abs() < 1e-9 {
            return self.clone();
        }
        let n_out = ((self.len() as f64) * fps / self.fps).round().max(1.0) as usize;
        let last = self.len() - 1;
        let quats: Vec<Vec<UnitQuaternion<f64>>> = self
            .poses
            .iter()
            .map(|p| {
                p.iter()
                    .map(|aa| {
                        UnitQuaternion::from_quaternion(axis_angle_to_quaternion(&Vector3::from(
                            *aa,
                        )))
                    })
                    .collect()
            })
            .collect();
        let mut out = Motion {
            fps,
            poses: Vec::with_capacity(n_out),
            trans: Vec::with_capacity(n_out),
            contacts: Vec::new(),
            format: self.format.clone(),
        };
        for i in 0..n_out {
            let x = (i as f64 * self.fps / fps).min(last as f64);
            let a = x.floor() as usize;
            let b = (a + 1).min(last);
            let w = x - a as f64;
            let mut pose = self.poses[a];
            for (j, slot) in pose.iter_mut().enumerate() {
                let q = slerp(&quats[a][j], &quats[b][j], w);
                let aa = quaternion_to_axis_angle(q.quaternion());
                *slot = [aa.x, aa.y, aa.z];
            }
            out.poses.push(pose);
            let (ta, tb) = (self.trans[a], self.trans[b]);
            out.trans
                .push(std::array::from_fn(|k| ta[k] + (tb[k] - ta[k]) * w));
            if self.contacts.len() == self.len() {
                out.contacts
                    .push(self.contacts[if w < 0.5 { a } else { b }]);
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use crate::{Motion, MotionFormat};

    fn ramp(n: usize, fps: f64) -> Motion {
        Motion {
            fps,
            poses: (0..n)
                .map(|t| {
                    let mut p = [[0.0; 3]; 52];
                    p[4] = [t as f64 / n as f64, 0.0, 0.0];
                    p
                })
                .collect(),
            trans: (0..n).map(|t| [t as f64, 0.0, 0.0]).collect(),
            contacts: Vec::new(),
            format: MotionFormat::Generated {
                generator: "test".into(),
            },
        }
    }

    #[test]
    fn halving_the_rate_keeps_duration_and_interpolates() {
        let m = ramp(120, 120.0).resample(30.0);
        assert_eq!(m.len(), 30);
        assert_eq!(m.fps, 30.0);
        // Frame 1 at 30 fps is frame 4 at 120 fps.
        assert!((m.trans[1][0] - 4.0).abs() < 1e-12);
        assert!((m.poses[1][4][0] - 4.0 / 120.0).abs() < 1e-12);
        // Upsampling interpolates between frames.
        let up = ramp(10, 10.0).resample(20.0);
        assert_eq!(up.len(), 20);
        assert!((up.trans[3][0] - 1.5).abs() < 1e-12);
    }
}
