//! The robot's contact plan: which foot is planted when (the human's contacts re-detected
//! for the robot with hysteresis), where each step lands, the swing paths, and the
//! support-centre signal the balance filter follows.

use crate::human::HFrame;
use crate::report::StepsDropped;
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
    /// Steps are dynamic ([`crate::RetargetOptions::dynamic_steps`]): lifts of opposite
    /// feet need only `double_support` frames between them.
    pub dynamic: bool,
    /// The double support a quick change of feet gets where the swings leave room, and
    /// the least it gets where they do not.
    pub double_support: usize,
    pub min_double_support: usize,
    /// The swing a quick lift is stretched to where its neighbours leave room (at least
    /// `min_swing`).
    pub swing: usize,
    /// Shortest human lift a dynamic step copies (stretched to `swing`); shorter ones are
    /// contact flicker.
    pub min_lift: usize,
}

/// Re-detects contacts for the robot: the robot never has both feet in the air, lifts a
/// foot only for at least `min_swing` frames, and only with time to shift its weight.
/// Also says why the other lifts were left out.
pub(crate) fn detect_swings(human: &[HFrame], knobs: &PlanKnobs) -> (Vec<Swing>, StepsDropped) {
    let mut dropped = StepsDropped::default();
    let contact = ground_contacts(human);
    let n = human.len();
    let runs = foot_lifts(&contact);
    // Merge same-foot swings separated by a touch shorter than min_stance.
    let mut merged: Vec<Swing> = Vec::new();
    for run in runs {
        if let Some(last) = merged
            .iter_mut()
            .rev()
            .find(|earlier| earlier.side == run.side)
        {
            if run.start <= last.end + knobs.min_stance
                && !overlaps_other(&contact, run.side, last.end + 1, run.start)
            {
                last.end = run.end;
                dropped.merged += 1;
                continue;
            }
        }
        merged.push(run);
    }
    merged.sort_by_key(|swing| swing.start);
    let mut out: Vec<Swing> = Vec::new();
    for mut swing in merged {
        let len = swing.end + 1 - swing.start;
        // A quick step (a tap, a change of feet) is quicker than a servo-driven leg can
        // lift and set down a foot: a dynamic step stretches it to `swing` around its
        // middle, so it stays on its beat (the double-support rule below trims it where
        // the neighbours leave no room for that, to no less than `min_swing`, or drops it).
        let stretch_to = knobs.swing.max(knobs.min_swing);
        if knobs.dynamic && len < stretch_to && len >= knobs.min_lift {
            let grow = stretch_to - len;
            swing.start = swing.start.saturating_sub(grow / 2);
            swing.end = swing.start + stretch_to - 1;
        }
        if swing.end + 1 - swing.start < knobs.min_swing {
            dropped.flicker += 1;
            continue;
        }
        if swing.start < knobs.lead || swing.end + 1 + knobs.lag >= n {
            dropped.at_edge += 1;
            continue;
        }
        if let Some(prev) = out.last_mut() {
            let gap = swing.start as isize - prev.end as isize - 1;
            if prev.side == swing.side {
                if gap < knobs.min_stance as isize {
                    dropped.same_foot += 1;
                    continue;
                }
            } else if knobs.dynamic {
                // Dynamic steps need only a short double support for the zero-moment
                // point to cross to the other foot. Where the human's is shorter (a
                // quick change of feet, a hop), both swings give up the difference,
                // neither below `min_swing`; where even that leaves less than
                // `double_support`, the change of feet is quicker, down to
                // `min_double_support`.
                let spare = |s: &Swing| (s.end + 1 - s.start) as isize - knobs.min_swing as isize;
                let (spare_prev, spare_next) = (spare(prev), spare(&swing));
                let want = knobs.double_support as isize - gap;
                let least = knobs.min_double_support.min(knobs.double_support) as isize - gap;
                if spare_prev + spare_next < least {
                    dropped.too_quick += 1;
                    continue;
                }
                let deficit = want.min(spare_prev + spare_next);
                if deficit > 0 {
                    let mut from_prev = (deficit / 2).min(spare_prev);
                    let from_next = (deficit - from_prev).min(spare_next);
                    from_prev = deficit - from_next;
                    prev.end -= from_prev as usize;
                    swing.start += from_next as usize;
                }
            } else {
                // Quasi-static: a dwell on each foot and one minimum-jerk ramp over
                // twice the mid-to-foot distance, which needs √2 times the single shift
                // for the same peak acceleration (the ZMP excursion is proportional to
                // d/T²); where even that moves the zero-moment point out of the feet,
                // the solve's ZMP check attenuates or cancels the step.
                let shift = (knobs.lead + knobs.lag).saturating_sub(2 * knobs.dwell) as f64 / 2.0;
                let need = 2 * knobs.dwell + (shift * std::f64::consts::SQRT_2).ceil() as usize;
                if gap < need as isize {
                    dropped.too_quick += 1;
                    continue;
                }
            }
        }
        out.push(swing);
    }
    (out, dropped)
}

