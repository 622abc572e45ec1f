//! Building blocks of the denoiser: rotary embedding (EDGE's quirk: applied to the whole
//! attention input before the Q/K projections), packed multi-head attention, FiLM and the
//! FiLM transformer decoder layer (spec §4 step 9).

use super::Trace;
use crate::config::ModelConfig;
use candle_core::{Module, Result, Tensor, D};
use candle_nn::{Init, LayerNorm, VarBuilder};

/// Which kernels to use: fused inference kernels (no backward) or plain differentiable ops.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Ops {
    /// Use only ops with a backward pass (for training).
    pub differentiable: bool,
    /// Apply dropout with the config's probability (training).
    pub dropout: Option<f32>,
}

impl Ops {
    /// Whether an op on `t` takes the fused CPU inference kernels: no backward pass and no
    /// dropout needed, and an f32 tensor on the CPU.
    pub(crate) fn fused(self, t: &Tensor) -> bool {
        !self.differentiable && self.dropout.is_none() && super::cpu_ops::fusable(t)
    }
}

/// A dense layer y = x·Wᵀ + b (PyTorch's `nn.Linear`, weight stored (out, in)).
///
/// For inference the weight is kept transposed and contiguous, (in, out): candle's CPU
/// gemm then reads the (out, in) operand column-major and skips packing it, which is
/// 1.4–1.9× faster for the model's (240 × 512 · 512 × 1024) products and 6× for the FiLMs'
/// two-row ones (`cargo bench -p dancebot-gcdance --bench sample`). A trainable weight (a
/// variable, or a view of one) keeps candle's own differentiable path: a transposed copy
/// would not follow the optimizer's in-place updates.
#[derive(Debug, Clone)]
pub struct Dense {
    /// (out, in) when trainable, (in, out) contiguous when `transposed`.
    w: Tensor,
    b: Option<Tensor>,
    transposed: bool,
}

impl Dense {
    pub fn new(w: Tensor, b: Option<Tensor>) -> Result<Self> {
        if w.track_op() {
            return Ok(Dense {
                w,
                b,
                transposed: false,
            });
        }
        Ok(Dense {
            w: w.t()?.contiguous()?,
            b,
            transposed: true,
        })
    }
}

impl Module for Dense {
    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let y = if self.transposed {
            if let (Some(b), true) = (&self.b, super::cpu_ops::fusable(x)) {
                return super::cpu_ops::dense(x, &self.w, b);
            }
            match *x.dims() {
                [m, k] => x.contiguous()?.reshape((m, k))?.matmul(&self.w)?,
                [b, m, k] => x
                    .contiguous()?
                    .reshape((b * m, k))?
                    .matmul(&self.w)?
                    .reshape((b, m, ()))?,
                _ => x.broadcast_matmul(&self.w)?,
            }
        } else {
            return candle_nn::Linear::new(self.w.clone(), self.b.clone()).forward(x);
        };
        match &self.b {
            Some(b) => y.broadcast_add(b),
            None => Ok(y),
        }
    }
}

pub(crate) fn linear(i: usize, o: usize, vb: VarBuilder) -> Result<Dense> {
    let l = candle_nn::linear(i, o, vb)?;
    Dense::new(l.weight().clone(), l.bias().cloned())
}

pub(crate) fn layer_norm(d: usize, vb: VarBuilder) -> Result<LayerNorm> {
    let w = vb.get_with_hints(d, "weight", Init::Const(1.0))?;
    let b = vb.get_with_hints(d, "bias", Init::Const(0.0))?;
    Ok(LayerNorm::new(w, b, 1e-5))
}

pub(crate) fn apply_ln(ln: &LayerNorm, x: &Tensor, ops: Ops) -> Result<Tensor> {
    if ops.differentiable {
        candle_nn::ops::layer_norm_slow(x, ln.weight(), ln.bias().expect("bias"), 1e-5)
    } else {
        ln.forward(x)
    }
}

/// Mish(x) = x · tanh(softplus(x)).
pub(crate) fn mish(x: &Tensor) -> Result<Tensor> {
    x.mul(&(x.exp()? + 1.0)?.log()?.tanh()?)
}

pub(crate) fn dropout(x: &Tensor, ops: Ops) -> Result<Tensor> {
    match ops.dropout {
        // seeded by the trainer (see super::dropout), so training is reproducible
        Some(p) if p > 0.0 => super::dropout::dropout(x, p),
        _ => Ok(x.clone()),
    }
}

