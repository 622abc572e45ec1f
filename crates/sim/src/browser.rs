//! Headless Chromium for the page's browser tests and `dancebot setup browser`: found on
//! the PATH (or `DANCEBOT_CHROMIUM`), else installed from Debian's packages
//! (`apt-get install -y chromium`), the way `setup mujoco` installs its wheel.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::SimError;

/// Names the browser is looked for by, in order.
const NAMES: &[&str] = &["chromium", "chromium-browser", "google-chrome", "chrome"];
/// Set to a browser binary to use that one.
pub const BROWSER_ENV: &str = "DANCEBOT_CHROMIUM";

/// The flags every headless run needs on a closed network: without the background and
/// component flags Chromium keeps trying to reach Google and logs each refused connection;
/// WebGL runs on SwiftShader (the CPU), which recent Chromium allows only when asked.
pub const HEADLESS_FLAGS: &[&str] = &[
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-quic",
    "--no-first-run",
    "--no-default-browser-check",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-extensions",
    "--disable-default-apps",
    "--mute-audio",
    "--autoplay-policy=no-user-gesture-required",
    "--allow-file-access-from-files",
];

fn on_path(name: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join(name))
        .find(|p| p.is_file())
}

/// The browser binary: `DANCEBOT_CHROMIUM`, else the first of [`NAMES`] on the PATH.
pub fn find_browser() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os(BROWSER_ENV) {
        return Some(PathBuf::from(p));
    }
    NAMES.iter().find_map(|n| on_path(n))
}

/// What `setup browser` found or installed.
#[derive(Debug, Clone)]
pub struct BrowserSetup {
    pub binary: PathBuf,
    pub version: String,
    /// False when it was already there.
    pub installed: bool,
}

fn fail(step: &str, reason: impl std::fmt::Display) -> SimError {
    SimError::Browser {
        step: step.to_string(),
        reason: reason.to_string(),
    }
}

fn version(binary: &Path) -> Result<String, SimError> {
    let o = Command::new(binary)
        .arg("--version")
        .output()
        .map_err(|e| fail(&format!("running {} --version", binary.display()), e))?;
    // Debian's wrapper script prints a shell warning on stderr; the version is on stdout.
    Ok(String::from_utf8_lossy(&o.stdout).trim().to_string())
}

/// Finds Chromium or installs Debian's `chromium` package with apt-get (as root, or
/// through `sudo -n` when not), then checks that it runs.
pub fn setup_browser() -> Result<BrowserSetup, SimError> {
    if let Some(binary) = find_browser() {
        let version = version(&binary)?;
        return Ok(BrowserSetup {
            binary,
            version,
            installed: false,
        });
    }
    // SAFETY: geteuid has no preconditions and cannot fail.
    let root = unsafe { libc::geteuid() } == 0;
    let apt = |args: &[&str]| -> Result<(), SimError> {
        let mut c = if root {
            Command::new("apt-get")
        } else {
            let mut c = Command::new("sudo");
            c.args(["-n", "apt-get"]);
            c
        };
        let step = format!("apt-get {}", args.join(" "));
        let o = c
            .args(args)
            .env("DEBIAN_FRONTEND", "noninteractive")
            .output()
            .map_err(|e| fail(&step, e))?;
        if o.status.success() {
            return Ok(());
        }
        let err = String::from_utf8_lossy(&o.stderr);
        let tail: Vec<&str> = err.lines().rev().take(4).collect();
        Err(fail(
            &step,
            format!(
                "{}: {}",
                o.status,
                tail.into_iter().rev().collect::<Vec<_>>().join(" | ")
            ),
        ))
    };
    if apt(&["install", "-y", "--no-install-recommends", "chromium"]).is_err() {
        // A fresh image may have no package lists yet.
        apt(&["update"])?;
        apt(&["install", "-y", "--no-install-recommends", "chromium"])?;
    }
    let binary = find_browser().ok_or_else(|| {
        fail(
            "find chromium",
            "apt-get installed chromium but no chromium is on the PATH",
        )
    })?;
    let version = version(&binary)?;
    Ok(BrowserSetup {
        binary,
        version,
        installed: true,
    })
}
