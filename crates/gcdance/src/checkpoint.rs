//! Checkpoints: safetensors with the official `state_dict` names plus metadata
//! (`config` = model JSON, optional genre table tensor), and official PyTorch `.pt` files
//! (`torch.save` zip with `ema_state_dict`), read through candle's pickle reader.

use crate::config::ModelConfig;
use crate::genre::GenreTable;
use crate::model::SeqModel;
use crate::GcDanceError;
use candle_core::{DType, Device, Tensor};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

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
    pub fn load(path: &Path) -> Result<Self, GcDanceError> {
        Self::load_on(path, &Device::Cpu)
    }

    /// Load onto a device (CPU, or CUDA with the `cuda` feature).
    pub fn load_on(path: &Path, dev: &Device) -> Result<Self, GcDanceError> {
        Self::load_with_heads(path, None, dev)
    }

    /// Like [`Checkpoint::load_on`]; `heads` = attention head count for files without
    /// config metadata (official `.pt`), whose weights cannot tell it (default: the
    /// official 8). Ignored when the file carries a config.
    pub fn load_with_heads(
        path: &Path,
        heads: Option<usize>,
        dev: &Device,
    ) -> Result<Self, GcDanceError> {
        let (tensors, meta) = read_tensors(path)?;
        let config = config_of(path, &tensors, &meta, heads)?;
        Self::from_config(path, tensors, config, dev)
    }

    /// Build from named tensors. `config_json` = metadata config; when absent (official
    /// `.pt` files carry none) the widths and layer count are read from the tensor shapes
    /// and the official 8 heads are assumed.
    pub fn from_tensors(
        path: &Path,
        tensors: HashMap<String, Tensor>,
        config_json: Option<&str>,
        dev: &Device,
    ) -> Result<Self, GcDanceError> {
        let mut meta = Metadata::new();
        if let Some(j) = config_json {
            meta.insert("config".into(), j.to_string());
        }
        let config = config_of(path, &tensors, &meta, None)?;
        Self::from_config(path, tensors, config, dev)
    }

    /// Build from named tensors and a known config.
    pub fn from_config(
        path: &Path,
        mut tensors: HashMap<String, Tensor>,
        config: ModelConfig,
        dev: &Device,
    ) -> Result<Self, GcDanceError> {
        let genres = match tensors.remove(GenreTable::KEY) {
            Some(t) => {
                let width = t.dim(1).unwrap_or(0);
                let data = t
                    .to_dtype(DType::F32)
                    .and_then(|t| t.flatten_all())
                    .and_then(|t| t.to_vec1::<f32>())
                    .map_err(|e| GcDanceError::File {
                        path: path.to_path_buf(),
                        msg: e.to_string(),
                    })?;
                let table = GenreTable::new(width, data).map_err(|source| {
                    GcDanceError::CheckpointGenre {
                        path: path.to_path_buf(),
                        source: Box::new(source),
                    }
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
                .map_err(|e| GcDanceError::CheckpointWeights {
                    path: path.to_path_buf(),
                    msg: format!("{k}: {e}"),
                })?;
            f32s.insert(k, t);
        }
        let vb = candle_nn::VarBuilder::from_tensors(f32s, DType::F32, dev);
        let model = SeqModel::new(&config, vb).map_err(|e| GcDanceError::CheckpointWeights {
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

fn file_err(path: &Path, msg: impl ToString) -> GcDanceError {
    GcDanceError::File {
        path: path.to_path_buf(),
        msg: msg.to_string(),
    }
}

/// Named tensors of a checkpoint.
pub type TensorMap = HashMap<String, Tensor>;
/// String metadata of a safetensors file.
pub type Metadata = HashMap<String, String>;

/// Read every tensor and the string metadata of a checkpoint file.
pub fn read_tensors(path: &Path) -> Result<(TensorMap, Metadata), GcDanceError> {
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
fn read_pt(path: &Path) -> Result<HashMap<String, Tensor>, GcDanceError> {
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

/// The config of a checkpoint: its metadata when it has one, else inferred from the shapes.
fn config_of(
    path: &Path,
    tensors: &TensorMap,
    meta: &Metadata,
    heads: Option<usize>,
) -> Result<ModelConfig, GcDanceError> {
    match meta.get("config") {
        Some(j) => ModelConfig::from_json(j).map_err(|source| GcDanceError::CheckpointConfig {
            path: path.to_path_buf(),
            source: Box::new(source),
        }),
        None => infer_config(tensors, heads).map_err(|msg| GcDanceError::CheckpointWeights {
            path: path.to_path_buf(),
            msg,
        }),
    }
}

/// Official checkpoints carry no config: read latent width, feed-forward width, layer
/// count, sequence length and condition width from the tensor shapes. The head count only
/// changes how attention splits the width, so no shape records it: `heads`, else the
/// official 8.
pub fn infer_config(t: &TensorMap, heads: Option<usize>) -> Result<ModelConfig, String> {
    let shape = |k: &str| -> Result<Vec<usize>, String> {
        t.get(k)
            .map(|x| x.dims().to_vec())
            .ok_or_else(|| format!("no tensor {k}: not a GCDance SeqModel state_dict"))
    };
    let ip = shape("network.body_net.input_projection.weight")?;
    if ip.len() != 2 || ip[1] != crate::config::BODY_FEATS {
        return Err(format!(
            "network.body_net.input_projection.weight is {ip:?}, expected [latent_dim, 139]"
        ));
    }
    let layers = (0..)
        .take_while(|i| {
            t.contains_key(&format!(
                "network.body_net.seqTransDecoder.stack.{i}.linear1.weight"
            ))
        })
        .count();
    if layers == 0 {
        return Err("no decoder layers (network.body_net.seqTransDecoder.stack.0.*)".into());
    }
    let ff = shape("network.body_net.seqTransDecoder.stack.0.linear1.weight")?[0];
    let seq = shape("network.body_net.null_cond_embed")?;
    let cond = shape("cond_hand.weight")?;
    let official = ModelConfig::official();
    let cfg = ModelConfig {
        seq_len: *seq.get(1).ok_or("null_cond_embed is not (1, L, d)")?,
        latent_dim: ip[0],
        ff_size: ff,
        num_layers: layers,
        num_heads: heads.unwrap_or(official.num_heads),
        dropout: official.dropout,
        cond_feature_dim: *cond.get(1).ok_or("cond_hand.weight is not 2-D")?,
        features: official.features,
    };
    cfg.validate().map_err(|e| {
        format!("no config metadata; config inferred from the shapes is invalid: {e} (give the head count if it is not 8)")
    })?;
    Ok(cfg)
}

/// Write a checkpoint as safetensors with the config (and genre table) in it.
pub fn save_safetensors(
    path: &Path,
    tensors: &HashMap<String, Tensor>,
    config: &ModelConfig,
    genres: Option<&GenreTable>,
) -> Result<(), GcDanceError> {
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
) -> Result<ConvertSummary, GcDanceError> {
    convert_with_heads(input, output, genre_table, None)
}

/// [`convert`] with the head count for inputs without config metadata (see
/// [`infer_config`]); the written config records it.
pub fn convert_with_heads(
    input: &Path,
    output: &Path,
    genre_table: Option<&Path>,
    heads: Option<usize>,
) -> Result<ConvertSummary, GcDanceError> {
    let (mut tensors, meta) = read_tensors(input)?;
    let config = config_of(input, &tensors, &meta, heads)?;
    let ck = Checkpoint::from_config(input, tensors.clone(), config, &Device::Cpu)?;
    let table = match genre_table {
        Some(p) => Some(
            GenreTable::load(p).map_err(|source| GcDanceError::CheckpointGenre {
                path: p.to_path_buf(),
                source: Box::new(source),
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
