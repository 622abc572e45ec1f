//! Gaussian diffusion of the official `GaussianDiffusion` (spec §5): cosine schedule,
//! T = 1000, x0 prediction, DDIM and DDPM steps. Buffers follow the official dtypes:
//! betas in f64 then f32; `alphas_cumprod` = f32 of an f64 running product of the f32
//! alphas (what torch's CPU cumprod does); everything else f32 arithmetic.

use candle_core::{Device, Result, Tensor};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Number of diffusion steps of the official model.
pub const T_STEPS: usize = 1000;
/// Official DDIM sampling steps.
pub const DDIM_STEPS: usize = 50;
/// Cosine schedule offset s.
const COSINE_S: f64 = 0.008;

/// The registered buffers of `GaussianDiffusion`.
#[derive(Debug, Clone, PartialEq)]
pub struct Schedule {
    pub betas: Vec<f32>,
    pub alphas_cumprod: Vec<f32>,
    pub alphas_cumprod_prev: Vec<f32>,
    pub sqrt_alphas_cumprod: Vec<f32>,
    pub sqrt_one_minus_alphas_cumprod: Vec<f32>,
    pub log_one_minus_alphas_cumprod: Vec<f32>,
    pub sqrt_recip_alphas_cumprod: Vec<f32>,
    pub sqrt_recipm1_alphas_cumprod: Vec<f32>,
    pub posterior_variance: Vec<f32>,
    pub posterior_log_variance_clipped: Vec<f32>,
    pub posterior_mean_coef1: Vec<f32>,
    pub posterior_mean_coef2: Vec<f32>,
}

/// `make_beta_schedule("cosine", n)` in f64 (before the f32 cast).
pub fn cosine_betas_f64(n: usize) -> Vec<f64> {
    let abar: Vec<f64> = (0..=n)
        .map(|i| {
            let t = i as f64 / n as f64 + COSINE_S;
            (t / (1.0 + COSINE_S) * std::f64::consts::PI / 2.0)
                .cos()
                .powi(2)
        })
        .collect();
    let a0 = abar[0];
    (0..n)
        .map(|i| (1.0 - (abar[i + 1] / a0) / (abar[i] / a0)).clamp(0.0, 0.999))
        .collect()
}

impl Schedule {
    /// The official cosine schedule with `n` steps.
    pub fn cosine(n: usize) -> Self {
        let betas: Vec<f32> = cosine_betas_f64(n).iter().map(|&b| b as f32).collect();
        let alphas: Vec<f32> = betas.iter().map(|b| 1.0 - b).collect();
        let mut acc = 1f64;
        let acp: Vec<f32> = alphas
            .iter()
            .map(|&a| {
                acc *= a as f64;
                acc as f32
            })
            .collect();
        let mut acp_prev = vec![1f32];
        acp_prev.extend_from_slice(&acp[..n - 1]);
        let map = |f: &dyn Fn(usize) -> f32| (0..n).map(f).collect::<Vec<f32>>();
        let pv = map(&|i| betas[i] * (1.0 - acp_prev[i]) / (1.0 - acp[i]));
        Schedule {
            sqrt_alphas_cumprod: map(&|i| acp[i].sqrt()),
            sqrt_one_minus_alphas_cumprod: map(&|i| (1.0 - acp[i]).sqrt()),
            log_one_minus_alphas_cumprod: map(&|i| (1.0 - acp[i]).ln()),
            sqrt_recip_alphas_cumprod: map(&|i| (1.0 / acp[i]).sqrt()),
            sqrt_recipm1_alphas_cumprod: map(&|i| (1.0 / acp[i] - 1.0).sqrt()),
            posterior_log_variance_clipped: pv.iter().map(|v| v.max(1e-20).ln()).collect(),
            posterior_mean_coef1: map(&|i| betas[i] * acp_prev[i].sqrt() / (1.0 - acp[i])),
            posterior_mean_coef2: map(&|i| (1.0 - acp_prev[i]) * alphas[i].sqrt() / (1.0 - acp[i])),
            posterior_variance: pv,
            betas,
            alphas_cumprod: acp,
            alphas_cumprod_prev: acp_prev,
        }
    }

    /// Number of diffusion steps.
    pub fn len(&self) -> usize {
        self.betas.len()
    }

    /// True for an empty schedule (never for [`Schedule::cosine`]).
    pub fn is_empty(&self) -> bool {
        self.betas.is_empty()
    }

    /// `ddim_sample` time pairs: `linspace(-1, T-1, steps+1)` (torch f32 linspace), cast to
    /// int (truncation toward zero), reversed and paired: (999, 979), ..., (19, -1).
    pub fn ddim_pairs(&self, steps: usize) -> Vec<(i64, i64)> {
        let steps = steps.clamp(1, self.len());
        let n = steps + 1;
        let (start, end) = (-1f32, self.len() as f32 - 1.0);
        let step = (end - start) / (n - 1) as f32;
        let times: Vec<i64> = (0..n)
            .map(|i| {
                // torch's CPU linspace fills the second half from the end.
                let v = if i < n / 2 {
                    start + step * i as f32
                } else {
                    end - step * (n - 1 - i) as f32
                };
                v as i64
            })
            .rev()
            .collect();
        times.windows(2).map(|w| (w[0], w[1])).collect()
    }

