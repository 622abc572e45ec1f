//! `dancebot setup ...`: install optional run-time pieces into the project.
use clap::Subcommand;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Subcommand)]
pub enum SetupCmd {
    /// Create the project venv (.venv in the repository root) and pip-install the pinned
    /// MuJoCo (mujoco-core).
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
    /// Find headless Chromium for the dance page's browser tests, or install Debian's
    /// `chromium` package (apt-get, as root or through `sudo -n`).
    #[command(after_help = "Examples:\n  dancebot setup browser")]
    Browser,
}

pub fn run(cmd: SetupCmd, json: bool) -> anyhow::Result<ExitCode> {
    match cmd {
        SetupCmd::Mujoco { venv, python } => {
            let venv = venv.unwrap_or_else(dancebot_sim::mujoco::default_venv);
            let out = dancebot_sim::mujoco::setup_mujoco(&venv, &python)?;
            report(
                json,
                serde_json::json!({
                    "venv": out.venv, "library": out.library, "version": out.version, "installed": out.installed
                }),
                out.installed,
                &format!("MuJoCo {}", out.version),
                &out.library,
            )
        }
        SetupCmd::Browser => {
            let out = dancebot_sim::browser::setup_browser()?;
            report(
                json,
                serde_json::json!({
                    "binary": out.binary, "version": out.version, "installed": out.installed
                }),
                out.installed,
                &out.version,
                &out.binary,
            )
        }
    }
}

/// Prints what a setup found or installed: `v` with --json, else "<what> installed: <path>".
fn report(
    json: bool,
    v: serde_json::Value,
    installed: bool,
    what: &str,
    path: &std::path::Path,
) -> anyhow::Result<ExitCode> {
    if json {
        println!("{v}");
    } else {
        let how = if installed {
            "installed"
        } else {
            "already installed"
        };
        println!("{what} {how}: {}", path.display());
    }
    Ok(ExitCode::SUCCESS)
}
