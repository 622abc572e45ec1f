//! `dancebot play`: stream a trajectory to the robot's servos, in time with the music.
use crate::args::PlayerArgs;
use anyhow::Context;
use clap::Args;
use dancebot_retarget::{Robot, Trajectory};
use dancebot_servo::audio::{self, MusicSink, MusicThread};
use dancebot_servo::player::StopCause;
use dancebot_servo::preflight;
use dancebot_servo::realtime::play_realtime;
use dancebot_servo::{bus, player, BusOptions, Calibration, Clock, PlayOptions, RealClock};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;

#[derive(Args)]
#[command(
    after_help = "Examples:\n  dancebot play --traj dance-out/trajectory.json --robot op3 --port /dev/ttyUSB0 --music song.ogg\n  dancebot play --traj traj.json --robot sts18 --port /dev/ttyACM0 --rate 100 --latency-ms 40"
)]
pub struct PlayArgs {
    /// Trajectory JSON (from `dancebot retarget`).
    #[arg(long)]
    traj: PathBuf,
    /// Robot profile: a shipped name (op3, sts18) or a profile file.
    #[arg(long)]
    robot: String,
    #[command(flatten)]
    load: crate::args::RobotLoadArgs,
    /// Serial device of the servo bus.
    #[arg(long)]
    port: PathBuf,
    /// Music to start in time with the dance: played on the sound card when built with
    /// `--features audio`, else by --audio-cmd.
    #[arg(long)]
    music: Option<PathBuf>,
    #[command(flatten)]
    player: PlayerArgs,
}

pub fn run(a: PlayArgs, json: bool) -> anyhow::Result<ExitCode> {
    let robot = calibrated(a.load.load(&a.robot)?, &a.player, json)?;
    let traj = Trajectory::load_json(&a.traj)?;
    play(&traj, &robot, &a.port, a.music.as_deref(), &a.player, json)
}

/// `robot` with its calibration applied: `--calibration`, else the per-robot file
/// `calibrate` writes when there is one.
pub fn calibrated(mut robot: Robot, o: &PlayerArgs, json: bool) -> anyhow::Result<Robot> {
    let cal_path = o
        .calibration
        .clone()
        .unwrap_or_else(|| Calibration::default_path(&robot.name));
    if o.calibration.is_some() || cal_path.is_file() {
        robot = Calibration::load(&cal_path)?
            .apply(&robot)
            .with_context(|| format!("applying {}", cal_path.display()))?;
        if !json {
            eprintln!("calibration: {}", cal_path.display());
        }
    }
    Ok(robot)
}

/// Plays `traj` on the servos of `robot` (calibrated, see [`calibrated`]) on `port`, in
/// time with `music`; prints the player's report. What `play` and `dance --port` run.
pub fn play(
    traj: &Trajectory,
    robot: &Robot,
    port: &Path,
    music: Option<&Path>,
    o: &PlayerArgs,
    json: bool,
) -> anyhow::Result<ExitCode> {
    // The song is decoded and its output opened before any servo moves.
    let music_clock: Arc<dyn Clock> = Arc::new(RealClock::new());
    let music = match music {
        Some(file) => Some(open_music(o, file, music_clock.clone())?),
        None => None,
    };
    let usb_latency = match o.usb_latency_ms {
        Some(ms) if ms.is_finite() && (0.0..=1000.0).contains(&ms) => {
            Some(std::time::Duration::from_secs_f64(ms / 1e3))
        }
        Some(ms) => anyhow::bail!(
            "--usb-latency-ms {ms}: must be between 0 and 1000 (an FTDI adapter's timer is 16 by default, 1 tuned)"
        ),
        None => None,
    };
    let adapter = preflight::adapter(port);
    let opts = PlayOptions {
        rate_hz: o.rate,
        start_delay_s: o.start_delay_ms / 1e3,
        latency_s: o.latency_ms / 1e3,
        max_temperature_c: o.max_temp,
        stabilizer: !o.no_stabilizer,
        configure: o.configure,
        changes_file: Some(changes_file(robot, o)),
        adapter,
        usb_latency,
        ..Default::default()
    };
    // The bus budget is printed by the player once it has read the servos' settings.
    let mut bus_opts = BusOptions::new(robot.baud);
    bus_opts.response_timeout = std::time::Duration::from_millis(o.timeout_ms);
    let mut bus = bus::open(player::protocol_of(robot.bus), port, bus_opts)
        .with_context(|| format!("opening {}", port.display()))?;
    let starter = music.as_ref().map(MusicThread::starter);
    let latency_s = opts.latency_s;
    let mut start_music = move |delay: std::time::Duration| {
        if let Some(s) = &starter {
            s.start(music_clock.now() + delay, latency_s);
        }
    };
    // The player checks the bus against the profile (ids, models) before anything moves.
    let played = play_realtime(bus.as_mut(), robot, traj, opts, &mut start_music);
    if let Some(m) = music {
        match m.stop() {
            Ok(Some(offset)) if offset > 0.0005 && !json => {
                eprintln!(
                    "music started {:.1} ms into the song to stay in step",
                    offset * 1e3
                )
            }
            Err(e) => eprintln!("warning: {e}"),
            _ => {}
        }
    }
    let report = match played {
        Ok(r) => r,
        Err(e) => {
            // Refused after --configure changed something: say where the way back is.
            let file = changes_file(robot, o);
            if o.configure && file.is_file() {
                eprintln!(
                    "the bus changes --configure made are recorded in {}; undo them with: dancebot bus restore --robot {} --port {}",
                    file.display(),
                    robot.name,
                    port.display()
                );
            }
            return Err(e.into());
        }
    };
    if json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        for e in &report.events {
            println!("[{:8.3} s, cycle {:6}] {}", e.t_s, e.cycle, e.text);
        }
        let [p50, p99, max] = report.jitter_s;
        println!(
            "{} cycles, {} skipped, {} clamped goals, {} retries ({} cycles with a retry, {} retries left to the next cycle); start jitter p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms",
            report.cycles,
            report.skipped_cycles,
            report.clamped_goals,
            report.retries,
            report.cycles_with_retry,
            report.retries_skipped,
            p50 * 1e3,
            p99 * 1e3,
            max * 1e3
        );
        match &report.balance {
            Some(b) => println!(
                "stabilizer ran on {}: {} IMU reads, {} read errors, {} cycles without a reading; max correction {:.1}°, max tilt {:.1}°",
                b.imu, b.reads, b.read_errors, b.missed_cycles, b.correction_max_deg, b.tilt_max_deg
            ),
            None => println!("stabilizer did not run (0 IMU reads)"),
        }
    }
    Ok(match report.stop {
        StopCause::Finished | StopCause::Interrupted => ExitCode::SUCCESS,
        _ => {
            eprintln!("stopped: {}", report.stop);
            ExitCode::from(1)
        }
    })
}

