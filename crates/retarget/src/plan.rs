//! The robot's contact plan: which foot is planted when (the human's contacts re-detected
//! for the robot with hysteresis), where each step lands, the swing paths, and the
//! support-centre signal the balance filter follows.

use crate::human::HFrame;
use nalgebra::{Point2, Rotation2, Vector2};

/// One accepted swing: frames `start..=end` have foot `side` in the air.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Swing {
    pub side: usize,
    pub start: usize,
    pub end: usize,
}

/// Hysteresis knobs (frames).
pub(crate) struct PlanKnobs {
    pub min_swing: usize,
    pub min_stance: usize,
    /// Double-stance frames needed before a swing to move the COM over the stance foot,
    /// and after it to move it back.
    pub lead: usize,
    pub lag: usize,
    /// Frames the COM rests over the stance foot before a lift and after a touch-down
    /// (part of `lead` / `lag`): a servo-driven robot is compliant and lags the planned
    /// weight shift, so it needs time to settle before its support shrinks to one foot.
    pub dwell: usize,
}

/// Re-detects contacts for the robot: the robot never has both feet in the air, lifts a
/// foot only for at least `min_swing` frames, and only with time to shift its weight.
pub(crate) fn detect_swings(h: &[HFrame], k: &PlanKnobs) -> Vec<Swing> {
    let n = h.len();
    let mut c: Vec<[bool; 2]> = h
        .iter()
        .map(|f| [f.contact[0] >= 0.5, f.contact[1] >= 0.5])
        .collect();
    // Flight frames: the lower foot stays down.
    for (t, ct) in c.iter_mut().enumerate() {
        if !ct[0] && !ct[1] {
            let lower = if h[t].ankle[0].z <= h[t].ankle[1].z {
                0
            } else {
                1
            };
            ct[lower] = true;
        }
    }
    let mut runs = Vec::new();
    for side in 0..2 {
        let mut t = 0;
        while t < n {
            if !c[t][side] {
                let s = t;
                while t < n && !c[t][side] {
                    t += 1;
                }
                runs.push(Swing {
                    side,
                    start: s,
                    end: t - 1,
                });
            } else {
                t += 1;
            }
        }
    }
    runs.sort_by_key(|s| s.start);
    // Merge same-foot swings separated by a touch shorter than min_stance.
    let mut merged: Vec<Swing> = Vec::new();
    for r in runs {
        if let Some(last) = merged.iter_mut().rev().find(|m| m.side == r.side) {
            if r.start <= last.end + k.min_stance
                && !overlaps_other(&c, r.side, last.end + 1, r.start)
            {
                last.end = r.end;
                continue;
            }
        }
        merged.push(r);
    }
    merged.sort_by_key(|s| s.start);
    let mut out: Vec<Swing> = Vec::new();
    for s in merged {
        if s.end + 1 - s.start < k.min_swing || s.start < k.lead || s.end + 1 + k.lag >= n {
            continue;
        }
        if let Some(prev) = out.last() {
            let gap = s.start as isize - prev.end as isize - 1;
            // Between lifts of opposite feet the weight goes straight from one stance foot
            // to the other: a dwell on each foot and one minimum-jerk ramp over twice the
            // mid-to-foot distance, which needs √2 times the single shift for the same
            // peak acceleration (the ZMP excursion is proportional to d/T²); where even
            // that moves the zero-moment point out of the feet, the solve's ZMP check
            // attenuates or cancels the step.
            let need = if prev.side == s.side {
                k.min_stance
            } else {
                let shift = (k.lead + k.lag).saturating_sub(2 * k.dwell) as f64 / 2.0;
                2 * k.dwell + (shift * std::f64::consts::SQRT_2).ceil() as usize
            };
            if gap < need as isize {
                continue;
            }
        }
        out.push(s);
    }
    out
}

fn overlaps_other(c: &[[bool; 2]], side: usize, a: usize, b: usize) -> bool {
    (a..b.min(c.len())).any(|t| !c[t][1 - side])
}

/// A flat foot on the ground plane: sole centre (x, y), height of the sole, yaw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct FootPose {
    pub xy: Point2<f64>,
    pub z: f64,
    pub yaw: f64,
}

