//! What the strips under the view show, per frame on the dance's time axis, and the
//! markers on them: every failed check at the moment it fails, every attenuated span, and
//! from a MuJoCo run the falls, slips and self-contacts.

use dancebot_retarget::external::nalgebra::{Isometry3, Point3};
use dancebot_retarget::{RetargetReport, Robot, Trajectory};
use serde::Serialize;

use super::pack::Packed;
use crate::preview::{limit_fraction, speed_fraction};
use crate::{Recording, Report};

/// A clickable moment: clicking it seeks the page to `t_s`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Marker {
    /// `check` (a failed criterion), `sim` (a fall, slip or self-contact in the MuJoCo run).
    pub kind: &'static str,
    pub label: String,
    /// `None` when the check gives no moment (e.g. the share of time a servo saturated):
    /// listed, not placed on the axis.
    pub t_s: Option<f64>,
    pub frame: Option<usize>,
}

#[derive(Debug, Clone, Serialize)]
pub struct Span {
    pub part: String,
    pub start_s: f64,
    pub end_s: f64,
    pub min_amplitude: f64,
}

/// The strips' data. `strips` columns: COM margin (m), ZMP margin (m), left and right
/// stance (0/1), then per joint its closeness to the nearer limit (0 mid-range, 1 at the
/// limit, above 1 past it), then per joint its speed over the servo's no-load speed.
#[derive(Debug, Clone, Serialize)]
pub struct Timeline {
    pub strips: Packed,
    pub beats_s: Vec<f64>,
    pub downbeats_s: Vec<f64>,
    pub spans: Vec<Span>,
    pub markers: Vec<Marker>,
}

/// Per-frame figures the markers are found in.
struct Figures {
    com: Vec<f64>,
    zmp: Vec<f64>,
    closeness: Vec<Vec<f64>>,
    speed: Vec<Vec<f64>>,
}

pub fn timeline(
    traj: &Trajectory,
    robot: &Robot,
    report: &Report,
    failures: &[String],
    retarget: Option<&RetargetReport>,
    rec: Option<&Recording>,
    beats: (&[f64], &[f64]),
) -> Timeline {
    let n = traj.frames();
    // The retargeter's own per-frame margins, judged as the built-in check judges them.
    let fig = crate::builtin::builtin_figures(traj, robot);
    let figures = Figures {
        com: fig.com_margin_per_frame.clone(),
        zmp: fig.zmp_margin_per_frame.clone(),
        closeness: limit_fraction(traj, robot)
            .into_iter()
            .map(|r| r.into_iter().map(|f| (2.0 * f - 1.0).abs()).collect())
            .collect(),
        speed: speed_fraction(traj, robot),
    };
    let j = robot.joints.len();
    let rows: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            let mut r = vec![
                figures.com.get(i).copied().unwrap_or(traj.com_margin_m[i]),
                figures.zmp.get(i).copied().unwrap_or(f64::NAN),
                traj.stance[i][0] as u8 as f64,
                traj.stance[i][1] as u8 as f64,
            ];
            r.extend(&figures.closeness[i]);
            r.extend(&figures.speed[i]);
            r
        })
        .collect();
    let beats_s = if beats.0.is_empty() {
        traj.beats.iter().map(|&b| b as f64 / traj.fps).collect()
    } else {
        beats.0.to_vec()
    };
    let mut markers: Vec<Marker> = failures
        .iter()
        .map(|f| {
            let t = failure_time(f, traj, robot, report, rec, &figures);
            marker("check", f.clone(), t, traj)
        })
        .collect();
    if let Some(r) = rec {
        markers.extend(sim_events(traj, robot, report, r));
    }
    Timeline {
        strips: Packed::coarse(&rows, 4 + 2 * j),
        beats_s,
        downbeats_s: beats.1.to_vec(),
        spans: retarget
            .map(|r| {
                r.attenuated_spans
                    .iter()
                    .map(|s| Span {
                        part: s.part.clone(),
                        start_s: s.start_s,
                        end_s: s.end_s,
                        min_amplitude: s.min_amplitude,
                    })
                    .collect()
            })
            .unwrap_or_default(),
        markers,
    }
}