    /// DDIM coefficients (sigma, c) of a pair with `eta`, computed in f32 as the code does.
    pub fn ddim_sigma_c(&self, t: i64, t_next: i64, eta: f64) -> (f32, f32) {
        let a = self.alphas_cumprod[t as usize];
        let an = self.alphas_cumprod[t_next as usize];
        let sigma = eta as f32 * ((1.0 - a / an) * (1.0 - an) / (1.0 - a)).sqrt();
        let c = (1.0 - an - sigma * sigma).sqrt();
        (sigma, c)
    }

    /// `q_sample`: sqrt(ᾱ_t)·x0 + sqrt(1 − ᾱ_t)·ε, one t per batch item.
    pub fn q_sample(&self, x0: &Tensor, t: &[i64], eps: &Tensor) -> Result<Tensor> {
        let a = per_item(&self.sqrt_alphas_cumprod, t, x0.device())?;
        let b = per_item(&self.sqrt_one_minus_alphas_cumprod, t, x0.device())?;
        x0.broadcast_mul(&a)? + eps.broadcast_mul(&b)?
    }

    /// One DDIM step from the raw model output (x0 prediction). Returns (x_next, x0, ε̂).
    /// With `t_next < 0` x_next = x0 (the last step). `z` is the fresh noise.
    #[allow(clippy::too_many_arguments)]
    pub fn ddim_step(
        &self,
        x_t: &Tensor,
        model_out: &Tensor,
        t: i64,
        t_next: i64,
        eta: f64,
        clamp: bool,
        z: &Tensor,
    ) -> Result<(Tensor, Tensor, Tensor)> {
        let x0 = if clamp {
            model_out.clamp(-1f32, 1f32)?
        } else {
            model_out.clone()
        };
        let ti = t as usize;
        let eps = ((x_t * self.sqrt_recip_alphas_cumprod[ti] as f64)? - &x0)?
            / self.sqrt_recipm1_alphas_cumprod[ti] as f64;
        let eps = eps?;
        if t_next < 0 {
            return Ok((x0.clone(), x0, eps));
        }
        let (sigma, c) = self.ddim_sigma_c(t, t_next, eta);
        let an = self.alphas_cumprod[t_next as usize];
        let x = (((&x0 * an.sqrt() as f64)? + (&eps * c as f64)?)? + (z * sigma as f64)?)?;
        Ok((x, x0, eps))
    }

    /// One DDPM posterior step q(x_{t−1} | x_t, x̂0); no noise at t = 0.
    pub fn ddpm_step(
        &self,
        x_t: &Tensor,
        model_out: &Tensor,
        t: i64,
        clamp: bool,
        z: &Tensor,
    ) -> Result<(Tensor, Tensor)> {
        let x0 = if clamp {
            model_out.clamp(-1f32, 1f32)?
        } else {
            model_out.clone()
        };
        let ti = t as usize;
        let mean = ((&x0 * self.posterior_mean_coef1[ti] as f64)?
            + (x_t * self.posterior_mean_coef2[ti] as f64)?)?;
        if t == 0 {
            return Ok((mean, x0));
        }
        let sd = (0.5 * self.posterior_log_variance_clipped[ti]).exp();
        Ok(((mean + (z * sd as f64)?)?, x0))
    }
}

/// Per-batch-item coefficient, shaped (B, 1, 1) for broadcasting.
fn per_item(buf: &[f32], t: &[i64], dev: &Device) -> Result<Tensor> {
    let v: Vec<f32> = t.iter().map(|&ti| buf[ti as usize]).collect();
    Tensor::from_vec(v, (t.len(), 1, 1), dev)
}

/// Reproducible N(0, 1) noise (ChaCha8 + Box–Muller); not torch's stream.
#[derive(Debug, Clone)]
pub struct Noise {
    rng: ChaCha8Rng,
}

impl Noise {
    pub fn new(seed: u64) -> Self {
        Noise {
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// A tensor of standard normal values.
    pub fn normal(&mut self, shape: &[usize], dev: &Device) -> Result<Tensor> {
        let n: usize = shape.iter().product();
        let mut v = Vec::with_capacity(n + 1);
        while v.len() < n {
            let u1: f64 = self.rng.random::<f64>().max(f64::MIN_POSITIVE);
            let u2: f64 = self.rng.random::<f64>();
            let r = (-2.0 * u1.ln()).sqrt();
            let th = 2.0 * std::f64::consts::PI * u2;
            v.push((r * th.cos()) as f32);
            v.push((r * th.sin()) as f32);
        }
        v.truncate(n);
        Tensor::from_vec(v, shape, dev)
    }
}