/// Rotary embedding over the full model width, interleaved pairs (lucidrains).
#[derive(Debug, Clone)]
pub struct Rotary {
    /// cos/sin of p·freq_i for positions 0..len, shape (len, d/2).
    cos: Tensor,
    sin: Tensor,
}

impl Rotary {
    /// `freqs` = the checkpoint's `rotary.freqs` buffer when present, else
    /// 1 / 10000^(2i/d) computed in f32 exactly as the official code does.
    pub fn new(
        cfg: &ModelConfig,
        freqs: Option<Vec<f32>>,
        dev: &candle_core::Device,
    ) -> Result<Self> {
        let d = cfg.latent_dim;
        let freqs = freqs.unwrap_or_else(|| rotary_freqs(d));
        let len = cfg.memory_len().max(cfg.seq_len);
        let mut cos = Vec::with_capacity(len * d / 2);
        let mut sin = Vec::with_capacity(len * d / 2);
        for p in 0..len {
            for f in &freqs {
                // einsum in f32: f32(p) * freq
                let a = p as f32 * f;
                cos.push(a.cos());
                sin.push(a.sin());
            }
        }
        Ok(Rotary {
            cos: Tensor::from_vec(cos, (len, d / 2), dev)?,
            sin: Tensor::from_vec(sin, (len, d / 2), dev)?,
        })
    }

    /// Rotate x (B, L, d) at positions 0..L.
    pub fn apply(&self, x: &Tensor, ops: Ops) -> Result<Tensor> {
        self.apply_from(x, 0, ops)
    }

    /// Rotate x (B, L, d) at positions start..start + L (the time tokens of a cached
    /// memory sit after the music and text rows).
    pub fn apply_from(&self, x: &Tensor, start: usize, ops: Ops) -> Result<Tensor> {
        let (b, l, d) = x.dims3()?;
        let cos = self.cos.narrow(0, start, l)?;
        let sin = self.sin.narrow(0, start, l)?;
        let x4 = x.contiguous()?.reshape((b, 1, l, d))?;
        let y = if ops.differentiable {
            candle_nn::rotary_emb::rope_i_slow(&x4, &cos, &sin)?
        } else {
            candle_nn::rotary_emb::rope_i(&x4, &cos, &sin)?
        };
        y.reshape((b, l, d))
    }
}

/// lucidrains `RotaryEmbedding(dim).freqs`: 1 / theta^(arange(0, d, 2) / d), in f32.
pub fn rotary_freqs(d: usize) -> Vec<f32> {
    (0..d / 2)
        .map(|i| 1.0f32 / 10000f32.powf((2 * i) as f32 / d as f32))
        .collect()
}

/// `nn.MultiheadAttention` with packed in-projection, batch first, no masks.
#[derive(Debug, Clone)]
pub struct Attention {
    q: Dense,
    k: Dense,
    /// q and k stacked, for self-attention where both read the same input.
    qk: Dense,
    v: Dense,
    out: Dense,
    heads: usize,
}

impl Attention {
    pub fn new(d: usize, heads: usize, vb: VarBuilder) -> Result<Self> {
        let bound = (6.0 / (4 * d) as f64).sqrt(); // xavier_uniform on (3d, d)
        let w = vb.get_with_hints(
            (3 * d, d),
            "in_proj_weight",
            Init::Uniform {
                lo: -bound,
                up: bound,
            },
        )?;
        let b = vb.get_with_hints(3 * d, "in_proj_bias", Init::Const(0.0))?;
        let part = |i: usize, n: usize| -> Result<Dense> {
            Dense::new(w.narrow(0, i * d, n * d)?, Some(b.narrow(0, i * d, n * d)?))
        };
        Ok(Attention {
            q: part(0, 1)?,
            k: part(1, 1)?,
            qk: part(0, 2)?,
            v: part(2, 1)?,
            out: linear(d, d, vb.pp("out_proj"))?,
            heads,
        })
    }

    fn split_heads(&self, x: &Tensor) -> Result<Tensor> {
        let (b, l, d) = x.dims3()?;
        x.reshape((b, l, self.heads, d / self.heads))?
            .transpose(1, 2)?
            .contiguous()
    }

