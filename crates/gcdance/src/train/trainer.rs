//! One optimizer step of GCDance training (EDGE/GC `train_loop` + `p_losses`, spec §6) and
//! the state that must survive a resume.
//!
//! Per step: t ~ U{0..999} per sample, ε ~ N(0, I), music kept per sample with probability
//! 1 − 0.25, independently for the body and the hand decoder (as upstream); x_t = q_sample;
//! x̂0 = model(x_t); the four losses; per-task gradients over all parameters (one backward
//! pass per task for Aligned/Nash, one for the fixed weights); task weights; the combined
//! gradient Σ wᵢ gᵢ goes to the optimizer; then the EMA.
//!
//! Every random draw comes from one ChaCha8 stream whose position is checkpointed (model
//! dropout included: the forward pass draws its masks from a stream seeded off it, see
//! [`crate::model::dropout`]), and the data order is a pure function of (seed, epoch), so a resumed
//! run repeats the uninterrupted one bit for bit on CPU.

use super::ema::{Ema, EMA_DECAY};
use super::fk::SmplxFk;
use super::losses::{diffusion_losses, EDGE_WEIGHTS};
use super::mtl::{task_weights, Gram, MtlMethod, MtlState};
use super::optim::{OptimConfig, Optimizer};
use crate::diffusion::Schedule;
use crate::model::dropout;
use candle_core::{backprop::GradStore, DType, Device, Result, Tensor, Var};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Chunk length of the flattened task gradients: the Gram matrix sums f32 dot products of
/// this many elements, then the chunks in f64.
const GRAM_CHUNK: usize = 1 << 16;

/// Number of diffusion steps (spec §5).
pub const N_TIMESTEPS: usize = 1000;

/// The denoiser as training sees it: x̂0 from (x_t, music, t, text) with per-sample keep
/// masks (1 = keep the music condition, 0 = null embeddings) for the body and hand decoders.
pub trait Denoiser {
    fn denoise(
        &self,
        x_t: &Tensor,
        cond: &Tensor,
        t: &[i64],
        text: &Tensor,
        keep_body: &Tensor,
        keep_hand: &Tensor,
    ) -> Result<Tensor>;
}

impl Denoiser for crate::model::SeqModel {
    fn denoise(
        &self,
        x_t: &Tensor,
        cond: &Tensor,
        t: &[i64],
        text: &Tensor,
        keep_body: &Tensor,
        keep_hand: &Tensor,
    ) -> Result<Tensor> {
        self.forward_masked(x_t, cond, t, text, keep_body, keep_hand, None)
    }
}

/// Training hyper-parameters (saved in every checkpoint).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    pub mtl: MtlMethod,
    pub optimizer: OptimConfig,
    pub batch_size: usize,
    pub ema_decay: f64,
    /// Probability of dropping the music condition per sample (classifier-free guidance).
    pub cond_drop_prob: f64,
    pub seed: u64,
}

impl Default for TrainConfig {
    /// The official recipe: Adan, EMA 0.9999, condition dropout 0.25; Nash-MTL as the
    /// official default `--mtl_method` (here really applied); batch 60 (release snapshot).
    fn default() -> Self {
        Self {
            mtl: MtlMethod::Nash,
            optimizer: OptimConfig::adan(),
            batch_size: 60,
            ema_decay: EMA_DECAY,
            cond_drop_prob: 0.25,
            seed: 0,
        }
    }
}

/// One batch: motion (B, 120, 319), music condition (B, 120, C), text vector (B, D).
pub struct Batch {
    pub motion: Tensor,
    pub cond: Tensor,
    pub text: Tensor,
}

/// What one step did.
#[derive(Debug, Clone, Serialize)]
pub struct StepReport {
    /// Steps completed after this one.
    pub step: u64,
    /// Raw task losses [simple, vel, fk, foot].
    pub losses: Vec<f64>,
    /// Task weights applied to the gradients.
    pub weights: Vec<f64>,
    /// Σ wᵢ Lᵢ.
    pub total: f64,
}