fn marker(kind: &'static str, label: String, t_s: Option<f64>, traj: &Trajectory) -> Marker {
    Marker {
        kind,
        label,
        t_s,
        frame: t_s.map(|t| traj.frame_at(t)),
    }
}

fn argmax(v: impl Iterator<Item = f64>) -> Option<usize> {
    v.enumerate()
        .filter(|(_, x)| x.is_finite())
        .fold(None, |b: Option<(usize, f64)>, (i, x)| match b {
            Some((_, y)) if y >= x => b,
            _ => Some((i, x)),
        })
        .map(|(i, _)| i)
}

/// "… at 12.34 s" in an event line (self-contacts) or a failure.
fn time_in(text: &str) -> Option<f64> {
    let (_, rest) = text.rsplit_once(" at ")?;
    rest.trim_end_matches([')', '.'])
        .strip_suffix(" s")?
        .trim()
        .parse()
        .ok()
}

/// The moment a failure line refers to. Reports carry failures as text (`Report::judge`
/// and `verdict` write them), so each kind of line is recognised by the words those write
/// and placed at its worst frame; a kind this does not know is listed without a time.
fn failure_time(
    failure: &str,
    traj: &Trajectory,
    robot: &Robot,
    report: &Report,
    rec: Option<&Recording>,
    fig: &Figures,
) -> Option<f64> {
    let at = |i: Option<usize>| i.map(|i| i as f64 / traj.fps);
    let row_max = |m: &[Vec<f64>]| argmax(m.iter().map(|r| r.iter().cloned().fold(0.0, f64::max)));
    if failure.starts_with("fell") {
        return report.fell_at_s.or_else(|| time_in(failure));
    }
    if failure.contains("self-collision contacts") {
        return report
            .self_collision_events
            .first()
            .and_then(|e| time_in(e));
    }
    if failure.contains("centre of mass") {
        return at(argmax(fig.com.iter().map(|m| -m)));
    }
    if failure.contains("zero-moment point") {
        return at(argmax(fig.zmp.iter().map(|m| -m)));
    }
    if failure.contains("past their limits") || failure.contains("joint-limit violations") {
        return at(row_max(&fig.closeness));
    }
    if failure.contains("speed") {
        return at(row_max(&fig.speed));
    }
    if failure.contains("acceleration") {
        let acc: Vec<f64> = (0..traj.frames())
            .map(|i| {
                let (a, b, c) = (i.saturating_sub(1), i, (i + 1).min(traj.frames() - 1));
                (0..robot.joints.len())
                    .map(|j| {
                        (traj.angles[c][j] - 2.0 * traj.angles[b][j] + traj.angles[a][j]).abs()
                    })
                    .fold(0.0, f64::max)
            })
            .collect();
        return at(argmax(acc.into_iter()));
    }
    if failure.contains("gravity torque") {
        let stall: Vec<f64> = (robot.joints.iter())
            .map(|s| s.servo.torque_at(robot.supply_voltage_v))
            .collect();
        return at(argmax((0..traj.frames()).map(|i| {
            let poses = robot.fk(&traj.base_pose(i), &traj.angles[i]);
            (robot.gravity_torques(&poses, traj.stance[i]).iter())
                .zip(&stall)
                .map(|(t, s)| t.abs() / s)
                .fold(0.0, f64::max)
        })));
    }
    if failure.contains("sinks") {
        let feet: Vec<usize> = (0..2)
            .filter_map(|s| robot.model.link(&robot.feet[s].link))
            .collect();
        return at(argmax((0..traj.frames()).map(|i| {
            let poses = robot.fk(&traj.base_pose(i), &traj.angles[i]);
            let mut low = f64::INFINITY;
            for (s, &f) in feet.iter().enumerate() {
                for c in robot.sole_corners(&poses[f], s) {
                    low = low.min(c.z);
                }
            }
            -low
        })));
    }
    if failure.contains("foot slip") {
        return match rec {
            Some(r) => slips(traj, robot, report, r).first().map(|(t, _, _)| *t),
            None => None,
        };
    }
    if failure.contains("tracking error") {
        let r = rec?;
        let i = argmax(r.poses.iter().enumerate().map(|(k, (_, q))| {
            let f = traj.frame_at(k as f64 / r.fps);
            q.iter()
                .zip(&traj.angles[f])
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max)
        }))?;
        return Some(i as f64 / r.fps);
    }
    None
}

