//! `dancebot validate`: every song × genre × robot through generate → retarget → check, in
//! simulation only. How a user qualifies a robot before it ever dances on hardware.
use crate::args::{BeatArgs, CheckKind, ModelArgs};
use crate::cmd::dance::{run_job, Job};
use crate::pipeline::{self, SongInput, SongSource};
use anyhow::{bail, Context, Result};
use clap::Args;
use dancebot_retarget::Robot;
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args)]
#[command(
    after_help = "Examples:\n  dancebot validate --music ../songs --genre popping --genre kun --robot op3 --robot sts18\n  \
dancebot validate --demo --genre jazz --robot op3 --check mujoco --csv runs.csv\n\n\
Exit 0 when every run passed, 2 when any failed, 1 on an error."
)]
pub struct ValidateArgs {
    /// Audio files, or folders whose audio files are all used.
    #[arg(long, num_args = 1..)]
    pub music: Vec<PathBuf>,
    /// Also run the built-in demo song.
    #[arg(long)]
    pub demo: bool,
    /// Genres (names or descriptions); repeat the flag or list several.
    #[arg(long, num_args = 1.., required = true)]
    pub genre: Vec<String>,
    /// Robots (shipped names or profile files).
    #[arg(long, num_args = 1.., required = true)]
    pub robot: Vec<String>,
    #[command(flatten)]
    pub load: crate::args::RobotLoadArgs,
    #[command(flatten)]
    pub model: ModelArgs,
    #[command(flatten)]
    pub beats: BeatArgs,
    #[arg(long = "check", value_enum, default_value = "builtin")]
    pub check: CheckKind,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Keep every run's outputs under this folder (one subfolder per run).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Also write the summary table as CSV.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Re-time the upper body between beats before shrinking it (as `dance --retime`).
    #[arg(long)]
    pub retime: bool,
}

#[derive(Serialize)]
pub struct Row {
    pub music: String,
    pub genre: String,
    pub robot: String,
    pub generator: String,
    pub passed: bool,
    pub fell: Option<bool>,
    pub slip_mm_max: f64,
    pub violations: usize,
    pub tracking_deg_mean: f64,
    pub tracking_deg_max: f64,
    /// Foot lifts the robot kept of those the dance has.
    pub steps_kept: usize,
    pub steps_detected: usize,
    /// Every foot lift of the dance, copyable or not.
    pub human_foot_lifts: usize,
    /// The dancer's steps (lifts that raise or move the foot; the rest is flicker).
    pub human_steps: usize,
    /// Frames with amplitude reduced, of all frames.
    pub attenuated_frames: usize,
    pub frames: usize,
    pub self_collision_frames: usize,
    pub pfc_robot: f64,
    pub pfc_human: f64,
    /// Largest base tilt in the check (MuJoCo; NaN for the built-in check).
    pub tilt_deg_max: f64,
    /// Simulated against planned joint angles, mean (MuJoCo; NaN for the built-in check):
    /// whether the plan is one the servos can execute.
    pub sim_tracking_deg_mean: f64,
    /// The arms' and head's kept amplitude of their fast part (1 = none shrunk).
    pub upper_amplitude_mean: f64,
    /// Largest fraction of a servo's stall torque the plan needs (inverse dynamics on the
    /// torque-speed line).
    pub torque_fraction_max: f64,
    /// Frames the time-warp between beats moved by more than half a frame.
    pub retimed_frames: usize,
    pub seconds: f64,
    /// Why the check failed (the report's failure lines); empty when it passed.
    pub failures: Vec<String>,
    pub error: Option<String>,
}

const AUDIO_EXT: [&str; 5] = ["wav", "flac", "mp3", "ogg", "oga"];

fn songs(a: &ValidateArgs) -> Result<Vec<SongSource>> {
    let inputs = song_inputs(a)?;
    if a.beats.beats.is_some() && inputs.len() > 1 {
        bail!(
            "--beats gives the beats of one song, but {} songs were given",
            inputs.len()
        );
    }
    let analysis = a.beats.options()?;
    Ok(inputs
        .into_iter()
        .map(|input| SongSource {
            input,
            analysis: analysis.clone(),
        })
        .collect())
}