/// Position of the ChaCha8 stream (enough to recreate it exactly).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RngState {
    pub seed: [u8; 32],
    pub stream: u64,
    /// u128 word position, as a decimal string (JSON numbers are f64).
    pub word_pos: String,
}

/// Where in the shuffled data the run is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct DataCursor {
    pub epoch: u64,
    /// Index into this epoch's permutation of the next window.
    pub pos: usize,
}

/// The trainer: model, its named parameters, optimizer, EMA and all resumable state.
pub struct Trainer<M> {
    pub model: M,
    params: Vec<(String, Var)>,
    pub ema: Ema,
    pub optim: Optimizer,
    pub mtl_state: MtlState,
    rng: ChaCha8Rng,
    pub step: u64,
    pub cursor: DataCursor,
    pub cfg: TrainConfig,
    schedule: Schedule,
    fk: SmplxFk,
    device: Device,
}

impl<M: Denoiser> Trainer<M> {
    /// A fresh run. `params` are all trainable tensors with their state-dict names (e.g.
    /// `VarMap::data()`); they are sorted by name so every reduction runs in a fixed order.
    pub fn new(
        model: M,
        mut params: Vec<(String, Var)>,
        cfg: TrainConfig,
        device: &Device,
    ) -> Result<Self> {
        params.sort_by(|a, b| a.0.cmp(&b.0));
        Ok(Self {
            ema: Ema::new(&params, cfg.ema_decay)?,
            optim: Optimizer::new(cfg.optimizer.clone()),
            mtl_state: MtlState::default(),
            rng: ChaCha8Rng::seed_from_u64(cfg.seed),
            step: 0,
            cursor: DataCursor::default(),
            schedule: Schedule::cosine(N_TIMESTEPS),
            fk: SmplxFk::new(device)?,
            device: device.clone(),
            model,
            params,
            cfg,
        })
    }

    /// The trainable parameters, sorted by name.
    pub fn params(&self) -> &[(String, Var)] {
        &self.params
    }

    pub fn device(&self) -> &Device {
        &self.device
    }

    /// Current position of the random stream.
    pub fn rng_state(&self) -> RngState {
        RngState {
            seed: self.rng.get_seed(),
            stream: self.rng.get_stream(),
            word_pos: self.rng.get_word_pos().to_string(),
        }
    }

    /// Puts the random stream back where [`Self::rng_state`] was taken.
    pub fn set_rng_state(&mut self, s: &RngState) -> std::result::Result<(), String> {
        let pos: u128 = s
            .word_pos
            .parse()
            .map_err(|e| format!("rng word_pos {:?}: {e}", s.word_pos))?;
        let mut rng = ChaCha8Rng::from_seed(s.seed);
        rng.set_stream(s.stream);
        rng.set_word_pos(pos);
        self.rng = rng;
        Ok(())
    }

    /// Standard normal values (Box–Muller on the trainer's stream).
    fn randn(&mut self, n: usize) -> Vec<f32> {
        let mut out = Vec::with_capacity(n + 1);
        while out.len() < n {
            let u1: f64 = 1.0 - self.rng.random::<f64>(); // (0, 1]
            let u2: f64 = self.rng.random::<f64>();
            let r = (-2.0 * u1.ln()).sqrt();
            let a = 2.0 * std::f64::consts::PI * u2;
            out.push((r * a.cos()) as f32);
            out.push((r * a.sin()) as f32);
        }
        out.truncate(n);
        out
    }

    fn keep_mask(&mut self, b: usize) -> Result<Tensor> {
        let p = self.cfg.cond_drop_prob;
        let keep: Vec<f32> = (0..b)
            .map(|_| {
                if self.rng.random::<f64>() < 1.0 - p {
                    1.0
                } else {
                    0.0
                }
            })
            .collect();
        Tensor::from_vec(keep, b, &self.device)
    }

