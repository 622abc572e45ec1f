//! Sampling a trajectory between frames, as the servo player does.
//!
//! Linear interpolation between neighbouring frames: it never leaves the range of the two
//! frames, so it never passes a joint limit or the frame-to-frame speed the retargeter
//! already checked. (Temporary home: this belongs on `Trajectory` in dancebot-retarget so
//! the player and the simulator share one function; see the sim report.)

use dancebot_retarget::Trajectory;

/// Joint angles at time `t_s` (clamped to the clip) into `out`.
pub fn sample_into(traj: &Trajectory, t_s: f64, out: &mut [f64]) {
    let n = traj.frames();
    let x = (t_s * traj.fps).clamp(0.0, (n - 1) as f64);
    let i = (x.floor() as usize).min(n - 1);
    let j = (i + 1).min(n - 1);
    let a = x - i as f64;
    for ((o, p), q) in out.iter_mut().zip(&traj.angles[i]).zip(&traj.angles[j]) {
        *o = p + a * (q - p);
    }
}

/// Frame index in force at time `t_s` (for per-frame flags like stance).
pub fn frame_at(traj: &Trajectory, t_s: f64) -> usize {
    ((t_s * traj.fps + 1e-9).floor().max(0.0) as usize).min(traj.frames() - 1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use dancebot_retarget::Provenance;

    #[test]
    fn interpolates_linearly_and_clamps() {
        let t = Trajectory {
            joint_names: vec!["a".into()],
            fps: 10.0,
            angles: vec![vec![0.0], vec![1.0], vec![3.0]],
            base_position: vec![[0.0; 3]; 3],
            base_orientation: vec![[1.0, 0.0, 0.0, 0.0]; 3],
            stance: vec![[true; 2]; 3],
            com_margin_m: vec![0.0; 3],
            beats: vec![],
            provenance: Provenance::default(),
        };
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
}
