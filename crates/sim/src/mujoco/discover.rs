//! Where libmujoco comes from: `DANCEBOT_MUJOCO_LIB`, then the project's `.venv`, then the
//! active Python's site-packages. The wheels ship only `libmujoco.so.<version>`.

use std::path::{Path, PathBuf};
use std::process::Command;

use super::ffi::LAYOUTS;
use crate::SimError;

/// Environment variable naming libmujoco (a file) or a folder holding it.
pub const LIB_ENV: &str = "DANCEBOT_MUJOCO_LIB";

/// The first libmujoco found, in the documented order.
pub fn find_library() -> Result<PathBuf, SimError> {
    let mut searched = Vec::new();
    if let Some(v) = std::env::var_os(LIB_ENV) {
        // An explicit choice is never silently replaced by another library.
        let p = PathBuf::from(v);
        if p.is_file() {
            return Ok(p);
        }
        if let Some(found) = lib_in_dir(&p) {
            return Ok(found);
        }
        return Err(SimError::NotFound {
            searched: vec![format!("${LIB_ENV}={}", p.display())],
        });
    }
    for venv in project_venvs() {
        searched.push(venv.display().to_string());
        for sp in venv_site_packages(&venv) {
            if let Some(found) = lib_in_dir(&sp.join("mujoco")) {
                return Ok(found);
            }
        }
    }
    for sp in python_site_packages() {
        searched.push(sp.display().to_string());
        if let Some(found) = lib_in_dir(&sp.join("mujoco")) {
            return Ok(found);
        }
    }
    Err(SimError::NotFound { searched })
}

/// The project's venv candidates: `.venv` in the current folder or any parent, then the one
/// beside this source tree (the repository root at build time).
pub(crate) fn project_venvs() -> Vec<PathBuf> {
    let mut out = Vec::new();
    if let Ok(cwd) = std::env::current_dir() {
        for dir in cwd.ancestors() {
            let v = dir.join(".venv");
            if v.is_dir() {
                out.push(v);
                break;
            }
        }
    }
    let built = repo_root().join(".venv");
    if built.is_dir() && !out.iter().any(|p| same(p, &built)) {
        out.push(built);
    }
    out
}

/// Where `dancebot setup mujoco` puts the venv: `.venv` in the nearest folder up from the
/// current one that holds a `Cargo.toml` with a `[workspace]`, else in the current folder.
pub fn default_venv() -> PathBuf {
    let cwd = std::env::current_dir().unwrap_or_else(|_| PathBuf::from("."));
    for dir in cwd.ancestors() {
        let manifest = dir.join("Cargo.toml");
        if std::fs::read_to_string(&manifest).is_ok_and(|t| t.contains("[workspace]")) {
            return dir.join(".venv");
        }
    }
    cwd.join(".venv")
}

/// The project venv's Python, if there is a venv (used only for rendering previews).
pub fn venv_python() -> Option<PathBuf> {
    project_venvs()
        .into_iter()
        .map(|v| v.join("bin/python"))
        .find(|p| p.exists())
}

/// The repository root this crate was built from.
pub(crate) fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn same(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
}

fn venv_site_packages(venv: &Path) -> Vec<PathBuf> {
    let Ok(rd) = std::fs::read_dir(venv.join("lib")) else {
        return Vec::new();
    };
    let mut out: Vec<PathBuf> = rd
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("python"))
        })
        .map(|p| p.join("site-packages"))
        .filter(|p| p.is_dir())
        .collect();
    out.sort();
    out
}

/// Site-packages of the active `python3` (a `VIRTUAL_ENV`'s first), asked without importing
/// mujoco so it stays fast.
fn python_site_packages() -> Vec<PathBuf> {
    let mut pythons = Vec::new();
    if let Some(v) = std::env::var_os("VIRTUAL_ENV") {
        pythons.push(PathBuf::from(v).join("bin/python"));
    }
    pythons.push(PathBuf::from("python3"));
    let script = "import site,sysconfig\nfor p in [sysconfig.get_paths()['purelib'],sysconfig.get_paths()['platlib'],*site.getsitepackages(),site.getusersitepackages()]: print(p)";
    let mut out: Vec<PathBuf> = Vec::new();
    for py in pythons {
        let Ok(o) = Command::new(&py).args(["-c", script]).output() else {
            continue;
        };
        if !o.status.success() {
            continue;
        }
        for line in String::from_utf8_lossy(&o.stdout).lines() {
            let p = PathBuf::from(line.trim());
            if !line.trim().is_empty() && !out.contains(&p) {
                out.push(p);
            }
        }
    }
    out
}

/// `libmujoco.so.<version>` in `dir`, preferring the newest version this crate supports.
fn lib_in_dir(dir: &Path) -> Option<PathBuf> {
    let rd = std::fs::read_dir(dir).ok()?;
    let mut found: Vec<(i64, PathBuf)> = rd
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().to_str()?.to_string();
            let ver = name.strip_prefix("libmujoco.so")?;
            let code = parse_version(ver.trim_start_matches('.'));
            Some((code, e.path()))
        })
        .collect();
    // Supported versions first (highest), then anything else so the version error is clear.
    found.sort_by_key(|(code, _)| {
        let supported = LAYOUTS.iter().any(|l| i64::from(l.version) == *code);
        (!supported, -code)
    });
    found.into_iter().next().map(|(_, p)| p)
}

/// "4.0.1" -> 4000001, like `mj_version()`; unparsable -> -1.
fn parse_version(v: &str) -> i64 {
    let parts: Vec<i64> = v.split('.').map(|s| s.parse().unwrap_or(-1)).collect();
    match parts.as_slice() {
        [a, b, c, ..] if *a >= 0 && *b >= 0 && *c >= 0 => a * 1_000_000 + b * 1000 + c,
        _ => -1,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn versions_parse_like_mj_version() {
        assert_eq!(parse_version("4.0.1"), 4000001);
        assert_eq!(parse_version("3.17.0"), 3017000);
        assert_eq!(parse_version(""), -1);
    }

    #[test]
    fn prefers_newest_supported_library() {
        let dir = std::env::temp_dir().join(format!("dancebot-sim-lib-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for n in [
            "libmujoco.so.3.17.0",
            "libmujoco.so.4.0.1",
            "libmujoco.so.9.9.9",
            "other.so",
        ] {
            std::fs::write(dir.join(n), b"").unwrap();
        }
        let got = lib_in_dir(&dir).unwrap();
        assert_eq!(got.file_name().unwrap(), "libmujoco.so.4.0.1");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
