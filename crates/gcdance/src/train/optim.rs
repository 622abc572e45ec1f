//! Optimizers with inspectable, saveable state: Adan (the lucidrains variant GC_Dance uses,
//! `model/adan.py`, spec §6) and AdamW (PyTorch semantics). candle-nn's own AdamW keeps its
//! moments private, so it cannot be checkpointed; these keep every moment by parameter name.

use candle_core::{Result, Tensor, Var};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};

/// Which update rule.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum OptimizerKind {
    Adan,
    AdamW,
}

impl std::str::FromStr for OptimizerKind {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "adan" => Ok(Self::Adan),
            "adamw" => Ok(Self::AdamW),
            other => Err(format!(
                "unknown optimizer {other:?}: expected adan or adamw"
            )),
        }
    }
}

/// Hyper-parameters. For Adan, `betas` are the weights of the NEW value (lucidrains
/// convention): m ← (1−β1)m + β1 g. For AdamW only `betas[0..2]` are used, PyTorch style.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OptimConfig {
    pub kind: OptimizerKind,
    pub lr: f64,
    pub weight_decay: f64,
    pub betas: [f64; 3],
    pub eps: f64,
}

impl OptimConfig {
    /// GC_Dance `train.py`: Adan(lr 2e-4, betas (0.02, 0.08, 0.01), weight_decay 0.02).
    pub fn adan() -> Self {
        Self {
            kind: OptimizerKind::Adan,
            lr: 2e-4,
            weight_decay: 0.02,
            betas: [0.02, 0.08, 0.01],
            eps: 1e-8,
        }
    }

    /// AdamW with the same lr and decay, β = (0.9, 0.999).
    pub fn adamw() -> Self {
        Self {
            kind: OptimizerKind::AdamW,
            lr: 2e-4,
            weight_decay: 0.02,
            betas: [0.9, 0.999, 0.0],
            eps: 1e-8,
        }
    }

    /// The preset for a kind.
    pub fn for_kind(kind: OptimizerKind) -> Self {
        match kind {
            OptimizerKind::Adan => Self::adan(),
            OptimizerKind::AdamW => Self::adamw(),
        }
    }
}

/// Per-parameter state. Adan: m, v, n, prev_grad. AdamW: m (= exp_avg), n (= exp_avg_sq).
struct ParamState {
    step: u64,
    m: Tensor,
    v: Option<Tensor>,
    n: Tensor,
    prev_grad: Option<Tensor>,
}

/// An optimizer over named parameters.
pub struct Optimizer {
    cfg: OptimConfig,
    state: BTreeMap<String, ParamState>,
}

impl Optimizer {
    pub fn new(cfg: OptimConfig) -> Self {
        Self {
            cfg,
            state: BTreeMap::new(),
        }
    }

    pub fn config(&self) -> &OptimConfig {
        &self.cfg
    }

    /// One update. `grads[i]` belongs to `params[i]`; a parameter without a gradient is
    /// skipped (as `p.grad is None` is upstream).
    pub fn step(&mut self, params: &[(String, Var)], grads: &[Option<Tensor>]) -> Result<()> {
        for ((name, var), grad) in params.iter().zip(grads) {
            let Some(g) = grad else { continue };
            let g = g.detach();
            let st = self.state.entry(name.clone()).or_insert_with(|| {
                let z = || g.zeros_like().expect("zeros_like of a gradient");
                ParamState {
                    step: 0,
                    m: z(),
                    v: matches!(self.cfg.kind, OptimizerKind::Adan).then(z),
                    n: z(),
                    prev_grad: matches!(self.cfg.kind, OptimizerKind::Adan).then(z),
                }
            });
            match self.cfg.kind {
                OptimizerKind::Adan => adan_step(&self.cfg, var, &g, st)?,
                OptimizerKind::AdamW => adamw_step(&self.cfg, var, &g, st)?,
            }
        }
        Ok(())
    }

    /// All moment tensors, keyed `<param>/<m|v|n|prev_grad>`.
    pub fn state_tensors(&self) -> HashMap<String, Tensor> {
        let mut out = HashMap::new();
        for (name, st) in &self.state {
            out.insert(format!("{name}/m"), st.m.clone());
            out.insert(format!("{name}/n"), st.n.clone());
            if let Some(v) = &st.v {
                out.insert(format!("{name}/v"), v.clone());
            }
            if let Some(p) = &st.prev_grad {
                out.insert(format!("{name}/prev_grad"), p.clone());
            }
        }
        out
    }

    /// Step count of every parameter that has state.
    pub fn steps(&self) -> BTreeMap<String, u64> {
        self.state
            .iter()
            .map(|(k, s)| (k.clone(), s.step))
            .collect()
    }

