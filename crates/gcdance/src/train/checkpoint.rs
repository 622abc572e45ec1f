//! Training checkpoints: a folder `step-NNNNNNNN/` with
//!
//! - `model.safetensors`: live weights, official state-dict names, model config JSON in the
//!   `config` metadata entry (what the model loader reads), plus the genre text table used in
//!   training (tensor `genre_embeddings`) and a `wav2clip` metadata entry saying whether the
//!   music condition had Wav2CLIP features (`features`), none (`zeros`) or some (`mixed`);
//! - `ema.safetensors`: EMA weights, same names and metadata (load this one for inference,
//!   e.g. `dancebot generate --checkpoint <folder>`; upstream's `ema_state_dict`);
//! - `optimizer.safetensors`: every optimizer moment, keyed `<param>/<m|v|n|prev_grad>`;
//! - `config.json`: [`CheckpointState`]: training config, step, data cursor, random stream
//!   position, MTL state and per-parameter optimizer step counts.
//!
//! Resume restores all four, fixing upstream's resume (spec §9.15: it loaded the EMA weights
//! into the live model, restarted the EMA from the fresh init and dropped the optimizer
//! state). The folder is written under a temporary name and renamed, so a crash mid-write
//! never leaves a half checkpoint under the final name.

use super::mtl::MtlState;
use super::optim::Optimizer;
use super::trainer::{DataCursor, Denoiser, RngState, TrainConfig, Trainer};
use crate::genre::{GenreTable, N_GENRES};
use crate::GcDanceError;
use candle_core::{Device, Tensor};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

/// Bumped when the layout changes.
pub const CHECKPOINT_FORMAT: u32 = 1;

/// `config.json` of a checkpoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckpointState {
    pub format: u32,
    pub step: u64,
    pub train: TrainConfig,
    /// The model's own config JSON (opaque here; the model code parses it).
    pub model_config: serde_json::Value,
    pub cursor: DataCursor,
    pub rng: RngState,
    pub mtl: MtlState,
    pub optimizer_steps: BTreeMap<String, u64>,
}

/// A checkpoint read back from disk.
pub struct Checkpoint {
    pub dir: PathBuf,
    pub state: CheckpointState,
    /// Live weights (the genre table is split off into `genre_table`).
    pub model: HashMap<String, Tensor>,
    pub ema: HashMap<String, Tensor>,
    pub optimizer: HashMap<String, Tensor>,
    /// The genre text table training used, when the checkpoint carries one.
    pub genre_table: Option<GenreTable>,
}

/// Whether the music condition of the training data carried Wav2CLIP features.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Wav2ClipUse {
    /// Every clip had precomputed Wav2CLIP features.
    #[default]
    Features,
    /// No clip had them: that part of the condition was zero throughout training, so
    /// sampling must feed zeros there too.
    Zeros,
    /// Some clips had them.
    Mixed,
}

impl Wav2ClipUse {
    /// From the dataset's counts.
    pub fn from_counts(clips: usize, missing: usize) -> Self {
        match missing {
            0 => Self::Features,
            m if m >= clips => Self::Zeros,
            _ => Self::Mixed,
        }
    }

    /// The `wav2clip` metadata value.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Features => "features",
            Self::Zeros => "zeros",
            Self::Mixed => "mixed",
        }
    }
}

/// What a checkpoint carries besides the trainer's state, so that the weights files can be
/// sampled from directly.
#[derive(Debug, Clone, Default)]
pub struct SaveExtras {
    pub genre_table: Option<GenreTable>,
    pub wav2clip: Wav2ClipUse,
}

/// The file to sample from: `ema.safetensors` inside a training checkpoint folder, else
/// `path` itself.
pub fn inference_weights(path: &Path) -> PathBuf {
    let ema = path.join("ema.safetensors");
    if path.is_dir() && ema.is_file() {
        ema
    } else {
        path.to_path_buf()
    }
}

/// True when `weights` (a `.safetensors` file) was written by training on data without
/// Wav2CLIP features (metadata `wav2clip = zeros`): the sampler must then feed zeros for
/// that part of the condition, as training did. False for anything else (official `.pt`,
/// converted checkpoints, unreadable files).
pub fn trained_without_wav2clip(weights: &Path) -> bool {
    read_metadata(weights)
        .ok()
        .and_then(|m| m.get("wav2clip").cloned())
        .is_some_and(|v| v == Wav2ClipUse::Zeros.as_str())
}

