//! `SeqModel` (spec §4): a body decoder and a hand decoder, each a stack of FiLM
//! transformer decoder layers cross-attending to 120 music tokens + 1 text token + 2 time
//! tokens; the hand decoder is conditioned on the body decoder's output. The network
//! predicts x0. Tensor names follow the official `state_dict`.

mod attention_cpu;
mod cpu_ops;
pub mod dropout;
pub mod layers;

pub use layers::Ops;

use crate::config::{ModelConfig, BODY_FEATS, COND_HAND_WIDTH, HAND_FEATS, NFEATS, STFT_WIDTH};
use candle_core::{DType, Device, Module, Result, Tensor};
use candle_nn::{Init, LayerNorm, VarBuilder};
use layers::{apply_ln, layer_norm, linear, mish, CrossMemory, DecoderLayer, Dense, Rotary};
use std::collections::BTreeMap;

/// Named intermediate tensors of one forward pass ("body.l0_sa_out", ...), for parity tests.
pub type Trace = BTreeMap<String, Tensor>;

/// Classifier-free guidance weight of the official sampler.
pub const GUIDANCE_WEIGHT: f64 = 2.7;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Branch {
    Body,
    Hand,
}

/// Step-invariant cross-attention memory of one decoder (see [`Decoder::prepare`]).
#[derive(Debug, Clone)]
struct MemoryCache {
    /// Pooled music hidden after the keep/null mix, (B, d).
    c_hid: Tensor,
    /// Raw text vector (B, d), for the gated FiLM.
    text: Tensor,
    /// Number of cached memory rows (L music + 1 text); the time tokens follow.
    rows: usize,
    /// Per layer: K-projection of RoPE(rows) and V-projection of rows, (B, rows, d).
    k: Vec<Tensor>,
    v: Vec<Tensor>,
}

/// What stays the same across the sampling steps of one batch: the body decoder's music
/// and text memory (keys/values of every layer), and `cond_hand(cond)`. Build it with
/// [`SeqModel::prepare`] or [`SeqModel::prepare_guided`].
#[derive(Debug, Clone)]
pub struct Prepared {
    body: MemoryCache,
    cond_hand: Tensor,
    text: Tensor,
    keep_hand: Tensor,
    /// Batch of the caller's x: the cache holds `copies` × that (2 for guidance).
    copies: usize,
}

/// `DanceDecoder` (body) / `DanceDecoder_hand` (hand).
#[derive(Debug, Clone)]
struct Decoder {
    branch: Branch,
    latent: usize,
    input_projection: Dense,
    cond_basic: Option<Dense>,
    cond_mlp: (Dense, Dense),
    text_mlp: (Dense, Dense),
    time_mlp: Dense,
    to_time_cond: Dense,
    to_time_tokens: Dense,
    null_cond_embed: Tensor,
    null_cond_hidden: Tensor,
    norm_cond: LayerNorm,
    nacp: (LayerNorm, Dense, Dense),
    layers: Vec<DecoderLayer>,
    final_layer: Dense,
    rotary: Rotary,
}

fn read_freqs(vb: &VarBuilder, d: usize) -> Result<Option<Vec<f32>>> {
    if vb.contains_tensor("rotary.freqs") {
        Ok(Some(vb.get(d / 2, "rotary.freqs")?.to_vec1::<f32>()?))
    } else {
        Ok(None)
    }
}

