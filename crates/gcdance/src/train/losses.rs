//! The four GCDance training losses (spec §6), port of the tail of
//! `GaussianDiffusion.p_losses` (GC_Dance `model/diffusion.py` 499c8b3e, nfeats = 319
//! branch, `loss_fn = F.mse_loss`, `use_p2 = False` so the p2 weight is exactly 1 and is
//! left out).
//!
//! Each loss is a mean per sample over all its elements, then a mean over the batch (the
//! per-sample vectors are kept for logging and tests). An optional fifth task, genre
//! cross-entropy, is added when the model has a classifier head (the official code's
//! classification loss is not functional, spec §9.2).

use super::fk::SmplxFk;
use candle_core::{Result, Tensor, D};

/// Frame layout of the 319-d motion (spec §1).
pub const CONTACT_DIMS: usize = 4;
/// First root-translation dim.
pub const ROOT_START: usize = 4;
/// First 6D rotation dim.
pub const ROT_START: usize = 7;
/// Width of one frame.
pub const NFEATS: usize = 319;
/// SMPL-X joints whose contact flags are dims 0..3: left/right ankle, left/right foot.
pub const FOOT_JOINTS: [u32; 4] = [7, 8, 10, 11];
/// A predicted contact counts as static when strictly above this.
pub const CONTACT_THRESHOLD: f64 = 0.95;
/// EDGE's fixed loss weights for (simple, vel, fk, foot), kept by GC_Dance.
pub const EDGE_WEIGHTS: [f64; 4] = [0.636, 2.964, 0.646, 10.942];
/// Task names in the official dict order (`loss, v_loss, fk_loss, foot_loss`), plus `cls`.
pub const TASK_NAMES: [&str; 5] = ["simple", "vel", "fk", "foot", "cls"];

/// The per-task losses of one batch. Scalars are 0-d tensors still attached to the graph.
pub struct TaskLosses {
    /// `[simple, vel, fk, foot]` then `cls` when a classifier head produced logits.
    pub tasks: Vec<Tensor>,
    /// Per-sample values (B,) of the same tasks (detached).
    pub per_sample: Vec<Tensor>,
}

impl TaskLosses {
    /// Number of tasks (4, or 5 with the classifier).
    pub fn len(&self) -> usize {
        self.tasks.len()
    }

    /// True when there are no tasks (never, for a built value).
    pub fn is_empty(&self) -> bool {
        self.tasks.is_empty()
    }

    /// Host values of the scalar losses.
    pub fn values(&self) -> Result<Vec<f64>> {
        self.tasks
            .iter()
            .map(|t| t.to_dtype(candle_core::DType::F64)?.to_scalar::<f64>())
            .collect()
    }

    /// Σ wᵢ Lᵢ as a graph tensor.
    pub fn weighted_sum(&self, weights: &[f64]) -> Result<Tensor> {
        let mut total: Option<Tensor> = None;
        for (l, &w) in self.tasks.iter().zip(weights) {
            let term = l.affine(w, 0.0)?;
            total = Some(match total {
                None => term,
                Some(t) => (t + term)?,
            });
        }
        total.ok_or_else(|| candle_core::Error::Msg("no losses to sum".into()))
    }
}

/// Mean over every axis but the batch axis: (B, ...) → (B,).
fn per_sample_mean(x: &Tensor) -> Result<Tensor> {
    x.flatten_from(1)?.mean(1)
}

/// Forward kinematics of a (B, T, 319) motion: (B, T, 55, 3).
pub fn motion_fk(fk: &SmplxFk, x: &Tensor) -> Result<Tensor> {
    let (b, t, c) = x.dims3()?;
    let root = x.narrow(2, ROOT_START, 3)?.reshape((b * t, 3))?;
    let rot = x
        .narrow(2, ROT_START, c - ROT_START)?
        .reshape((b * t, (c - ROT_START) / 6, 6))?;
    fk.forward_6d(&rot, &root)?.reshape((b, t, 55, 3))
}