/// The string metadata of a safetensors file, from its header only.
pub fn read_metadata(path: &Path) -> Result<HashMap<String, String>, GcDanceError> {
    use std::io::Read;
    let mut f = std::fs::File::open(path).map_err(io(path))?;
    let mut len = [0u8; 8];
    f.read_exact(&mut len).map_err(io(path))?;
    let n = u64::from_le_bytes(len);
    if n > 100 << 20 {
        return Err(bad(path, format!("safetensors header of {n} bytes")));
    }
    let mut header = vec![0u8; n as usize];
    f.read_exact(&mut header).map_err(io(path))?;
    let v: serde_json::Value = serde_json::from_slice(&header)
        .map_err(|e| bad(path, format!("safetensors header: {e}")))?;
    Ok(v.get("__metadata__")
        .and_then(|m| m.as_object())
        .map(|m| {
            m.iter()
                .filter_map(|(k, v)| Some((k.clone(), v.as_str()?.to_string())))
                .collect()
        })
        .unwrap_or_default())
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> GcDanceError + '_ {
    move |source| GcDanceError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn bad(path: &Path, problem: impl Into<String>) -> GcDanceError {
    GcDanceError::TrainCheckpoint {
        path: path.to_path_buf(),
        problem: problem.into(),
    }
}

fn write_safetensors(
    path: &Path,
    tensors: &HashMap<String, Tensor>,
    meta: Option<HashMap<String, String>>,
) -> Result<(), GcDanceError> {
    let mut sorted: Vec<(&String, &Tensor)> = tensors.iter().collect();
    sorted.sort_by(|a, b| a.0.cmp(b.0));
    safetensors::serialize_to_file(sorted, meta, path).map_err(|e| bad(path, e.to_string()))
}

fn read_safetensors(path: &Path, device: &Device) -> Result<HashMap<String, Tensor>, GcDanceError> {
    if !path.exists() {
        return Err(bad(path, "missing"));
    }
    candle_core::safetensors::load(path, device).map_err(|e| bad(path, e.to_string()))
}

/// Name of the checkpoint folder for a step.
pub fn checkpoint_name(step: u64) -> String {
    format!("step-{step:08}")
}

/// Writes a checkpoint of `trainer` into `out/step-NNNNNNNN/` and returns that folder.
/// `model_config` is the model's config JSON string (stored as safetensors metadata too).
pub fn save<M: Denoiser>(
    trainer: &Trainer<M>,
    model_config: &str,
    out: &Path,
) -> Result<PathBuf, GcDanceError> {
    save_with(trainer, model_config, &SaveExtras::default(), out)
}

/// [`save`] with the genre table and the Wav2CLIP note in the weights files.
pub fn save_with<M: Denoiser>(
    trainer: &Trainer<M>,
    model_config: &str,
    extras: &SaveExtras,
    out: &Path,
) -> Result<PathBuf, GcDanceError> {
    std::fs::create_dir_all(out).map_err(io(out))?;
    let final_dir = out.join(checkpoint_name(trainer.step));
    let tmp = out.join(format!(".{}.tmp", checkpoint_name(trainer.step)));
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp).map_err(io(&tmp))?;
    }
    std::fs::create_dir_all(&tmp).map_err(io(&tmp))?;
    let meta = Some(HashMap::from([
        ("config".to_string(), model_config.to_string()),
        ("format".to_string(), "dancebot-gcdance/1".to_string()),
        ("wav2clip".to_string(), extras.wav2clip.as_str().to_string()),
    ]));
    let table = match &extras.genre_table {
        Some(g) => Some(Tensor::from_vec(
            g.as_slice().to_vec(),
            (N_GENRES, g.width()),
            &Device::Cpu,
        )?),
        None => None,
    };
    let with_table = |mut m: HashMap<String, Tensor>| {
        if let Some(t) = &table {
            m.insert(GenreTable::KEY.to_string(), t.clone());
        }
        m
    };
    let weights: HashMap<String, Tensor> = trainer
        .params()
        .iter()
        .map(|(n, v)| (n.clone(), v.as_tensor().clone()))
        .collect();
    write_safetensors(
        &tmp.join("model.safetensors"),
        &with_table(weights),
        meta.clone(),
    )?;
    write_safetensors(
        &tmp.join("ema.safetensors"),
        &with_table(trainer.ema.tensors()),
        meta,
    )?;
    write_safetensors(
        &tmp.join("optimizer.safetensors"),
        &trainer.optim.state_tensors(),
        None,
    )?;
    let model_config: serde_json::Value = serde_json::from_str(model_config)
        .map_err(|e| bad(&tmp, format!("model config is not JSON: {e}")))?;
    let state = CheckpointState {
        format: CHECKPOINT_FORMAT,
        step: trainer.step,
        train: trainer.cfg.clone(),
        model_config,
        cursor: trainer.cursor,
        rng: trainer.rng_state(),
        mtl: trainer.mtl_state.clone(),
        optimizer_steps: trainer.optim.steps(),
    };
    let json = serde_json::to_string_pretty(&state).map_err(|e| bad(&tmp, e.to_string()))?;
    let cfg_path = tmp.join("config.json");
    std::fs::write(&cfg_path, json).map_err(io(&cfg_path))?;
    if final_dir.exists() {
        std::fs::remove_dir_all(&final_dir).map_err(io(&final_dir))?;
    }
    std::fs::rename(&tmp, &final_dir).map_err(io(&final_dir))?;
    Ok(final_dir)
}