impl Decoder {
    fn new(cfg: &ModelConfig, branch: Branch, vb: VarBuilder) -> Result<Self> {
        let d = cfg.latent_dim;
        let (in_feats, cond_mlp_name, cond_in) = match branch {
            Branch::Body => (BODY_FEATS, "cond_mlp_basic", d),
            Branch::Hand => (HAND_FEATS, "cond_mlp", BODY_FEATS + COND_HAND_WIDTH),
        };
        let cond_basic = match branch {
            Branch::Body => Some(linear(STFT_WIDTH, d, vb.pp("cond_basic"))?),
            Branch::Hand => None,
        };
        let mlp = |name: &str, i: usize| -> Result<(Dense, Dense)> {
            Ok((
                linear(i, d, vb.pp(name).pp("0"))?,
                linear(d, d, vb.pp(name).pp("2"))?,
            ))
        };
        let stack = vb.pp("seqTransDecoder").pp("stack");
        let layers = (0..cfg.num_layers)
            .map(|i| DecoderLayer::new(cfg, stack.pp(i.to_string())))
            .collect::<Result<Vec<_>>>()?;
        let rotary = Rotary::new(cfg, read_freqs(&vb, d)?, vb.device())?;
        let randn = Init::Randn {
            mean: 0.0,
            stdev: 1.0,
        };
        Ok(Decoder {
            branch,
            latent: d,
            input_projection: linear(in_feats, d, vb.pp("input_projection"))?,
            cond_basic,
            cond_mlp: mlp(cond_mlp_name, cond_in)?,
            text_mlp: mlp("text_mlp", d)?,
            time_mlp: linear(d, 4 * d, vb.pp("time_mlp").pp("1"))?,
            to_time_cond: linear(4 * d, d, vb.pp("to_time_cond").pp("0"))?,
            to_time_tokens: linear(4 * d, 2 * d, vb.pp("to_time_tokens").pp("0"))?,
            null_cond_embed: vb.get_with_hints((1, cfg.seq_len, d), "null_cond_embed", randn)?,
            null_cond_hidden: vb.get_with_hints((1, d), "null_cond_hidden", randn)?,
            norm_cond: layer_norm(d, vb.pp("norm_cond"))?,
            nacp: (
                layer_norm(d, vb.pp("non_attn_cond_projection").pp("0"))?,
                linear(d, d, vb.pp("non_attn_cond_projection").pp("1"))?,
                linear(d, d, vb.pp("non_attn_cond_projection").pp("3"))?,
            ),
            layers,
            final_layer: linear(d, in_feats, vb.pp("final_layer"))?,
            rotary,
        })
    }

    /// Music tokens (B, L, d) and the pooled hidden (raw, and after the keep/null mix).
    fn music_tokens(
        &self,
        cond: &Tensor,
        keep: &Tensor,
        ops: Ops,
    ) -> Result<(Tensor, Tensor, Tensor)> {
        let d = self.latent;
        let b = cond.dim(0)?;
        let m = match &self.cond_basic {
            Some(cb) => {
                let w2c = cond.narrow(2, 0, d)?;
                let stft = cond.narrow(2, d, STFT_WIDTH)?;
                (w2c + cb.forward(&stft.contiguous()?)?)?
            }
            None => cond.clone(),
        };
        let c_tok = self
            .cond_mlp
            .1
            .forward(&self.cond_mlp.0.forward(&m.contiguous()?)?.relu()?)?;
        let keep3 = keep.reshape((b, 1, 1))?;
        let drop3 = (1.0 - &keep3)?;
        let c_tok = (c_tok.broadcast_mul(&keep3)? + self.null_cond_embed.broadcast_mul(&drop3)?)?;

        let pooled = c_tok.mean(1)?;
        let c_hid = apply_ln(&self.nacp.0, &pooled, ops)?;
        let c_hid_raw = self.nacp.2.forward(&self.nacp.1.forward(&c_hid)?.silu()?)?;
        let keep2 = keep.reshape((b, 1))?;
        let drop2 = (1.0 - &keep2)?;
        let c_hid =
            (c_hid_raw.broadcast_mul(&keep2)? + self.null_cond_hidden.broadcast_mul(&drop2)?)?;
        Ok((c_tok, c_hid_raw, c_hid))
    }

    fn text_token(&self, text: &Tensor) -> Result<Tensor> {
        self.text_mlp
            .1
            .forward(&self.text_mlp.0.forward(text)?.relu()?)?
            .unsqueeze(1)
    }

    /// The step-invariant part of the memory: music and text rows (LayerNorm is per token,
    /// RoPE per position, so those rows of norm_cond(memory) and their cross-attention
    /// keys/values are the same at every sampling step).
    fn prepare(
        &self,
        cond: &Tensor,
        text: &Tensor,
        keep: &Tensor,
        ops: Ops,
    ) -> Result<MemoryCache> {
        let (c_tok, _, c_hid) = self.music_tokens(cond, keep, ops)?;
        let rows = Tensor::cat(&[&c_tok, &self.text_token(text)?], 1)?;
        let rows = apply_ln(&self.norm_cond, &rows, ops)?;
        let rows_rot = self.rotary.apply(&rows, ops)?;
        let mut k = Vec::with_capacity(self.layers.len());
        let mut v = Vec::with_capacity(self.layers.len());
        for layer in &self.layers {
            k.push(layer.cross_attention().project_k(&rows_rot)?);
            v.push(layer.cross_attention().project_v(&rows)?);
        }
        Ok(MemoryCache {
            c_hid,
            text: text.clone(),
            rows: rows.dim(1)?,
            k,
            v,
        })
    }