/// The human's contacts with flight frames filled in: when both feet are off the ground
/// the lower one counts as down (the robot never jumps).
fn ground_contacts(human: &[HFrame]) -> Vec<[bool; 2]> {
    let mut contact: Vec<[bool; 2]> = human
        .iter()
        .map(|frame| [frame.contact[0] >= 0.5, frame.contact[1] >= 0.5])
        .collect();
    for (t, frame_contact) in contact.iter_mut().enumerate() {
        if !frame_contact[0] && !frame_contact[1] {
            let lower = if human[t].ankle[0].z <= human[t].ankle[1].z {
                0
            } else {
                1
            };
            frame_contact[lower] = true;
        }
    }
    contact
}

/// Every run of frames with a foot off the ground, both feet, sorted by start.
fn foot_lifts(contact: &[[bool; 2]]) -> Vec<Swing> {
    let n = contact.len();
    let mut runs = Vec::new();
    for side in 0..2 {
        let mut t = 0;
        while t < n {
            if !contact[t][side] {
                let first = t;
                while t < n && !contact[t][side] {
                    t += 1;
                }
                runs.push(Swing {
                    side,
                    start: first,
                    end: t - 1,
                });
            } else {
                t += 1;
            }
        }
    }
    runs.sort_by_key(|swing| swing.start);
    runs
}

/// How many times the human lifts a foot (flights counted as the lower foot down), the
/// lifts [`detect_swings`] chooses the copyable ones from.
pub(crate) fn count_foot_lifts(human: &[HFrame]) -> usize {
    foot_lifts(&ground_contacts(human)).len()
}

/// Lifts shorter than this are contact flicker (a pivot, a heel rocking), not steps.
pub(crate) const STEP_MIN_S: f64 = 0.1;
/// A step raises the ankle this far over where it lifted off, or moves it this far.
const STEP_RISE_M: f64 = 0.015;
const STEP_TRAVEL_M: f64 = 0.03;

/// The human's steps: foot lifts (as [`count_foot_lifts`]) of at least [`STEP_MIN_S`] on
/// which the ankle rises [`STEP_RISE_M`] or travels [`STEP_TRAVEL_M`], what a viewer
/// sees as a step. The robot's steps are measured against these.
pub(crate) fn count_steps(human: &[HFrame], fps: f64) -> usize {
    let n = human.len();
    foot_lifts(&ground_contacts(human))
        .iter()
        .filter(|lift| {
            let (side, from, to) = (
                lift.side,
                lift.start.saturating_sub(1),
                (lift.end + 1).min(n - 1),
            );
            let rise = (lift.start..=lift.end)
                .map(|t| human[t].ankle[side].z - human[from].ankle[side].z)
                .fold(0.0, f64::max);
            let travel = (human[to].ankle[side].xy() - human[from].ankle[side].xy()).norm();
            (lift.end + 1 - lift.start) as f64 >= STEP_MIN_S * fps
                && (rise >= STEP_RISE_M || travel >= STEP_TRAVEL_M)
        })
        .count()
}

