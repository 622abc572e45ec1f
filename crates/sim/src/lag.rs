//! How far the servos' executed motion lags the plan in MuJoCo: per joint, the delay that
//! best lines the simulated joint velocity up with the planned one (cross-correlation with a
//! parabolic peak), the figure a profile's `command_lead_ms` comes from.

use dancebot_retarget::{Robot, Trajectory};

use crate::interp::angle_at;
use crate::mujoco::Mujoco;
use crate::physics::{run_mujoco, CheckOptions};
use crate::SimError;

/// Delays searched, either way (s).
const MAX_LAG_S: f64 = 0.4;

/// What [`measure_lag`] found.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Lag {
    /// The lead the run commanded with (ms): 0 measures the servos' own lag.
    pub command_lead_ms: f64,
    /// Per joint (profile order): name and lag behind the plan (ms); `None` for a joint that
    /// hardly moves (nothing to line up).
    pub joints: Vec<(String, Option<f64>)>,
    /// The arms' and head's lag, weighted by how much each joint moves (ms): what
    /// `command_lead_ms` should be when measured with a lead of 0.
    pub upper_body_ms: Option<f64>,
    pub legs_ms: Option<f64>,
}

/// Runs the MuJoCo check on `traj` with `opts` (its `command_lead_s`, else the robot's) and
/// measures each joint's lag behind the plan.
pub fn measure_lag(
    mj: &Mujoco,
    traj: &Trajectory,
    robot: &Robot,
    opts: &CheckOptions,
) -> Result<Lag, SimError> {
    let rate = opts.control_rate_hz;
    let opts = CheckOptions {
        // One pose a control tick, taken after the tick's physics steps.
        record_fps: rate,
        ..opts.clone()
    };
    let (report, rec) = run_mujoco(mj, traj, robot, &opts)?;
    let max = (MAX_LAG_S * rate).round() as usize;
    let mut joints = Vec::with_capacity(robot.joints.len());
    let mut sums = [(0.0, 0.0); 2];
    for (j, spec) in robot.joints.iter().enumerate() {
        let sim: Vec<f64> = rec.poses.iter().map(|p| p.1[j]).collect();
        let plan: Vec<f64> = (0..sim.len())
            .map(|k| angle_at(traj, (k + 1) as f64 / rate, j))
            .collect();
        let (vp, vs) = (velocity(&plan, rate), velocity(&sim, rate));
        let energy: f64 = vp.iter().map(|v| v * v).sum::<f64>() / vp.len().max(1) as f64;
        // Below 0.05 rad/s RMS a joint is still: its lag would be noise.
        let found = (energy > 0.05f64.powi(2))
            .then(|| delay(&vp, &vs, rate, max))
            .flatten();
        if let Some((d, c)) = found {
            let w = energy * c.max(0.0);
            let s = &mut sums[robot.is_leg_joint(j) as usize];
            s.0 += d * w;
            s.1 += w;
        }
        joints.push((spec.name.clone(), found.map(|(d, _)| d * 1e3)));
    }
    let mean = |(dw, w): (f64, f64)| (w > 0.0).then(|| dw / w * 1e3);
    Ok(Lag {
        command_lead_ms: report.command_lead_ms.unwrap_or(0.0),
        joints,
        upper_body_ms: mean(sums[0]),
        legs_ms: mean(sums[1]),
    })
}

fn velocity(x: &[f64], rate: f64) -> Vec<f64> {
    (0..x.len())
        .map(|i| {
            let (a, b) = (i.saturating_sub(1), (i + 1).min(x.len() - 1));
            (x[b] - x[a]) * rate / (b - a).max(1) as f64
        })
        .collect()
}

/// Delay (s) of `y` behind `x` maximising their correlation within ±`max` samples, and the
/// normalised correlation there; `None` without a clear peak inside the range.
fn delay(x: &[f64], y: &[f64], rate: f64, max: usize) -> Option<(f64, f64)> {
    let n = x.len().min(y.len());
    // The mean product over the overlap: a plain sum has fewer terms the larger |k| is,
    // which pulls the peak towards 0.
    let corr = |k: isize| -> f64 {
        let (sum, count) = (0..n)
            .filter_map(|i| {
                let j = i as isize + k;
                (j >= 0 && (j as usize) < n).then(|| x[i] * y[j as usize])
            })
            .fold((0.0, 0usize), |(s, c), v| (s + v, c + 1));
        sum / count.max(1) as f64
    };
    let ks: Vec<isize> = (-(max as isize)..=max as isize).collect();
    let c: Vec<f64> = ks.iter().map(|&k| corr(k)).collect();
    let (b, &peak) = c.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1))?;
    if b == 0 || b + 1 == c.len() || peak <= 0.0 {
        return None;
    }
    let (l, r) = (c[b - 1], c[b + 1]);
    let curvature = l - 2.0 * peak + r;
    let frac = if curvature < 0.0 {
        0.5 * (l - r) / curvature
    } else {
        0.0
    };
    let mean_sq = |v: &[f64]| v.iter().map(|a| a * a).sum::<f64>() / v.len().max(1) as f64;
    let norm = (mean_sq(x) * mean_sq(y)).sqrt().max(1e-12);
    Some(((ks[b] as f64 + frac) / rate, peak / norm))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_delayed_copy_is_found_to_a_fraction_of_a_sample() {
        let rate = 125.0;
        // Joint-velocity-like: several components across a dance's 1–7 Hz.
        let tau = std::f64::consts::TAU;
        let f = |t: f64| {
            (tau * 1.3 * t).sin()
                + 0.7 * (tau * 2.9 * t + 1.0).sin()
                + 0.5 * (tau * 4.7 * t + 2.0).sin()
                + 0.3 * (tau * 7.1 * t + 3.0).sin()
        };
        let x: Vec<f64> = (0..2000).map(|k| f(k as f64 / rate)).collect();
        // 61.3 ms late: 7.66 samples.
        let y: Vec<f64> = (0..2000).map(|k| f(k as f64 / rate - 0.0613)).collect();
        let (d, c) = delay(&x, &y, rate, 50).unwrap();
        assert!((d - 0.0613).abs() < 0.002, "{d}");
        assert!(c > 0.95, "{c}");
        // Ahead instead of behind: negative.
        let (d, _) = delay(&y, &x, rate, 50).unwrap();
        assert!((d + 0.0613).abs() < 0.002, "{d}");
    }
}
