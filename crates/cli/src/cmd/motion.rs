//! `dancebot motion ...`
use clap::Subcommand;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Subcommand)]
pub enum MotionCmd {
    /// Print format, fps, frames, duration, skeleton, up axis, contacts, PFC and foot skate.
    Info {
        /// A motion file.
        file: PathBuf,
    },
}

pub fn run(cmd: MotionCmd, _json: bool) -> anyhow::Result<ExitCode> {
    match cmd {
        MotionCmd::Info { file } => anyhow::bail!("{}: motion info is not implemented yet", file.display()),
    }
}
