//! Checkpoints: safetensors with the official `state_dict` names plus metadata
//! (`config` = model JSON, optional genre table tensor), and official PyTorch `.pt` files
//! (`torch.save` zip with `ema_state_dict`), read through candle's pickle reader.

use crate::config::{ConfigError, ModelConfig};
use crate::genre::{GenreTable, GenreTableError};
use crate::model::SeqModel;
use candle_core::{DType, Device, Tensor};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Why a checkpoint could not be used.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    #[error("{path}: {msg}")]
    File { path: PathBuf, msg: String },
    #[error("{path}: bad model config: {source}")]
    Config {
        path: PathBuf,
        #[source]
        source: ConfigError,
    },
    #[error("{path}: weights do not fit the config: {msg}")]
    Weights { path: PathBuf, msg: String },
    #[error("{path}: genre table: {source}")]
    Genre {
        path: PathBuf,
        #[source]
        source: GenreTableError,
    },
}

/// A loaded checkpoint: the denoiser, its config, and the genre table when it has one.
#[derive(Debug, Clone)]
pub struct Checkpoint {
    pub model: SeqModel,
    pub config: ModelConfig,
    pub genres: Option<GenreTable>,
    pub path: PathBuf,
}

impl Checkpoint {
    /// Load `.safetensors` or an official `.pt` on the CPU.
    pub fn load(path: &Path) -> Result<Self, CheckpointError> {
        Self::load_on(path, &Device::Cpu)
    }

    /// Load onto a device (CPU, or CUDA with the `cuda` feature).
    pub fn load_on(path: &Path, dev: &Device) -> Result<Self, CheckpointError> {
        let (tensors, meta) = read_tensors(path)?;
        Self::from_tensors(path, tensors, meta.get("config").map(String::as_str), dev)
    }

    /// Build from named tensors. `config_json` = metadata config; when absent (official
    /// `.pt` files carry none) the official configuration is assumed, after checking the
    /// layer count and widths against the tensors.
    pub fn from_tensors(
        path: &Path,
        mut tensors: HashMap<String, Tensor>,
        config_json: Option<&str>,
        dev: &Device,
    ) -> Result<Self, CheckpointError> {
        let config = match config_json {
            Some(j) => ModelConfig::from_json(j).map_err(|source| CheckpointError::Config {
                path: path.to_path_buf(),
                source,
            })?,
            None => infer_official(&tensors).map_err(|msg| CheckpointError::Weights {
                path: path.to_path_buf(),
                msg,
            })?,
        };
        let genres = match tensors.remove(GenreTable::KEY) {
            Some(t) => {
                let width = t.dim(1).unwrap_or(0);
                let data = t
                    .to_dtype(DType::F32)
                    .and_then(|t| t.flatten_all())
                    .and_then(|t| t.to_vec1::<f32>())
                    .map_err(|e| CheckpointError::File {
                        path: path.to_path_buf(),
                        msg: e.to_string(),
                    })?;
                let table =
                    GenreTable::new(width, data).map_err(|source| CheckpointError::Genre {
                        path: path.to_path_buf(),
                        source,
                    })?;
                Some(table)
            }
            None => None,
        };
        let mut f32s = HashMap::with_capacity(tensors.len());
        for (k, t) in tensors {
            let t = t
                .to_dtype(DType::F32)
                .and_then(|t| t.to_device(dev))
                .map_err(|e| CheckpointError::Weights {
                    path: path.to_path_buf(),
                    msg: format!("{k}: {e}"),
                })?;
            f32s.insert(k, t);
        }
        let vb = candle_nn::VarBuilder::from_tensors(f32s, DType::F32, dev);
        let model = SeqModel::new(&config, vb).map_err(|e| CheckpointError::Weights {
            path: path.to_path_buf(),
            msg: e.to_string(),
        })?;
        Ok(Checkpoint {
            model,
            config,
            genres,
            path: path.to_path_buf(),
        })
    }
}

fn file_err(path: &Path, msg: impl ToString) -> CheckpointError {
    CheckpointError::File {
        path: path.to_path_buf(),
        msg: msg.to_string(),
    }
}

/// Named tensors of a checkpoint.
pub type TensorMap = HashMap<String, Tensor>;
/// String metadata of a safetensors file.
pub type Metadata = HashMap<String, String>;

/// Read every tensor and the string metadata of a checkpoint file.
pub fn read_tensors(path: &Path) -> Result<(TensorMap, Metadata), CheckpointError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    if !path.exists() {
        return Err(file_err(path, "no such file"));
    }
    match ext.as_str() {
        "safetensors" => {
            let bytes = std::fs::read(path).map_err(|e| file_err(path, e))?;
            let (_, meta) = safetensors::SafeTensors::read_metadata(&bytes)
                .map_err(|e| file_err(path, format!("not a safetensors file: {e}")))?;
            let meta = meta.metadata().clone().unwrap_or_default();
            let tensors = candle_core::safetensors::load_buffer(&bytes, &Device::Cpu)
                .map_err(|e| file_err(path, e))?;
            Ok((tensors, meta))
        }
        "pt" | "pth" | "ckpt" | "bin" => {
            let tensors = read_pt(path)?;
            Ok((tensors, HashMap::new()))
        }
        other => Err(file_err(
            path,
            format!(
                "unsupported checkpoint extension {other:?} (use .safetensors or an official .pt)"
            ),
        )),
    }
}

