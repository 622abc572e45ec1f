//! A safe owner of one `mjModel` + `mjData` pair.

use std::ffi::{c_char, c_int, c_void, CString};
use std::path::Path;
use std::sync::{Arc, Mutex};

use super::ffi::{self, Api};
use super::find_library;
use crate::SimError;

/// A loaded MuJoCo library (cheap to clone).
#[derive(Clone, Debug)]
pub struct Mujoco {
    api: Arc<Api>,
}

static LOADED: Mutex<Option<Arc<Api>>> = Mutex::new(None);

impl Mujoco {
    /// Find (see [`find_library`]) and load MuJoCo; later calls reuse the loaded library.
    pub fn load() -> Result<Mujoco, SimError> {
        let mut cached = LOADED.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(api) = cached.as_ref() {
            return Ok(Mujoco { api: api.clone() });
        }
        let api = Arc::new(Api::load(&find_library()?)?);
        *cached = Some(api.clone());
        Ok(Mujoco { api })
    }

    /// Load a specific library file.
    pub fn from_path(path: &Path) -> Result<Mujoco, SimError> {
        Ok(Mujoco {
            api: Arc::new(Api::load(path)?),
        })
    }

    pub fn path(&self) -> &Path {
        &self.api.path
    }

    /// "3.17.0" or "4.0.1".
    pub fn version(&self) -> String {
        self.api.version_string()
    }
}

/// One contact from `mjData.contact` that takes part in the dynamics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    pub geom: [i32; 2],
    /// Signed distance, negative when penetrating (m).
    pub dist: f64,
    /// Contact point (world, m).
    pub pos: [f64; 3],
    /// Index in MuJoCo's contact list (for [`Simulation::contact_force`]).
    pub index: usize,
    /// Contact frame, rows: the normal (from geom 0 to geom 1) and two tangents (world).
    pub frame: [f64; 9],
}

/// A compiled model and its data. Not `Sync`; one per thread.
pub struct Simulation {
    api: Arc<Api>,
    m: *mut c_void,
    d: *mut c_void,
    pub nq: usize,
    pub nv: usize,
    pub nu: usize,
    state: Vec<f64>,
}

// SAFETY: the model and data are owned exclusively by this value; MuJoCo keeps no
// thread-local state tied to them.
unsafe impl Send for Simulation {}

impl Drop for Simulation {
    fn drop(&mut self) {
        // SAFETY: both pointers came from mj_makeData / mj_loadXML and are freed once.
        unsafe {
            (self.api.delete_data)(self.d);
            (self.api.delete_model)(self.m);
        }
    }
}

impl Simulation {
    /// Compile MJCF text. `label` names the model in errors. Files the XML refers to
    /// (meshes, includes) resolve relative to `dir`.
    pub fn from_xml(
        mj: &Mujoco,
        xml: &str,
        dir: &Path,
        label: &str,
    ) -> Result<Simulation, SimError> {
        // mj_loadXML reads a file: write the text next to the files it refers to.
        static SEQ: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = SEQ.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let tmp_dir = if dir.as_os_str().is_empty() {
            std::env::temp_dir()
        } else {
            dir.to_path_buf()
        };
        let mut file = tmp_dir.join(format!(".dancebot-model-{}-{n}.xml", std::process::id()));
        if std::fs::write(&file, xml).is_err() {
            file = std::env::temp_dir()
                .join(format!(".dancebot-model-{}-{n}.xml", std::process::id()));
            std::fs::write(&file, xml).map_err(|e| SimError::Load {
                model: label.into(),
                message: format!("writing {}: {e}", file.display()),
            })?;
        }
        let result = Self::from_file(mj, &file, label);
        let _ = std::fs::remove_file(&file);
        result
    }

