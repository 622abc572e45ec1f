//! Trainer-level tests: per-task gradients really drive the update, and resume continues
//! bit-identically. (The SeqModel overfit test is in `seqmodel_tests`.)

use super::checkpoint;
use super::losses::diffusion_losses;
use super::mtl::{aligned_mtl, MtlMethod};
use super::testutil::golden;
use super::trainer::{combine, gram_matrix, Batch, Denoiser, TrainConfig, Trainer};
use super::{OptimConfig, SmplxFk};
use candle_core::{DType, Device, Module, Result, Tensor, Var};
use candle_nn::{linear, Linear, VarBuilder, VarMap};

/// A small differentiable denoiser with the model's interface: per-frame linear maps of
/// x_t, the (keep-masked) music and the text.
struct Tiny {
    x: Linear,
    cond: Linear,
    text: Linear,
}

impl Denoiser for Tiny {
    fn denoise(
        &self,
        x_t: &Tensor,
        cond: &Tensor,
        _t: &[i64],
        text: &Tensor,
        keep_body: &Tensor,
        _keep_hand: &Tensor,
    ) -> Result<Tensor> {
        let b = x_t.dim(0)?;
        let c = self
            .cond
            .forward(cond)?
            .broadcast_mul(&keep_body.reshape((b, 1, 1))?)?;
        let tx = self.text.forward(text)?.unsqueeze(1)?;
        (self.x.forward(x_t)? + c)?.broadcast_add(&tx)
    }
}

fn tiny(dev: &Device) -> (Tiny, Vec<(String, Var)>) {
    let vm = VarMap::new();
    let vb = VarBuilder::from_varmap(&vm, DType::F32, dev);
    let m = Tiny {
        x: linear(319, 319, vb.pp("x")).unwrap(),
        cond: linear(16, 319, vb.pp("cond")).unwrap(),
        text: linear(8, 319, vb.pp("text")).unwrap(),
    };
    let params = vm
        .data()
        .lock()
        .unwrap()
        .iter()
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect();
    (m, params)
}

fn batch(dev: &Device) -> Batch {
    let motion = Tensor::read_npy(golden("losses/target.npy")).unwrap();
    let cond = Tensor::arange(0f32, (2 * 120 * 16) as f32, dev)
        .unwrap()
        .reshape((2, 120, 16))
        .unwrap()
        .affine(1e-3, -1.0)
        .unwrap()
        .sin()
        .unwrap();
    let text = Tensor::new(
        &[
            [0.1f32, -0.2, 0.3, 0.0, 0.5, -0.1, 0.2, 0.05],
            [0.0, 0.1, -0.3, 0.2, 0.1, 0.4, -0.2, 0.3],
        ],
        dev,
    )
    .unwrap();
    Batch { motion, cond, text }
}

#[test]
fn train_per_task_gradients_combine_to_the_weighted_loss_gradient() {
    let dev = Device::Cpu;
    let (m, mut params) = tiny(&dev);
    params.sort_by(|a, b| a.0.cmp(&b.0));
    let fk = SmplxFk::new(&dev).unwrap();
    let b = batch(&dev);
    let keep = Tensor::ones(2, DType::F32, &dev).unwrap();
    let pred = m
        .denoise(&b.motion, &b.cond, &[3, 500], &b.text, &keep, &keep)
        .unwrap();
    let losses = diffusion_losses(&fk, &pred, &b.motion, None).unwrap();
    let per_task: Vec<Vec<Option<Tensor>>> = losses
        .tasks
        .iter()
        .map(|l| {
            let g = l.backward().unwrap();
            params
                .iter()
                .map(|(_, v)| g.get(v.as_tensor()).cloned())
                .collect()
        })
        .collect();
    let gram = gram_matrix(&per_task).unwrap();
    // diagonal = squared gradient norms, computed independently
    for (i, g) in per_task.iter().enumerate() {
        let sq: f64 = g
            .iter()
            .flatten()
            .map(|t| {
                t.sqr()
                    .unwrap()
                    .sum_all()
                    .unwrap()
                    .to_dtype(DType::F64)
                    .unwrap()
                    .to_scalar::<f64>()
                    .unwrap()
            })
            .sum();
        assert!(
            (gram[i][i] - sq).abs() <= 1e-4 * sq,
            "task {i}: {} vs {sq}",
            gram[i][i]
        );
        assert!(sq > 0.0, "task {i} has no gradient");
    }
    let w = aligned_mtl(&gram).weights;
    let combined = combine(&per_task, &w).unwrap();
    let direct = losses.weighted_sum(&w).unwrap().backward().unwrap();
    for ((name, v), c) in params.iter().zip(&combined) {
        let d = direct.get(v.as_tensor()).unwrap();
        let diff = (d - c.as_ref().unwrap())
            .unwrap()
            .abs()
            .unwrap()
            .max_all()
            .unwrap()
            .to_scalar::<f32>()
            .unwrap();
        let scale = d
            .abs()
            .unwrap()
            .max_all()
            .unwrap()
            .to_scalar::<f32>()
            .unwrap();
        assert!(
            diff <= 1e-4 * scale + 1e-9,
            "{name}: {diff} (scale {scale})"
        );
    }
}