fn overlaps_other(contact: &[[bool; 2]], side: usize, from: usize, to: usize) -> bool {
    (from..to.min(contact.len())).any(|t| !contact[t][1 - side])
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
    /// Frame period (s) and the leg servos' acceleration limit (rad/s², the slowest leg
    /// joint): a quick step can only lift the foot as high as the knee can bend and
    /// straighten again within the swing.
    pub dt: f64,
    pub leg_accel: f64,
}

/// How much wider than the nominal stance a step may land, per leg length: a wider foot
/// has to be reached with the weight over the other one, which is where small robots run
/// out of ankle and hip roll (0.15 made sts18 cancel most steps of the shared clips).
const MAX_WIDENING: f64 = 0.06;

/// The swing foot's height over the swing (0 at lift-off and touch-down, 1 in the
/// middle), with zero vertical speed at both ends: sin²(πp), whose peak acceleration is
/// 2π²·h/T² (19.7), against 24·h/T² for the smoother 64·p³(1−p)³ bump it replaced. The
/// knee takes the lift; at 0.2 s swings the old bump's 4 mm lift alone asked sts18's
/// knees for 1.1–1.4× the servo's acceleration, and 14 of the shared clips' steps were
/// cancelled for it (6 now).
fn lift_bump(phase: f64) -> f64 {
    (std::f64::consts::PI * phase.clamp(0.0, 1.0)).sin().powi(2)
}

/// Peak vertical acceleration of [`lift_bump`] per unit height over a unit swing.
const LIFT_BUMP_PEAK_ACCEL: f64 = 2.0 * std::f64::consts::PI * std::f64::consts::PI;

fn min_jerk(phase: f64) -> f64 {
    let phase = phase.clamp(0.0, 1.0);
    phase * phase * phase * (10.0 - 15.0 * phase + 6.0 * phase * phase)
}

