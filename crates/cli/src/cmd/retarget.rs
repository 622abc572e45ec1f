//! `dancebot retarget`: a motion file → a robot trajectory (JSON, optional CSV) + report.
use anyhow::Context;
use clap::Args;
use dancebot_retarget::{retarget, RetargetOptions};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args)]
#[command(
    after_help = "Examples:\n  dancebot retarget --motion dance.pkl --robot op3 --out traj.json\n  dancebot retarget --motion clip.bvh --robot robots/my_robot.toml --out traj.json --csv traj.csv --json"
)]
pub struct RetargetArgs {
    /// Motion file (BVH, SMPL-X pickle, FineDance .npy, AIST++).
    #[arg(long)]
    motion: PathBuf,
    /// Robot: a shipped name (op3, sts18) or a profile TOML.
    #[arg(long)]
    robot: String,
    #[command(flatten)]
    load: crate::args::RobotLoadArgs,
    /// Output trajectory JSON.
    #[arg(long)]
    out: PathBuf,
    /// Also write the trajectory as CSV here.
    #[arg(long)]
    csv: Option<PathBuf>,
    /// Output frame rate (Hz).
    #[arg(long, default_value_t = 50.0)]
    fps: f64,
    /// Turn self-collision avoidance off (on by default).
    #[arg(long)]
    no_self_collision: bool,
    /// COM margin inside the support polygon (m).
    #[arg(long, default_value_t = 0.01)]
    com_margin: f64,
    #[command(flatten)]
    steps: crate::args::StepArgs,
    #[command(flatten)]
    mapping: crate::args::MappingArgs,
}

pub fn run(a: RetargetArgs, json: bool) -> anyhow::Result<ExitCode> {
    let robot = a.load.load(&a.robot)?;
    let rig = a.mapping.options()?;
    let (view, _) = dancebot_motion::load_segments_with(&a.motion, &rig)
        .with_context(|| format!("reading {}", a.motion.display()))?;
    let opts = RetargetOptions {
        fps: a.fps,
        self_collision: !a.no_self_collision,
        com_margin_m: a.com_margin,
        steps: a.steps.choice(),
        source: a.motion.display().to_string(),
        ..RetargetOptions::default()
    };
    let out = retarget(&view, &robot, &opts)
        .with_context(|| format!("retargeting {}", a.motion.display()))?;
    out.trajectory.save_json(&a.out)?;
    if let Some(csv) = &a.csv {
        out.trajectory.save_csv(csv)?;
    }
    let r = &out.report;
    if json {
        println!("{}", serde_json::to_string_pretty(r)?);
    } else {
        println!(
            "{} → {} ({}), {} frames at {} fps ({:.1} s)",
            a.motion.display(),
            a.out.display(),
            r.robot,
            r.frames,
            r.fps,
            r.duration_s
        );
        println!(
            "  limits/speed/accel violations  {} / {} / {}",
            r.figures.joint_limit_violations,
            r.figures.speed_violations,
            r.figures.accel_violations
        );
        println!(
            "  max speed / accel ratio        {:.2} / {:.2} (of the allowed)",
            r.figures.speed_fraction_max, r.figures.accel_fraction_max
        );
        println!(
            "  foot slip max                  {:.2} mm",
            r.figures.foot_slip_mm_max
        );
        println!(
            "  ground penetration max         {:.2} mm",
            r.figures.penetration_mm_max
        );
        println!(
            "  COM margin min                 {:.1} mm",
            r.figures.com_margin_mm_min
        );
        println!(
            "  self-collision frames          {} (closest {:.1} mm)",
            r.figures.self_collision_frames, r.figures.link_distance_mm_min
        );
        println!(
            "  tracking error mean / max      {:.1}° / {:.1}°",
            r.tracking_error_deg_mean, r.tracking_error_deg_max
        );
        println!(
            "  attenuated frames              {} in {} spans; steps kept {}/{}",
            r.attenuated_frames,
            r.attenuated_spans.len(),
            r.steps_kept,
            r.steps_detected
        );
        println!(
            "  PFC human / robot              {:.3} / {:.3}",
            r.pfc_human, r.pfc_robot
        );
        for s in r.attenuated_spans.iter().take(12) {
            println!(
                "    {:<10} {:6.2}–{:6.2} s  amplitude ≥ {:.2}",
                s.part, s.start_s, s.end_s, s.min_amplitude
            );
        }
        if r.attenuated_spans.len() > 12 {
            println!(
                "    … {} more spans (see --json)",
                r.attenuated_spans.len() - 12
            );
        }
    }
    let safe = r.figures.joint_limit_violations == 0
        && r.figures.speed_violations == 0
        && r.figures.accel_violations == 0;
    Ok(if safe {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(2)
    })
}
