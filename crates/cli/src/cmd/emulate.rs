//! `dancebot emulate`: virtual servos of a robot on a pseudo-terminal, for trying `scan`,
//! `calibrate` and `play` without hardware.
use anyhow::Context;
use clap::Args;
use dancebot_retarget::Robot;
use dancebot_servo::emulator::{Emulator, FaultSpec};
use dancebot_servo::RealClock;
use std::io::Write;
use std::process::ExitCode;
use std::sync::Arc;

#[derive(Args)]
#[command(
    after_help = "Examples:\n  dancebot emulate --robot op3\n  dancebot emulate --robot sts18 --fault drop:3@5 --fault overheat=85:1@10"
)]
pub struct EmulateArgs {
    /// Robot profile: a shipped name (op3, sts18) or a profile file.
    #[arg(long)]
    robot: String,
    /// Inject a fault: KIND[=VALUE][:ID][@SECONDS], e.g. drop:3@5, error=overload:2@10,
    /// delay=30:4@2, overheat=85:1@3, corrupt:5@1, unplug@20, tilt=60@5 (the emulated
    /// OpenCR reports a 60° forward lean) (seconds from the first goal).
    #[arg(long)]
    fault: Vec<String>,
    /// Make replies take the wire time of this baud rate (a pty has none).
    #[arg(long)]
    wire_baud: Option<u32>,
}

pub fn run(a: EmulateArgs, json: bool) -> anyhow::Result<ExitCode> {
    let robot = Robot::load(&a.robot)?;
    let faults = a
        .fault
        .iter()
        .map(|f| f.parse::<FaultSpec>())
        .collect::<Result<Vec<_>, _>>()?;
    let emu = Emulator::for_robot(&robot, faults, a.wire_baud, Arc::new(RealClock::new()))
        .context("starting the emulator")?;
    if json {
        println!(
            "{}",
            serde_json::json!({ "path": emu.path(), "robot": robot.name, "servos": robot.joints.len(), "baud": robot.baud })
        );
    } else {
        println!("{}", emu.path());
        eprintln!(
            "{} virtual {} servos of {} on {} (use --baud {}); Ctrl-C to stop",
            robot.joints.len(),
            robot.bus.as_str(),
            robot.name,
            emu.path(),
            robot.baud
        );
    }
    std::io::stdout().flush()?;
    while emu.running() {
        std::thread::sleep(std::time::Duration::from_millis(200));
    }
    eprintln!("emulator: adapter unplugged (fault)");
    Ok(ExitCode::SUCCESS)
}