/// Everything the solver needs per frame from the plan.
pub(crate) struct Plan {
    pub stance: Vec<[bool; 2]>,
    pub feet: Vec<[FootPose; 2]>,
    /// Support centre the COM should follow (before sway), robot world.
    pub support: Vec<Point2<f64>>,
    /// Robot feet heading (rad).
    pub heading: Vec<f64>,
    /// Human support centre and heading, for the sway signal.
    pub human_support: Vec<Point2<f64>>,
    /// How much of the human's sway the COM follows (1 away from steps, 0 while the COM
    /// rests over a stance foot, minimum-jerk in between), so a weight shift is exactly
    /// the planned ramp and not the ramp plus the human's own lean.
    pub sway_weight: Vec<f64>,
}

pub(crate) struct StepKnobs<'a> {
    pub nominal: [FootPose; 2],
    pub leg_scale: f64,
    pub robot_leg: f64,
    pub human_hip_width: f64,
    pub human_ankle_height: f64,
    pub human_ground: f64,
    pub has_yaw: bool,
    pub alpha: &'a [f64],
    pub smooth_sigma_frames: f64,
    pub lead: usize,
    pub lag: usize,
    pub dwell: usize,
}

fn min_jerk(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
}

fn wrap(a: f64) -> f64 {
    (a + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI
}

pub(crate) fn build(h: &[HFrame], swings: &[Swing], k: &StepKnobs) -> Plan {
    let (stance, feet) = place_feet(h, swings, k);
    let (support, sway_weight, human_raw) = support_targets(h, swings, k, &feet);
    let human_support = smooth_points(&human_raw, k.smooth_sigma_frames);
    let heading = feet
        .iter()
        .map(|f| {
            let v = Vector2::new(
                f[0].yaw.cos() + f[1].yaw.cos(),
                f[0].yaw.sin() + f[1].yaw.sin(),
            );
            v.y.atan2(v.x)
        })
        .collect();
    Plan {
        stance,
        feet,
        support,
        heading,
        human_support,
        sway_weight,
    }
}

/// Per frame, which feet are planted and where both feet are: planted feet stay put, each
/// swing moves its foot on a minimum-jerk path (with a lift) to where the human put it
/// relative to the other foot, scaled to the robot and by the amplitude.
fn place_feet(
    h: &[HFrame],
    swings: &[Swing],
    k: &StepKnobs,
) -> (Vec<[bool; 2]>, Vec<[FootPose; 2]>) {
    let n = h.len();
    let mut stance = vec![[true, true]; n];
    let mut feet = vec![k.nominal; n];
    let mut cur = k.nominal;
    let nominal_rel = |side: usize| -> Vector2<f64> {
        let other = 1 - side;
        Rotation2::new(-k.nominal[other].yaw) * (k.nominal[side].xy - k.nominal[other].xy)
    };
    let mut t = 0;
    for sw in swings.iter().chain(std::iter::once(&Swing {
        side: 0,
        start: n,
        end: n,
    })) {
        while t < sw.start.min(n) {
            feet[t] = cur;
            t += 1;
        }
        if sw.start >= n {
            break;
        }
        let (a, b) = (sw.side, 1 - sw.side);
        let land = (sw.end + 1).min(n - 1);
        let alpha = k.alpha[sw.start..=land].iter().cloned().fold(1.0, f64::min);
        // Where the human put this foot relative to the other one, scaled to the robot.
        let hb = &h[land];
        let rel_h = Rotation2::new(-hb.foot_yaw[b]) * (hb.ankle[a].xy() - hb.ankle[b].xy());
        let side_sign = if a == 0 { 1.0 } else { -1.0 };
        let rel_h0 = Vector2::new(0.0, side_sign * k.human_hip_width);
        let r0 = nominal_rel(a);
        let mut rel = r0 + (rel_h - rel_h0) * k.leg_scale;
        rel.x = rel
            .x
            .clamp(r0.x - 0.2 * k.robot_leg, r0.x + 0.2 * k.robot_leg);
        let lat =
            (rel.y * side_sign).clamp(r0.y * side_sign, r0.y * side_sign + 0.15 * k.robot_leg);
        rel.y = lat * side_sign;
        let rel = r0 + (rel - r0) * alpha;
        let yaw_rel = if k.has_yaw {
            wrap(hb.foot_yaw[a] - hb.foot_yaw[b]).clamp(-0.25, 0.25) * alpha
        } else {
            0.0
        };
        let base = cur[b];
        let p1 = FootPose {
            xy: base.xy + Rotation2::new(base.yaw) * rel,
            z: 0.0,
            yaw: base.yaw + yaw_rel + (k.nominal[a].yaw - k.nominal[b].yaw),
        };
        let p0 = cur[a];
        // Lift height: the human's ankle lift over its standing ankle height, scaled.
        let lift = (sw.start..=sw.end)
            .map(|i| h[i].ankle[a].z - k.human_ground - k.human_ankle_height)
            .fold(0.0, f64::max)
            * k.leg_scale;
        let height = (lift * alpha).clamp(0.004, 0.15 * k.robot_leg);
        let len = (land - sw.start + 1) as f64;
        while t <= sw.end {
            let s = (t + 1 - sw.start) as f64 / len;
            let m = min_jerk(s);
            let bump = 64.0 * s.powi(3) * (1.0 - s).powi(3);
            let mut f = cur;
            f[a] = FootPose {
                xy: p0.xy + (p1.xy - p0.xy) * m,
                z: height * bump,
                yaw: p0.yaw + wrap(p1.yaw - p0.yaw) * m,
            };
            stance[t] = [a != 0, a != 1];
            feet[t] = f;
            t += 1;
        }
        cur[a] = p1;
    }
    (stance, feet)
}

/// The support centre the COM follows and the sway weight per frame, with the human's
/// support centre (unsmoothed) for the sway signal.
fn support_targets(
    h: &[HFrame],
    swings: &[Swing],
    k: &StepKnobs,
    feet: &[[FootPose; 2]],
) -> (Vec<Point2<f64>>, Vec<f64>, Vec<Point2<f64>>) {
    let n = h.len();
    // Support targets: the stance foot during a swing, the middle of both feet away from
    // steps, and minimum-jerk transitions over the `lead` frames before a lift and the `lag`
    // frames after touch-down. (A smoothed step would be steepest right at its ends; the
    // minimum-jerk ramp bounds the COM acceleration, which is what moves the zero-moment
    // point, to 5.77·d/T² and ends at rest when the foot lifts.)
    let mut human_raw: Vec<Point2<f64>> = (0..n)
        .map(|t| Point2::from((h[t].ankle[0].xy().coords + h[t].ankle[1].xy().coords) / 2.0))
        .collect();
    // Held values: the middle of both feet (full sway) away from steps, the stance foot
    // (no sway) from `dwell` frames before a lift to `dwell` frames after touch-down, free
    // (ramped) in the rest of the lead and lag windows. Windows first, then every held
    // stance, so a later window never frees an earlier swing's frames.
    let mut held: Vec<Option<(Point2<f64>, f64)>> = (0..n)
        .map(|t| {
            Some((
                Point2::from((feet[t][0].xy.coords + feet[t][1].xy.coords) / 2.0),
                1.0,
            ))
        })
        .collect();
    for sw in swings {
        let b = 1 - sw.side;
        let lo = sw.start.saturating_sub(k.lead);
        let hi = (sw.end + k.lag).min(n - 1);
        for t in lo..=hi {
            human_raw[t] = h[t].ankle[b].xy();
            held[t] = None;
        }
    }
    for sw in swings {
        let b = 1 - sw.side;
        let lo = sw.start.saturating_sub(k.dwell.min(k.lead));
        let hi = (sw.end + k.dwell.min(k.lag)).min(n - 1);
        for t in lo..=hi {
            held[t] = Some((feet[t][b].xy, 0.0));
        }
    }
    let mut support: Vec<Point2<f64>> = Vec::with_capacity(n);
    let mut sway_weight: Vec<f64> = Vec::with_capacity(n);
    let mut t = 0;
    while t < n {
        if let Some((p, w)) = held[t] {
            support.push(p);
            sway_weight.push(w);
            t += 1;
            continue;
        }
        let a = t;
        while t < n && held[t].is_none() {
            t += 1;
        }
        // Frames a..t are free: ramp from the last held value to the next one.
        let from = if a > 0 { held[a - 1] } else { None };
        let to = if t < n { held[t] } else { None };
        let (from, to) = match (from, to) {
            (Some(f), Some(g)) => (f, g),
            (Some(f), None) => (f, f),
            (None, Some(g)) => (g, g),
            (None, None) => ((Point2::origin(), 1.0), (Point2::origin(), 1.0)),
        };
        let len = (t - a + 1) as f64;
        for i in a..t {
            let m = min_jerk((i + 1 - a) as f64 / len);
            support.push(from.0 + (to.0 - from.0) * m);
            sway_weight.push(from.1 + (to.1 - from.1) * m);
        }
    }
    (support, sway_weight, human_raw)
}

pub(crate) fn smooth_points(p: &[Point2<f64>], sigma: f64) -> Vec<Point2<f64>> {
    let n = p.len();
    let half = (3.0 * sigma).ceil() as isize;
    (0..n)
        .map(|t| {
            let mut s = Vector2::zeros();
            let mut w = 0.0;
            for d in -half..=half {
                let i = (t as isize + d).clamp(0, n as isize - 1) as usize;
                let wi = (-0.5 * (d as f64 / sigma).powi(2)).exp();
                s += p[i].coords * wi;
                w += wi;
            }
            Point2::from(s / w)
        })
        .collect()
}

/// Gaussian smoothing of a scalar signal; the window is cut at the clip's ends and
/// renormalised, so every output is a weighted mean of inputs within 3σ (the base-height
/// smoothing relies on that).
pub(crate) fn smooth(x: &[f64], sigma: f64) -> Vec<f64> {
    smooth_padded(x, sigma, None)
}

/// Slow baseline of a signal for amplitude reduction: Gaussian smoothing with the signal
/// continued past each end by its mean over the last 2σ, so the baseline flattens out at
/// the ends instead of following the raw signal's end slope.
pub(crate) fn baseline(x: &[f64], sigma: f64) -> Vec<f64> {
    let n = x.len();
    let k = ((2.0 * sigma).ceil() as usize).clamp(1, n.max(1));
    let head = x[..k.min(n)].iter().sum::<f64>() / k.min(n).max(1) as f64;
    let tail = x[n.saturating_sub(k)..].iter().sum::<f64>() / k.min(n).max(1) as f64;
    smooth_padded(x, sigma, Some((head, tail)))
}

fn smooth_padded(x: &[f64], sigma: f64, pad: Option<(f64, f64)>) -> Vec<f64> {
    let n = x.len();
    if sigma <= 0.0 || n == 0 {
        return x.to_vec();
    }
    let half = (3.0 * sigma).ceil() as isize;
    let w: Vec<f64> = (-half..=half)
        .map(|d| (-0.5 * (d as f64 / sigma).powi(2)).exp())
        .collect();
    (0..n)
        .map(|t| {
            let mut s = 0.0;
            let mut ws = 0.0;
            for (k, d) in (-half..=half).enumerate() {
                let i = t as isize + d;
                let v = if i < 0 {
                    match pad {
                        Some((h, _)) => h,
                        None => continue,
                    }
                } else if i >= n as isize {
                    match pad {
                        Some((_, tl)) => tl,
                        None => continue,
                    }
                } else {
                    x[i as usize]
                };
                s += v * w[k];
                ws += w[k];
            }
            s / ws
        })
        .collect()
}

/// Minimum over a window of `w` frames either side.
pub(crate) fn sliding_min(x: &[f64], w: usize) -> Vec<f64> {
    let n = x.len();
    (0..n)
        .map(|t| {
            x[t.saturating_sub(w)..(t + w + 1).min(n)]
                .iter()
                .cloned()
                .fold(f64::INFINITY, f64::min)
        })
        .collect()
}