    /// The next batch's window indices: a fresh permutation of `n_items` per epoch (a pure
    /// function of seed and epoch), batches of `batch_size`, the last partial batch dropped.
    pub fn next_indices(&mut self, n_items: usize) -> std::result::Result<Vec<usize>, String> {
        let bs = self.cfg.batch_size;
        if bs == 0 || n_items < bs {
            return Err(format!(
                "{n_items} training windows are fewer than one batch of {bs}"
            ));
        }
        if self.cursor.pos + bs > n_items {
            self.cursor = DataCursor {
                epoch: self.cursor.epoch + 1,
                pos: 0,
            };
        }
        let perm = epoch_permutation(self.cfg.seed, self.cursor.epoch, n_items);
        let out = perm[self.cursor.pos..self.cursor.pos + bs].to_vec();
        self.cursor.pos += bs;
        Ok(out)
    }

    /// One optimizer step on `batch`.
    pub fn step(&mut self, batch: &Batch) -> Result<StepReport> {
        let (b, l, c) = batch.motion.dims3()?;
        let t: Vec<i64> = (0..b)
            .map(|_| self.rng.random_range(0..N_TIMESTEPS as i64))
            .collect();
        let noise = Tensor::from_vec(self.randn(b * l * c), (b, l, c), &self.device)?;
        let keep_body = self.keep_mask(b)?;
        let keep_hand = self.keep_mask(b)?;
        let x_t = self.schedule.q_sample(&batch.motion, &t, &noise)?;
        // model dropout draws from a stream seeded off ours (one draw per step)
        let dropout_seed: u64 = self.rng.random();
        let pred = {
            let _seeded = dropout::seeded(dropout_seed);
            self.model
                .denoise(&x_t, &batch.cond, &t, &batch.text, &keep_body, &keep_hand)?
        };
        let losses = diffusion_losses(&self.fk, &pred, &batch.motion, None)?;
        let values = losses.values()?;
        let (weights, grads) = match self.cfg.mtl {
            MtlMethod::Fixed => {
                let w = task_weights(MtlMethod::Fixed, None, losses.len(), &mut self.mtl_state);
                let store = losses.weighted_sum(&w)?.backward()?;
                (w, self.collect(&store))
            }
            method => {
                // one backward pass per task; each task's gradient flattened into one row
                // right away (its GradStore is freed before the next pass)
                let mut present = vec![false; self.params.len()];
                let rows = losses
                    .tasks
                    .iter()
                    .map(|l| self.flat_grad(&l.backward()?, &mut present))
                    .collect::<Result<Vec<_>>>()?;
                // G as (chunks, k, GRAM_CHUNK): the Gram matrix is one batched matmul,
                // accumulated over chunks in f64
                let g = Tensor::stack(&rows, 1)?;
                drop(rows);
                let gram: Gram = g
                    .matmul(&g.transpose(1, 2)?)?
                    .to_dtype(DType::F64)?
                    .sum(0)?
                    .to_vec2()?;
                let w = task_weights(method, Some(&gram), losses.len(), &mut self.mtl_state);
                let wt = Tensor::from_vec(
                    w.iter().map(|&x| x as f32).collect::<Vec<_>>(),
                    (1, 1, w.len()),
                    &self.device,
                )?;
                let combined = wt.broadcast_matmul(&g)?.flatten_all()?; // Σ wᵢ gᵢ
                (w, self.unflatten(&combined, &present)?)
            }
        };
        self.optim.step(&self.params, &grads)?;
        self.ema.update(&self.params)?;
        self.step += 1;
        let total = values.iter().zip(&weights).map(|(l, w)| l * w).sum();
        Ok(StepReport {
            step: self.step,
            losses: values,
            weights,
            total,
        })
    }

