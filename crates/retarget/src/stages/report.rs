//! The trajectory and its report from the stage outputs: beat marks, attenuated spans and
//! their causes, provenance notes, the check's figures of the finished trajectory, tracking
//! error, the breakdown and PFC.

use super::amplitude::Amplitude;
use super::assemble::Assembled;
use super::breakdown::breakdown;
use super::collision_push::Pushed;
use super::contact_plan::ContactPlan;
use super::lower_body::LowerBody;
use super::retime::Retimed;
use super::upper_body::UpperBody;
use super::{Clip, NOTABLE};
use crate::check::check;
use crate::options::RetargetOptions;
use crate::pfc::{pfc_human, pfc_robot};
use crate::report::StepsDropped;
use crate::report::{AttenuatedSpan, AttenuationCauses, RetargetReport};
use crate::robot::Robot;
use crate::setup::Setup;
use crate::tracking::{chest_error, tracking_error};
use crate::trajectory::{Provenance, Trajectory};

/// What the stages produced, for the report.
pub(crate) struct StageOutputs<'a> {
    pub upper: &'a UpperBody,
    pub retimed: &'a Retimed,
    pub amplitude: &'a Amplitude,
    pub contacts: &'a ContactPlan,
    pub lower: &'a LowerBody,
    pub assembled: &'a Assembled,
    pub pushed: Pushed,
}

/// The trajectory and its report.
pub(crate) fn finish(
    setup: &Setup,
    clip: &Clip,
    opts: &RetargetOptions,
    outputs: StageOutputs,
) -> (Trajectory, RetargetReport) {
    let robot = setup.robot;
    let (n, fps) = (clip.n, clip.fps);
    let att = attenuation(clip, outputs.amplitude, &outputs.lower.alpha);
    let mut trajectory = trajectory(
        robot,
        clip,
        opts,
        outputs.lower,
        outputs.pushed.qs,
        &att.spans,
    );
    let figures = check(&trajectory, robot, opts);
    trajectory.com_margin_m = figures.com_margin_per_frame.clone();
    let tracking = tracking_error(&trajectory, robot, &clip.human);
    let chest = chest_error(&trajectory, robot, &clip.human);
    let (sum, count) = (0..n)
        .filter(|&t| clip.ramp[t] >= 1.0)
        .flat_map(|t| {
            outputs
                .amplitude
                .upper_alpha
                .iter()
                .map(move |(_, alpha)| alpha[t])
        })
        .fold((0.0, 0usize), |(total, frames), alpha| {
            (total + alpha, frames + 1)
        });
    let breakdown = crate::report::Breakdown {
        upper_amplitude_mean: if count > 0 { sum / count as f64 } else { 1.0 },
        ..breakdown(
            robot,
            setup,
            &clip.human,
            [
                &outputs.upper.reach_q,
                &outputs.upper.raw,
                &outputs.amplitude.out,
                &outputs.lower.legs_reach,
                &outputs.lower.legs_q,
            ],
            [
                &outputs.assembled.assembled,
                &outputs.assembled.netted,
                &trajectory.angles,
            ],
            att.causes,
            &outputs.amplitude.dip_log,
        )
    };
    let pfc_human = pfc_human(&clip.human, fps);
    let pfc_robot = pfc_robot(&trajectory, robot, clip.leg_scale);
    let report = RetargetReport {
        robot: robot.name.clone(),
        source: opts.source.clone(),
        frames: n,
        fps,
        duration_s: n as f64 / fps,
        figures,
        tracking_error_deg_mean: tracking.0,
        tracking_error_deg_max: tracking.1,
        chest_tracking_deg_mean: chest.0,
        chest_tracking_deg_max: chest.1,
        attenuated_frames: att.frames,
        attenuated_spans: att.spans,
        steps_detected: outputs.contacts.detected_steps,
        human_foot_lifts: outputs.contacts.human_lifts,
        human_steps: outputs.contacts.human_steps,
        steps_kept: outputs.lower.swings.len(),
        steps_dropped: StepsDropped {
            cancelled: if outputs.contacts.steps_on {
                outputs.contacts.detected_steps - outputs.lower.swings.len()
            } else {
                0
            },
            ..outputs.contacts.dropped
        },
        steps_policy: String::new(),
        safety_net_frames: outputs.pushed.net_frames,
        leg_ik_error_mm_max: (outputs.lower.leg_res.iter())
            .map(|residual| residual.pos_m * 1000.0)
            .fold(0.0, f64::max),
        pfc_human,
        pfc_robot,
        lower_body_limits: outputs.lower.first_reasons,
        retimed: crate::report::Retiming {
            intervals: outputs.retimed.intervals,
            intervals_short: outputs.retimed.intervals_short,
            frames: outputs.retimed.frames_moved(),
            shift_ms_max: outputs.retimed.shift_max() * 1000.0 / fps,
        },
        lower_body_passes: outputs.lower.passes,
        breakdown,
    };
    (trajectory, report)
}

/// Where and why amplitude was reduced.
struct Attenuation {
    spans: Vec<AttenuatedSpan>,
    /// Frames with a reduction of at least [`NOTABLE`].
    frames: usize,
    causes: AttenuationCauses,
}