    /// [`Decoder::forward`] with the invariant memory rows taken from `cache`; only the 2
    /// time tokens are projected here.
    fn forward_cached(
        &self,
        x: &Tensor,
        t_emb: &Tensor,
        cache: &MemoryCache,
        ops: Ops,
    ) -> Result<Tensor> {
        let d = self.latent;
        let b = x.dim(0)?;
        let h = self.input_projection.forward(x)?;
        let th = mish(&self.time_mlp.forward(t_emb)?)?;
        let tvec = (self.to_time_cond.forward(&th)? + &cache.c_hid)?;
        let t_tok = self.to_time_tokens.forward(&th)?.reshape((b, 2, d))?;
        let mem_t = apply_ln(&self.norm_cond, &t_tok, ops)?;
        let rot_t = self.rotary.apply_from(&mem_t, cache.rows, ops)?;
        let text = &cache.text;
        let gated = ((candle_nn::ops::sigmoid(&tvec)? * &tvec)?
            + (candle_nn::ops::sigmoid(text)? * text)?)?;
        let mut h = h;
        for (i, layer) in self.layers.iter().enumerate() {
            let ca = layer.cross_attention();
            let k = Tensor::cat(&[&cache.k[i], &ca.project_k(&rot_t)?], 1)?;
            let v = Tensor::cat(&[&cache.v[i], &ca.project_v(&mem_t)?], 1)?;
            h = layer.forward_with(
                &h,
                CrossMemory::Projected { k: &k, v: &v },
                &tvec,
                &gated,
                &self.rotary,
                ops,
                None,
            )?;
        }
        self.final_layer.forward(&h)
    }

    /// x (B, L, in_feats), cond (B, L, ·), t_emb (B, d) sinusoidal, text (B, d),
    /// keep (B,) 1.0 = keep the music condition, 0.0 = use the null embeddings.
    #[allow(clippy::too_many_arguments)]
    fn forward(
        &self,
        x: &Tensor,
        cond: &Tensor,
        t_emb: &Tensor,
        text: &Tensor,
        keep: &Tensor,
        ops: Ops,
        mut trace: Option<&mut Trace>,
    ) -> Result<Tensor> {
        let prefix = match self.branch {
            Branch::Body => "body.",
            Branch::Hand => "hand.",
        };
        let tracing = trace.is_some();
        let mut rec = |k: &str, t: &Tensor| {
            if let Some(tr) = trace.as_deref_mut() {
                tr.insert(format!("{prefix}{k}"), t.clone());
            }
        };
        let d = self.latent;
        let b = x.dim(0)?;
        let h = self.input_projection.forward(x)?;
        rec("input_projection", &h);

        let (c_tok, c_hid_raw, c_hid) = self.music_tokens(cond, keep, ops)?;
        rec("cond_hidden_raw", &c_hid_raw);

        let th = mish(&self.time_mlp.forward(t_emb)?)?;
        rec("time_mlp", &th);
        let tvec = (self.to_time_cond.forward(&th)? + c_hid)?;
        let t_tok = self.to_time_tokens.forward(&th)?.reshape((b, 2, d))?;
        let text_tok = self.text_token(text)?;
        let memory = Tensor::cat(&[&c_tok, &text_tok, &t_tok], 1)?;
        let memory = apply_ln(&self.norm_cond, &memory, ops)?;
        rec("memory_norm_cond", &memory);
        rec("decoder_in_x", &h);
        rec("decoder_in_memory", &memory);
        rec("tvec", &tvec);
        rec("text_raw", text);

        // GatedUnits: sigmoid(t)·t + sigmoid(text)·text, with the raw CLIP text vector.
        let gated = ((candle_nn::ops::sigmoid(&tvec)? * &tvec)?
            + (candle_nn::ops::sigmoid(text)? * text)?)?;
        let mem_rot = self.rotary.apply(&memory, ops)?;
        let mut h = h;
        for (i, layer) in self.layers.iter().enumerate() {
            let mut lt = Trace::new();
            let want = tracing && i == 0;
            h = layer.forward(
                &h,
                &memory,
                &mem_rot,
                &tvec,
                &gated,
                &self.rotary,
                ops,
                if want { Some(&mut lt) } else { None },
            )?;
            for (k, v) in lt {
                rec(&format!("l{i}_{k}"), &v);
            }
        }
        let out = self.final_layer.forward(&h)?;
        rec("final_layer", &out);
        Ok(out)
    }
}

