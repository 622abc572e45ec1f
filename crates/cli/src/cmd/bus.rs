//! `dancebot bus restore`: write back the bus settings `play --configure` changed, from
//! its changes file (the checks and writes are `dancebot_servo::restore`'s).
use anyhow::Context;
use clap::Subcommand;
use dancebot_servo::restore::{self, ChangesFile};
use dancebot_servo::{bus, player, preflight, BusOptions};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Subcommand)]
pub enum BusCmd {
    /// Write back the old values `play --configure` recorded (return delays, status return
    /// levels, the OpenCR's return delay, the FTDI latency timer). Servos must have torque
    /// off; nothing is written unless every recorded servo answers as recorded.
    #[command(
        after_help = "Examples:\n  dancebot bus restore --robot op3 --port /dev/ttyUSB0\n  dancebot bus restore --robot sts18 --port /dev/ttyACM0 --file sts18.bus-changes.json"
    )]
    Restore {
        /// Robot profile: a shipped name (op3, sts18) or a profile file.
        #[arg(long)]
        robot: String,
        #[command(flatten)]
        load: crate::args::RobotLoadArgs,
        /// Serial device of the servo bus.
        #[arg(long)]
        port: PathBuf,
        /// The changes file (default: <robot>.bus-changes.json beside the calibration,
        /// where `play --configure` writes it).
        #[arg(long)]
        file: Option<PathBuf>,
        /// Wait this long for each reply beyond its expected arrival (ms).
        #[arg(long, default_value_t = 20)]
        timeout_ms: u64,
    },
}

pub fn run(cmd: BusCmd, json: bool) -> anyhow::Result<ExitCode> {
    let BusCmd::Restore {
        robot,
        port,
        file,
        timeout_ms,
        load,
    } = cmd;
    let robot = load.load(&robot)?;
    let path = file.unwrap_or_else(|| restore::default_path(&robot.name));
    let changes = ChangesFile::load(&path)?;
    // Replies wait for the adapter as it is now (an FTDI timer --configure set to 1 ms is
    // put back last).
    let adapter = preflight::adapter(&port);
    let mut opts = BusOptions::new(robot.baud);
    opts.response_timeout = std::time::Duration::from_millis(timeout_ms);
    opts.usb_latency = adapter.latency();
    let mut bus = bus::open(player::protocol_of(robot.bus), &port, opts)
        .with_context(|| format!("opening {}", port.display()))?;
    let done = restore::restore(
        bus.as_mut(),
        &robot,
        &changes,
        &path,
        std::path::Path::new("/sys"),
    )?;
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({
                "file": path, "port": port, "recorded_on": changes.port, "done": done
            }))?
        );
    } else {
        eprintln!(
            "{}: {} changes recorded on {}",
            path.display(),
            changes.changes.len(),
            changes.port
        );
        for line in &done {
            println!("{line}");
        }
    }
    Ok(ExitCode::SUCCESS)
}