    /// Rebuilds the optimizer from [`Self::state_tensors`] and [`Self::steps`].
    pub fn restore(
        cfg: OptimConfig,
        tensors: &HashMap<String, Tensor>,
        steps: &BTreeMap<String, u64>,
    ) -> std::result::Result<Self, String> {
        let mut state = BTreeMap::new();
        for (name, &step) in steps {
            let get = |k: &str| tensors.get(&format!("{name}/{k}")).cloned();
            let missing = |k: &str| format!("optimizer state has no {name}/{k}");
            let adan = matches!(cfg.kind, OptimizerKind::Adan);
            state.insert(
                name.clone(),
                ParamState {
                    step,
                    m: get("m").ok_or_else(|| missing("m"))?,
                    n: get("n").ok_or_else(|| missing("n"))?,
                    v: if adan {
                        Some(get("v").ok_or_else(|| missing("v"))?)
                    } else {
                        None
                    },
                    prev_grad: if adan {
                        Some(get("prev_grad").ok_or_else(|| missing("prev_grad"))?)
                    } else {
                        None
                    },
                },
            );
        }
        Ok(Self { cfg, state })
    }
}

/// lucidrains `Adan.step` for one parameter (spec §6; comments name the upstream lines).
fn adan_step(cfg: &OptimConfig, var: &Var, g: &Tensor, st: &mut ParamState) -> Result<()> {
    let [b1, b2, b3] = cfg.betas;
    let (Some(v), Some(prev)) = (st.v.as_ref(), st.prev_grad.as_ref()) else {
        candle_core::bail!("Adan state without v / prev_grad");
    };
    let mut v = v.clone();
    if st.step > 0 {
        // m.mul_(1 - beta1).add_(grad, alpha = beta1)
        st.m = (st.m.affine(1.0 - b1, 0.0)? + g.affine(b1, 0.0)?)?;
        let diff = (g - prev)?;
        // v.mul_(1 - beta2).add_(grad_diff, alpha = beta2)
        v = (v.affine(1.0 - b2, 0.0)? + diff.affine(b2, 0.0)?)?;
        // next_n = (grad + (1 - beta2) * grad_diff) ** 2; n.mul_(1 - beta3).add_(next_n, alpha = beta3)
        let next_n = (g + diff.affine(1.0 - b2, 0.0)?)?.sqr()?;
        st.n = (st.n.affine(1.0 - b3, 0.0)? + next_n.affine(b3, 0.0)?)?;
    }
    st.step += 1;
    let k = st.step as i32;
    let correct = |b: f64| 1.0 / (1.0 - (1.0 - b).powi(k));
    let (cm, cv, cn) = (correct(b1), correct(b2), correct(b3));
    // weighted_step_size = lr / (n * correct_n).sqrt().add_(eps)
    let denom = st.n.affine(cn, 0.0)?.sqrt()?.affine(1.0, cfg.eps)?;
    let step_size = denom.recip()?.affine(cfg.lr, 0.0)?;
    // data.addcmul_(wss, m * correct_m + (1 - beta2) * v * correct_v, value=-1).div_(1 + wd*lr)
    let dir = (st.m.affine(cm, 0.0)? + v.affine(1.0 - b2, 0.0)?.affine(cv, 0.0)?)?;
    let theta = (var.as_tensor() - (step_size * dir)?)?
        .affine(1.0 / (1.0 + cfg.weight_decay * cfg.lr), 0.0)?;
    var.set(&theta)?;
    st.v = Some(v);
    st.prev_grad = Some(g.clone());
    Ok(())
}