/// The GCDance denoiser.
#[derive(Debug, Clone)]
pub struct SeqModel {
    cfg: ModelConfig,
    body: Decoder,
    hand: Decoder,
    cond_hand: Dense,
    device: Device,
    ops: Ops,
}

impl SeqModel {
    /// Build from a VarBuilder holding the official state_dict names (or a VarMap for
    /// training, which initialises missing tensors like PyTorch's defaults).
    pub fn new(cfg: &ModelConfig, vb: VarBuilder) -> Result<Self> {
        let net = vb.pp("network");
        Ok(SeqModel {
            cfg: cfg.clone(),
            body: Decoder::new(cfg, Branch::Body, net.pp("body_net"))?,
            hand: Decoder::new(cfg, Branch::Hand, net.pp("hand_net"))?,
            cond_hand: linear(cfg.cond_feature_dim, COND_HAND_WIDTH, vb.pp("cond_hand"))?,
            device: vb.device().clone(),
            ops: Ops::default(),
        })
    }

    /// Switch kernels/dropout for training (see [`Ops`]).
    pub fn set_ops(&mut self, ops: Ops) {
        self.ops = ops;
    }

    pub fn config(&self) -> &ModelConfig {
        &self.cfg
    }

    pub fn device(&self) -> &Device {
        &self.device
    }

    /// `SinusoidalPosEmb(d)` of integer timesteps, f32 as in the official code.
    pub fn timestep_embedding(&self, t: &[i64]) -> Result<Tensor> {
        let d = self.cfg.latent_dim;
        Tensor::from_vec(sinusoidal(t, d), (t.len(), d), &self.device)
    }

    /// One forward pass. x (B, L, 319), cond (B, L, cond_feature_dim), t (B), text (B, d);
    /// keep_body / keep_hand (B) with 1.0 = keep the music, 0.0 = drop (null embeddings).
    #[allow(clippy::too_many_arguments)]
    pub fn forward_masked(
        &self,
        x: &Tensor,
        cond: &Tensor,
        t: &[i64],
        text: &Tensor,
        keep_body: &Tensor,
        keep_hand: &Tensor,
        mut trace: Option<&mut Trace>,
    ) -> Result<Tensor> {
        let t_emb = self.timestep_embedding(t)?;
        let xb = x.narrow(2, 0, BODY_FEATS)?.contiguous()?;
        let xh = x.narrow(2, BODY_FEATS, HAND_FEATS)?.contiguous()?;
        let body = self.body.forward(
            &xb,
            cond,
            &t_emb,
            text,
            keep_body,
            self.ops,
            trace.as_deref_mut(),
        )?;
        let hand_cond = Tensor::cat(&[&body, &self.cond_hand.forward(cond)?], 2)?;
        let hand = self
            .hand
            .forward(&xh, &hand_cond, &t_emb, text, keep_hand, self.ops, trace)?;
        Tensor::cat(&[&body, &hand], 2)
    }

    /// `forward(..., cond_drop_prob = p)` with p = 0 (`keep = true`) or 1 (`keep = false`).
    pub fn forward(
        &self,
        x: &Tensor,
        cond: &Tensor,
        t: &[i64],
        text: &Tensor,
        keep: bool,
    ) -> Result<Tensor> {
        let b = x.dim(0)?;
        let k = Tensor::full(if keep { 1f32 } else { 0f32 }, b, &self.device)?;
        self.forward_masked(x, cond, t, text, &k, &k, None)
    }