/// Reads a checkpoint folder.
pub fn load(dir: &Path, device: &Device) -> Result<Checkpoint, GcDanceError> {
    let cfg_path = dir.join("config.json");
    let text = std::fs::read_to_string(&cfg_path).map_err(io(&cfg_path))?;
    let state: CheckpointState =
        serde_json::from_str(&text).map_err(|e| bad(&cfg_path, e.to_string()))?;
    if state.format != CHECKPOINT_FORMAT {
        return Err(bad(
            &cfg_path,
            format!(
                "checkpoint format {} (this build reads {CHECKPOINT_FORMAT})",
                state.format
            ),
        ));
    }
    let model_path = dir.join("model.safetensors");
    let mut model = read_safetensors(&model_path, device)?;
    let mut ema = read_safetensors(&dir.join("ema.safetensors"), device)?;
    ema.remove(GenreTable::KEY);
    let genre_table = match model.remove(GenreTable::KEY) {
        Some(t) => {
            let width = t.dim(1).unwrap_or(0);
            let data = t.flatten_all()?.to_vec1::<f32>()?;
            Some(
                GenreTable::new(width, data)
                    .map_err(|e| bad(&model_path, format!("genre table: {e}")))?,
            )
        }
        None => None,
    };
    Ok(Checkpoint {
        dir: dir.to_path_buf(),
        model,
        ema,
        optimizer: read_safetensors(&dir.join("optimizer.safetensors"), device)?,
        genre_table,
        state,
    })
}

/// The newest `step-*` checkpoint under `out`, if any.
pub fn latest(out: &Path) -> Option<PathBuf> {
    let rd = std::fs::read_dir(out).ok()?;
    rd.filter_map(|e| e.ok())
        .filter(|e| {
            e.file_name().to_string_lossy().starts_with("step-")
                && e.path().join("config.json").exists()
        })
        .map(|e| e.path())
        .max()
}

impl<M: Denoiser> Trainer<M> {
    /// Restores live weights, EMA, optimizer, step, data cursor, random stream and MTL state
    /// from `ckpt` into a trainer built with the same model shape.
    pub fn restore(&mut self, ckpt: &Checkpoint) -> Result<(), GcDanceError> {
        let dir = &ckpt.dir;
        for (name, var) in self.params() {
            let t = ckpt
                .model
                .get(name)
                .ok_or_else(|| bad(dir, format!("model.safetensors has no tensor {name}")))?;
            if t.dims() != var.as_tensor().dims() {
                return Err(bad(
                    dir,
                    format!(
                        "{name} has shape {:?} in the checkpoint, {:?} in the model",
                        t.dims(),
                        var.as_tensor().dims()
                    ),
                ));
            }
            var.set(&t.to_device(var.device())?)?;
        }
        if ckpt.model.len() != self.params().len() {
            return Err(bad(
                dir,
                format!(
                    "checkpoint has {} tensors, the model {}",
                    ckpt.model.len(),
                    self.params().len()
                ),
            ));
        }
        let params = self.params().to_vec();
        self.ema = super::ema::Ema::restore(&params, ckpt.state.train.ema_decay, &ckpt.ema)
            .map_err(|e| bad(dir, e))?;
        self.optim = Optimizer::restore(
            ckpt.state.train.optimizer.clone(),
            &ckpt.optimizer,
            &ckpt.state.optimizer_steps,
        )
        .map_err(|e| bad(dir, e))?;
        self.cfg = ckpt.state.train.clone();
        self.step = ckpt.state.step;
        self.cursor = ckpt.state.cursor;
        self.mtl_state = ckpt.state.mtl.clone();
        self.set_rng_state(&ckpt.state.rng)
            .map_err(|e| bad(dir, e))?;
        Ok(())
    }
}
