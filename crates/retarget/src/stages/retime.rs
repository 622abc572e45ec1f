//! Time-warp before amplitude: between two beats the arms and head may take their moves at
//! another pace, so long as each beat's pose stays on its beat. Where the dancer's move is
//! faster than the servos allow, it is stretched over the time the dancer spent holding or
//! moving slowly around it within the same beat interval (it starts earlier or ends later),
//! and only what no re-timing can fit is left for the amplitude reduction to shrink.
//!
//! One time map serves the whole upper body, so arms that move together stay together. Per
//! beat interval, each source frame step gets the duration its fastest joint needs at the
//! servo's bound (speed, and acceleration, which re-timing by a factor k divides by k²);
//! steps that need less than a frame are shortened evenly to pay for it, never below the
//! duration they need. The durations are smoothed so the pace changes gently, the interval
//! keeps its length exactly, and the motion is resampled on the new times.

use super::{Clip, HEADROOM};
use crate::setup::Setup;

/// The upper body on its new times, and how much was re-timed.
pub(crate) struct Retimed {
    /// Joint angles per frame (upper-body columns re-timed, the rest as given).
    pub out: Vec<Vec<f64>>,
    /// Per output frame, the source time it shows (in frames).
    pub source_frame: Vec<f64>,
    /// Beat intervals re-timed, and intervals whose moves would not fit even with every
    /// step at its bound (left as the dancer timed them, for the amplitude reduction).
    pub intervals: usize,
    pub intervals_short: usize,
}

impl Retimed {
    /// Frames shown more than half a frame away from their own time.
    pub fn frames_moved(&self) -> usize {
        (self.source_frame.iter().enumerate())
            .filter(|(t, &s)| (s - *t as f64).abs() > 0.5)
            .count()
    }

    /// Largest shift between a frame and the source time it shows (frames).
    pub fn shift_max(&self) -> f64 {
        (self.source_frame.iter().enumerate())
            .map(|(t, &s)| (s - t as f64).abs())
            .fold(0.0, f64::max)
    }
}

/// How fast a re-timed step may be at most, relative to the dancer's: speeding the slow
/// parts up by more would turn a hold into a jerk.
const MAX_SPEED_UP: f64 = 2.0;

/// Gaussian σ (frames) of the smoothing of the step durations.
const PACE_SMOOTHING: f64 = 2.0;

/// Fraction of the bounds the re-timing aims for: below the amplitude reduction's, because
/// the smoothing and the resampling add a little speed and acceleration of their own.
const AIM: f64 = 0.9 * HEADROOM;

pub(crate) fn retime(setup: &Setup, clip: &Clip, beats: &[usize], raw: &[Vec<f64>]) -> Retimed {
    let n = raw.len();
    let mut dofs: Vec<usize> = setup.arms.iter().flat_map(|a| a.dofs.clone()).collect();
    if let Some((head, _)) = &setup.head {
        dofs.extend(&head.dofs);
    }
    dofs.extend(setup.robot.spine_joints());
    let mut source_frame: Vec<f64> = (0..n).map(|t| t as f64).collect();
    let (mut intervals, mut intervals_short) = (0, 0);
    // Only where the robot is at full amplitude: the start and end fades are the
    // robot's own, not the dancer's.
    let full = |t: usize| clip.ramp[t] >= 1.0;
    for pair in beats.windows(2) {
        let (b0, b1) = (pair[0], pair[1]);
        if b1 <= b0 + 2 || b1 >= n || !full(b0) || !full(b1) {
            continue;
        }
        let need: Vec<f64> = (b0..b1).map(|i| step_need(setup, raw, &dofs, i)).collect();
        if need.iter().all(|&k| k <= 1.0) {
            continue;
        }
        let span = (b1 - b0) as f64;
        let durations = match fit_durations(&need, span) {
            Some(d) => d,
            None => {
                // Even every step at its bound does not fit: nothing slow to borrow from.
                // Spreading the interval by need was tried and kept less amplitude (the
                // slow steps sped up add acceleration of their own); the amplitude
                // reduction takes the whole interval as the dancer timed it.
                intervals_short += 1;
                continue;
            }
        };
        intervals += 1;
        let durations = smooth_keeping_sum(&durations, PACE_SMOOTHING, span);
        // Output frame b0 + τ shows the source time where the cumulative duration is τ.
        let mut cumulative = vec![0.0; durations.len() + 1];
        for (i, d) in durations.iter().enumerate() {
            cumulative[i + 1] = cumulative[i] + d;
        }
        for t in b0 + 1..b1 {
            let tau = (t - b0) as f64;
            let i = cumulative
                .partition_point(|&c| c <= tau)
                .clamp(1, durations.len())
                - 1;
            let within = ((tau - cumulative[i]) / durations[i]).clamp(0.0, 1.0);
            source_frame[t] = (b0 + i) as f64 + within;
        }
    }
    let mut out = raw.to_vec();
    for t in 0..n {
        let s = source_frame[t];
        if (s - t as f64).abs() < 1e-12 {
            continue;
        }
        let i = (s.floor() as usize).min(n - 1);
        let j = (i + 1).min(n - 1);
        let w = s - i as f64;
        for &d in &dofs {
            out[t][d] = raw[i][d] + w * (raw[j][d] - raw[i][d]);
        }
    }
    Retimed {
        out,
        source_frame,
        intervals,
        intervals_short,
    }
}