    /// Compile an MJCF (or URDF) file.
    pub fn from_file(mj: &Mujoco, file: &Path, label: &str) -> Result<Simulation, SimError> {
        let api = mj.api.clone();
        let c_path =
            CString::new(file.to_string_lossy().as_bytes()).map_err(|_| SimError::Load {
                model: label.into(),
                message: "path contains a NUL byte".into(),
            })?;
        let mut err = vec![0 as c_char; 1024];
        // SAFETY: valid C string, null VFS, error buffer of the stated size.
        let m = unsafe {
            (api.load_xml)(
                c_path.as_ptr(),
                std::ptr::null(),
                err.as_mut_ptr(),
                err.len() as c_int,
            )
        };
        if m.is_null() {
            let bytes: Vec<u8> = err
                .iter()
                .take_while(|&&c| c != 0)
                .map(|&c| c as u8)
                .collect();
            return Err(SimError::Load {
                model: label.into(),
                message: String::from_utf8_lossy(&bytes).into_owned(),
            });
        }
        // SAFETY: m is a valid model.
        let d = unsafe { (api.make_data)(m) };
        if d.is_null() {
            // SAFETY: m is valid and not used afterwards.
            unsafe { (api.delete_model)(m) };
            return Err(SimError::Load {
                model: label.into(),
                message: "mj_makeData returned NULL".into(),
            });
        }
        // SAFETY: m valid.
        let (nq, nv, nu) = unsafe {
            (
                (api.state_size)(m, ffi::STATE_QPOS) as usize,
                (api.state_size)(m, ffi::STATE_QVEL) as usize,
                (api.state_size)(m, ffi::STATE_CTRL) as usize,
            )
        };
        let mut sim = Simulation {
            api,
            m,
            d,
            nq,
            nv,
            nu,
            state: Vec::new(),
        };
        sim.forward();
        sim.check_layout()?;
        Ok(sim)
    }

    /// Prove the offset table on live data: `mjData.qpos` must hold what mj_getState says.
    fn check_layout(&mut self) -> Result<(), SimError> {
        let version = self.api.version_string();
        let fail = |what: String| SimError::Layout {
            version: version.clone(),
            what,
        };
        let mut q = self.qpos();
        for (i, v) in q.iter_mut().enumerate() {
            *v += 0.001 * (i as f64 + 1.0);
        }
        self.set_qpos(&q);
        // SAFETY: the layout was chosen for this library version; we only read nq doubles.
        let raw =
            unsafe { std::slice::from_raw_parts(self.ptr_f64(self.api.layout.qpos), self.nq) };
        if raw != q.as_slice() {
            return Err(fail("qpos".into()));
        }
        let ncon = self.ncon();
        if !(0..=100_000).contains(&ncon) {
            return Err(fail(format!("ncon = {ncon}")));
        }
        // SAFETY: model and data are valid.
        unsafe { (self.api.reset_data)(self.m, self.d) };
        self.forward();
        Ok(())
    }

    fn ptr_f64(&self, offset: usize) -> *const f64 {
        // SAFETY: offset is inside mjData for this version; the field is a pointer.
        unsafe { *((self.d as *const u8).add(offset) as *const *const f64) }
    }

    fn get(&mut self, sig: c_int, len: usize) -> Vec<f64> {
        self.state.resize(len, 0.0);
        // SAFETY: buffer has mj_stateSize(sig) doubles.
        unsafe { (self.api.get_state)(self.m, self.d, self.state.as_mut_ptr(), sig) };
        self.state.clone()
    }

    fn set(&mut self, sig: c_int, values: &[f64], len: usize) {
        assert_eq!(values.len(), len, "state component has the wrong length");
        // SAFETY: values has mj_stateSize(sig) doubles.
        unsafe { (self.api.set_state)(self.m, self.d, values.as_ptr(), sig) };
    }

    pub fn qpos(&mut self) -> Vec<f64> {
        self.get(ffi::STATE_QPOS, self.nq)
    }
    pub fn qvel(&mut self) -> Vec<f64> {
        self.get(ffi::STATE_QVEL, self.nv)
    }
    pub fn set_qpos(&mut self, q: &[f64]) {
        self.set(ffi::STATE_QPOS, q, self.nq);
    }
    pub fn set_qvel(&mut self, v: &[f64]) {
        self.set(ffi::STATE_QVEL, v, self.nv);
    }
    pub fn set_ctrl(&mut self, u: &[f64]) {
        self.set(ffi::STATE_CTRL, u, self.nu);
    }
    /// Simulated time (s).
    pub fn time(&mut self) -> f64 {
        self.get(ffi::STATE_TIME, 1)[0]
    }

    /// Read qpos without allocating (hot loop).
    pub fn qpos_into(&self, out: &mut [f64]) {
        assert_eq!(out.len(), self.nq);
        // SAFETY: out has nq doubles.
        unsafe { (self.api.get_state)(self.m, self.d, out.as_mut_ptr(), ffi::STATE_QPOS) };
    }

    /// Read qvel without allocating (hot loop).
    pub fn qvel_into(&self, out: &mut [f64]) {
        assert_eq!(out.len(), self.nv);
        // SAFETY: out has nv doubles.
        unsafe { (self.api.get_state)(self.m, self.d, out.as_mut_ptr(), ffi::STATE_QVEL) };
    }

    pub fn step(&mut self) {
        // SAFETY: valid model and data.
        unsafe { (self.api.step)(self.m, self.d) };
    }

    pub fn forward(&mut self) {
        // SAFETY: valid model and data.
        unsafe { (self.api.forward)(self.m, self.d) };
    }