    fn attend(&self, q: &Tensor, k: &Tensor, v: &Tensor, ops: Ops) -> Result<Tensor> {
        if ops.fused(q) {
            let o = super::attention_cpu::attention(q, k, v, self.heads)?;
            return self.out.forward(&o);
        }
        let (b, lq, d) = q.dims3()?;
        let hd = d / self.heads;
        let q = (self.split_heads(q)? * (1.0 / (hd as f64).sqrt()))?;
        let k = self.split_heads(k)?;
        let v = self.split_heads(v)?;
        let scores = q.matmul(&k.t()?)?;
        let p = if ops.differentiable {
            candle_nn::ops::softmax(&scores, D::Minus1)?
        } else {
            candle_nn::ops::softmax_last_dim(&scores)?
        };
        let p = dropout(&p, ops)?;
        let o = p.matmul(&v)?.transpose(1, 2)?.reshape((b, lq, d))?;
        self.out.forward(&o)
    }

    /// Self-attention: queries and keys both read `qk_in`, values read `v_in`.
    pub fn self_attn(&self, qk_in: &Tensor, v_in: &Tensor, ops: Ops) -> Result<Tensor> {
        let d = qk_in.dim(2)?;
        let qk = self.qk.forward(qk_in)?;
        let q = qk.narrow(2, 0, d)?;
        let k = qk.narrow(2, d, d)?;
        self.attend(&q, &k, &self.v.forward(v_in)?, ops)
    }

    /// Key projection (of RoPE(memory)) for cross-attention.
    pub fn project_k(&self, k_in: &Tensor) -> Result<Tensor> {
        self.k.forward(k_in)
    }

    /// Value projection (of memory) for cross-attention.
    pub fn project_v(&self, v_in: &Tensor) -> Result<Tensor> {
        self.v.forward(v_in)
    }

    /// Cross-attention from `q_in` to already projected keys `k` and values `v`.
    pub fn cross_attn_projected(
        &self,
        q_in: &Tensor,
        k: &Tensor,
        v: &Tensor,
        ops: Ops,
    ) -> Result<Tensor> {
        self.attend(&self.q.forward(q_in)?, k, v, ops)
    }

    /// Cross-attention from `q_in` to keys `k_in` and values `v_in`.
    pub fn cross_attn(
        &self,
        q_in: &Tensor,
        k_in: &Tensor,
        v_in: &Tensor,
        ops: Ops,
    ) -> Result<Tensor> {
        let q = self.q.forward(q_in)?;
        let k = self.k.forward(k_in)?;
        self.attend(&q, &k, &self.v.forward(v_in)?, ops)
    }
}

/// FiLM: `[scale | shift] = Linear(Mish(c))`, y ↦ (1 + scale)·y + shift over time.
#[derive(Debug, Clone)]
pub struct Film {
    lin: Dense,
}

impl Film {
    pub fn new(d: usize, vb: VarBuilder) -> Result<Self> {
        Ok(Film {
            lin: linear(d, 2 * d, vb.pp("block").pp("1"))?,
        })
    }

    /// [scale | shift], (B, 1, 2d).
    pub fn params(&self, c: &Tensor) -> Result<FilmParams> {
        Ok(FilmParams(self.lin.forward(&mish(c)?)?.unsqueeze(1)?))
    }
}

/// A FiLM's [scale | shift] for every batch row, (B, 1, 2d).
pub struct FilmParams(Tensor);

impl FilmParams {
    pub fn scale(&self) -> Result<Tensor> {
        let d = self.0.dim(2)? / 2;
        self.0.narrow(2, 0, d)
    }

    pub fn shift(&self) -> Result<Tensor> {
        let d = self.0.dim(2)? / 2;
        self.0.narrow(2, d, d)
    }

    /// h + (1 + scale)·dropout(y) + shift: the residual of a FiLM-modulated sub-layer.
    fn residual(&self, h: &Tensor, y: &Tensor, ops: Ops) -> Result<Tensor> {
        if ops.fused(h) {
            return super::cpu_ops::film_residual(h, y, &self.0);
        }
        let y = dropout(y, ops)?;
        h + y
            .broadcast_mul(&(self.scale()? + 1.0)?)?
            .broadcast_add(&self.shift()?)?
    }
}

/// What the cross-attention of a layer reads.
#[derive(Debug, Clone, Copy)]
pub enum CrossMemory<'a> {
    /// memory and RoPE(memory), projected inside the layer.
    Raw {
        memory: &'a Tensor,
        mem_rot: &'a Tensor,
    },
    /// Keys and values already projected (the sampler's step-invariant cache).
    Projected { k: &'a Tensor, v: &'a Tensor },
}

/// `FiLMTransformerDecoderLayer`, norm first.
#[derive(Debug, Clone)]
pub struct DecoderLayer {
    norm1: LayerNorm,
    norm2: LayerNorm,
    norm3: LayerNorm,
    self_attn: Attention,
    cross_attn: Attention,
    linear1: Dense,
    linear2: Dense,
    film1: Film,
    film2: Film,
    film3: Film,
}

