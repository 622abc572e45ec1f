//! [`Trajectory`]: what the retargeter produces and the simulator and servo player consume.

use crate::error::RetargetError;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::Path;

/// Where a trajectory came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Provenance {
    /// The motion it was made from (file path or generator name).
    pub source: String,
    /// Robot profile name.
    pub robot: String,
    /// Program and version that wrote it, e.g. `dancebot-retarget 0.1.0`.
    pub generator: String,
    /// Free-form notes (options used, attenuated spans).
    #[serde(default)]
    pub notes: Vec<String>,
}

/// A robot joint trajectory at a fixed frame rate.
///
/// Invariants (checked by [`Trajectory::validate`], so a loaded one is known good):
/// every per-frame vector has `frames()` entries, each `angles` row has one value per
/// joint name, everything is finite, `fps > 0`, beat marks are valid frame indices.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trajectory {
    /// Joint names, the column order of `angles` (the robot profile's order).
    pub joint_names: Vec<String>,
    /// Frames per second.
    pub fps: f64,
    /// T × J joint angles (rad, URDF convention).
    pub angles: Vec<Vec<f64>>,
    /// Per frame, the floating base pose the angles imply with the stance feet planted:
    /// position (m, world, z-up, ground at z = 0) and orientation quaternion `[w, x, y, z]`.
    pub base_position: Vec<[f64; 3]>,
    pub base_orientation: Vec<[f64; 4]>,
    /// Per frame, left and right foot planted (flat, not slipping).
    pub stance: Vec<[bool; 2]>,
    /// Per frame, the balance margin (m, negative = outside): the signed distance of the
    /// centre of mass's ground projection inside the support polygon of both feet; on
    /// one foot, the cart-table zero-moment point's inside the stance foot (a dynamic
    /// step balances on it while the COM swings between the feet).
    pub com_margin_m: Vec<f64>,
    /// Frame indices of musical beats (kept on time by the retargeter).
    pub beats: Vec<usize>,
    /// Where it came from.
    pub provenance: Provenance,
}

impl Trajectory {
    /// Number of frames.
    pub fn frames(&self) -> usize {
        self.angles.len()
    }

    /// Duration in seconds.
    pub fn duration_s(&self) -> f64 {
        self.frames() as f64 / self.fps
    }

    /// The floating base pose of frame `i` (world), from `base_position` and
    /// `base_orientation` (normalised).
    /// The frames around time `t_s` (clamped to the clip) and how far past the first it is:
    /// `(i, j, a)` with the value at `t_s` = frame i + a·(frame j − frame i). The one rule
    /// the MuJoCo check and the balance reference sample by.
    pub fn bracket(&self, t_s: f64) -> (usize, usize, f64) {
        let n = self.frames();
        let x = (t_s * self.fps).clamp(0.0, (n - 1) as f64);
        let i = (x.floor() as usize).min(n - 1);
        (i, (i + 1).min(n - 1), x - i as f64)
    }

    /// Frame in force at time `t_s` (for per-frame flags like stance).
    pub fn frame_at(&self, t_s: f64) -> usize {
        ((t_s * self.fps + 1e-9).floor().max(0.0) as usize).min(self.frames() - 1)
    }

