//! `dancebot dance`: the whole job — generate, retarget, check, write everything, and
//! optionally play on the servos.
use crate::args::{CheckKind, GenreArgs, ModelArgs, PlayerArgs, SongArgs};
use crate::pipeline::{self, GenerateOptions, SongInput, SongSource};
use anyhow::{bail, Context, Result};
use clap::Args;
use dancebot_retarget::{retarget, RetargetOptions, Robot, Trajectory};
use dancebot_sim::CheckOptions;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

#[derive(Args)]
#[command(
    after_help = "Examples:\n  dancebot dance --demo --genre popping --robot op3\n  \
dancebot dance --music song.ogg --genre \"graceful Chinese classical dance\" --robot sts18 --check mujoco\n  \
dancebot dance --music song.ogg --genre hiphop --robot op3 --port /dev/ttyUSB0\n\n\
Writes into --out: index.html (the dance with its song, in any browser, from disk) and the song\n\
beside it, motion.pkl (GCDance pickle), trajectory.json, trajectory.csv, report.json,\n\
timeline.png, timeline.svg, dance.gif, side_by_side.gif. Exit 0 passed, 2 the check failed, 1 error."
)]
pub struct DanceArgs {
    #[command(flatten)]
    pub song: SongArgs,
    #[command(flatten)]
    pub genre: GenreArgs,
    /// Robot: a shipped name (op3, sts18) or a profile TOML.
    #[arg(long)]
    pub robot: String,
    #[command(flatten)]
    pub load: crate::args::RobotLoadArgs,
    #[command(flatten)]
    pub model: ModelArgs,
    /// Which simulation check gates the dance.
    #[arg(long = "check", value_enum, default_value = "builtin")]
    pub check: CheckKind,
    /// Output folder (replaced if it holds an earlier dancebot result).
    #[arg(long, default_value = "dance-out")]
    pub out: PathBuf,
    /// Random seed: the same seed gives the same dance.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// After a passed check, play on the servos on this serial port.
    #[arg(long)]
    pub port: Option<PathBuf>,
    #[command(flatten)]
    pub player: PlayerArgs,
    /// Play without asking for confirmation.
    #[arg(long)]
    pub yes: bool,
    /// Play even though the check failed.
    #[arg(long)]
    pub force: bool,
    /// Skip the animations (dance.gif, side_by_side.gif); the plots are still written.
    #[arg(long)]
    pub no_animation: bool,
    #[command(flatten)]
    pub steps: crate::args::StepArgs,
    /// Re-time the arms' and head's fast moves between beats before shrinking them
    /// (experimental: more amplitude, but the executed hits land less on the beat; see
    /// the retarget report's `retimed`).
    #[arg(long)]
    pub retime: bool,
}

/// Everything one run produced, for report.json and the summary.
#[derive(serde::Serialize)]
pub struct DanceSummary {
    pub music: String,
    pub genre: pipeline::GenreChoice,
    pub generator: pipeline::GeneratorInfo,
    pub robot: String,
    pub tempo_bpm: f64,
    pub beats: usize,
    /// Which beats the dance follows (tracker and method, the user's tempo or beat file).
    pub beat_source: dancebot_music::BeatSource,
    pub beat_offset_ms: f64,
    pub passed: bool,
    /// Why the gate failed, one line per criterion; empty when it passed.
    pub failures: Vec<String>,
    pub retarget: dancebot_retarget::RetargetReport,
    pub check: dancebot_sim::Report,
    pub files: Vec<PathBuf>,
    pub seconds: f64,
}

/// One song × genre × robot through generate → retarget → check, writing into `dir`.
pub struct Job<'a> {
    pub source: &'a SongSource,
    pub genre_text: &'a str,
    pub robot: &'a Robot,
    pub gen: &'a GenerateOptions,
    pub check: CheckKind,
    pub animation: bool,
    /// Whether the retargeted robot steps (`None`: the robot decides); see `StepArgs`.
    pub stepping: Option<bool>,
    /// Re-time the upper body between beats (`RetargetOptions::retime`).
    pub retime: bool,
}