/// Where a simulated stance foot first slid more than the threshold within one planned
/// stance phase: (time, foot 0 left / 1 right, slip in mm).
fn slips(
    traj: &Trajectory,
    robot: &Robot,
    report: &Report,
    rec: &Recording,
) -> Vec<(f64, usize, f64)> {
    let limit_m = report.thresholds.foot_slip_mm_max / 1000.0;
    let mut out = Vec::new();
    for s in 0..2 {
        let Some(link) = robot.model.link(&robot.feet[s].link) else {
            continue;
        };
        let sole = |pose: &(Isometry3<f64>, Vec<f64>)| -> Point3<f64> {
            let c = robot.sole_corners(&robot.fk(&pose.0, &pose.1)[link], s);
            Point3::from((c[0].coords + c[1].coords + c[2].coords + c[3].coords) / 4.0)
        };
        let mut start: Option<Point3<f64>> = None;
        let mut reported = false;
        for (k, pose) in rec.poses.iter().enumerate() {
            let t = k as f64 / rec.fps;
            if !traj.stance[traj.frame_at(t)][s] {
                (start, reported) = (None, false);
                continue;
            }
            let p = sole(pose);
            let p0 = *start.get_or_insert(p);
            let d = (p.xy() - p0.xy()).norm();
            if d > limit_m && !reported {
                out.push((t, s, d * 1000.0));
                reported = true;
            }
        }
    }
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    out
}

/// The MuJoCo run's moments: the fall, where the stabilizer saw it, each slip, each
/// self-contact the report names.
fn sim_events(traj: &Trajectory, robot: &Robot, report: &Report, rec: &Recording) -> Vec<Marker> {
    let mut m = Vec::new();
    if let Some(t) = report.fell_at_s.filter(|_| report.fell == Some(true)) {
        m.push(marker("sim", format!("fell at {t:.2} s"), Some(t), traj));
    }
    if let Some(t) = report.balance_fall_detected_at_s {
        m.push(marker(
            "sim",
            format!("stabilizer saw a fall at {t:.2} s"),
            Some(t),
            traj,
        ));
    }
    for (t, s, mm) in slips(traj, robot, report, rec) {
        let foot = ["left", "right"][s];
        m.push(marker(
            "sim",
            format!("{foot} foot slips {mm:.1} mm at {t:.2} s"),
            Some(t),
            traj,
        ));
    }
    for e in &report.self_collision_events {
        m.push(marker("sim", format!("self-contact {e}"), time_in(e), traj));
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn times_are_read_from_event_lines() {
        assert_eq!(time_in("l_el / body_link at 12.34 s"), Some(12.34));
        assert_eq!(time_in("fell at 3.20 s"), Some(3.2));
        assert_eq!(time_in("torque saturated 12 % of the time"), None);
    }

    #[test]
    fn argmax_skips_nan_and_keeps_the_first_maximum() {
        assert_eq!(argmax([1.0, f64::NAN, 3.0, 3.0, 2.0].into_iter()), Some(2));
        assert_eq!(argmax(std::iter::empty()), None);
    }
}