fn song_inputs(a: &ValidateArgs) -> Result<Vec<SongInput>> {
    let mut out = Vec::new();
    for p in &a.music {
        if p.is_dir() {
            let mut files: Vec<PathBuf> = std::fs::read_dir(p)
                .with_context(|| format!("reading folder {}", p.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| {
                    f.extension()
                        .and_then(|e| e.to_str())
                        .is_some_and(|e| AUDIO_EXT.contains(&e.to_ascii_lowercase().as_str()))
                })
                .collect();
            files.sort();
            if files.is_empty() {
                bail!(
                    "{}: no audio files (wav, flac, mp3, ogg) in this folder",
                    p.display()
                );
            }
            out.extend(files.into_iter().map(SongInput::File));
        } else if p.is_file() {
            out.push(SongInput::File(p.clone()));
        } else {
            bail!("{}: no such file or folder", p.display());
        }
    }
    if a.demo {
        out.push(SongInput::Demo);
    }
    if out.is_empty() {
        bail!("no music: give --music FILE|DIR... and/or --demo");
    }
    Ok(out)
}

pub fn run(a: ValidateArgs, json: bool) -> Result<ExitCode> {
    let songs = songs(&a)?;
    for g in &a.genre {
        pipeline::resolve_genre(g)?;
    }
    let robots: Vec<Robot> = a
        .robot
        .iter()
        .map(|r| a.load.load(r))
        .collect::<Result<_>>()?;
    let gen = a.model.options(a.seed);
    let total = songs.len() * a.genre.len() * robots.len();
    let pb = if json {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(total as u64)
    };
    pb.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} [{elapsed}<{eta}] {msg}")
            .expect("valid template"),
    );
    let scratch = std::env::temp_dir().join(format!("dancebot-validate-{}", std::process::id()));
    let mut rows = Vec::new();
    for song in &songs {
        for genre in &a.genre {
            for robot in &robots {
                pb.set_message(format!("{} · {genre} · {}", song.label(), robot.name));
                let run_name = format!("{:03}-{}-{}", rows.len(), sanitize(genre), robot.name);
                let dir = match &a.out {
                    Some(o) => o.join(&run_name),
                    None => scratch.join(&run_name),
                };
                std::fs::create_dir_all(&dir)
                    .with_context(|| format!("creating {}", dir.display()))?;
                let job = Job {
                    source: song,
                    genre_text: genre,
                    robot,
                    gen: &gen,
                    check: a.check,
                    animation: false,
                    stepping: None,
                    retime: a.retime,
                };
                let t0 = std::time::Instant::now();
                let row = match run_job(&job, &dir, &ProgressBar::hidden()) {
                    Ok((s, _)) => Row {
                        music: s.music,
                        genre: s.genre.genre.to_string(),
                        robot: s.robot,
                        generator: s.generator.name.to_string(),
                        passed: s.passed,
                        fell: s.check.fell,
                        slip_mm_max: s
                            .check
                            .foot_slip_mm_max
                            .max(s.retarget.figures.foot_slip_mm_max),
                        violations: s.retarget.figures.joint_limit_violations
                            + s.retarget.figures.speed_violations
                            + s.retarget.figures.accel_violations,
                        tracking_deg_mean: s.retarget.tracking_error_deg_mean,
                        tracking_deg_max: s.retarget.tracking_error_deg_max,
                        steps_kept: s.retarget.steps_kept,
                        steps_detected: s.retarget.steps_detected,
                        human_foot_lifts: s.retarget.human_foot_lifts,
                        human_steps: s.retarget.human_steps,
                        attenuated_frames: s.retarget.attenuated_frames,
                        frames: s.retarget.frames,
                        self_collision_frames: s.retarget.figures.self_collision_frames,
                        pfc_robot: s.retarget.pfc_robot,
                        pfc_human: s.retarget.pfc_human,
                        tilt_deg_max: s.check.max_tilt_deg.unwrap_or(f64::NAN),
                        sim_tracking_deg_mean: s.check.tracking_error_deg_mean.unwrap_or(f64::NAN),
                        upper_amplitude_mean: s.retarget.breakdown.upper_amplitude_mean,
                        torque_fraction_max: s.retarget.figures.torque_fraction_max,
                        retimed_frames: s.retarget.retimed.frames,
                        seconds: s.seconds,
                        failures: s.failures.clone(),
                        error: None,
                    },
                    Err(e) => Row {
                        music: song.label(),
                        genre: genre.clone(),
                        robot: robot.name.clone(),
                        generator: if gen.model.is_some() {
                            "gcdance"
                        } else {
                            "choreo"
                        }
                        .into(),
                        passed: false,
                        fell: None,
                        slip_mm_max: f64::NAN,
                        violations: 0,
                        tracking_deg_mean: f64::NAN,
                        tracking_deg_max: f64::NAN,
                        steps_kept: 0,
                        steps_detected: 0,
                        human_foot_lifts: 0,
                        human_steps: 0,
                        attenuated_frames: 0,
                        frames: 0,
                        self_collision_frames: 0,
                        pfc_robot: f64::NAN,
                        pfc_human: f64::NAN,
                        tilt_deg_max: f64::NAN,
                        sim_tracking_deg_mean: f64::NAN,
                        upper_amplitude_mean: f64::NAN,
                        torque_fraction_max: f64::NAN,
                        retimed_frames: 0,
                        seconds: t0.elapsed().as_secs_f64(),
                        failures: Vec::new(),
                        error: Some(format!("{e:#}")),
                    },
                };
                rows.push(row);
                pb.inc(1);
            }
        }
    }
    pb.finish_and_clear();
    if a.out.is_none() {
        let _ = std::fs::remove_dir_all(&scratch);
    }
    if let Some(p) = &a.csv {
        pipeline::write_atomic(p, to_csv(&rows).as_bytes())?;
    }
    let failed = rows.iter().filter(|r| !r.passed).count();
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(
                &serde_json::json!({ "runs": rows.len(), "failed": failed, "rows": rows })
            )?
        );
    } else {
        print_table(&rows);
    }
    Ok(if failed == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(2)
    })
}