/// Runs `job`, writing its files and report.json into `dir`; returns the summary and the
/// checked trajectory (what `dance --port` plays).
pub fn run_job(
    job: &Job,
    dir: &Path,
    progress: &ProgressBar,
) -> Result<(DanceSummary, Trajectory)> {
    let t0 = Instant::now();
    let genre = pipeline::resolve_genre(job.genre_text)?;
    progress.set_message(format!("analysing {}", job.source.label()));
    let song = job.source.load()?;
    progress.set_message(format!(
        "generating {} ({})",
        genre.genre,
        if job.gen.model.is_some() {
            "GCDance"
        } else {
            "choreographer"
        }
    ));
    let (motion, generator) = pipeline::generate(&song, genre.genre, job.gen)?;
    progress.set_message(format!("retargeting to {}", job.robot.name));
    let opts = RetargetOptions {
        beats_s: song.beat_times_s.clone(),
        source: format!(
            "{} ({}, {})",
            job.source.label(),
            genre.genre,
            generator.name
        ),
        steps: job.stepping,
        retime: job.retime,
        ..RetargetOptions::default()
    };
    let out = retarget(&motion.segment_view(), job.robot, &opts)?;
    progress.set_message(format!("{:?} check", job.check));
    let mut check_opts = CheckOptions::default();
    if job.check == CheckKind::Mujoco {
        // The page ghosts the simulated robot over the plan (recording reads state only).
        check_opts.record_fps = 30.0;
    }
    let (report, rec) =
        dancebot_sim::check(&out.trajectory, job.robot, job.check.backend(), &check_opts)?;

    progress.set_message("writing results");
    let mut files = Vec::new();
    let mut put = |name: &str, bytes: &[u8]| -> Result<()> {
        let p = dir.join(name);
        std::fs::write(&p, bytes).with_context(|| format!("writing {}", p.display()))?;
        files.push(p);
        Ok(())
    };
    put(
        "motion.pkl",
        &dancebot_motion::formats::gcdance_pickle_bytes(&motion),
    )?;
    put(
        "trajectory.json",
        serde_json::to_string(&out.trajectory)?.as_bytes(),
    )?;
    put("trajectory.csv", out.trajectory.to_csv().as_bytes())?;
    if job.animation {
        files.extend(dancebot_sim::write_preview(
            dir,
            &out.trajectory,
            job.robot,
            rec.as_ref(),
        )?);
        // The robot (as simulated when MuJoCo ran, else as planned) beside the human dance
        // it was retargeted from, so a user can judge what the retargeting kept.
        let side = dir.join("side_by_side.gif");
        let (poses, fps) = match rec.as_ref().filter(|r| !r.poses.is_empty()) {
            Some(r) => (r.poses.clone(), r.fps),
            None => (
                dancebot_sim::trajectory_poses(&out.trajectory),
                out.trajectory.fps,
            ),
        };
        dancebot_sim::write_side_by_side_gif(
            &side,
            job.robot,
            &poses,
            fps,
            &motion.segment_view(),
        )?;
        files.push(side);
    } else {
        files.extend(dancebot_sim::write_timeline(
            dir,
            &out.trajectory,
            job.robot,
        )?);
    }
    // The gate: the check's own criteria, plus the retargeter's hard constraints.
    let verdict = dancebot_sim::verdict(&out.report, &report);
    let demo = matches!(job.source.input, SongInput::Demo)
        .then(|| dancebot_music::demo::demo_song(pipeline::DEMO_TEMPO_BPM, pipeline::DEMO_BARS));
    let audio = match (&job.source.input, &demo) {
        (SongInput::File(p), _) => dancebot_sim::PageAudio::File(p),
        (SongInput::Demo, Some(d)) => dancebot_sim::PageAudio::Samples {
            samples: &d.samples,
            rate: d.sample_rate,
        },
        (SongInput::Demo, None) => dancebot_sim::PageAudio::None,
    };
    let human = motion.segment_view();
    files.extend(dancebot_sim::write_page(
        dir,
        &dancebot_sim::PageInput {
            title: format!(
                "{} · {} · {}",
                job.source.label(),
                genre.genre,
                job.robot.name
            ),
            traj: &out.trajectory,
            robot: job.robot,
            report: &report,
            failures: &verdict.failures,
            passed: verdict.passed,
            retarget: Some(&out.report),
            recording: rec.as_ref(),
            human: Some(&human),
            beats_s: &song.beat_times_s,
            downbeats_s: &song.downbeat_times_s,
            audio,
        },
    )?);
    let mut summary = DanceSummary {
        music: job.source.label(),
        genre,
        generator,
        robot: job.robot.name.clone(),
        tempo_bpm: song.tempo_bpm,
        beats: song.beat_times_s.len(),
        beat_source: song.beat_source.clone(),
        beat_offset_ms: song.beat_offset_ms,
        passed: verdict.passed,
        failures: verdict.failures,
        retarget: out.report,
        check: report,
        files,
        seconds: 0.0,
    };
    summary.files.push(dir.join("report.json"));
    summary.seconds = t0.elapsed().as_secs_f64();
    std::fs::write(
        dir.join("report.json"),
        serde_json::to_string_pretty(&summary)?,
    )
    .with_context(|| format!("writing {}", dir.join("report.json").display()))?;
    Ok((summary, out.trajectory))
}

