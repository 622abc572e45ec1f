//! MuJoCo, loaded at run time: finding the library, a safe model/data wrapper, and the
//! project's venv install (`dancebot setup mujoco`).

mod discover;
pub(crate) mod ffi;
mod setup;
mod sim;

pub use discover::{default_venv, find_library, venv_python, LIB_ENV};
pub use setup::{load_or_setup, setup_mujoco, SetupOutcome, MUJOCO_CORE_VERSION};
pub use sim::{Contact, Mujoco, Simulation};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::SimError;

    #[test]
    fn not_found_names_the_places_searched_and_the_install_command() {
        let e = SimError::NotFound {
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