/// How many frames source step `i → i+1` needs at the bounds (1 = as the dancer did it):
/// its speed over the speed bound, or the root of its acceleration over the acceleration
/// bound, whichever asks more, over the chain's joints.
fn step_need(setup: &Setup, raw: &[Vec<f64>], dofs: &[usize], i: usize) -> f64 {
    let dt = setup.dt;
    let mut need: f64 = 0.0;
    for &d in dofs {
        let speed = (raw[i + 1][d] - raw[i][d]).abs() / dt;
        need = need.max(speed / (AIM * setup.vmax[d]));
        // The acceleration at both ends of the step.
        for c in [i, i + 1] {
            if c >= 1 && c + 1 < raw.len() {
                let accel = (raw[c + 1][d] - 2.0 * raw[c][d] + raw[c - 1][d]).abs() / (dt * dt);
                need = need.max((accel / (AIM * setup.amax[d])).sqrt());
            }
        }
    }
    need
}

/// Step durations (frames) summing to `span`: each at least its need and at least
/// 1/[`MAX_SPEED_UP`], the steps with room shortened by one common factor. `None` when the
/// needs alone do not fit.
fn fit_durations(need: &[f64], span: f64) -> Option<Vec<f64>> {
    let floor = 1.0 / MAX_SPEED_UP;
    let at = |scale: f64| -> Vec<f64> { need.iter().map(|&k| k.max(scale).max(floor)).collect() };
    let sum = |d: &[f64]| d.iter().sum::<f64>();
    if sum(&at(floor)) > span {
        return None;
    }
    // Σ max(need, s) grows with s from ≤ span (at the floor) to ≥ span (at 1).
    let (mut lo, mut hi) = (floor, 1.0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if sum(&at(mid)) > span {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let mut d = at(lo);
    let total = sum(&d);
    // Whatever the bisection left goes to the steps that were shortened.
    let slack = span - total;
    let free: Vec<usize> = (0..d.len()).filter(|&i| d[i] > need[i] + 1e-12).collect();
    if !free.is_empty() {
        for &i in &free {
            d[i] += slack / free.len() as f64;
        }
    } else if let Some(last) = d.last_mut() {
        *last += slack;
    }
    Some(d)
}

/// Gaussian smoothing of the durations, rescaled so they still sum to `span`.
fn smooth_keeping_sum(d: &[f64], sigma: f64, span: f64) -> Vec<f64> {
    let smoothed = crate::plan::smooth(d, sigma);
    let total: f64 = smoothed.iter().sum();
    smoothed.iter().map(|&x| x * span / total).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fast_move_takes_the_time_of_the_hold_beside_it() {
        // Ten steps: two need 3 frames each, the rest nothing: the fast ones get their
        // 3 frames and the eight others share the remaining 4.
        let mut need = vec![0.1; 10];
        need[4] = 3.0;
        need[5] = 3.0;
        let d = fit_durations(&need, 10.0).unwrap();
        assert!((d.iter().sum::<f64>() - 10.0).abs() < 1e-9);
        assert!(d[4] >= 3.0 - 1e-9 && d[5] >= 3.0 - 1e-9);
        for i in [0, 1, 2, 3, 6, 7, 8, 9] {
            assert!((d[i] - 0.5).abs() < 1e-6, "{i}: {}", d[i]);
        }
    }

    #[test]
    fn moves_that_cannot_fit_are_refused() {
        let need = vec![2.5; 10];
        assert!(fit_durations(&need, 10.0).is_none());
        // Nor can the slow steps be sped up past twice the dancer's pace.
        let mut need = vec![0.0; 10];
        need[0] = 6.0;
        assert!(fit_durations(&need, 10.0).is_none());
        need[0] = 5.5;
        assert!(fit_durations(&need, 10.0).is_some());
    }

    #[test]
    fn smoothing_keeps_the_interval() {
        let d = [0.5, 0.5, 3.0, 3.0, 0.5, 0.5, 1.0, 1.0];
        let s = smooth_keeping_sum(&d, 2.0, 10.0);
        assert!((s.iter().sum::<f64>() - 10.0).abs() < 1e-9);
        assert!(s[2] < 3.0 && s[0] > 0.5);
    }
}