/// A spinner on stderr (hidden when stderr is not a terminal or output is JSON).
pub fn spinner(json: bool) -> ProgressBar {
    if json {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new_spinner();
    pb.set_style(
        ProgressStyle::with_template("{spinner} [{elapsed}] {msg}").expect("valid template"),
    );
    pb.enable_steady_tick(Duration::from_millis(120));
    pb
}

/// Runs `f` on a fresh temporary folder next to `out`, then moves it to `out`: an error
/// leaves no partial output folder behind.
pub fn with_output_dir<T>(out: &Path, f: impl FnOnce(&Path) -> Result<T>) -> Result<T> {
    if out.exists()
        && !out.join("report.json").is_file()
        && out
            .read_dir()
            .map(|mut d| d.next().is_some())
            .unwrap_or(true)
    {
        bail!(
            "{}: exists and is not an earlier dancebot result; choose another --out",
            out.display()
        );
    }
    let parent = out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent).with_context(|| format!("creating {}", parent.display()))?;
    let name = out
        .file_name()
        .context("--out has no folder name")?
        .to_string_lossy()
        .to_string();
    let tmp = parent.join(format!(".{name}.partial-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
    let armed = interrupt_cleans(&tmp);
    let result = f(&tmp);
    armed.store(false, std::sync::atomic::Ordering::SeqCst);
    match result {
        Ok(v) => {
            if out.exists() {
                std::fs::remove_dir_all(out)
                    .with_context(|| format!("replacing {}", out.display()))?;
            }
            std::fs::rename(&tmp, out)
                .with_context(|| format!("moving results to {}", out.display()))?;
            Ok(v)
        }
        Err(e) => {
            let _ = std::fs::remove_dir_all(&tmp);
            Err(e)
        }
    }
}

/// While the returned flag is set, Ctrl-C removes `tmp` and exits 130, so an interrupted
/// run leaves nothing half-written. Cleared, Ctrl-C is left to whoever handles it next (the
/// servo player's safe stop).
fn interrupt_cleans(tmp: &Path) -> std::sync::Arc<std::sync::atomic::AtomicBool> {
    use std::sync::atomic::{AtomicBool, Ordering};
    let armed = std::sync::Arc::new(AtomicBool::new(true));
    let (flag, tmp) = (armed.clone(), tmp.to_path_buf());
    std::thread::spawn(move || {
        let Ok(rt) = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
        else {
            return;
        };
        rt.block_on(async {
            loop {
                if tokio::signal::ctrl_c().await.is_err() {
                    return;
                }
                if flag.load(Ordering::SeqCst) {
                    let _ = std::fs::remove_dir_all(&tmp);
                    eprintln!("interrupted: nothing was written");
                    std::process::exit(130);
                }
            }
        });
    });
    armed
}

pub fn run(a: DanceArgs, json: bool) -> Result<ExitCode> {
    let source = a.song.source()?;
    if let SongInput::File(p) = &source.input {
        if !p.is_file() {
            bail!(
                "{}: no such file; give an audio file (wav, flac, mp3, ogg) or use --demo",
                p.display()
            );
        }
    }
    pipeline::resolve_genre(&a.genre.genre)?; // fail fast, before any work
    let robot = a.load.load(&a.robot)?;
    let gen = a.model.options(a.seed);
    let job = Job {
        source: &source,
        genre_text: &a.genre.genre,
        robot: &robot,
        gen: &gen,
        check: a.check,
        animation: !a.no_animation,
        stepping: a.steps.choice(),
        retime: a.retime,
    };
    let pb = spinner(json);
    let result = with_output_dir(&a.out, |dir| run_job(&job, dir, &pb));
    pb.finish_and_clear();
    let (mut s, trajectory) = result?;
    for f in &mut s.files {
        *f = a.out.join(f.file_name().expect("files have names"));
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&s)?);
    } else {
        print_summary(&s, &a.out);
    }
    if !s.passed {
        if a.port.is_some() && !a.force {
            eprintln!("not playing on the servos: the check failed (use --force to play anyway)");
        }
        if !(a.port.is_some() && a.force) {
            return Ok(ExitCode::from(2));
        }
    }
    if let Some(port) = &a.port {
        return crate::cmd::play::play_after_dance(
            &trajectory,
            &robot,
            port,
            a.song.music.as_deref(),
            &a.player,
            a.yes,
            json,
        );
    }
    Ok(if s.passed {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(2)
    })
}

