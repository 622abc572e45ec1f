//! `dancebot calibrate`: record the zero pose and check joint directions, interactively.
use anyhow::Context;
use clap::Args;
use dancebot_servo::calibration::{calibrate, Operator};
use dancebot_servo::ServoError;
use dancebot_servo::{bus, player, BusOptions, Calibration};
use std::io::{BufRead, Write};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args)]
#[command(
    after_help = "Examples:\n  dancebot calibrate --robot op3 --port /dev/ttyUSB0\n  dancebot calibrate --robot robots/my_robot.toml --port /dev/ttyACM0"
)]
pub struct CalibrateArgs {
    /// Robot profile: a shipped name (op3, sts18) or a profile file.
    #[arg(long)]
    robot: String,
    #[command(flatten)]
    load: crate::args::RobotLoadArgs,
    /// Serial device of the servo bus.
    #[arg(long)]
    port: PathBuf,
    /// Where to write the calibration (default: the per-robot file `play` reads).
    #[arg(long)]
    out: Option<PathBuf>,
}

struct Terminal;

impl Operator for Terminal {
    fn wait(&mut self, prompt: &str) -> Result<(), ServoError> {
        eprint!("{prompt} ");
        std::io::stderr().flush().ok();
        let mut line = String::new();
        match std::io::stdin().lock().read_line(&mut line) {
            Ok(0) => Err(ServoError::Aborted("end of input".into())),
            Ok(_) if line.trim().eq_ignore_ascii_case("q") => {
                Err(ServoError::Aborted("quit".into()))
            }
            Ok(_) => Ok(()),
            Err(e) => Err(ServoError::Aborted(e.to_string())),
        }
    }
    fn tell(&mut self, message: &str) {
        eprintln!("{message}");
    }
}

pub fn run(a: CalibrateArgs, json: bool) -> anyhow::Result<ExitCode> {
    let robot = a.load.load(&a.robot)?;
    let mut bus = bus::open(
        player::protocol_of(robot.bus),
        &a.port,
        BusOptions::new(robot.baud),
    )
    .with_context(|| format!("opening {}", a.port.display()))?;
    let cal = calibrate(bus.as_mut(), &robot, &mut Terminal)?;
    let path = a
        .out
        .unwrap_or_else(|| Calibration::default_path(&robot.name));
    cal.save(&path)?;
    if json {
        println!(
            "{}",
            serde_json::json!({ "path": path, "calibration": cal })
        );
    } else {
        println!(
            "calibration of {} written to {}",
            robot.name,
            path.display()
        );
        for j in &cal.joints {
            println!(
                "  {:20} id {:3}  zero offset {:+5} ticks  direction {:+}",
                j.name, j.motor_id, j.zero_offset_ticks, j.direction
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
