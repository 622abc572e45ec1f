//! `dancebot`: the one binary. Thin: argument parsing and printing; the work is in the
//! crates. Exit codes: 0 ok, 1 error, 2 a check failed.

mod cmd;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Make small servo-driven humanoid robots dance to music, checked in simulation first.
#[derive(Parser)]
#[command(name = "dancebot", version, about, long_about = None)]
struct Cli {
    /// Print machine-readable JSON instead of text.
    #[arg(long, global = true)]
    json: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Inspect motion files (SMPL-X pickles, FineDance .npy, AIST++, BVH).
    #[command(subcommand)]
    Motion(cmd::motion::MotionCmd),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Motion(c) => cmd::motion::run(c, cli.json),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}