    /// All parameters' gradients in `store`, flattened and concatenated in parameter order
    /// (zeros where a parameter has none; `present` records which have one), zero-padded to
    /// whole chunks: one row of G as (chunks, GRAM_CHUNK). One such row per task turns the
    /// Gram matrix and the combination into one matmul each, instead of a few small ops
    /// per parameter and task.
    fn flat_grad(&self, store: &GradStore, present: &mut [bool]) -> Result<Tensor> {
        let mut parts = Vec::with_capacity(self.params.len() + 1);
        let mut n = 0;
        for ((_, v), seen) in self.params.iter().zip(present.iter_mut()) {
            let t = v.as_tensor();
            n += t.elem_count();
            parts.push(match store.get(t) {
                Some(g) => {
                    *seen = true;
                    g.flatten_all()?
                }
                None => t.zeros_like()?.flatten_all()?,
            });
        }
        let chunks = n.div_ceil(GRAM_CHUNK).max(1);
        if chunks * GRAM_CHUNK > n {
            parts.push(Tensor::zeros(
                chunks * GRAM_CHUNK - n,
                DType::F32,
                &self.device,
            )?);
        }
        Tensor::cat(&parts, 0)?.reshape((chunks, GRAM_CHUNK))
    }

    /// Splits a flat (padded) vector back into per-parameter tensors (parameter order and
    /// shapes); None for parameters no task reached, which the optimizer then skips.
    fn unflatten(&self, flat: &Tensor, present: &[bool]) -> Result<Vec<Option<Tensor>>> {
        let mut off = 0;
        self.params
            .iter()
            .zip(present)
            .map(|((_, v), &seen)| {
                let n = v.as_tensor().elem_count();
                let t = flat.narrow(0, off, n)?.reshape(v.as_tensor().shape())?;
                off += n;
                Ok(seen.then_some(t))
            })
            .collect()
    }

    fn collect(&self, store: &GradStore) -> Vec<Option<Tensor>> {
        self.params
            .iter()
            .map(|(_, v)| store.get(v.as_tensor()).cloned())
            .collect()
    }
}

/// The fixed weights, for reporting before the first step.
pub fn fixed_weights() -> Vec<f64> {
    EDGE_WEIGHTS.to_vec()
}

/// Deterministic Fisher–Yates permutation for one epoch.
pub fn epoch_permutation(seed: u64, epoch: u64, n: usize) -> Vec<usize> {
    let mut rng =
        ChaCha8Rng::seed_from_u64(seed ^ epoch.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0x5EED);
    let mut p: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        let j = rng.random_range(0..=i);
        p.swap(i, j);
    }
    p
}

/// `G Gᵀ` of the per-task gradients (`per_task[task][param]`), accumulated in f64 over
/// parameters; a missing gradient counts as zero.
#[allow(clippy::needless_range_loop)] // p indexes parameters across all tasks
pub fn gram_matrix(per_task: &[Vec<Option<Tensor>>]) -> Result<Gram> {
    let k = per_task.len();
    let n_params = per_task.first().map_or(0, |g| g.len());
    let mut gram = vec![vec![0.0f64; k]; k];
    for p in 0..n_params {
        let present: Vec<usize> = (0..k).filter(|&i| per_task[i][p].is_some()).collect();
        if present.is_empty() {
            continue;
        }
        let rows = present
            .iter()
            .map(|&i| per_task[i][p].as_ref().expect("present").flatten_all())
            .collect::<Result<Vec<_>>>()?;
        let g = Tensor::stack(&rows, 0)?; // (k', n)
        let m: Vec<Vec<f64>> = g.matmul(&g.t()?)?.to_dtype(DType::F64)?.to_vec2()?;
        for (a, &i) in present.iter().enumerate() {
            for (bb, &j) in present.iter().enumerate() {
                gram[i][j] += m[a][bb];
            }
        }
    }
    Ok(gram)
}

/// Σ wᵢ gᵢ per parameter (None where no task has a gradient).
pub fn combine(per_task: &[Vec<Option<Tensor>>], w: &[f64]) -> Result<Vec<Option<Tensor>>> {
    let n_params = per_task.first().map_or(0, |g| g.len());
    (0..n_params)
        .map(|p| {
            let mut acc: Option<Tensor> = None;
            for (i, g) in per_task.iter().enumerate() {
                if let Some(g) = &g[p] {
                    let term = g.affine(w[i], 0.0)?;
                    acc = Some(match acc {
                        None => term,
                        Some(a) => (a + term)?,
                    });
                }
            }
            Ok(acc)
        })
        .collect()
}