fn sanitize(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '_'
            }
        })
        .take(24)
        .collect()
}

fn to_csv(rows: &[Row]) -> String {
    let mut s = String::from("music,genre,robot,generator,passed,fell,slip_mm_max,violations,tracking_deg_mean,tracking_deg_max,steps_kept,steps_detected,human_foot_lifts,human_steps,attenuated_frames,frames,self_collision_frames,pfc_robot,pfc_human,tilt_deg_max,sim_tracking_deg_mean,upper_amplitude_mean,torque_fraction_max,retimed_frames,seconds,failures,error\n");
    for r in rows {
        let q = |v: &str| format!("\"{}\"", v.replace('"', "\"\""));
        s += &format!(
            "{},{},{},{},{},{},{:.3},{},{:.3},{:.3},{},{},{},{},{},{},{},{:.3e},{:.3e},{:.2},{:.3},{:.3},{:.3},{},{:.2},{},{}\n",
            q(&r.music),
            q(&r.genre),
            q(&r.robot),
            r.generator,
            r.passed,
            r.fell.map_or(String::new(), |f| f.to_string()),
            r.slip_mm_max,
            r.violations,
            r.tracking_deg_mean,
            r.tracking_deg_max,
            r.steps_kept,
            r.steps_detected,
            r.human_foot_lifts,
            r.human_steps,
            r.attenuated_frames,
            r.frames,
            r.self_collision_frames,
            r.pfc_robot,
            r.pfc_human,
            r.tilt_deg_max,
            r.sim_tracking_deg_mean,
            r.upper_amplitude_mean,
            r.torque_fraction_max,
            r.retimed_frames,
            r.seconds,
            q(&r.failures.join("; ")),
            q(r.error.as_deref().unwrap_or(""))
        );
    }
    s
}

