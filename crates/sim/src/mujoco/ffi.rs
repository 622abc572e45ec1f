//! The small part of the MuJoCo C API this crate uses, loaded at run time with libloading.
//!
//! Functions go through their stable C signatures (identical in 3.17 and 4.0). Reading outputs
//! that have no API function (`site_xpos`, `actuator_force`, the contact list) needs the
//! offsets of a few `mjData` fields; those differ between versions, so they come from a table
//! measured with `offsetof` against each release's headers, and [`Api::load`] refuses a
//! version that is not in the table. `Model::new` then checks the offsets on the live data.

use std::ffi::{c_char, c_int, c_void};
use std::path::{Path, PathBuf};

use crate::SimError;

/// `mjSTATE_*` bits; identical in 3.17 and 4.0 (checked against both headers).
pub const STATE_TIME: c_int = 1;
pub const STATE_QPOS: c_int = 2;
pub const STATE_QVEL: c_int = 4;
pub const STATE_CTRL: c_int = 64;

/// `mjtObj` values used with `mj_name2id`.
pub const OBJ_BODY: c_int = 1;
pub const OBJ_JOINT: c_int = 3;
pub const OBJ_GEOM: c_int = 5;
pub const OBJ_SITE: c_int = 6;
pub const OBJ_ACTUATOR: c_int = 19;

/// `mjWARN_BADQACC`: the integrator produced a bad acceleration (the model blew up).
pub const WARN_BADQACC: usize = 5;

/// Byte offsets of the `mjData` fields read directly, for one MuJoCo release.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    pub version: c_int,
    pub qpos: usize,
    pub ncon: usize,
    pub contact: usize,
    pub site_xpos: usize,
    pub actuator_force: usize,
    pub warning: usize,
    pub contact_size: usize,
    pub contact_geom: usize,
    pub contact_exclude: usize,
}

/// Measured with `offsetof` on x86_64 against the headers shipped in the wheels
/// `mujoco==3.17.0` and `mujoco-core==4.0.1` (`mjData` gained fields such as `xiquat` in 4.0).
pub const LAYOUTS: &[Layout] = &[
    Layout {
        version: 3017000,
        qpos: 160688,
        ncon: 160560,
        contact: 161472,
        site_xpos: 160912,
        actuator_force: 161400,
        warning: 160264,
        contact_size: 584,
        contact_geom: 540,
        contact_exclude: 572,
    },
    Layout {
        version: 4000001,
        qpos: 160688,
        ncon: 160560,
        contact: 161488,
        site_xpos: 160936,
        actuator_force: 161416,
        warning: 160264,
        contact_size: 608,
        contact_geom: 564,
        contact_exclude: 596,
    },
];

type LoadXml =
    unsafe extern "C" fn(*const c_char, *const c_void, *mut c_char, c_int) -> *mut c_void;
type MakeData = unsafe extern "C" fn(*const c_void) -> *mut c_void;
type Step = unsafe extern "C" fn(*const c_void, *mut c_void);
type StateSize = unsafe extern "C" fn(*const c_void, c_int) -> c_int;
type GetState = unsafe extern "C" fn(*const c_void, *const c_void, *mut f64, c_int);
type SetState = unsafe extern "C" fn(*const c_void, *mut c_void, *const f64, c_int);
type Name2Id = unsafe extern "C" fn(*const c_void, c_int, *const c_char) -> c_int;
type Delete = unsafe extern "C" fn(*mut c_void);
type Version = unsafe extern "C" fn() -> c_int;
type ContactForce = unsafe extern "C" fn(*const c_void, *const c_void, c_int, *mut f64);

/// The loaded library and its function pointers. The pointers stay valid while `_lib` lives.
pub struct Api {
    pub path: PathBuf,
    pub layout: Layout,
    pub load_xml: LoadXml,
    pub make_data: MakeData,
    pub step: Step,
    pub forward: Step,
    pub reset_data: Step,
    pub state_size: StateSize,
    pub get_state: GetState,
    pub set_state: SetState,
    pub name2id: Name2Id,
    pub delete_data: Delete,
    pub delete_model: Delete,
    pub contact_force: ContactForce,
    _lib: libloading::Library,
}

impl std::fmt::Debug for Api {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Api")
            .field("path", &self.path)
            .field("version", &self.layout.version)
            .finish()
    }
}

fn sym<T: Copy>(lib: &libloading::Library, path: &Path, name: &str) -> Result<T, SimError> {
    // SAFETY: each caller names the symbol's real C signature (see mujoco.h in both wheels).
    unsafe { lib.get::<T>(name.as_bytes()) }
        .map(|s| *s)
        .map_err(|e| SimError::Symbol {
            path: path.to_path_buf(),
            name: name.to_string(),
            reason: e.to_string(),
        })
}

impl Api {
    /// Load `path` and resolve every function; fails on a version without a known layout.
    pub fn load(path: &Path) -> Result<Api, SimError> {
        // SAFETY: loading libmujoco runs no initialisers beyond its own static setup.
        let lib = unsafe { libloading::Library::new(path) }.map_err(|e| SimError::Open {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
        let version: Version = sym(&lib, path, "mj_version")?;
        // SAFETY: mj_version takes nothing and returns an int.
        let v = unsafe { version() };
        let layout = *LAYOUTS.iter().find(|l| l.version == v).ok_or_else(|| {
            SimError::UnsupportedVersion {
                path: path.to_path_buf(),
                version: v,
                supported: LAYOUTS.iter().map(|l| l.version).collect(),
            }
        })?;
        Ok(Api {
            path: path.to_path_buf(),
            layout,
            load_xml: sym(&lib, path, "mj_loadXML")?,
            make_data: sym(&lib, path, "mj_makeData")?,
            step: sym(&lib, path, "mj_step")?,
            forward: sym(&lib, path, "mj_forward")?,
            reset_data: sym(&lib, path, "mj_resetData")?,
            state_size: sym(&lib, path, "mj_stateSize")?,
            get_state: sym(&lib, path, "mj_getState")?,
            set_state: sym(&lib, path, "mj_setState")?,
            name2id: sym(&lib, path, "mj_name2id")?,
            delete_data: sym(&lib, path, "mj_deleteData")?,
            delete_model: sym(&lib, path, "mj_deleteModel")?,
            contact_force: sym(&lib, path, "mj_contactForce")?,
            _lib: lib,
        })
    }

    /// MuJoCo's version as text, e.g. "4.0.1".
    pub fn version_string(&self) -> String {
        let v = self.layout.version;
        format!("{}.{}.{}", v / 1_000_000, (v / 1000) % 1000, v % 1000)
    }
}