    pub fn base_pose(&self, i: usize) -> Isometry3<f64> {
        let p = self.base_position[i];
        let q = self.base_orientation[i];
        Isometry3::from_parts(
            Translation3::new(p[0], p[1], p[2]),
            UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3])),
        )
    }

    /// Checks the invariants; `what` names the file or producer for the error.
    pub fn validate(&self, what: &str) -> Result<(), RetargetError> {
        let bad = |problem: String| RetargetError::Trajectory {
            what: what.to_string(),
            problem,
        };
        if !(self.fps.is_finite() && self.fps > 0.0) {
            return Err(bad(format!("fps {} is not a positive number", self.fps)));
        }
        let t = self.frames();
        if t == 0 {
            return Err(bad("no frames".into()));
        }
        for (name, n) in [
            ("base_position", self.base_position.len()),
            ("base_orientation", self.base_orientation.len()),
            ("stance", self.stance.len()),
            ("com_margin_m", self.com_margin_m.len()),
        ] {
            if n != t {
                return Err(bad(format!("{name} has {n} frames, angles has {t}")));
            }
        }
        let j = self.joint_names.len();
        for (i, row) in self.angles.iter().enumerate() {
            if row.len() != j {
                return Err(bad(format!(
                    "frame {i} has {} angles for {j} joints",
                    row.len()
                )));
            }
            if row.iter().any(|v| !v.is_finite()) {
                return Err(bad(format!("frame {i} has a non-finite angle")));
            }
        }
        for (i, (p, q)) in self
            .base_position
            .iter()
            .zip(&self.base_orientation)
            .enumerate()
        {
            if p.iter().chain(q.iter()).any(|v| !v.is_finite()) {
                return Err(bad(format!("frame {i} has a non-finite base pose")));
            }
            let n: f64 = q.iter().map(|v| v * v).sum::<f64>().sqrt();
            if (n - 1.0).abs() > 1e-6 {
                return Err(bad(format!(
                    "frame {i}: base orientation is not a unit quaternion (norm {n})"
                )));
            }
        }
        if let Some(b) = self.beats.iter().find(|&&b| b >= t) {
            return Err(bad(format!(
                "beat mark {b} is past the last frame {}",
                t - 1
            )));
        }
        if self.com_margin_m.iter().any(|v| !v.is_finite()) {
            return Err(bad("non-finite COM margin".into()));
        }
        Ok(())
    }

    /// Index of a joint column by name.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joint_names.iter().position(|n| n == name)
    }

    /// Writes the trajectory as JSON.
    pub fn save_json(&self, path: &Path) -> Result<(), RetargetError> {
        let text = serde_json::to_string(self).map_err(|e| RetargetError::Parse {
            path: path.to_path_buf(),
            problem: e.to_string(),
        })?;
        std::fs::write(path, text).map_err(|source| RetargetError::Io {
            path: path.to_path_buf(),
            source,
        })
    }

    /// Reads and validates a JSON trajectory.
    pub fn load_json(path: &Path) -> Result<Trajectory, RetargetError> {
        let text = std::fs::read_to_string(path).map_err(|source| RetargetError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let t: Trajectory = serde_json::from_str(&text).map_err(|e| RetargetError::Parse {
            path: path.to_path_buf(),
            problem: format!("not a trajectory: {e}"),
        })?;
        t.validate(&path.display().to_string())?;
        Ok(t)
    }

    /// CSV text: `frame,t_s,<joints...>,stance_left,stance_right,com_margin_m,beat`.
    pub fn to_csv(&self) -> String {
        let mut s = String::from("frame,t_s");
        for n in &self.joint_names {
            s.push(',');
            s.push_str(n);
        }
        s.push_str(",stance_left,stance_right,com_margin_m,beat\n");
        for (i, row) in self.angles.iter().enumerate() {
            let _ = write!(s, "{i},{:.6}", i as f64 / self.fps);
            for v in row {
                let _ = write!(s, ",{v:.6}");
            }
            let [l, r] = self.stance[i];
            let beat = self.beats.contains(&i);
            let _ = writeln!(
                s,
                ",{},{},{:.6},{}",
                l as u8, r as u8, self.com_margin_m[i], beat as u8
            );
        }
        s
    }

    /// Writes [`Trajectory::to_csv`] to a file.
    pub fn save_csv(&self, path: &Path) -> Result<(), RetargetError> {
        std::fs::write(path, self.to_csv()).map_err(|source| RetargetError::Io {
            path: path.to_path_buf(),
            source,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small() -> Trajectory {
        Trajectory {
            joint_names: vec!["a".into(), "b".into()],
            fps: 50.0,
            angles: vec![vec![0.1, -0.2], vec![0.15, -0.25], vec![0.2, -0.3]],
            base_position: vec![[0.0, 0.0, 0.25]; 3],
            base_orientation: vec![[1.0, 0.0, 0.0, 0.0]; 3],
            stance: vec![[true, true], [true, false], [true, true]],
            com_margin_m: vec![0.02, 0.015, 0.02],
            beats: vec![1],
            provenance: Provenance {
                source: "test".into(),
                robot: "op3".into(),
                generator: "t".into(),
                notes: vec![],
            },
        }
    }

    #[test]
    fn json_round_trip_is_exact_and_validated() {
        let dir = std::env::temp_dir().join(format!("dancebot-traj-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("t.json");
        let t = small();
        t.save_json(&p).unwrap();
        assert_eq!(Trajectory::load_json(&p).unwrap(), t);
        let mut bad = t.clone();
        bad.angles[1].pop();
        bad.save_json(&p).unwrap();
        let e = Trajectory::load_json(&p).unwrap_err().to_string();
        assert!(
            e.contains("t.json") && e.contains("frame 1 has 1 angles"),
            "{e}"
        );
    }

    #[test]
    fn csv_has_one_row_per_frame_and_marks_beats() {
        let csv = small().to_csv();
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(
            lines[0],
            "frame,t_s,a,b,stance_left,stance_right,com_margin_m,beat"
        );
        assert_eq!(lines.len(), 4);
        assert_eq!(lines[2], "1,0.020000,0.150000,-0.250000,1,0,0.015000,1");
    }
}