/// The four losses of `p_losses` for model output `pred` (x̂0) and target `x` (both
/// (B, T, 319)); `logits`/`labels` add the genre cross-entropy task.
pub fn diffusion_losses(
    fk: &SmplxFk,
    pred: &Tensor,
    target: &Tensor,
    classifier: Option<(&Tensor, &Tensor)>,
) -> Result<TaskLosses> {
    let (b, t, c) = pred.dims3()?;
    if target.dims() != pred.dims() {
        candle_core::bail!(
            "target shape {:?} differs from prediction {:?}",
            target.dims(),
            pred.dims()
        );
    }
    if c != NFEATS {
        candle_core::bail!("motion frames have {c} dims, expected {NFEATS}");
    }
    // L_simple: all 319 dims, contacts included.
    let simple = per_sample_mean(&(pred - target)?.sqr()?)?;

    // L_vel: frame differences of dims 4..318 (T − 1 of them).
    let vel_of = |x: &Tensor| -> Result<Tensor> {
        let body = x.narrow(2, CONTACT_DIMS, c - CONTACT_DIMS)?;
        body.narrow(1, 1, t - 1)? - body.narrow(1, 0, t - 1)?
    };
    let vel = per_sample_mean(&(vel_of(pred)? - vel_of(target)?)?.sqr()?)?;

    // L_fk: all 55 joints.
    let pred_joints = motion_fk(fk, pred)?;
    let target_joints = motion_fk(fk, target)?;
    let fk_loss = per_sample_mean(&(&pred_joints - &target_joints)?.sqr()?)?;

    // L_foot: velocity of the predicted foot joints (v_{T-1} = 0), kept only where the
    // predicted contact is > 0.95 (strict); the mean includes the zeroed entries.
    let feet_idx = Tensor::new(&FOOT_JOINTS, pred.device())?;
    let feet = pred_joints.index_select(&feet_idx, 2)?; // (B,T,4,3)
    let foot_v = (feet.narrow(1, 1, t - 1)? - feet.narrow(1, 0, t - 1)?)?;
    let foot_v = Tensor::cat(
        &[
            foot_v,
            Tensor::zeros((b, 1, 4, 3), pred.dtype(), pred.device())?,
        ],
        1,
    )?;
    let static_mask = pred
        .narrow(2, 0, CONTACT_DIMS)?
        .detach()
        .gt(CONTACT_THRESHOLD)?
        .to_dtype(pred.dtype())?
        .unsqueeze(D::Minus1)?; // (B,T,4,1)
    let foot = per_sample_mean(&foot_v.broadcast_mul(&static_mask)?.sqr()?)?;

    let mut per_sample = vec![simple, vel, fk_loss, foot];
    if let Some((logits, labels)) = classifier {
        let log_p = candle_nn::ops::log_softmax(logits, D::Minus1)?;
        let picked = log_p.gather(&labels.unsqueeze(1)?, 1)?.squeeze(1)?;
        per_sample.push(picked.neg()?);
    }
    let tasks = per_sample
        .iter()
        .map(|l| l.mean(0))
        .collect::<Result<Vec<_>>>()?;
    let per_sample = per_sample.iter().map(|l| l.detach()).collect();
    Ok(TaskLosses { tasks, per_sample })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::train::testutil::{golden, golden_json, max_abs_diff};
    use candle_core::Device;

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs()
    }

    #[test]
    fn losses_match_golden() {
        let dev = Device::Cpu;
        let fk = SmplxFk::new(&dev).unwrap();
        let pred = Tensor::read_npy(golden("losses/pred.npy")).unwrap();
        let target = Tensor::read_npy(golden("losses/target.npy")).unwrap();
        let v = golden_json("losses/values.json");
        let l = diffusion_losses(&fk, &pred, &target, None).unwrap();
        let got = l.values().unwrap();
        for (i, key) in ["L_simple", "L_vel", "L_fk", "L_foot"].iter().enumerate() {
            let want = v[key].as_f64().unwrap();
            assert!(
                rel(got[i], want) < 1e-5,
                "{key}: {} vs {want} (rel {})",
                got[i],
                rel(got[i], want)
            );
            let per: Vec<f32> = l.per_sample[i].to_vec1().unwrap();
            let want_per = v[format!("{key}_per_sample")].as_array().unwrap();
            for (g, w) in per.iter().zip(want_per) {
                let w = w.as_f64().unwrap();
                assert!(rel(*g as f64, w) < 1e-5, "{key} per sample: {g} vs {w}");
            }
        }
        let total = l
            .weighted_sum(&EDGE_WEIGHTS)
            .unwrap()
            .to_scalar::<f32>()
            .unwrap() as f64;
        let want = v["total_fixed_weight"].as_f64().unwrap();
        assert!(rel(total, want) < 1e-5, "total {total} vs {want}");
    }

    #[test]
    fn fk_of_loss_inputs_matches_golden() {
        let dev = Device::Cpu;
        let fk = SmplxFk::new(&dev).unwrap();
        for (x, j) in [
            ("losses/pred.npy", "losses/fk_pred.npy"),
            ("losses/target.npy", "losses/fk_target.npy"),
        ] {
            let got = motion_fk(&fk, &Tensor::read_npy(golden(x)).unwrap()).unwrap();
            let d = max_abs_diff(&got, &Tensor::read_npy(golden(j)).unwrap());
            assert!(d < 1e-5, "{j}: {d}");
        }
    }

    #[test]
    fn foot_loss_counts_only_strictly_static_contacts() {
        // A prediction equal to the target except for its contacts: simple/vel change,
        // FK does not; the foot loss is zero when no contact is above 0.95 and positive
        // when one is (and exactly 0.95 does not count).
        let dev = Device::Cpu;
        let fk = SmplxFk::new(&dev).unwrap();
        let target = Tensor::read_npy(golden("losses/target.npy")).unwrap();
        let set_contacts = |v: f32| {
            let c = Tensor::full(v, (2, 120, 4), &dev).unwrap();
            Tensor::cat(&[c, target.narrow(2, 4, 315).unwrap()], 2).unwrap()
        };
        let at = diffusion_losses(&fk, &set_contacts(0.95), &target, None)
            .unwrap()
            .values()
            .unwrap();
        assert_eq!(at[3], 0.0);
        assert!(at[2] < 1e-12, "fk loss {}", at[2]);
        let above = diffusion_losses(&fk, &set_contacts(0.951), &target, None)
            .unwrap()
            .values()
            .unwrap();
        assert!(
            above[3] > 1e-6,
            "moving feet marked static must cost: {}",
            above[3]
        );
    }
}