/// The changes file of `--configure`: `--changes-file`, else beside the calibration.
pub fn changes_file(robot: &Robot, o: &PlayerArgs) -> PathBuf {
    o.changes_file
        .clone()
        .unwrap_or_else(|| dancebot_servo::restore::default_path(&robot.name))
}

/// `dance --port`: play the just-checked trajectory, after the user confirms (or `--yes`).
pub fn play_after_dance(
    traj: &Trajectory,
    robot: &Robot,
    port: &Path,
    music: Option<&Path>,
    o: &PlayerArgs,
    yes: bool,
    json: bool,
) -> anyhow::Result<ExitCode> {
    if !yes {
        use std::io::{BufRead, Write};
        eprint!(
            "About to move the servos of {} on {} (the robot ramps slowly to the first pose, \
             then dances; Ctrl-C stops safely). Type 'yes' to start: ",
            robot.name,
            port.display()
        );
        std::io::stderr().flush().ok();
        let mut line = String::new();
        std::io::stdin().lock().read_line(&mut line)?;
        if line.trim() != "yes" {
            anyhow::bail!(
                "not confirmed; nothing was sent to the servos (use --yes to skip the question)"
            );
        }
    }
    let robot = calibrated(robot.clone(), o, json)?;
    play(traj, &robot, port, music, o, json)
}

/// Decode the song and open its output on the music thread (sound card with the `audio`
/// feature unless `--audio-cmd` is given; the command otherwise).
fn open_music(a: &PlayerArgs, file: &Path, clock: Arc<dyn Clock>) -> anyhow::Result<MusicThread> {
    if !file.is_file() {
        anyhow::bail!("{}: no such music file", file.display());
    }
    #[cfg(feature = "audio")]
    if a.audio_cmd.is_none() {
        let song = dancebot_music::decode_file(file)?;
        let device = a.audio_device.clone();
        return MusicThread::spawn(
            move || {
                let sink =
                    audio::DeviceSink::open(device.as_deref(), song.samples, 1, song.sample_rate)?;
                Ok(Box::new(sink) as Box<dyn MusicSink>)
            },
            clock,
        )
        .with_context(|| format!("playing {}", file.display()));
    }
    if a.audio_device.is_some() && a.audio_cmd.is_none() {
        anyhow::bail!(
            "--audio-device needs a dancebot built with `--features audio` (this one plays \
             music with --audio-cmd)"
        );
    }
    let sink = audio::CommandSink::new(a.audio_cmd.as_deref().unwrap_or("aplay -q {}"), file)?;
    Ok(MusicThread::spawn(
        move || Ok(Box::new(sink) as Box<dyn MusicSink>),
        clock,
    )?)
}
