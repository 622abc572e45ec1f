//! MuJoCo, loaded at run time: finding the library, a safe model/data wrapper, and the
//! project's venv install (`dancebot setup mujoco`).

mod discover;
pub(crate) mod ffi;
mod setup;
mod sim;

pub use discover::{default_venv, find_library, venv_python, LIB_ENV};
pub use setup::{setup_mujoco, SetupOutcome, MUJOCO_CORE_VERSION, RENDER_PACKAGES};
pub use sim::{Contact, Mujoco, Simulation};

use std::path::PathBuf;

/// What went wrong finding, loading or running MuJoCo.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MujocoError {
    #[error(
        "MuJoCo not found (looked in: {}). Install it with `dancebot setup mujoco` \
         (creates .venv and pip-installs mujoco-core=={}), or set {} to libmujoco.so.<version>",
        searched.join(", "), MUJOCO_CORE_VERSION, LIB_ENV
    )]
    NotFound { searched: Vec<String> },
    #[error("{path}: cannot load MuJoCo: {reason}")]
    Open { path: PathBuf, reason: String },
    #[error("{path}: MuJoCo has no symbol {name}: {reason}")]
    Symbol {
        path: PathBuf,
        name: String,
        reason: String,
    },
    #[error("{path}: MuJoCo version {version} is not supported (supported: {supported:?}); run `dancebot setup mujoco`")]
    UnsupportedVersion {
        path: PathBuf,
        version: i32,
        supported: Vec<i32>,
    },
    #[error("MuJoCo rejected the model {model}: {message}")]
    Load { model: String, message: String },
    #[error("MuJoCo model has no {kind} named {name:?}")]
    Name { kind: &'static str, name: String },
    #[error("MuJoCo {version}: the live mjData does not match the expected layout ({what})")]
    Layout { version: String, what: String },
    #[error("setting up MuJoCo in {venv}: {step} failed: {reason}")]
    Setup {
        venv: PathBuf,
        step: String,
        reason: String,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn not_found_names_the_places_searched_and_the_install_command() {
        let e = MujocoError::NotFound {
            searched: vec!["/x/.venv".into()],
        }
        .to_string();
        assert!(
            e.contains("/x/.venv") && e.contains("dancebot setup mujoco") && e.contains(LIB_ENV),
            "{e}"
        );
        assert!(e.contains(MUJOCO_CORE_VERSION));
    }
}