fn wrap(angle: f64) -> f64 {
    (angle + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI
}

pub(crate) fn build(human: &[HFrame], swings: &[Swing], knobs: &StepKnobs) -> Plan {
    let (stance, feet) = place_feet(human, swings, knobs);
    let (support, sway_weight, human_raw) = support_targets(human, swings, knobs, &feet);
    let human_support = smooth_points(&human_raw, knobs.smooth_sigma_frames);
    let heading = feet
        .iter()
        .map(|pair| {
            let dir = Vector2::new(
                pair[0].yaw.cos() + pair[1].yaw.cos(),
                pair[0].yaw.sin() + pair[1].yaw.sin(),
            );
            dir.y.atan2(dir.x)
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
    human: &[HFrame],
    swings: &[Swing],
    knobs: &StepKnobs,
) -> (Vec<[bool; 2]>, Vec<[FootPose; 2]>) {
    let n = human.len();
    let mut stance = vec![[true, true]; n];
    let mut feet = vec![knobs.nominal; n];
    let mut cur = knobs.nominal;
    let nominal_rel = |side: usize| -> Vector2<f64> {
        let other = 1 - side;
        Rotation2::new(-knobs.nominal[other].yaw)
            * (knobs.nominal[side].xy - knobs.nominal[other].xy)
    };
    let mut t = 0;
    for swing in swings.iter().chain(std::iter::once(&Swing {
        side: 0,
        start: n,
        end: n,
    })) {
        while t < swing.start.min(n) {
            feet[t] = cur;
            t += 1;
        }
        if swing.start >= n {
            break;
        }
        let (side, other) = (swing.side, 1 - swing.side);
        let land = (swing.end + 1).min(n - 1);
        let alpha = knobs.alpha[swing.start..=land]
            .iter()
            .cloned()
            .fold(1.0, f64::min);
        // Where the human put this foot relative to the other one, scaled to the robot.
        let landing = &human[land];
        let rel_h = Rotation2::new(-landing.foot_yaw[other])
            * (landing.ankle[side].xy() - landing.ankle[other].xy());
        let side_sign = if side == 0 { 1.0 } else { -1.0 };
        let rel_h0 = Vector2::new(0.0, side_sign * knobs.human_hip_width);
        let rel0 = nominal_rel(side);
        let mut rel = rel0 + (rel_h - rel_h0) * knobs.leg_scale;
        rel.x = rel.x.clamp(
            rel0.x - 0.2 * knobs.robot_leg,
            rel0.x + 0.2 * knobs.robot_leg,
        );
        let lat = (rel.y * side_sign).clamp(
            rel0.y * side_sign,
            rel0.y * side_sign + MAX_WIDENING * knobs.robot_leg,
        );
        rel.y = lat * side_sign;
        let rel = rel0 + (rel - rel0) * alpha;
        let yaw_rel = if knobs.has_yaw {
            wrap(landing.foot_yaw[side] - landing.foot_yaw[other]).clamp(-0.25, 0.25) * alpha
        } else {
            0.0
        };
        let base = cur[other];
        let mut to = FootPose {
            xy: base.xy + Rotation2::new(base.yaw) * rel,
            z: 0.0,
            yaw: base.yaw + yaw_rel + (knobs.nominal[side].yaw - knobs.nominal[other].yaw),
        };
        let from = cur[side];
        // The minimum-jerk travel needs up to 5.77·d/T² of acceleration, which the hip and
        // ankle pitch turn into about that over half a leg length: a quick step is a short
        // one (half the servos' budget, as for the lift).
        let swing_s = (land - swing.start + 1) as f64 * knobs.dt;
        let travel_cap = 0.5 * knobs.leg_accel * 0.5 * knobs.robot_leg * swing_s * swing_s / 5.77;
        let travel = to.xy - from.xy;
        if travel.norm() > travel_cap {
            to.xy = from.xy + travel * (travel_cap / travel.norm());
        }
        // Lift height: the human's ankle lift over its standing ankle height, scaled.
        let lift = (swing.start..=swing.end)
            .map(|i| human[i].ankle[side].z - knobs.human_ground - knobs.human_ankle_height)
            .fold(0.0, f64::max)
            * knobs.leg_scale;
        let len = (land - swing.start + 1) as f64;
        // The lift bump needs up to LIFT_BUMP_PEAK_ACCEL·h/T² of vertical acceleration. A
        // nearly straight leg shortens slowly as the knee bends: with the thigh and shank
        // each half the leg and the knee bent to 8 % crouch, dh = 0.2·L·dθ. Half the
        // servo's budget goes to the lift, the rest to the travel and the body.
        let swing_s = len * knobs.dt;
        let lift_cap = 0.5 * knobs.leg_accel * 0.2 * knobs.robot_leg * swing_s * swing_s
            / LIFT_BUMP_PEAK_ACCEL;
        let height = (lift * alpha)
            .min(lift_cap)
            .clamp(0.004, 0.15 * knobs.robot_leg);
        while t <= swing.end {
            let phase = (t + 1 - swing.start) as f64 / len;
            let ramp = min_jerk(phase);
            let bump = lift_bump(phase);
            let mut pose = cur;
            pose[side] = FootPose {
                xy: from.xy + (to.xy - from.xy) * ramp,
                z: height * bump,
                yaw: from.yaw + wrap(to.yaw - from.yaw) * ramp,
            };
            stance[t] = [side != 0, side != 1];
            feet[t] = pose;
            t += 1;
        }
        cur[side] = to;
    }
    (stance, feet)
}

/// The support centre the COM follows and the sway weight per frame, with the human's
/// support centre (unsmoothed) for the sway signal.
fn support_targets(
    human: &[HFrame],
    swings: &[Swing],
    knobs: &StepKnobs,
    feet: &[[FootPose; 2]],
) -> (Vec<Point2<f64>>, Vec<f64>, Vec<Point2<f64>>) {
    let n = human.len();
    // Support targets: the stance foot during a swing, the middle of both feet away from
    // steps, and minimum-jerk transitions over the `lead` frames before a lift and the `lag`
    // frames after touch-down. (A smoothed step would be steepest right at its ends; the
    // minimum-jerk ramp bounds the COM acceleration, which is what moves the zero-moment
    // point, to 5.77·d/T² and ends at rest when the foot lifts.)
    let mut human_raw: Vec<Point2<f64>> = (0..n)
        .map(|t| {
            Point2::from((human[t].ankle[0].xy().coords + human[t].ankle[1].xy().coords) / 2.0)
        })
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
    for swing in swings {
        let other = 1 - swing.side;
        let lo = swing.start.saturating_sub(knobs.lead);
        let hi = (swing.end + knobs.lag).min(n - 1);
        for t in lo..=hi {
            human_raw[t] = human[t].ankle[other].xy();
            held[t] = None;
        }
    }
    for swing in swings {
        let other = 1 - swing.side;
        let lo = swing.start.saturating_sub(knobs.dwell.min(knobs.lead));
        let hi = (swing.end + knobs.dwell.min(knobs.lag)).min(n - 1);
        for t in lo..=hi {
            held[t] = Some((feet[t][other].xy, 0.0));
        }
    }
    let mut support: Vec<Point2<f64>> = Vec::with_capacity(n);
    let mut sway_weight: Vec<f64> = Vec::with_capacity(n);
    let mut t = 0;
    while t < n {
        if let Some((point, weight)) = held[t] {
            support.push(point);
            sway_weight.push(weight);
            t += 1;
            continue;
        }
        let first = t;
        while t < n && held[t].is_none() {
            t += 1;
        }
        // Frames a..t are free: ramp from the last held value to the next one.
        let from = if first > 0 { held[first - 1] } else { None };
        let to = if t < n { held[t] } else { None };
        let (from, to) = match (from, to) {
            (Some(before), Some(after)) => (before, after),
            (Some(before), None) => (before, before),
            (None, Some(after)) => (after, after),
            (None, None) => ((Point2::origin(), 1.0), (Point2::origin(), 1.0)),
        };
        let len = (t - first + 1) as f64;
        for i in first..t {
            let ramp = min_jerk((i + 1 - first) as f64 / len);
            support.push(from.0 + (to.0 - from.0) * ramp);
            sway_weight.push(from.1 + (to.1 - from.1) * ramp);
        }
    }
    (support, sway_weight, human_raw)
}

pub(crate) fn smooth_points(points: &[Point2<f64>], sigma: f64) -> Vec<Point2<f64>> {
    let n = points.len();
    let half = (3.0 * sigma).ceil() as isize;
    (0..n)
        .map(|t| {
            let mut sum = Vector2::zeros();
            let mut weight_sum = 0.0;
            for d in -half..=half {
                let i = (t as isize + d).clamp(0, n as isize - 1) as usize;
                let weight = (-0.5 * (d as f64 / sigma).powi(2)).exp();
                sum += points[i].coords * weight;
                weight_sum += weight;
            }
            Point2::from(sum / weight_sum)
        })
        .collect()
}

/// Gaussian smoothing of a scalar signal; the window is cut at the clip's ends and
/// renormalised, so every output is a weighted mean of inputs within 3σ (the base-height
/// smoothing relies on that).
pub(crate) fn smooth(signal: &[f64], sigma: f64) -> Vec<f64> {
    smooth_padded(signal, sigma, None)
}

/// Slow baseline of a signal for amplitude reduction: Gaussian smoothing with the signal
/// continued past each end by its mean over the last 2σ, so the baseline flattens out at
/// the ends instead of following the raw signal's end slope.
pub(crate) fn baseline(signal: &[f64], sigma: f64) -> Vec<f64> {
    let n = signal.len();
    let edge = ((2.0 * sigma).ceil() as usize).clamp(1, n.max(1));
    let head = signal[..edge.min(n)].iter().sum::<f64>() / edge.min(n).max(1) as f64;
    let tail = signal[n.saturating_sub(edge)..].iter().sum::<f64>() / edge.min(n).max(1) as f64;
    smooth_padded(signal, sigma, Some((head, tail)))
}

fn smooth_padded(signal: &[f64], sigma: f64, pad: Option<(f64, f64)>) -> Vec<f64> {
    let n = signal.len();
    if sigma <= 0.0 || n == 0 {
        return signal.to_vec();
    }
    let half = (3.0 * sigma).ceil() as isize;
    let weights: Vec<f64> = (-half..=half)
        .map(|d| (-0.5 * (d as f64 / sigma).powi(2)).exp())
        .collect();
    (0..n)
        .map(|t| {
            let mut sum = 0.0;
            let mut weight_sum = 0.0;
            for (k, d) in (-half..=half).enumerate() {
                let i = t as isize + d;
                let value = if i < 0 {
                    match pad {
                        Some((head, _)) => head,
                        None => continue,
                    }
                } else if i >= n as isize {
                    match pad {
                        Some((_, tail)) => tail,
                        None => continue,
                    }
                } else {
                    signal[i as usize]
                };
                sum += value * weights[k];
                weight_sum += weights[k];
            }
            sum / weight_sum
        })
        .collect()
}

/// Minimum over a window of `width` frames either side.
pub(crate) fn sliding_min(signal: &[f64], width: usize) -> Vec<f64> {
    let n = signal.len();
    (0..n)
        .map(|t| {
            signal[t.saturating_sub(width)..(t + width + 1).min(n)]
                .iter()
                .cloned()
                .fold(f64::INFINITY, f64::min)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Point3, UnitQuaternion, Vector3};

    /// A standing human whose feet are off the ground on the given frames.
    fn human(n: usize, lifted: &[(usize, std::ops::Range<usize>)]) -> Vec<HFrame> {
        (0..n)
            .map(|t| {
                let mut contact = [1.0, 1.0];
                let mut ankle = [Point3::new(0.0, 0.1, 0.08), Point3::new(0.0, -0.1, 0.08)];
                for (side, frames) in lifted {
                    if frames.contains(&t) {
                        contact[*side] = 0.0;
                        ankle[*side].z += 0.05;
                    }
                }
                HFrame {
                    pelvis: Point3::new(0.0, 0.0, 0.9),
                    torso: UnitQuaternion::identity(),
                    head_in_torso: UnitQuaternion::identity(),
                    chest_in_torso: UnitQuaternion::identity(),
                    hand_in_upper: [UnitQuaternion::identity(); 2],
                    arm: [[-Vector3::z(); 2]; 2],
                    leg: [[-Vector3::z(); 2]; 2],
                    ankle,
                    toe: ankle.map(|a| a + Vector3::new(0.1, 0.0, -0.05)),
                    foot_yaw: [0.0; 2],
                    contact,
                }
            })
            .collect()
    }

    fn knobs(dynamic: bool) -> PlanKnobs {
        PlanKnobs {
            min_swing: 12,
            min_stance: 10,
            lead: 50,
            lag: 50,
            dwell: if dynamic { 0 } else { 15 },
            dynamic,
            double_support: 8,
            min_double_support: 8,
            swing: 12,
            min_lift: 5,
        }
    }

    #[test]
    fn dynamic_steps_follow_each_other_with_a_short_double_support() {
        // Left up 100..120, right up 120..140 (no double support at all), left again
        // 150..170: a walk-like change of feet every 0.4 s at 50 fps.
        let h = human(300, &[(0, 100..120), (1, 120..140), (0, 150..170)]);
        let swings = detect_swings(&h, &knobs(true)).0;
        assert_eq!(swings.len(), 3, "{swings:?}");
        for pair in swings.windows(2) {
            let gap = pair[1].start - pair[0].end - 1;
            assert!(gap >= 8, "double support {gap} frames: {swings:?}");
            assert!(pair[0].end + 1 - pair[0].start >= 12);
        }
        // Quasi-static steps need the COM to travel to the other foot and rest: the
        // right foot's lift between the two left ones is dropped.
        let slow = detect_swings(&h, &knobs(false)).0;
        assert_eq!(slow.len(), 2, "{slow:?}");
        assert!(slow.iter().all(|s| s.side == 0), "{slow:?}");
    }

    #[test]
    fn a_quick_change_of_feet_shortens_swings_and_double_support_to_their_floors() {
        let knobs = PlanKnobs {
            min_swing: 10,
            swing: 14,
            double_support: 8,
            min_double_support: 4,
            ..knobs(true)
        };
        // A lone 6-frame tap gets the full stretch.
        let lone = detect_swings(&human(300, &[(0, 100..106)]), &knobs).0;
        assert_eq!(lone.len(), 1);
        assert_eq!(lone[0].end + 1 - lone[0].start, 14, "{lone:?}");
        // Two taps of opposite feet 9 frames apart (middle to middle): trimmed to 10
        // frames each they would still overlap by a frame, under the 4-frame floor, so
        // the second is left out. 13 apart: 7 frames of double support fit between two
        // 10-frame swings (less than the 8 wanted, more than the floor).
        let (quick, dropped) = detect_swings(&human(300, &[(0, 100..106), (1, 109..115)]), &knobs);
        assert_eq!(quick.len(), 1, "{quick:?}");
        assert_eq!(dropped.too_quick, 1);
        let pair = detect_swings(&human(300, &[(0, 100..106), (1, 113..119)]), &knobs).0;
        assert_eq!(pair.len(), 2, "{pair:?}");
        let gap = pair[1].start - pair[0].end - 1;
        assert!((4..8).contains(&gap), "double support {gap}: {pair:?}");
        assert!(pair.iter().all(|s| s.end + 1 - s.start >= 10), "{pair:?}");
        // With room, the double support is the full 8 frames and the swings keep more.
        let roomy = detect_swings(&human(300, &[(0, 100..106), (1, 125..131)]), &knobs).0;
        assert_eq!(roomy.len(), 2);
        let roomy_gap = roomy[1].start - roomy[0].end - 1;
        assert!(roomy_gap >= 8, "{roomy:?}");
    }

    #[test]
    fn the_lift_is_flat_at_both_ends_and_its_peak_acceleration_is_as_documented() {
        assert_eq!(lift_bump(0.0), 0.0);
        assert!(lift_bump(1.0).abs() < 1e-12);
        assert!((lift_bump(0.5) - 1.0).abs() < 1e-12);
        let h = 1e-4;
        let speed = |p: f64| (lift_bump(p + h) - lift_bump(p - h)) / (2.0 * h);
        assert!(speed(h).abs() < 1e-2 && speed(1.0 - h).abs() < 1e-2);
        let peak = (0..=1000)
            .map(|i| i as f64 / 1000.0)
            .map(|p| ((lift_bump(p + h) - 2.0 * lift_bump(p) + lift_bump(p - h)) / (h * h)).abs())
            .filter(|a| a.is_finite())
            .fold(0.0, f64::max);
        assert!(
            (peak - LIFT_BUMP_PEAK_ACCEL).abs() / LIFT_BUMP_PEAK_ACCEL < 0.01,
            "{peak}"
        );
    }

    #[test]
    fn a_quick_tap_is_stretched_around_its_middle_and_flicker_is_not_a_step() {
        // A 6-frame tap (0.12 s) centred on frame 102.5, and a 3-frame flicker.
        let h = human(300, &[(0, 100..106), (1, 200..203)]);
        let swings = detect_swings(&h, &knobs(true)).0;
        assert_eq!(swings.len(), 1, "{swings:?}");
        let s = swings[0];
        assert_eq!(s.end + 1 - s.start, 12);
        let middle = (s.start + s.end) as f64 / 2.0;
        assert!((middle - 102.5).abs() <= 1.0, "{s:?}");
        assert_eq!(count_steps(&h, 50.0), 1, "the flicker is not a step");
        assert_eq!(count_foot_lifts(&h), 2);
    }
}
