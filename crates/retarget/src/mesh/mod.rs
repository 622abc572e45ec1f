//! Mesh files as CAD exporters write them for URDFs (STL binary and ASCII, Wavefront OBJ,
//! COLLADA DAE): read into one plain vertex-and-triangle [`MeshData`] in metres, their
//! `package://` / `file://` / relative URIs resolved ([`resolve`]), and capsules and boxes
//! fitted to them ([`fit`]) for the self-collision model.
//!
//! The readers are parsers of hostile input (a URDF names any file): every count is checked
//! against what the file holds before anything is allocated for it, every index against the
//! vertices it indexes, and every coordinate must be finite. A bad file is a [`MeshError`]
//! naming the file and the problem, never a panic.

mod dae;
pub mod fit;
mod obj;
pub mod resolve;
mod stl;

use std::path::{Path, PathBuf};

/// The largest mesh file read (bytes). A robot part exported from CAD is well under this
/// (a 1 M-triangle binary STL is 50 MB); anything larger is refused rather than read into
/// memory, which also keeps `file:///dev/zero`-style names harmless.
pub const MAX_FILE_BYTES: u64 = 256 << 20;

/// The most vertices one mesh may have after instancing (a DAE's nodes can instance one
/// geometry many times): 2^24, far more than any robot part.
pub const MAX_VERTICES: usize = 1 << 24;

/// A triangle mesh in its own frame, in metres (the file's unit and the URDF `scale`
/// applied).
#[derive(Clone, PartialEq, Default)]
pub struct MeshData {
    pub vertices: Vec<[f64; 3]>,
    /// Indices into `vertices`, each checked in range.
    pub triangles: Vec<[u32; 3]>,
}

/// The counts, not the numbers: a `Robot` printed with `{:?}` (in a test failure, say)
/// would otherwise spell out every vertex of every part.
impl std::fmt::Debug for MeshData {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "MeshData {{ {} vertices, {} triangles }}",
            self.vertices.len(),
            self.triangles.len()
        )
    }
}

impl MeshData {
    /// The mesh with every vertex multiplied per axis by `scale` (a URDF `<mesh scale>`).
    pub fn scaled(mut self, scale: [f64; 3]) -> MeshData {
        for v in &mut self.vertices {
            for k in 0..3 {
                v[k] *= scale[k];
            }
        }
        self
    }

    /// Checks the invariants the readers promise: some vertices, all finite, indices in
    /// range, not too many.
    fn validated(self) -> Result<MeshData, String> {
        if self.vertices.is_empty() {
            return Err("no vertices".into());
        }
        if self.vertices.len() > MAX_VERTICES {
            return Err(format!(
                "{} vertices, more than the {MAX_VERTICES} a robot part may have",
                self.vertices.len()
            ));
        }
        if let Some(i) = self
            .vertices
            .iter()
            .position(|v| v.iter().any(|c| !c.is_finite()))
        {
            return Err(format!("vertex {i} is not finite: {:?}", self.vertices[i]));
        }
        let n = self.vertices.len();
        if let Some((t, tri)) = self
            .triangles
            .iter()
            .enumerate()
            .find(|(_, t)| t.iter().any(|&i| i as usize >= n))
        {
            return Err(format!(
                "triangle {t} indexes vertex {:?}, but there are {n} vertices",
                tri
            ));
        }
        Ok(self)
    }
}

/// A mesh file that could not be read: the file and what is wrong with it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{path}: {problem}")]
pub struct MeshError {
    pub path: PathBuf,
    pub problem: String,
}

/// The mesh formats read, by file extension (case-insensitive, as CAD exporters write
/// `.STL`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    Stl,
    Obj,
    Dae,
}

impl Format {
    pub fn of(path: &Path) -> Option<Format> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "stl" => Some(Format::Stl),
            "obj" => Some(Format::Obj),
            "dae" => Some(Format::Dae),
            _ => None,
        }
    }
}

/// Reads a mesh file (STL, OBJ or DAE by its extension), in metres, without any URDF scale.
pub fn read(path: &Path) -> Result<MeshData, MeshError> {
    let err = |problem: String| MeshError {
        path: path.to_path_buf(),
        problem,
    };
    let format = Format::of(path).ok_or_else(|| {
        err("unknown mesh format (the extension must be .stl, .obj or .dae)".into())
    })?;
    let meta = std::fs::metadata(path).map_err(|e| err(e.to_string()))?;
    if !meta.is_file() {
        return Err(err("not a regular file".into()));
    }
    if meta.len() > MAX_FILE_BYTES {
        return Err(err(format!(
            "{} bytes, more than the {MAX_FILE_BYTES} a mesh file may have",
            meta.len()
        )));
    }
    let bytes = std::fs::read(path).map_err(|e| err(e.to_string()))?;
    parse(&bytes, format).map_err(err)
}

/// Parses mesh bytes of a known format (what [`read`] does after reading the file).
pub fn parse(bytes: &[u8], format: Format) -> Result<MeshData, String> {
    let mesh = match format {
        Format::Stl => stl::parse(bytes)?,
        Format::Obj => obj::parse(bytes)?,
        Format::Dae => dae::parse(bytes)?,
    };
    mesh.validated()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small in-process fuzz: valid files of each format cut short, bit-flipped and with
    /// bytes spliced in never panic the readers, and what reads is valid (and fits).
    #[test]
    fn mutated_files_never_panic_the_readers() {
        let root =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/fixtures/sts18_meshes/meshes");
        let seeds = [
            ("left_foot.STL", Format::Stl),
            ("left_forearm.stl", Format::Stl),
            ("torso.obj", Format::Obj),
            ("left_thigh.dae", Format::Dae),
        ];
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let mut read = 0;
        for (file, format) in seeds {
            let good = std::fs::read(root.join(file)).unwrap();
            assert!(parse(&good, format).is_ok(), "{file}");
            for _ in 0..1500 {
                let mut b = good.clone();
                for _ in 0..1 + next() % 4 {
                    let at = (next() as usize) % b.len().max(1);
                    match next() % 4 {
                        0 => b.truncate(at),
                        1 if !b.is_empty() => b[at] ^= 1 << (next() % 8),
                        2 if !b.is_empty() => {
                            b[at] = b"0123456789-.e \n<>/\"#"[(next() % 20) as usize]
                        }
                        _ => b.insert(at.min(b.len()), next() as u8),
                    }
                }
                if let Ok(m) = parse(&b, format) {
                    read += 1;
                    let _ = fit::fit(&m.vertices);
                    let _ = fit::hull_points(&m.vertices, 64);
                }
            }
        }
        // Many mutations (a digit changed in a coordinate) still read.
        assert!(read > 500, "{read}");
    }
}
