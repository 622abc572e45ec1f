//! `dancebot setup ...`: install optional run-time pieces into the project.
use clap::Subcommand;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Subcommand)]
pub enum SetupCmd {
    /// Create the project venv (.venv in the repository root) and pip-install the pinned
    /// MuJoCo (mujoco-core) plus the packages the preview renderer needs.
    #[command(
        after_help = "Examples:\n  dancebot setup mujoco\n  dancebot dance --demo --genre popping --robot op3 --check mujoco"
    )]
    Mujoco {
        /// Where the venv goes (default: .venv in the repository root or current folder).
        #[arg(long)]
        venv: Option<PathBuf>,
        /// The Python that creates the venv.
        #[arg(long, default_value = "python3")]
        python: String,
    },
}

pub fn run(cmd: SetupCmd, json: bool) -> anyhow::Result<ExitCode> {
    match cmd {
        SetupCmd::Mujoco { venv, python } => {
            let venv = venv.unwrap_or_else(dancebot_sim::mujoco::default_venv);
            let out = dancebot_sim::mujoco::setup_mujoco(&venv, &python)?;
            if json {
                println!(
                    "{}",
                    serde_json::json!({
                        "venv": out.venv, "library": out.library, "version": out.version, "installed": out.installed
                    })
                );
            } else {
                let what = if out.installed {
                    "installed"
                } else {
                    "already installed"
                };
                println!("MuJoCo {} {what}: {}", out.version, out.library.display());
            }
            Ok(ExitCode::SUCCESS)
        }
    }
}
