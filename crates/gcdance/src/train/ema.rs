//! Exponential moving average of the parameters (EDGE `EMA`, β = 0.9999, every step):
//! `ema ← ema·β + (1 − β)·θ`. The EMA copy is what inference loads (`ema_state_dict`).

use candle_core::{Result, Tensor, Var};
use std::collections::HashMap;

/// EMA decay of the official training.
pub const EMA_DECAY: f64 = 0.9999;

/// Shadow weights, in the same order as the trainer's parameters.
pub struct Ema {
    pub decay: f64,
    shadow: Vec<(String, Tensor)>,
}

impl Ema {
    /// Starts from a copy of the current weights (upstream deep-copies the fresh model).
    pub fn new(params: &[(String, Var)], decay: f64) -> Result<Self> {
        let shadow = params
            .iter()
            .map(|(n, v)| Ok((n.clone(), v.as_tensor().detach().copy()?)))
            .collect::<Result<_>>()?;
        Ok(Self { decay, shadow })
    }

    /// Restores saved shadow weights; every parameter must be present with its shape.
    pub fn restore(
        params: &[(String, Var)],
        decay: f64,
        saved: &HashMap<String, Tensor>,
    ) -> std::result::Result<Self, String> {
        let mut shadow = Vec::with_capacity(params.len());
        for (n, v) in params {
            let t = saved
                .get(n)
                .ok_or_else(|| format!("EMA weights have no tensor {n}"))?;
            if t.dims() != v.as_tensor().dims() {
                return Err(format!(
                    "EMA tensor {n} has shape {:?}, the model {:?}",
                    t.dims(),
                    v.as_tensor().dims()
                ));
            }
            shadow.push((n.clone(), t.clone()));
        }
        Ok(Self { decay, shadow })
    }

    /// One update: `old * beta + (1 - beta) * new` (EDGE `EMA.update_average`).
    pub fn update(&mut self, params: &[(String, Var)]) -> Result<()> {
        for ((_, s), (_, v)) in self.shadow.iter_mut().zip(params) {
            *s = (s.affine(self.decay, 0.0)?
                + v.as_tensor().detach().affine(1.0 - self.decay, 0.0)?)?;
        }
        Ok(())
    }

    /// Named shadow weights (the official `ema_state_dict` keys).
    pub fn tensors(&self) -> HashMap<String, Tensor> {
        self.shadow.iter().cloned().collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::Device;

    #[test]
    fn ema_follows_the_recurrence() {
        let dev = Device::Cpu;
        let v = Var::from_tensor(&Tensor::new(&[1.0f64], &dev).unwrap()).unwrap();
        let params = vec![("w".to_string(), v.clone())];
        let mut ema = Ema::new(&params, 0.9).unwrap();
        v.set(&Tensor::new(&[3.0f64], &dev).unwrap()).unwrap();
        ema.update(&params).unwrap();
        ema.update(&params).unwrap();
        let got: Vec<f64> = ema.tensors()["w"].to_vec1().unwrap();
        // 1 → 0.9 + 0.3 = 1.2 → 1.08 + 0.3 = 1.38
        assert!((got[0] - 1.38).abs() < 1e-12, "{got:?}");
    }
}
