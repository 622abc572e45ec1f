//! Sampling a trajectory between frames, as the servo player does.
//!
//! Linear interpolation between neighbouring frames: it never leaves the range of the two
//! frames, so it never passes a joint limit or the frame-to-frame speed the retargeter
//! already checked. The frame rule is `Trajectory::bracket` / `Trajectory::frame_at`, the
//! one the balance stabilizer's reference uses too.

use dancebot_retarget::Trajectory;

/// Joint angles at time `t_s` (clamped to the clip) into `out`.
pub fn sample_into(traj: &Trajectory, t_s: f64, out: &mut [f64]) {
    let (i, j, a) = traj.bracket(t_s);
    for ((o, p), q) in out.iter_mut().zip(&traj.angles[i]).zip(&traj.angles[j]) {
        *o = p + a * (q - p);
    }
}

/// Each joint `i` at `t_s + lead_s[i]` (commands sent ahead of the plan by the servos' lag).
pub fn sample_ahead(traj: &Trajectory, t_s: f64, lead_s: &[f64], out: &mut [f64]) {
    for (i, (o, lead)) in out.iter_mut().zip(lead_s).enumerate() {
        *o = angle_at(traj, t_s + lead, i);
    }
}

/// Joint `j`'s angle at `t_s`, interpolated as [`sample_into`] does.
pub(crate) fn angle_at(traj: &Trajectory, t_s: f64, j: usize) -> f64 {
    let (a, b, w) = traj.bracket(t_s);
    traj.angles[a][j] + w * (traj.angles[b][j] - traj.angles[a][j])
}

/// Frame index in force at time `t_s` (for per-frame flags like stance).
pub fn frame_at(traj: &Trajectory, t_s: f64) -> usize {
    traj.frame_at(t_s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use dancebot_retarget::Provenance;

    /// A 10-fps trajectory of these joint columns, each row `angles[k]` for every joint.
    fn traj(joints: &[&str], angles: &[f64]) -> Trajectory {
        let n = angles.len();
        Trajectory {
            joint_names: joints.iter().map(|j| j.to_string()).collect(),
            fps: 10.0,
            angles: angles.iter().map(|&a| vec![a; joints.len()]).collect(),
            base_position: vec![[0.0; 3]; n],
            base_orientation: vec![[1.0, 0.0, 0.0, 0.0]; n],
            stance: vec![[true; 2]; n],
            com_margin_m: vec![0.0; n],
            beats: vec![],
            provenance: Provenance::default(),
        }
    }

    #[test]
    fn interpolates_linearly_and_clamps() {
        let t = traj(&["a"], &[0.0, 1.0, 3.0]);
        let mut o = [0.0];
        sample_into(&t, 0.05, &mut o);
        assert!((o[0] - 0.5).abs() < 1e-12);
        sample_into(&t, 0.15, &mut o);
        assert!((o[0] - 2.0).abs() < 1e-12);
        sample_into(&t, 5.0, &mut o);
        assert_eq!(o[0], 3.0);
        sample_into(&t, -1.0, &mut o);
        assert_eq!(o[0], 0.0);
        assert_eq!(frame_at(&t, 0.1), 1);
        assert_eq!(frame_at(&t, 99.0), 2);
    }

    #[test]
    fn each_joint_is_sampled_its_own_lead_ahead() {
        let t = traj(&["arm", "leg"], &[0.0, 1.0, 3.0]);
        let mut o = [0.0; 2];
        sample_ahead(&t, 0.05, &[0.1, 0.0], &mut o);
        assert!(
            (o[0] - 2.0).abs() < 1e-12 && (o[1] - 0.5).abs() < 1e-12,
            "{o:?}"
        );
        // Past the end the commands hold the last frame.
        sample_ahead(&t, 0.18, &[0.065, 0.0], &mut o);
        assert!(
            (o[0] - 3.0).abs() < 1e-12 && (o[1] - 2.6).abs() < 1e-12,
            "{o:?}"
        );
    }
}
