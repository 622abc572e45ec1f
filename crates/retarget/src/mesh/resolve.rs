//! Where a URDF's mesh `filename` is on disk: `package://pkg/rel` searched in the package
//! paths ([`LoadOptions::package_paths`], then `ROS_PACKAGE_PATH`), `file:///abs`, and plain
//! paths (relative ones to the URDF's folder).

use std::path::{Path, PathBuf};

/// How a robot's files are found beyond its profile and URDF (see `Robot::load_with`).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct LoadOptions {
    /// Folders searched for `package://pkg/...` meshes, in order: each may be the package
    /// itself (its folder name is `pkg`) or hold it (`DIR/pkg/...`). The CLI's
    /// `--package-path DIR`.
    pub package_paths: Vec<PathBuf>,
    /// Leave `ROS_PACKAGE_PATH` out of the search (it is searched after `package_paths`,
    /// as ROS tools do).
    pub ignore_ros_package_path: bool,
}

impl LoadOptions {
    /// The folders searched for packages: the given ones, then `ROS_PACKAGE_PATH`'s.
    pub fn search_dirs(&self) -> Vec<PathBuf> {
        let mut dirs = self.package_paths.clone();
        if !self.ignore_ros_package_path {
            if let Some(v) = std::env::var_os("ROS_PACKAGE_PATH") {
                dirs.extend(std::env::split_paths(&v).filter(|p| !p.as_os_str().is_empty()));
            }
        }
        dirs
    }
}

/// Where mesh files may be read from while a URDF is parsed.
#[derive(Debug, Clone)]
pub enum MeshFiles {
    /// Read them: relative paths from `urdf_dir` (none for a URDF that is not a file),
    /// packages from `search_dirs`.
    Read {
        urdf_dir: Option<PathBuf>,
        search_dirs: Vec<PathBuf>,
    },
    /// Read none (a robot built from texts promises to read no file); the reason is the
    /// warning every mesh gets.
    None(String),
}

impl MeshFiles {
    pub fn new(urdf_dir: Option<&Path>, opts: &LoadOptions) -> MeshFiles {
        MeshFiles::Read {
            urdf_dir: urdf_dir.map(Path::to_path_buf),
            search_dirs: opts.search_dirs(),
        }
    }

    /// The file a mesh URI names, or why it cannot be found (the mesh is then missing).
    pub fn locate(&self, uri: &str) -> Result<PathBuf, String> {
        let (urdf_dir, search_dirs) = match self {
            MeshFiles::Read {
                urdf_dir,
                search_dirs,
            } => (urdf_dir.as_deref(), search_dirs),
            MeshFiles::None(why) => return Err(why.clone()),
        };
        let exists = |p: PathBuf| -> Result<PathBuf, String> {
            if p.is_file() {
                Ok(p)
            } else {
                Err(format!("{}: no such file", p.display()))
            }
        };
        if let Some(rest) = uri.strip_prefix("package://") {
            let (pkg, rel) = rest.split_once('/').unwrap_or((rest, ""));
            if pkg.is_empty() || rel.is_empty() {
                return Err(format!("{uri:?} is not package://PACKAGE/PATH"));
            }
            if search_dirs.is_empty() {
                return Err(format!(
                    "package {pkg:?}: no package path to search (give --package-path DIR, or set ROS_PACKAGE_PATH)"
                ));
            }
            for dir in search_dirs {
                let own = dir.file_name().is_some_and(|n| n == pkg);
                let candidates = [own.then(|| dir.join(rel)), Some(dir.join(pkg).join(rel))];
                if let Some(p) = candidates.into_iter().flatten().find(|p| p.is_file()) {
                    return Ok(p);
                }
            }
            let dirs: Vec<String> = search_dirs
                .iter()
                .map(|d| d.display().to_string())
                .collect();
            return Err(format!(
                "package {pkg:?}: {rel} is in none of the package paths [{}]",
                dirs.join(", ")
            ));
        }
        let plain = match uri.strip_prefix("file://") {
            Some(p) => p,
            None if uri.contains("://") => {
                return Err(format!(
                    "{uri:?}: only package://, file:// and plain paths are read"
                ))
            }
            None => uri,
        };
        let p = Path::new(plain);
        if p.is_absolute() {
            return exists(p.to_path_buf());
        }
        match urdf_dir {
            Some(d) => exists(d.join(p)),
            None => Err(format!(
                "{uri:?} is relative, and the URDF was not read from a folder"
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn package_uris_find_the_package_itself_or_a_folder_holding_it() {
        let root = std::env::temp_dir().join(format!("dancebot-resolve-{}", std::process::id()));
        let pkg = root.join("my_robot");
        std::fs::create_dir_all(pkg.join("meshes")).unwrap();
        std::fs::write(pkg.join("meshes/a.stl"), b"x").unwrap();
        let files = |dirs: Vec<PathBuf>| MeshFiles::Read {
            urdf_dir: Some(pkg.clone()),
            search_dirs: dirs,
        };
        let want = pkg.join("meshes/a.stl");
        let uri = "package://my_robot/meshes/a.stl";
        assert_eq!(files(vec![root.clone()]).locate(uri).unwrap(), want);
        assert_eq!(files(vec![pkg.clone()]).locate(uri).unwrap(), want);
        let e = files(vec![root.join("elsewhere")]).locate(uri).unwrap_err();
        assert!(e.contains("none of the package paths"), "{e}");
        assert!(files(vec![])
            .locate(uri)
            .unwrap_err()
            .contains("--package-path"));
        // Plain paths are relative to the URDF's folder; file:// takes an absolute one.
        assert_eq!(files(vec![]).locate("meshes/a.stl").unwrap(), want);
        let abs = format!("file://{}", want.display());
        assert_eq!(files(vec![]).locate(&abs).unwrap(), want);
        assert!(files(vec![]).locate("http://x/a.stl").is_err());
        std::fs::remove_dir_all(&root).unwrap();
    }
}
