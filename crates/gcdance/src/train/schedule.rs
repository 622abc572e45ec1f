//! The forward-noising half of the cosine schedule that training needs (`q_sample`).
//!
//! Computed as `GaussianDiffusion.__init__` does (spec §5): betas from
//! `make_beta_schedule("cosine", 1000)` in f64 cast to f32; `alphas_cumprod` = torch's
//! float32 cumprod, which accumulates in f64 and rounds each output to f32 (golden README §3);
//! the square roots are f32. The sampler side of the schedule lives with the model code.

use candle_core::{Result, Tensor};

/// Number of diffusion steps.
pub const N_TIMESTEPS: usize = 1000;

/// `sqrt(ᾱ_t)` and `sqrt(1 − ᾱ_t)` per step.
#[derive(Debug, Clone)]
pub struct NoiseSchedule {
    pub sqrt_alphas_cumprod: Vec<f32>,
    pub sqrt_one_minus_alphas_cumprod: Vec<f32>,
}

impl NoiseSchedule {
    /// The official cosine schedule (s = 0.008, T = 1000).
    pub fn cosine() -> Self {
        let s = 0.008f64;
        let n = N_TIMESTEPS;
        let abar: Vec<f64> = (0..=n)
            .map(|i| {
                let x = (i as f64 / n as f64 + s) / (1.0 + s) * std::f64::consts::PI / 2.0;
                x.cos().powi(2)
            })
            .collect();
        let a0 = abar[0];
        let abar: Vec<f64> = abar.iter().map(|a| a / a0).collect();
        let betas: Vec<f32> = (0..n)
            .map(|i| (1.0 - abar[i + 1] / abar[i]).min(0.999) as f32)
            .collect();
        let mut prod = 1.0f64;
        let acp: Vec<f32> = betas
            .iter()
            .map(|b| {
                prod *= f64::from(1.0f32 - b);
                prod as f32
            })
            .collect();
        Self {
            sqrt_alphas_cumprod: acp.iter().map(|a| a.sqrt()).collect(),
            sqrt_one_minus_alphas_cumprod: acp.iter().map(|a| (1.0f32 - a).sqrt()).collect(),
        }
    }

    /// `q_sample(x0, t, noise) = sqrt(ᾱ_t) x0 + sqrt(1 − ᾱ_t) ε`, t per sample.
    pub fn q_sample(&self, x0: &Tensor, t: &[i64], noise: &Tensor) -> Result<Tensor> {
        let b = x0.dim(0)?;
        let pick = |v: &[f32]| -> Result<Tensor> {
            let vals: Vec<f32> = t.iter().map(|&ti| v[ti as usize]).collect();
            Tensor::from_vec(vals, (b, 1, 1), x0.device())
        };
        let a = pick(&self.sqrt_alphas_cumprod)?;
        let s = pick(&self.sqrt_one_minus_alphas_cumprod)?;
        x0.broadcast_mul(&a)? + noise.broadcast_mul(&s)?
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::train::testutil::{golden, max_abs_diff};

    #[test]
    fn train_schedule_and_q_sample_match_golden() {
        let s = NoiseSchedule::cosine();
        for (name, v) in [
            ("sqrt_alphas_cumprod", &s.sqrt_alphas_cumprod),
            (
                "sqrt_one_minus_alphas_cumprod",
                &s.sqrt_one_minus_alphas_cumprod,
            ),
        ] {
            let want: Vec<f32> = Tensor::read_npy(golden(&format!("diffusion/{name}.npy")))
                .unwrap()
                .to_vec1()
                .unwrap();
            for (i, (a, b)) in v.iter().zip(&want).enumerate() {
                assert!(
                    (a - b).abs() <= 2e-6 * b.abs().max(1e-3),
                    "{name}[{i}] {a} vs {b}"
                );
            }
        }
        let x0 = Tensor::read_npy(golden("diffusion/step_q_x0.npy")).unwrap();
        let eps = Tensor::read_npy(golden("diffusion/step_q_eps.npy")).unwrap();
        let t: Vec<i64> = Tensor::read_npy(golden("diffusion/q_t.npy"))
            .unwrap()
            .to_vec1()
            .unwrap();
        let got = s.q_sample(&x0, &t, &eps).unwrap();
        let d = max_abs_diff(
            &got,
            &Tensor::read_npy(golden("diffusion/step_q_xt.npy")).unwrap(),
        );
        assert!(d < 1e-6, "q_sample off by {d}");
    }
}