/// `torch.optim.AdamW.step` (decoupled decay, bias-corrected moments).
fn adamw_step(cfg: &OptimConfig, var: &Var, g: &Tensor, st: &mut ParamState) -> Result<()> {
    let [b1, b2, _] = cfg.betas;
    st.step += 1;
    let k = st.step as i32;
    st.m = (st.m.affine(b1, 0.0)? + g.affine(1.0 - b1, 0.0)?)?;
    st.n = (st.n.affine(b2, 0.0)? + g.sqr()?.affine(1.0 - b2, 0.0)?)?;
    let bc1 = 1.0 - b1.powi(k);
    let bc2 = 1.0 - b2.powi(k);
    let decayed = var
        .as_tensor()
        .affine(1.0 - cfg.lr * cfg.weight_decay, 0.0)?;
    let denom = st.n.affine(1.0 / bc2, 0.0)?.sqrt()?.affine(1.0, cfg.eps)?;
    let upd = (st.m.affine(cfg.lr / bc1, 0.0)? / denom)?;
    var.set(&(decayed - upd)?)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{DType, Device};

    /// Scalar reference of the lucidrains update, written from spec §6.
    fn adan_ref(theta0: f64, grads: &[f64], cfg: &OptimConfig) -> f64 {
        let [b1, b2, b3] = cfg.betas;
        let (mut th, mut m, mut v, mut n, mut prev) = (theta0, 0.0, 0.0, 0.0, 0.0);
        for (k, &g) in grads.iter().enumerate() {
            if k > 0 {
                m = (1.0 - b1) * m + b1 * g;
                v = (1.0 - b2) * v + b2 * (g - prev);
                n = (1.0 - b3) * n + b3 * (g + (1.0 - b2) * (g - prev)).powi(2);
            }
            let s = (k + 1) as i32;
            let c = |b: f64| 1.0 / (1.0 - (1.0 - b).powi(s));
            th = (th
                - cfg.lr / ((n * c(b3)).sqrt() + cfg.eps) * (m * c(b1) + (1.0 - b2) * v * c(b2)))
                / (1.0 + cfg.weight_decay * cfg.lr);
            prev = g;
        }
        th
    }

    #[test]
    fn adan_matches_scalar_reference_and_first_step_only_decays() {
        let dev = Device::Cpu;
        let cfg = OptimConfig {
            lr: 0.05,
            ..OptimConfig::adan()
        };
        let var = Var::from_tensor(&Tensor::new(&[1.5f64, -0.7], &dev).unwrap()).unwrap();
        let params = vec![("w".to_string(), var.clone())];
        let mut opt = Optimizer::new(cfg.clone());
        let gs = [
            [0.3, -1.0],
            [0.1, 0.5],
            [-0.4, 0.2],
            [0.9, 0.0],
            [0.2, -0.3],
        ];
        for (k, g) in gs.iter().enumerate() {
            opt.step(&params, &[Some(Tensor::new(g, &dev).unwrap())])
                .unwrap();
            if k == 0 {
                let th: Vec<f64> = var.as_tensor().to_vec1().unwrap();
                let d = 1.0 + cfg.weight_decay * cfg.lr;
                assert!((th[0] - 1.5 / d).abs() < 1e-15 && (th[1] + 0.7 / d).abs() < 1e-15);
            }
        }
        let th: Vec<f64> = var.as_tensor().to_vec1().unwrap();
        for i in 0..2 {
            let want = adan_ref(
                [1.5, -0.7][i],
                &gs.iter().map(|g| g[i]).collect::<Vec<_>>(),
                &cfg,
            );
            assert!(
                (th[i] - want).abs() < 1e-12,
                "param {i}: {} vs {want}",
                th[i]
            );
        }
    }

    #[test]
    fn adamw_first_step_moves_by_lr() {
        let dev = Device::Cpu;
        let cfg = OptimConfig {
            weight_decay: 0.0,
            ..OptimConfig::adamw()
        };
        let var = Var::from_tensor(&Tensor::new(&[1.0f64, 1.0], &dev).unwrap()).unwrap();
        let mut opt = Optimizer::new(cfg.clone());
        opt.step(
            &[("w".into(), var.clone())],
            &[Some(Tensor::new(&[2.0f64, -3.0], &dev).unwrap())],
        )
        .unwrap();
        let th: Vec<f64> = var.as_tensor().to_vec1().unwrap();
        // bias-corrected m/√v = sign(g) on step 1
        assert!(
            (th[0] - (1.0 - cfg.lr)).abs() < 1e-9 && (th[1] - (1.0 + cfg.lr)).abs() < 1e-9,
            "{th:?}"
        );
    }

    #[test]
    fn state_round_trip_continues_identically() {
        let dev = Device::Cpu;
        for cfg in [OptimConfig::adan(), OptimConfig::adamw()] {
            let mk =
                || Var::from_tensor(&Tensor::new(&[0.2f32, -0.1, 0.4], &dev).unwrap()).unwrap();
            let (a, b) = (mk(), mk());
            let g = |s: f32| Some(Tensor::new(&[s, -2.0 * s, 0.5], &dev).unwrap());
            let mut oa = Optimizer::new(cfg.clone());
            let pa = vec![("p".to_string(), a.clone())];
            oa.step(&pa, &[g(1.0)]).unwrap();
            oa.step(&pa, &[g(0.3)]).unwrap();
            let mut ob = Optimizer::restore(cfg.clone(), &oa.state_tensors(), &oa.steps()).unwrap();
            b.set(a.as_tensor()).unwrap();
            let pb = vec![("p".to_string(), b.clone())];
            oa.step(&pa, &[g(-0.7)]).unwrap();
            ob.step(&pb, &[g(-0.7)]).unwrap();
            let (va, vb): (Vec<f32>, Vec<f32>) = (
                a.as_tensor().to_vec1().unwrap(),
                b.as_tensor().to_vec1().unwrap(),
            );
            assert_eq!(va, vb);
            assert_eq!(a.as_tensor().dtype(), DType::F32);
        }
    }
}
