//! `dancebot emulate`: virtual servos of a robot on a pseudo-terminal, for trying `scan`,
//! `calibrate` and `play` without hardware.
use anyhow::Context;
use clap::Args;
use dancebot_servo::emulator::{Emulator, FaultSpec, Timing};
use dancebot_servo::RealClock;
use std::io::Write;
use std::process::ExitCode;
use std::sync::Arc;

#[derive(Args)]
#[command(
    after_help = "Examples:\n  dancebot emulate --robot op3\n  dancebot emulate --robot sts18 --fault drop:3@5 --fault overheat=85:1@10\n  dancebot emulate --robot op3 --usb-latency-ms 16 --fault drop=1% --fault corrupt=0.1%\n\nThe servos start with their factory settings (return delay 500 µs) at the profile's baud;\n`dancebot play --configure` tunes them as it would a real bus."
)]
pub struct EmulateArgs {
    /// Robot profile: a shipped name (op3, sts18) or a profile file.
    #[arg(long)]
    robot: String,
    #[command(flatten)]
    load: crate::args::RobotLoadArgs,
    /// Inject a fault: KIND[=VALUE][:ID][@SECONDS], e.g. drop:3@5, error=overload:2@10,
    /// delay=30:4@2, overheat=85:1@3, corrupt:5@1, unplug@20, tilt=60@5 (the emulated
    /// OpenCR reports a 60° forward lean) (seconds from the first goal).
    #[arg(long)]
    fault: Vec<String>,
    /// Replies take the wire time of this baud rate (default: the profile's baud), plus
    /// each servo's return delay.
    #[arg(long, conflicts_with = "instant")]
    wire_baud: Option<u32>,
    /// Model an FTDI adapter's latency timer (ms): replies reach the host in 62-byte
    /// chunks, the last one when the timer runs out (FTDI's Linux default is 16; tell
    /// `play` with its --usb-latency-ms, a pseudo-terminal cannot).
    #[arg(long, default_value_t = 0.0, conflicts_with = "instant")]
    usb_latency_ms: f64,
    /// Answer at once, with no wire time or return delays (the compute-free mode).
    #[arg(long)]
    instant: bool,
}

pub fn run(a: EmulateArgs, json: bool) -> anyhow::Result<ExitCode> {
    let robot = a.load.load(&a.robot)?;
    let faults = a
        .fault
        .iter()
        .map(|f| f.parse::<FaultSpec>())
        .collect::<Result<Vec<_>, _>>()?;
    if !(a.usb_latency_ms.is_finite() && (0.0..=1000.0).contains(&a.usb_latency_ms)) {
        anyhow::bail!(
            "--usb-latency-ms {}: must be between 0 and 1000 (FTDI's default timer is 16, a tuned one 1)",
            a.usb_latency_ms
        );
    }
    let timing = if a.instant {
        Timing::Instant
    } else {
        Timing::Wire {
            baud: a.wire_baud.unwrap_or(robot.baud),
            usb_latency: std::time::Duration::from_secs_f64(a.usb_latency_ms / 1e3),
        }
    };
    let emu = Emulator::for_robot(&robot, faults, timing, Arc::new(RealClock::new()))
        .context("starting the emulator")?;
    if json {
        println!(
            "{}",
            serde_json::json!({ "path": emu.path(), "robot": robot.name, "servos": robot.joints.len(), "baud": robot.baud, "usb_latency_ms": a.usb_latency_ms, "instant": a.instant })
        );
    } else {
        println!("{}", emu.path());
        let timing = match timing {
            Timing::Instant => "answering at once (no wire time)".to_string(),
            Timing::Wire { baud, usb_latency } if usb_latency.is_zero() => {
                format!("wire time at {baud} baud, factory return delays")
            }
            Timing::Wire { baud, .. } => format!(
                "wire time at {baud} baud, factory return delays, a {} ms USB latency timer (play with --usb-latency-ms {})",
                a.usb_latency_ms, a.usb_latency_ms
            ),
        };
        eprintln!(
            "{} virtual {} servos of {} on {}: {timing}; Ctrl-C to stop",
            robot.joints.len(),
            robot.bus.as_str(),
            robot.name,
            emu.path(),
        );
    }
    std::io::stdout().flush()?;
    while emu.running() {
        std::thread::sleep(std::time::Duration::from_millis(200));
    }
    eprintln!("emulator: adapter unplugged (fault)");
    Ok(ExitCode::SUCCESS)
}