fn attenuation(clip: &Clip, amp: &Amplitude, alpha: &[f64]) -> Attenuation {
    let (n, ramp) = (clip.n, &clip.ramp);
    let upper_alpha = &amp.upper_alpha;
    let dip_log = &amp.dip_log;
    let mut spans = Vec::new();
    for (name, chain_alpha) in upper_alpha
        .iter()
        .chain(std::iter::once(&("lower body".to_string(), alpha.to_vec())))
    {
        spans.extend(spans_of(name, chain_alpha, ramp, clip.fps));
    }
    // Reduction of the fast component by at least 2 % counts; less is noise.
    let reduced_by = |t: usize| {
        upper_alpha
            .iter()
            .map(|(_, chain_alpha)| ramp[t] - chain_alpha[t])
            .fold(ramp[t] - alpha[t], f64::max)
    };
    let frames = (0..n).filter(|&t| reduced_by(t) >= NOTABLE).count();
    let upper_reduced = |t: usize| {
        upper_alpha
            .iter()
            .any(|(_, chain_alpha)| ramp[t] - chain_alpha[t] >= NOTABLE)
    };
    let causes = AttenuationCauses {
        speed: (0..n)
            .filter(|&t| upper_reduced(t) && dip_log.speed[t])
            .count(),
        accel: (0..n)
            .filter(|&t| upper_reduced(t) && dip_log.accel[t])
            .count(),
        torque: (0..n)
            .filter(|&t| upper_reduced(t) && dip_log.torque[t])
            .count(),
        lower_body: (0..n).filter(|&t| ramp[t] - alpha[t] >= NOTABLE).count(),
        negligible: (0..n)
            .filter(|&t| (1e-3..NOTABLE).contains(&reduced_by(t)))
            .count(),
    };
    Attenuation {
        spans,
        frames,
        causes,
    }
}

/// Spans where the amplitude is below the start/end fade (the fade itself is not counted).
fn spans_of(part: &str, alpha: &[f64], ramp: &[f64], fps: f64) -> Vec<AttenuatedSpan> {
    let mut out = Vec::new();
    let mut t = 0;
    while t < alpha.len() {
        if ramp[t] - alpha[t] >= NOTABLE {
            let first = t;
            let mut lowest: f64 = 1.0;
            while t < alpha.len() && ramp[t] - alpha[t] >= NOTABLE {
                lowest = lowest.min(alpha[t]);
                t += 1;
            }
            out.push(AttenuatedSpan {
                part: part.to_string(),
                start: first,
                end: t - 1,
                start_s: first as f64 / fps,
                end_s: (t - 1) as f64 / fps,
                min_amplitude: lowest,
            });
        } else {
            t += 1;
        }
    }
    out
}

/// The trajectory (COM margins still zero: the check fills them in).
fn trajectory(
    robot: &Robot,
    clip: &Clip,
    opts: &RetargetOptions,
    lower: &LowerBody,
    qs: Vec<Vec<f64>>,
    spans: &[AttenuatedSpan],
) -> Trajectory {
    let (n, fps) = (clip.n, clip.fps);
    let bases = &lower.bases;
    Trajectory {
        joint_names: robot.joint_names(),
        fps,
        angles: qs,
        base_position: bases
            .iter()
            .map(|base| base.translation.vector.into())
            .collect(),
        base_orientation: bases
            .iter()
            .map(|base| {
                let quat = base.rotation.quaternion();
                [quat.w, quat.i, quat.j, quat.k]
            })
            .collect(),
        stance: lower.plan.stance.clone(),
        com_margin_m: vec![0.0; n],
        beats: beat_frames(opts, n, fps),
        provenance: Provenance {
            source: opts.source.clone(),
            robot: robot.name.clone(),
            generator: format!("dancebot-retarget {}", env!("CARGO_PKG_VERSION")),
            notes: notes(robot, opts, clip.leg_scale, spans),
        },
    }
}

/// The beat times as frame indices inside the clip, sorted, without repeats.
pub(crate) fn beat_frames(opts: &RetargetOptions, n: usize, fps: f64) -> Vec<usize> {
    let mut beats: Vec<usize> = opts
        .beats_s
        .iter()
        .map(|&secs| (secs * fps).round() as usize)
        .filter(|&frame| frame < n)
        .collect();
    beats.sort();
    beats.dedup();
    beats
}

/// The provenance notes: the options used, then the attenuated spans.
fn notes(
    robot: &Robot,
    opts: &RetargetOptions,
    leg_scale: f64,
    spans: &[AttenuatedSpan],
) -> Vec<String> {
    let fps = opts.fps;
    let mut notes = vec![format!(
        "fps {fps}, limit margin {} rad, speed {}x no-load at {} V, accel {}x the servo's torque over its load, COM margin {} m, ZMP margin {} m, self-collision {} ({} m), leg scale {leg_scale:.3}",
        opts.limit_margin_rad, opts.speed_fraction, robot.supply_voltage_v, opts.accel_fraction, opts.com_margin_m, opts.zmp_margin_m, opts.self_collision, opts.min_link_distance_m
    )];
    for span in spans {
        notes.push(format!(
            "{}: frames {}..={} ({:.2}-{:.2} s) amplitude down to {:.2}",
            span.part, span.start, span.end, span.start_s, span.end_s, span.min_amplitude
        ));
    }
    notes
}