impl DecoderLayer {
    pub fn new(cfg: &ModelConfig, vb: VarBuilder) -> Result<Self> {
        let d = cfg.latent_dim;
        Ok(DecoderLayer {
            norm1: layer_norm(d, vb.pp("norm1"))?,
            norm2: layer_norm(d, vb.pp("norm2"))?,
            norm3: layer_norm(d, vb.pp("norm3"))?,
            self_attn: Attention::new(d, cfg.num_heads, vb.pp("self_attn"))?,
            cross_attn: Attention::new(d, cfg.num_heads, vb.pp("multihead_attn"))?,
            linear1: linear(d, cfg.ff_size, vb.pp("linear1"))?,
            linear2: linear(cfg.ff_size, d, vb.pp("linear2"))?,
            film1: Film::new(d, vb.pp("film1"))?,
            film2: Film::new(d, vb.pp("film2"))?,
            film3: Film::new(d, vb.pp("film3"))?,
        })
    }

    pub fn cross_attention(&self) -> &Attention {
        &self.cross_attn
    }

    /// One layer. `mem_rot` is RoPE(memory), computed once per decoder.
    #[allow(clippy::too_many_arguments)]
    pub fn forward(
        &self,
        h: &Tensor,
        memory: &Tensor,
        mem_rot: &Tensor,
        tvec: &Tensor,
        gated: &Tensor,
        rotary: &Rotary,
        ops: Ops,
        trace: Option<&mut Trace>,
    ) -> Result<Tensor> {
        self.forward_with(
            h,
            CrossMemory::Raw { memory, mem_rot },
            tvec,
            gated,
            rotary,
            ops,
            trace,
        )
    }

    /// One layer, with the cross-attention memory given either way.
    #[allow(clippy::too_many_arguments)]
    pub fn forward_with(
        &self,
        h: &Tensor,
        mem: CrossMemory<'_>,
        tvec: &Tensor,
        gated: &Tensor,
        rotary: &Rotary,
        ops: Ops,
        mut trace: Option<&mut Trace>,
    ) -> Result<Tensor> {
        let mut rec = |k: &str, t: &Tensor| {
            if let Some(tr) = trace.as_deref_mut() {
                tr.insert(k.to_string(), t.clone());
            }
        };
        rec("gated", gated);
        let n1 = apply_ln(&self.norm1, h, ops)?;
        let q1 = rotary.apply(&n1, ops)?;
        let sa = self.self_attn.self_attn(&q1, &n1, ops)?;
        let f1 = self.film1.params(tvec)?;
        rec("norm1", &n1);
        rec("sa_q_rot", &q1);
        rec("sa_v", &n1);
        rec("sa_out", &sa);
        rec("film1_scale", &f1.scale()?);
        rec("film1_shift", &f1.shift()?);
        let h = f1.residual(h, &sa, ops)?;

        let n2 = apply_ln(&self.norm2, &h, ops)?;
        let q2 = rotary.apply(&n2, ops)?;
        let ca = match mem {
            CrossMemory::Raw { memory, mem_rot } => {
                rec("ca_k_rot", mem_rot);
                rec("ca_v", memory);
                self.cross_attn.cross_attn(&q2, mem_rot, memory, ops)?
            }
            CrossMemory::Projected { k, v } => {
                self.cross_attn.cross_attn_projected(&q2, k, v, ops)?
            }
        };
        let f2 = self.film2.params(tvec)?;
        rec("norm2", &n2);
        rec("ca_q_rot", &q2);
        rec("ca_out", &ca);
        rec("film2_scale", &f2.scale()?);
        rec("film2_shift", &f2.shift()?);
        let h = f2.residual(&h, &ca, ops)?;

        let n3 = apply_ln(&self.norm3, &h, ops)?;
        let l1 = self.linear1.forward(&n3)?;
        let act = if ops.fused(&l1) {
            super::cpu_ops::gelu_erf(&l1)?
        } else {
            l1.gelu_erf()?
        };
        let ff = self.linear2.forward(&dropout(&act, ops)?)?;
        let f3 = self.film3.params(gated)?;
        rec("norm3", &n3);
        rec("linear1", &l1);
        rec("ff_out", &ff);
        rec("film3_scale", &f3.scale()?);
        rec("film3_shift", &f3.shift()?);
        let h = f3.residual(&h, &ff, ops)?;
        rec("out", &h);
        Ok(h)
    }
}