fn print_summary(s: &DanceSummary, out: &Path) {
    let r = &s.retarget;
    let c = &s.check;
    println!("generator:  {} — {}", s.generator.name, s.generator.detail);
    println!(
        "genre:      {} ({} from {:?}, {:.0} %)",
        s.genre.genre,
        s.genre.how,
        s.genre.text,
        s.genre.confidence * 100.0
    );
    println!(
        "music:      {} ({:.1} BPM, {} beats, {})",
        s.music,
        s.tempo_bpm,
        s.beats,
        pipeline::beats_used(&s.beat_source, s.beat_offset_ms)
    );
    println!(
        "robot:      {} — {} frames at {} fps ({:.1} s)",
        s.robot, r.frames, r.fps, r.duration_s
    );
    println!(
        "retarget:   limits {} / speed {} / accel {} violations, max speed {:.0} % of the allowed, slip {:.2} mm, COM margin {:.1} mm, self-collision frames {}, tracking {:.1}° mean / {:.1}° max, attenuated frames {}",
        r.figures.joint_limit_violations, r.figures.speed_violations, r.figures.accel_violations, r.figures.speed_fraction_max * 100.0, r.figures.foot_slip_mm_max, r.figures.com_margin_mm_min, r.figures.self_collision_frames, r.tracking_error_deg_mean, r.tracking_error_deg_max, r.attenuated_frames
    );
    println!(
        "steps:      {} kept of the {} foot lifts a robot can copy; the dancer steps {} times ({} foot lifts in all); stepping {}",
        r.steps_kept, r.steps_detected, r.human_steps, r.human_foot_lifts, r.steps_policy
    );
    let d = &r.steps_dropped;
    println!(
        "            left out: {} too quick to change feet, {} flicker, {} merged into the lift before, {} same foot too soon, {} at the start or end, {} cancelled by the solve",
        d.too_quick, d.flicker, d.merged, d.same_foot, d.at_edge, d.cancelled
    );
    let opt = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.2}"));
    let balance = match c.balance_correction_deg_max {
        Some(d) => format!(", stabilizer on (largest correction {d:.1}°)"),
        None if c.backend == dancebot_sim::Backend::Mujoco => ", stabilizer off".to_string(),
        None => String::new(),
    };
    println!(
        "check:      {:?}: {} — fell {}, tilt max {}°, slip {:.2} mm{}, torque saturated {}{balance}",
        c.backend,
        if c.passed { "PASS" } else { "FAIL" },
        c.fell.map_or("-".into(), |f| f.to_string()),
        opt(c.max_tilt_deg),
        c.foot_slip_mm_max,
        super::check::slip_detail(c),
        opt(c.torque_saturation_fraction)
    );
    for f in &s.failures {
        println!("            - {f}");
    }
    println!(
        "page:       {} (open it in a browser: the dance with its song)",
        out.join("index.html").display()
    );
    println!(
        "wrote:      {} ({} files, {:.1} s)",
        out.display(),
        s.files.len(),
        s.seconds
    );
}
