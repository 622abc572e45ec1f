//! `dancebot check`: the built-in or MuJoCo check of a trajectory, with an optional preview.
use crate::args::CheckKind;
use anyhow::Context;
use clap::Args;
use dancebot_retarget::{Robot, Trajectory};
use dancebot_sim::{Backend, CheckOptions, Thresholds};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args)]
#[command(
    after_help = "Examples:\n  dancebot check --traj dance-out/trajectory.json --robot op3\n  dancebot check --traj traj.json --robot sts18 --check mujoco --preview preview/ --json"
)]
pub struct CheckArgs {
    /// Trajectory JSON (from `dancebot retarget`).
    #[arg(long)]
    traj: PathBuf,
    /// Robot: a shipped name (op3, sts18) or a profile TOML.
    #[arg(long)]
    robot: String,
    #[command(flatten)]
    load: crate::args::RobotLoadArgs,
    /// Which check to run.
    #[arg(long = "check", value_enum, default_value = "builtin")]
    kind: CheckKind,
    /// Write index.html (the dance page), timeline.png, timeline.svg and dance.gif into this
    /// folder.
    #[arg(long)]
    preview: Option<PathBuf>,
    /// JSON file overriding some pass/fail thresholds (the rest keep their defaults).
    #[arg(long)]
    thresholds: Option<PathBuf>,
    /// Rate at which targets are sent to the servos, as the player does (Hz; 125 is the
    /// OP3's 8 ms cycle, where the balance stabilizer runs).
    #[arg(long, default_value_t = 125.0)]
    control_rate: f64,
    /// MuJoCo: replay the plan open loop, without the balance stabilizer (the ablation;
    /// robots without an [imu] always do).
    #[arg(long)]
    no_stabilizer: bool,
    /// MuJoCo: measure how far each servo's executed motion lags the plan, commanding with
    /// no lead (prints the profile's `command_lead_ms` to use) instead of checking.
    #[arg(long)]
    measure_lag: bool,
}

pub fn run(a: CheckArgs, json: bool) -> anyhow::Result<ExitCode> {
    let robot = a.load.load(&a.robot)?;
    let traj =
        Trajectory::load_json(&a.traj).with_context(|| format!("reading {}", a.traj.display()))?;
    let mut opts = CheckOptions {
        control_rate_hz: a.control_rate,
        stabilizer: !a.no_stabilizer,
        ..CheckOptions::default()
    };
    if let Some(p) = &a.thresholds {
        let text =
            std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
        opts.thresholds = serde_json::from_str::<Thresholds>(&text)
            .with_context(|| format!("{}: not a thresholds JSON", p.display()))?;
    }
    let backend = a.kind.backend();
    if a.measure_lag {
        anyhow::ensure!(
            backend == Backend::Mujoco,
            "--measure-lag needs the MuJoCo check: add --check mujoco"
        );
        return measure_lag(&traj, &robot, &opts, json);
    }
    if a.preview.is_some() && backend == Backend::Mujoco {
        opts.record_fps = 30.0;
        // Show the whole clip, fall included; the figures still stop at the fall.
        opts.stop_on_fall = false;
    }
    let (report, rec) = dancebot_sim::check(&traj, &robot, backend, &opts)?;
    let mut files = Vec::new();
    if let Some(dir) = &a.preview {
        files = dancebot_sim::write_preview(dir, &traj, &robot, rec.as_ref())?;
        let title = format!("{} · {}", a.traj.display(), robot.name);
        files.extend(dancebot_sim::write_page(
            dir,
            &dancebot_sim::PageInput {
                recording: rec.as_ref(),
                ..dancebot_sim::PageInput::new(title, &traj, &robot, &report)
            },
        )?);
    }
    if json {
        let mut v = serde_json::to_value(&report)?;
        if !files.is_empty() {
            v["preview"] = serde_json::json!(files);
        }
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        let verdict = if report.passed { "PASS" } else { "FAIL" };
        println!(
            "{verdict} ({:?} check, {} on {}, {:.1} s)",
            report.backend,
            a.traj.display(),
            robot.name,
            report.duration_s
        );
        for f in &report.failures {
            println!("  - {f}");
        }
        let opt = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.2}"));
        println!(
            "  tilt max {}°, slip max {:.2} mm{}, tracking mean/max {}/{}°, torque saturated {}, self-contacts {}, {:.1}x real time",
            opt(report.max_tilt_deg),
            report.foot_slip_mm_max,
            slip_detail(&report),
            opt(report.tracking_error_deg_mean),
            opt(report.tracking_error_deg_max),
            opt(report.torque_saturation_fraction),
            report.self_collision_contacts,
            report.realtime_factor
        );
        if report.backend == Backend::Builtin {
            println!(
                "  COM margin min {} mm, speed {}x, accel {}x, gravity torque {}x stall, limit violations {}",
                opt(report.com_margin_mm_min),
                opt(report.speed_fraction_max),
                opt(report.accel_fraction_max),
                opt(report.gravity_torque_fraction_max),
                report.joint_limit_violations.unwrap_or(0)
            );
        }
        for f in &files {
            println!("  wrote {}", f.display());
        }
    }
    Ok(if report.passed {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(2)
    })
}

/// `--measure-lag`: the servos' own lag (no lead), per joint and for the arms and head.
fn measure_lag(
    traj: &Trajectory,
    robot: &Robot,
    opts: &CheckOptions,
    json: bool,
) -> anyhow::Result<ExitCode> {
    let mj = dancebot_sim::mujoco::Mujoco::load()?;
    let opts = CheckOptions {
        command_lead_s: Some(0.0),
        ..opts.clone()
    };
    let lag = dancebot_sim::measure_lag(&mj, traj, robot, &opts)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&lag)?);
        return Ok(ExitCode::SUCCESS);
    }
    println!(
        "servo lag behind the plan in MuJoCo, {} (commanded with no lead):",
        robot.name
    );
    for (name, ms) in &lag.joints {
        match ms {
            Some(ms) => println!("  {name:24} {ms:6.1} ms"),
            None => println!("  {name:24}      - (hardly moves in this dance)"),
        }
    }
    let fmt = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.1} ms"));
    println!(
        "arms and head {}, legs {}; the profile has command_lead_ms = {:.0}{}",
        fmt(lag.upper_body_ms),
        fmt(lag.legs_ms),
        robot.command_lead.s * 1e3,
        if robot.command_lead.from_profile {
            ""
        } else {
            " (estimated: no command_lead_ms in the profile)"
        }
    );
    if let Some(ms) = lag.upper_body_ms {
        println!("put in the profile: command_lead_ms = {:.0}", ms.max(0.0));
    }
    Ok(ExitCode::SUCCESS)
}

/// What a MuJoCo run adds to its slip figure: the creep rate of stances of a minute or more,
/// and the most friction a loaded foot used (near 100 % a foot slides; far below, slip is the
/// contact model's creep).
pub(crate) fn slip_detail(r: &dancebot_sim::Report) -> String {
    let mut s = String::new();
    if let Some(c) = r.foot_creep_mm_per_min {
        s += &format!(" (creep {c:.2} mm/min)");
    }
    if let Some(u) = r.friction_use_max {
        s += &format!(", friction used ≤ {:.0} %", u * 100.0);
    }
    s
}
