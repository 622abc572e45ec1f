//! `dancebot setup mujoco`: a project venv with the pinned MuJoCo wheel.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::SimError;

/// The pinned `mujoco-core` wheel (the 4.x library plus headers; no GUI).
pub const MUJOCO_CORE_VERSION: &str = "4.0.1";

/// The venv and the library it now holds.
#[derive(Debug, Clone)]
pub struct SetupOutcome {
    pub venv: PathBuf,
    pub library: PathBuf,
    pub version: String,
    /// False when the venv already had the pinned version and nothing was installed.
    pub installed: bool,
}

fn run(venv: &Path, step: &str, cmd: &mut Command) -> Result<(), SimError> {
    let out = cmd.output().map_err(|e| SimError::Setup {
        venv: venv.to_path_buf(),
        step: step.to_string(),
        reason: e.to_string(),
    })?;
    if out.status.success() {
        return Ok(());
    }
    let stderr = String::from_utf8_lossy(&out.stderr);
    let tail: Vec<&str> = stderr.lines().rev().take(8).collect();
    Err(SimError::Setup {
        venv: venv.to_path_buf(),
        step: step.to_string(),
        reason: format!(
            "{}: {}",
            out.status,
            tail.into_iter().rev().collect::<Vec<_>>().join("\n")
        ),
    })
}

/// Create `venv` with `python3 -m venv` (if missing) and pip-install the pinned mujoco-core;
/// then load the library once to prove it works.
pub fn setup_mujoco(venv: &Path, python: &str) -> Result<SetupOutcome, SimError> {
    if !venv.join("bin/python").exists() {
        run(
            venv,
            "python3 -m venv",
            Command::new(python).args(["-m", "venv"]).arg(venv),
        )?;
    }
    let py = venv.join("bin/python");
    let lib_dir = |v: &Path| -> Option<PathBuf> {
        let rd = std::fs::read_dir(v.join("lib")).ok()?;
        rd.flatten()
            .map(|e| e.path().join("site-packages/mujoco"))
            .find(|p| p.is_dir())
    };
    let wanted = venv_lib_path(venv, &lib_dir);
    let installed = wanted.is_none();
    if installed {
        let mut pip = Command::new(&py);
        pip.args(["-m", "pip", "install", "--disable-pip-version-check", "-q"])
            .arg(format!("mujoco-core=={MUJOCO_CORE_VERSION}"));
        run(venv, "pip install", &mut pip)?;
    }
    let library = venv_lib_path(venv, &lib_dir).ok_or_else(|| SimError::Setup {
        venv: venv.to_path_buf(),
        step: "find libmujoco".into(),
        reason: format!(
            "no libmujoco.so.{MUJOCO_CORE_VERSION} under {}/lib/*/site-packages/mujoco",
            venv.display()
        ),
    })?;
    let api = super::ffi::Api::load(&library)?;
    Ok(SetupOutcome {
        venv: venv.to_path_buf(),
        library,
        version: api.version_string(),
        installed,
    })
}

fn venv_lib_path(venv: &Path, lib_dir: &dyn Fn(&Path) -> Option<PathBuf>) -> Option<PathBuf> {
    let p = lib_dir(venv)?.join(format!("libmujoco.so.{MUJOCO_CORE_VERSION}"));
    p.is_file().then_some(p)
}

/// MuJoCo for the test suites and CI: loaded the documented way ([`Mujoco::load`]), or, when
/// no library is found and `DANCEBOT_MUJOCO_LIB` is not set, after setting up the project's
/// own venv exactly as `dancebot setup mujoco` does. A MuJoCo test therefore runs its check
/// for real or fails saying why; it never passes without running. Concurrent callers (test
/// threads, test binaries) are serialised by a lock file, so the venv is set up once.
pub fn load_or_setup() -> Result<super::Mujoco, SimError> {
    static SETUP: std::sync::Mutex<()> = std::sync::Mutex::new(());
    if let Ok(m) = super::Mujoco::load() {
        return Ok(m);
    }
    if std::env::var_os(super::LIB_ENV).is_some() {
        // An explicit choice is never replaced by an install.
        return super::Mujoco::load();
    }
    let _in_process = SETUP.lock().unwrap_or_else(|p| p.into_inner());
    let venv = super::default_venv();
    let lock_path = venv.with_extension("setup-lock");
    let lock = std::fs::File::create(&lock_path).map_err(|e| SimError::Setup {
        venv: venv.clone(),
        step: format!("create {}", lock_path.display()),
        reason: e.to_string(),
    })?;
    lock.lock().map_err(|e| SimError::Setup {
        venv: venv.clone(),
        step: format!("lock {}", lock_path.display()),
        reason: e.to_string(),
    })?;
    // Another process may have finished the setup while this one waited for the lock.
    if let Ok(m) = super::Mujoco::load() {
        return Ok(m);
    }
    eprintln!(
        "MuJoCo not found: setting it up in {} (as `dancebot setup mujoco`)",
        venv.display()
    );
    setup_mujoco(&venv, "python3")?;
    super::Mujoco::load()
}