/// Official `train-N.pt`: take `ema_state_dict` (what the official test code loads), else
/// `model_state_dict`, else a bare state_dict; strip a DDP `module.` prefix.
fn read_pt(path: &Path) -> Result<HashMap<String, Tensor>, CheckpointError> {
    let mut last_err = String::new();
    for key in [Some("ema_state_dict"), Some("model_state_dict"), None] {
        match candle_core::pickle::read_all_with_key(path, key) {
            Ok(v) if !v.is_empty() => {
                return Ok(v
                    .into_iter()
                    .map(|(k, t)| (k.strip_prefix("module.").unwrap_or(&k).to_string(), t))
                    .collect())
            }
            Ok(_) => last_err = format!("no tensors under {key:?}"),
            Err(e) => last_err = e.to_string(),
        }
    }
    Err(file_err(
        path,
        format!("cannot read PyTorch checkpoint: {last_err}"),
    ))
}

/// Official checkpoints carry no config: check the tensors are the official shapes.
fn infer_official(t: &HashMap<String, Tensor>) -> Result<ModelConfig, String> {
    let cfg = ModelConfig::official();
    let w = t.get("network.body_net.input_projection.weight").ok_or(
        "no tensor network.body_net.input_projection.weight: not a GCDance SeqModel state_dict",
    )?;
    if w.dims() != [cfg.latent_dim, crate::config::BODY_FEATS] {
        return Err(format!(
            "no config metadata and input_projection is {:?}, not the official [512, 139]",
            w.dims()
        ));
    }
    let layers = (0..)
        .take_while(|i| {
            t.contains_key(&format!(
                "network.body_net.seqTransDecoder.stack.{i}.linear1.weight"
            ))
        })
        .count();
    if layers != cfg.num_layers {
        return Err(format!(
            "no config metadata and {layers} decoder layers, not the official 8"
        ));
    }
    Ok(cfg)
}

/// Write a checkpoint as safetensors with the config (and genre table) in it.
pub fn save_safetensors(
    path: &Path,
    tensors: &HashMap<String, Tensor>,
    config: &ModelConfig,
    genres: Option<&GenreTable>,
) -> Result<(), CheckpointError> {
    let mut all: Vec<(String, Tensor)> = tensors
        .iter()
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect();
    if let Some(g) = genres {
        let t = Tensor::from_vec(
            g.as_slice().to_vec(),
            (crate::genre::N_GENRES, g.width()),
            &Device::Cpu,
        )
        .map_err(|e| file_err(path, e))?;
        all.push((GenreTable::KEY.to_string(), t));
    }
    all.sort_by(|a, b| a.0.cmp(&b.0));
    let mut meta = HashMap::new();
    meta.insert("config".to_string(), config.to_json());
    meta.insert("format".to_string(), "dancebot-gcdance/1".to_string());
    let views: Vec<(String, Tensor)> = all
        .into_iter()
        .map(|(k, t)| Ok((k, t.to_device(&Device::Cpu)?.contiguous()?)))
        .collect::<candle_core::Result<_>>()
        .map_err(|e| file_err(path, e))?;
    safetensors::tensor::serialize_to_file(
        views.iter().map(|(k, t)| (k.as_str(), t)),
        Some(meta),
        path,
    )
    .map_err(|e| file_err(path, e))
}

/// What [`convert`] wrote.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ConvertSummary {
    pub parameters: usize,
    pub config: ModelConfig,
    pub genre_table: bool,
}

/// Convert any readable checkpoint (official `.pt` or safetensors) into our safetensors
/// with config metadata, after checking that the weights build a model. `genre_table`
/// (a table file) replaces the table the input carries, if any.
pub fn convert(
    input: &Path,
    output: &Path,
    genre_table: Option<&Path>,
) -> Result<ConvertSummary, CheckpointError> {
    let (mut tensors, meta) = read_tensors(input)?;
    let ck = Checkpoint::from_tensors(
        input,
        tensors.clone(),
        meta.get("config").map(String::as_str),
        &Device::Cpu,
    )?;
    let table = match genre_table {
        Some(p) => Some(
            GenreTable::load(p).map_err(|source| CheckpointError::Genre {
                path: p.to_path_buf(),
                source,
            })?,
        ),
        None => ck.genres.clone(),
    };
    tensors.remove(GenreTable::KEY);
    save_safetensors(output, &tensors, &ck.config, table.as_ref())?;
    Ok(ConvertSummary {
        parameters: tensors.values().map(|t| t.elem_count()).sum(),
        config: ck.config,
        genre_table: table.is_some(),
    })
}