#[test]
fn train_mtl_methods_give_different_updates() {
    let dev = Device::Cpu;
    let b = batch(&dev);
    let mut finals = Vec::new();
    let (_, params0) = tiny(&dev);
    let start: Vec<(String, Tensor)> = params0
        .iter()
        .map(|(n, v)| (n.clone(), v.as_tensor().copy().unwrap()))
        .collect();
    for mtl in [MtlMethod::Fixed, MtlMethod::Aligned, MtlMethod::Nash] {
        let (m, params) = tiny(&dev);
        for (n, v) in &params {
            v.set(&start.iter().find(|(k, _)| k == n).unwrap().1)
                .unwrap();
        }
        let cfg = TrainConfig {
            mtl,
            batch_size: 2,
            optimizer: OptimConfig {
                lr: 1e-3,
                ..OptimConfig::adamw()
            },
            ..TrainConfig::default()
        };
        let mut tr = Trainer::new(m, params, cfg, &dev).unwrap();
        let r = tr.step(&b).unwrap();
        match mtl {
            MtlMethod::Fixed => assert_eq!(r.weights, super::EDGE_WEIGHTS.to_vec()),
            _ => assert!(
                r.weights
                    .iter()
                    .zip(super::EDGE_WEIGHTS)
                    .any(|(a, b)| (a - b).abs() > 1e-3),
                "{mtl}: {:?}",
                r.weights
            ),
        }
        finals.push(
            tr.params()[0]
                .1
                .as_tensor()
                .flatten_all()
                .unwrap()
                .to_vec1::<f32>()
                .unwrap(),
        );
    }
    assert_ne!(finals[0], finals[1]);
    assert_ne!(finals[1], finals[2]);
}

#[test]
fn train_resume_continues_bit_identically() {
    let dev = Device::Cpu;
    let b = batch(&dev);
    let out = std::env::temp_dir().join(format!("gcdance-resume-{}", std::process::id()));
    for mtl in [MtlMethod::Fixed, MtlMethod::Aligned, MtlMethod::Nash] {
        let cfg = TrainConfig {
            mtl,
            batch_size: 2,
            seed: 7,
            ..TrainConfig::default()
        };
        let (m, params) = tiny(&dev);
        let mut a = Trainer::new(m, params, cfg.clone(), &dev).unwrap();
        for _ in 0..2 {
            a.step(&b).unwrap();
        }
        let dir = checkpoint::save(&a, "{\"tiny\": true}", &out).unwrap();
        assert_eq!(checkpoint::latest(&out).as_deref(), Some(dir.as_path()));
        let mut a_reports = Vec::new();
        for _ in 0..3 {
            a_reports.push(a.step(&b).unwrap());
        }
        // a fresh process: new (differently initialised) model, restored from disk
        let (m2, params2) = tiny(&dev);
        let mut r = Trainer::new(
            m2,
            params2,
            TrainConfig {
                seed: 99,
                ..cfg.clone()
            },
            &dev,
        )
        .unwrap();
        r.restore(&checkpoint::load(&dir, &dev).unwrap()).unwrap();
        assert_eq!(r.step, 2);
        for ra in &a_reports {
            let rb = r.step(&b).unwrap();
            assert_eq!(ra.losses, rb.losses, "{mtl}: losses after resume");
            assert_eq!(ra.weights, rb.weights, "{mtl}: task weights after resume");
        }
        for ((na, va), (nb, vb)) in a.params().iter().zip(r.params()) {
            assert_eq!(na, nb);
            let (x, y): (Vec<f32>, Vec<f32>) = (
                va.as_tensor().flatten_all().unwrap().to_vec1().unwrap(),
                vb.as_tensor().flatten_all().unwrap().to_vec1().unwrap(),
            );
            assert!(
                x.iter().zip(&y).all(|(p, q)| p.to_bits() == q.to_bits()),
                "{mtl}: {na} differs after resume"
            );
        }
        let (ea, eb) = (a.ema.tensors(), r.ema.tensors());
        for (k, t) in &ea {
            let (x, y): (Vec<f32>, Vec<f32>) = (
                t.flatten_all().unwrap().to_vec1().unwrap(),
                eb[k].flatten_all().unwrap().to_vec1().unwrap(),
            );
            assert!(
                x.iter().zip(&y).all(|(p, q)| p.to_bits() == q.to_bits()),
                "{mtl}: EMA {k} differs"
            );
        }
        assert_eq!(a.rng_state(), r.rng_state());
        assert_eq!(a.mtl_state, r.mtl_state);
        std::fs::remove_dir_all(&out).unwrap();
    }
}

#[test]
fn train_checkpoint_errors_name_the_problem() {
    let dev = Device::Cpu;
    let out = std::env::temp_dir().join(format!("gcdance-badckpt-{}", std::process::id()));
    let (m, params) = tiny(&dev);
    let a = Trainer::new(m, params, TrainConfig::default(), &dev).unwrap();
    let dir = checkpoint::save(&a, "{}", &out).unwrap();
    std::fs::remove_file(dir.join("optimizer.safetensors")).unwrap();
    let e = checkpoint::load(&dir, &dev).err().unwrap().to_string();
    assert!(
        e.contains("optimizer.safetensors") && e.contains("missing"),
        "{e}"
    );
    std::fs::remove_dir_all(&out).unwrap();
}