    pub fn reset(&mut self) {
        // SAFETY: valid model and data.
        unsafe { (self.api.reset_data)(self.m, self.d) };
    }

    /// Id of a named object (`ffi::OBJ_*`).
    fn id(&self, obj: c_int, kind: &'static str, name: &str) -> Result<usize, SimError> {
        let c = CString::new(name).map_err(|_| SimError::Name {
            kind,
            name: name.into(),
        })?;
        // SAFETY: valid model and C string.
        let id = unsafe { (self.api.name2id)(self.m, obj, c.as_ptr()) };
        usize::try_from(id).map_err(|_| SimError::Name {
            kind,
            name: name.into(),
        })
    }
    pub fn site_id(&self, name: &str) -> Result<usize, SimError> {
        self.id(ffi::OBJ_SITE, "site", name)
    }
    pub fn geom_id(&self, name: &str) -> Result<usize, SimError> {
        self.id(ffi::OBJ_GEOM, "geom", name)
    }
    pub fn body_id(&self, name: &str) -> Result<usize, SimError> {
        self.id(ffi::OBJ_BODY, "body", name)
    }
    pub fn joint_id(&self, name: &str) -> Result<usize, SimError> {
        self.id(ffi::OBJ_JOINT, "joint", name)
    }
    pub fn actuator_id(&self, name: &str) -> Result<usize, SimError> {
        self.id(ffi::OBJ_ACTUATOR, "actuator", name)
    }

    /// World position of site `id` after the last step/forward. `id` must come from
    /// [`Simulation::site_id`].
    pub fn site_xpos(&self, id: usize) -> [f64; 3] {
        let p = self.ptr_f64(self.api.layout.site_xpos);
        // SAFETY: id is a valid site id, site_xpos has 3 * nsite doubles.
        unsafe { [*p.add(3 * id), *p.add(3 * id + 1), *p.add(3 * id + 2)] }
    }

    /// Actuator forces (N·m for hinge position actuators) after the last step/forward.
    pub fn actuator_force(&self) -> &[f64] {
        // SAFETY: actuator_force has nu doubles and lives as long as `self.d`.
        unsafe { std::slice::from_raw_parts(self.ptr_f64(self.api.layout.actuator_force), self.nu) }
    }

    fn ncon(&self) -> i32 {
        // SAFETY: ncon is an int inside mjData at this offset.
        unsafe { *((self.d as *const u8).add(self.api.layout.ncon) as *const i32) }
    }

    /// Active contacts (excluded ones, e.g. in the margin gap, are skipped).
    pub fn contacts(&self, out: &mut Vec<Contact>) {
        out.clear();
        let l = &self.api.layout;
        let n = self.ncon().max(0) as usize;
        // SAFETY: `contact` points at an array of ncon mjContact of contact_size bytes each.
        unsafe {
            let base = *((self.d as *const u8).add(l.contact) as *const *const u8);
            for i in 0..n {
                let c = base.add(i * l.contact_size);
                let exclude = *(c.add(l.contact_exclude) as *const i32);
                if exclude != 0 {
                    continue;
                }
                let g = c.add(l.contact_geom) as *const i32;
                // `frame` follows `dist` and `pos[3]` in every release's mjContact.
                let fr = c.add(32) as *const f64;
                out.push(Contact {
                    geom: [*g, *g.add(1)],
                    dist: *(c as *const f64),
                    index: i,
                    pos: std::array::from_fn(|k| *(c.add(8) as *const f64).add(k)),
                    frame: std::array::from_fn(|k| *fr.add(k)),
                });
            }
        }
    }

    /// The force of contact `c` on geom 1 from geom 0, in world coordinates (N), from
    /// `mj_contactForce` (which gives it in the contact frame).
    pub fn contact_force(&self, c: &Contact) -> [f64; 3] {
        let mut w = [0.0; 6];
        // SAFETY: c.index < ncon (it came from `contacts` after the same step); w has 6 doubles.
        unsafe { (self.api.contact_force)(self.m, self.d, c.index as c_int, w.as_mut_ptr()) };
        let f = &c.frame;
        std::array::from_fn(|k| w[0] * f[k] + w[1] * f[3 + k] + w[2] * f[6 + k])
    }

    /// How often MuJoCo has flagged a bad acceleration (a numerical blow-up) since reset.
    pub fn bad_qacc_count(&self) -> i32 {
        // SAFETY: warning is an array of mjWarningStat {int lastinfo; int number}.
        unsafe {
            *((self.d as *const u8).add(self.api.layout.warning + 8 * ffi::WARN_BADQACC + 4)
                as *const i32)
        }
    }
}