    /// Precompute what does not change across sampling steps for this condition and text;
    /// `keep` as in [`SeqModel::forward`] (the same for body and hand).
    pub fn prepare(&self, cond: &Tensor, text: &Tensor, keep: bool) -> Result<Prepared> {
        let b = cond.dim(0)?;
        let k = Tensor::full(if keep { 1f32 } else { 0f32 }, b, &self.device)?;
        self.prepare_masked(cond, text, &k, &k, 1)
    }

    /// [`SeqModel::prepare`] for guidance: the unconditional and conditional halves of
    /// one 2B batch.
    pub fn prepare_guided(&self, cond: &Tensor, text: &Tensor) -> Result<Prepared> {
        let b = cond.dim(0)?;
        let c2 = Tensor::cat(&[cond, cond], 0)?;
        let txt2 = Tensor::cat(&[text, text], 0)?;
        let mut keep = vec![0f32; b];
        keep.extend(std::iter::repeat_n(1f32, b));
        let keep = Tensor::from_vec(keep, 2 * b, &self.device)?;
        self.prepare_masked(&c2, &txt2, &keep, &keep, 2)
    }

    fn prepare_masked(
        &self,
        cond: &Tensor,
        text: &Tensor,
        keep_body: &Tensor,
        keep_hand: &Tensor,
        copies: usize,
    ) -> Result<Prepared> {
        Ok(Prepared {
            body: self.body.prepare(cond, text, keep_body, self.ops)?,
            cond_hand: self.cond_hand.forward(cond)?,
            text: text.clone(),
            keep_hand: keep_hand.clone(),
            copies,
        })
    }

    /// One forward pass with a prepared condition. x (B·copies, L, 319): for a guided
    /// preparation pass x twice (see [`SeqModel::guided_forward`]).
    pub fn forward_prepared(&self, x: &Tensor, t: &[i64], p: &Prepared) -> Result<Tensor> {
        let t_emb = self.timestep_embedding(t)?;
        let xb = x.narrow(2, 0, BODY_FEATS)?.contiguous()?;
        let xh = x.narrow(2, BODY_FEATS, HAND_FEATS)?.contiguous()?;
        let body = self.body.forward_cached(&xb, &t_emb, &p.body, self.ops)?;
        let hand_cond = Tensor::cat(&[&body, &p.cond_hand], 2)?;
        let hand = self.hand.forward(
            &xh,
            &hand_cond,
            &t_emb,
            &p.text,
            &p.keep_hand,
            self.ops,
            None,
        )?;
        Tensor::cat(&[&body, &hand], 2)
    }

    /// Classifier-free guidance u + w·(c − u) with a [`SeqModel::prepare_guided`] cache:
    /// the unconditional and conditional passes run as ONE batch of 2B (cheaper than two
    /// passes on CPU and GPU), through the cached-memory path. The one guided forward of
    /// the model: the sampler's (crate::sample) and the tests' reference.
    pub fn guided_forward(&self, x: &Tensor, t: &[i64], p: &Prepared, w: f64) -> Result<Tensor> {
        let b = x.dim(0)?;
        if p.copies != 2 {
            candle_core::bail!("guided_forward needs a prepare_guided cache");
        }
        let x2 = Tensor::cat(&[x, x], 0)?;
        let t2: Vec<i64> = t.iter().chain(t.iter()).copied().collect();
        let out = self.forward_prepared(&x2, &t2, p)?;
        let u = out.narrow(0, 0, b)?;
        let c = out.narrow(0, b, b)?;
        &u + ((c - &u)? * w)?
    }

    /// Frame width the model denoises.
    pub fn nfeats(&self) -> usize {
        NFEATS
    }

    /// dtype of the weights.
    pub fn dtype(&self) -> DType {
        DType::F32
    }
}

/// [sin(t·f), cos(t·f)] with f_i = exp(−i·ln(10000)/(half − 1)), all in f32.
pub fn sinusoidal(t: &[i64], d: usize) -> Vec<f32> {
    let half = d / 2;
    let scale = -(10000f64.ln() / (half as f64 - 1.0)) as f32;
    let freqs: Vec<f32> = (0..half).map(|i| (i as f32 * scale).exp()).collect();
    let mut out = Vec::with_capacity(t.len() * d);
    for &ti in t {
        let tf = ti as f32;
        out.extend(freqs.iter().map(|f| (tf * f).sin()));
        out.extend(freqs.iter().map(|f| (tf * f).cos()));
    }
    out
}