fn print_table(rows: &[Row]) {
    println!(
        "{:<32} {:<12} {:<6} {:<6} {:>5} {:>8} {:>5} {:>15} {:>11} {:>6} {:>6} {:>6} {:>7}",
        "music",
        "genre",
        "robot",
        "result",
        "fell",
        "slip mm",
        "viol",
        "track mean/max°",
        "steps k/c/h",
        "att %",
        "tilt°",
        "sim°",
        "time s"
    );
    for r in rows {
        println!(
            "{:<32} {:<12} {:<6} {:<6} {:>5} {:>8.2} {:>5} {:>15} {:>11} {:>6.0} {:>6.1} {:>6.2} {:>7.1}",
            short_name(&r.music, 32),
            r.genre,
            r.robot,
            if r.passed {
                "pass"
            } else if r.error.is_some() {
                "ERROR"
            } else {
                "FAIL"
            },
            r.fell.map_or("-".into(), |f| if f {
                "yes".into()
            } else {
                "no".to_string()
            }),
            r.slip_mm_max,
            r.violations,
            format!("{:.1}/{:.1}", r.tracking_deg_mean, r.tracking_deg_max),
            format!("{}/{}/{}", r.steps_kept, r.steps_detected, r.human_steps),
            100.0 * r.attenuated_frames as f64 / r.frames.max(1) as f64,
            r.tilt_deg_max,
            r.sim_tracking_deg_mean,
            r.seconds
        );
        if let Some(e) = &r.error {
            println!("    {e}");
        }
        for f in &r.failures {
            println!("    {f}");
        }
    }
    let failed = rows.iter().filter(|r| !r.passed).count();
    let falls = rows.iter().filter(|r| r.fell == Some(true)).count();
    let slip = rows
        .iter()
        .map(|r| r.slip_mm_max)
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    let viol: usize = rows.iter().map(|r| r.violations).sum();
    let worst = rows
        .iter()
        .map(|r| r.tracking_deg_max)
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    let means: Vec<f64> = rows
        .iter()
        .map(|r| r.tracking_deg_mean)
        .filter(|v| v.is_finite())
        .collect();
    let mean = means.iter().sum::<f64>() / means.len().max(1) as f64;
    let sims: Vec<f64> = rows
        .iter()
        .map(|r| r.sim_tracking_deg_mean)
        .filter(|v| v.is_finite())
        .collect();
    let sim = if sims.is_empty() {
        String::new()
    } else {
        format!(
            ", simulated vs planned {:.2}° mean",
            sims.iter().sum::<f64>() / sims.len() as f64
        )
    };
    let time: f64 = rows.iter().map(|r| r.seconds).sum();
    let kept: usize = rows.iter().map(|r| r.steps_kept).sum();
    let lifts: usize = rows.iter().map(|r| r.steps_detected).sum();
    let all_lifts: usize = rows.iter().map(|r| r.human_foot_lifts).sum();
    let human_steps: usize = rows.iter().map(|r| r.human_steps).sum();
    let collisions: usize = rows.iter().map(|r| r.self_collision_frames).sum();
    println!(
        "{} runs, {} failed, {falls} falls, max slip {slip:.2} mm, {viol} violations, {collisions} self-collision frames, steps kept {kept} of {lifts} copyable, of the dancers' {human_steps} steps ({all_lifts} foot lifts in all), tracking {mean:.1}° mean (worst frame {worst:.1}°){sim}, {time:.1} s",
        rows.len(),
        failed
    );
}

/// The song's file name without folder and extension, cut to `width` characters (the start
/// of a name tells songs apart better than its end).
fn short_name(music: &str, width: usize) -> String {
    let p = std::path::Path::new(music);
    let stem = p
        .file_stem()
        .map_or(music.into(), |s| s.to_string_lossy().into_owned());
    if stem.chars().count() <= width {
        stem
    } else {
        let mut s: String = stem.chars().take(width - 1).collect();
        s.push('…');
        s
    }
}
