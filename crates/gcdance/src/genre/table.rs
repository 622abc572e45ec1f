//! The genre-embedding table: one text vector per genre (16 × width).
//!
//! The official model was conditioned on CLIP ViT-B/32 `get_text_features` of
//! [`Genre::prompt`] (512-d, not normalised, spec §3). We cannot run CLIP here, so the
//! table travels with the checkpoint (tensor [`GenreTable::KEY`]) or is supplied by the
//! user as a file (`.safetensors` with that key, or a `.npy` / `.json` 16 × width array).

use super::{Genre, N_GENRES};
use crate::GcDanceError;
use std::path::Path;

/// Per-genre text embeddings, row = [`Genre::index`].
#[derive(Debug, Clone, PartialEq)]
pub struct GenreTable {
    width: usize,
    data: Vec<f32>,
}

impl GenreTable {
    /// Tensor name inside checkpoints and `.safetensors` table files.
    pub const KEY: &'static str = "genre_embeddings";

    /// Build from row-major values (16 × width).
    pub fn new(width: usize, data: Vec<f32>) -> Result<Self, GcDanceError> {
        if width == 0 || data.len() != N_GENRES * width {
            return Err(GcDanceError::GenreTableShape {
                got: vec![data.len() / width.max(1), width],
            });
        }
        for (row, chunk) in data.chunks(width).enumerate() {
            if chunk.iter().any(|v| !v.is_finite()) {
                return Err(GcDanceError::GenreTableNotFinite {
                    row,
                    genre: Genre::ALL[row],
                });
            }
        }
        Ok(GenreTable { width, data })
    }

    /// Embedding width (512 for the official model).
    pub fn width(&self) -> usize {
        self.width
    }

    /// The text vector for a genre.
    pub fn row(&self, g: Genre) -> &[f32] {
        &self.data[g.index() * self.width..(g.index() + 1) * self.width]
    }

    /// Row-major values.
    pub fn as_slice(&self) -> &[f32] {
        &self.data
    }

    /// A reproducible stand-in table (N(0, 0.4²)-like values from a seed) for randomly
    /// initialised models in tests and benchmarks. It carries no meaning: real use needs
    /// the CLIP table of the checkpoint.
    pub fn placeholder(width: usize, seed: u64) -> Self {
        let mut state = seed;
        let data = (0..N_GENRES * width)
            .map(|_| {
                state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
                let mut z = state;
                z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
                z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
                z ^= z >> 31;
                let u = (z >> 40) as f64 / (1u64 << 24) as f64;
                (0.7 * (2.0 * u - 1.0)) as f32
            })
            .collect();
        GenreTable { width, data }
    }

    /// Read a table file: `.safetensors` (tensor `genre_embeddings`), `.npy` (f32 or f64,
    /// C order) or `.json` (array of 16 arrays).
    pub fn load(path: &Path) -> Result<Self, GcDanceError> {
        let err = |msg: String| GcDanceError::File {
            path: path.to_path_buf(),
            msg,
        };
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or("")
            .to_ascii_lowercase();
        match ext.as_str() {
            "safetensors" => {
                let bytes = std::fs::read(path).map_err(|e| err(e.to_string()))?;
                let st = safetensors::SafeTensors::deserialize(&bytes)
                    .map_err(|e| err(format!("not a safetensors file: {e}")))?;
                let view = st
                    .tensor(Self::KEY)
                    .map_err(|_| err(format!("no tensor named {:?}", Self::KEY)))?;
                Self::from_view(&view).map_err(|e| err(e.to_string()))
            }
            "npy" => {
                let t = candle_core::Tensor::read_npy(path).map_err(|e| err(e.to_string()))?;
                let t = t
                    .to_dtype(candle_core::DType::F32)
                    .map_err(|e| err(e.to_string()))?;
                let dims = t.dims().to_vec();
                if dims.len() != 2 || dims[0] != N_GENRES {
                    return Err(err(GcDanceError::GenreTableShape { got: dims }.to_string()));
                }
                let data = t
                    .flatten_all()
                    .and_then(|t| t.to_vec1::<f32>())
                    .map_err(|e| err(e.to_string()))?;
                Self::new(dims[1], data).map_err(|e| err(e.to_string()))
            }
            "json" => {
                let text = std::fs::read_to_string(path).map_err(|e| err(e.to_string()))?;
                let rows: Vec<Vec<f32>> = serde_json::from_str(&text)
                    .map_err(|e| err(format!("expected a JSON array of 16 arrays: {e}")))?;
                let width = rows.first().map_or(0, Vec::len);
                if rows.len() != N_GENRES || rows.iter().any(|r| r.len() != width) {
                    return Err(err(format!(
                        "expected 16 rows of equal width, got {} rows",
                        rows.len()
                    )));
                }
                Self::new(width, rows.concat()).map_err(|e| err(e.to_string()))
            }
            other => Err(err(format!(
                "unsupported genre table extension {other:?} (use .safetensors, .npy or .json)"
            ))),
        }
    }

    /// From a safetensors view (f32, shape [16, width]).
    pub fn from_view(view: &safetensors::tensor::TensorView<'_>) -> Result<Self, GcDanceError> {
        let shape = view.shape().to_vec();
        if shape.len() != 2 || shape[0] != N_GENRES || view.dtype() != safetensors::Dtype::F32 {
            return Err(GcDanceError::GenreTableShape { got: shape });
        }
        let data = view
            .data()
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        Self::new(shape[1], data)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_round_trip_and_bad_files() {
        let dir = std::env::temp_dir().join(format!("gcdance-table-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let t = GenreTable::placeholder(8, 3);
        let rows: Vec<Vec<f32>> = t.as_slice().chunks(8).map(|c| c.to_vec()).collect();
        let p = dir.join("t.json");
        std::fs::write(&p, serde_json::to_string(&rows).unwrap()).unwrap();
        let back = GenreTable::load(&p).unwrap();
        assert_eq!(back, t);
        assert_eq!(back.row(Genre::Wei), &t.as_slice()[15 * 8..]);

        let bad = dir.join("bad.json");
        std::fs::write(&bad, "[[1,2],[3]]").unwrap();
        let msg = GenreTable::load(&bad).unwrap_err().to_string();
        assert!(msg.contains("bad.json") && msg.contains("16 rows"), "{msg}");
        let msg = GenreTable::load(&dir.join("t.csv"))
            .unwrap_err()
            .to_string();
        assert!(msg.contains("unsupported"), "{msg}");
        assert!(GenreTable::new(4, vec![f32::NAN; 64]).is_err());
    }
}
