//! Training the real SeqModel on real dance: two 4-s windows cut from the BVH clips in
//! `shared/data/motion`, converted to 319-d frames through dancebot-motion. The model
//! overfits them; dropout and initialisation come from the seed, so reruns and resumes are
//! bit-identical with dropout on. Run with `--release` (candle is ~150x slower in debug).

use candle_core::Device;
use dancebot_gcdance::config::ModelConfig;
use dancebot_gcdance::genre::GenreTable;
use dancebot_gcdance::train::checkpoint;
use dancebot_gcdance::train::dataset::{
    motion_frames, window_starts, Clip, Dataset, DatasetOptions, NFEATS,
};
use dancebot_gcdance::train::session::{new_model, tiny_model_config};
use dancebot_gcdance::train::{
    MtlMethod, OptimConfig, StepReport, TrainConfig, Trainer, EDGE_WEIGHTS,
};
use dancebot_motion::genre::Genre;
use std::path::Path;

fn shared(rel: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared")
        .join(rel)
}

/// Two 120-frame windows (the first kept window of each clip), with a fixed pseudo-music
/// condition per clip.
fn two_windows(cond_dim: usize) -> Dataset {
    let opts = DatasetOptions::new(cond_dim);
    let mut clips = Vec::new();
    for (file, genre) in [
        ("motion/animated_drawings/jesse_dance.bvh", Genre::Hiphop),
        (
            "motion/animated_drawings_history/cmu_1006_dance_ballet.bvh",
            Genre::Jazz,
        ),
    ] {
        let path = shared(&format!("data/{file}"));
        let (frames, motion) = motion_frames(&path, None).unwrap_or_else(|e| panic!("{e}"));
        assert!(frames >= 120, "{file}: only {frames} frames at 30 fps");
        let starts = window_starts(&motion, frames, &opts);
        let s = *starts
            .first()
            .unwrap_or_else(|| panic!("{file}: no window passes the std filter"));
        let motion = motion[s * NFEATS..(s + 120) * NFEATS].to_vec();
        let cond = (0..120 * cond_dim)
            .map(|i| {
                (((i % cond_dim) as f32) * 0.37 + (i / cond_dim) as f32 * 0.05 + clips.len() as f32)
                    .sin()
                    * 0.2
            })
            .collect();
        clips.push(Clip {
            name: file.into(),
            motion,
            cond,
            genre,
            frames: 120,
        });
    }
    let ds = Dataset::from_clips(clips, &opts);
    assert_eq!(ds.len(), 2);
    ds
}

struct Run {
    trainer: Trainer<dancebot_gcdance::model::SeqModel>,
    data: Dataset,
    table: GenreTable,
}

fn run(cfg: &ModelConfig, tc: TrainConfig) -> Run {
    let dev = Device::Cpu;
    let (model, params) = new_model(cfg, tc.seed, &dev).unwrap();
    Run {
        trainer: Trainer::new(model, params, tc, &dev).unwrap(),
        data: two_windows(cfg.cond_feature_dim),
        table: GenreTable::placeholder(cfg.text_dim(), 3),
    }
}

impl Run {
    fn step(&mut self) -> StepReport {
        let idx = self.trainer.next_indices(self.data.len()).unwrap();
        let text = |g: Genre| self.table.row(g).to_vec();
        let b = self.data.batch(&idx, &text, &Device::Cpu).unwrap();
        self.trainer.step(&b).unwrap()
    }

    fn weights(&self) -> Vec<Vec<u32>> {
        self.trainer
            .params()
            .iter()
            .map(|(_, v)| {
                let x: Vec<f32> = v.as_tensor().flatten_all().unwrap().to_vec1().unwrap();
                x.iter().map(|f| f.to_bits()).collect()
            })
            .collect()
    }
}

/// Mean fixed-weight objective of the first and the last 8 steps (progress is measured on
/// the same objective whatever the balancer).
fn overfit(mtl: MtlMethod, steps: usize, lr: f64) -> (f64, f64) {
    let mut r = run(
        &tiny_model_config(),
        TrainConfig {
            mtl,
            batch_size: 2,
            optimizer: OptimConfig {
                lr,
                ..OptimConfig::adan()
            },
            seed: 1,
            ..TrainConfig::default()
        },
    );
    let totals: Vec<f64> = (0..steps)
        .map(|_| {
            let rep = r.step();
            rep.losses
                .iter()
                .zip(EDGE_WEIGHTS)
                .map(|(l, w)| l * w)
                .sum()
        })
        .collect();
    let head = totals[..8].iter().sum::<f64>() / 8.0;
    let tail = totals[steps - 8..].iter().sum::<f64>() / 8.0;
    eprintln!(
        "{mtl}: {head:.4} -> {tail:.4} ({:.1}x) in {steps} steps",
        head / tail
    );
    (head, tail)
}

#[test]
fn train_small_seqmodel_overfits_two_real_bvh_windows() {
    let (head, tail) = overfit(MtlMethod::Fixed, OVERFIT_STEPS, OVERFIT_LR);
    assert!(
        head / tail >= 10.0,
        "loss fell only {:.1}x: {head:.4} -> {tail:.4}",
        head / tail
    );
}

#[test]
fn train_small_seqmodel_learns_with_aligned_and_nash() {
    for mtl in [MtlMethod::Aligned, MtlMethod::Nash] {
        let (head, tail) = overfit(mtl, 30, OVERFIT_LR);
        assert!(
            head / tail >= 3.0,
            "{mtl}: loss fell only {:.1}x: {head:.4} -> {tail:.4}",
            head / tail
        );
    }
}

/// 80 steps of the tiny config at a 50x the official learning rate (no schedule): the loss
/// falls 24x (seed 1; 16-24x over seeds 1-3) in about 20 s of one core.
const OVERFIT_STEPS: usize = 80;
const OVERFIT_LR: f64 = 1e-2;

fn with_dropout() -> ModelConfig {
    ModelConfig {
        dropout: 0.1,
        ..tiny_model_config()
    }
}

#[test]
fn train_is_a_function_of_the_seed_with_dropout_on() {
    let tc = |seed| TrainConfig {
        mtl: MtlMethod::Fixed,
        batch_size: 2,
        seed,
        ..TrainConfig::default()
    };
    let mut a = run(&with_dropout(), tc(4));
    let mut b = run(&with_dropout(), tc(4));
    assert_eq!(a.weights(), b.weights(), "same seed, same initial weights");
    let mut c = run(&with_dropout(), tc(5));
    assert_ne!(a.weights(), c.weights(), "another seed, other weights");
    // the same weights and seed without dropout: dropout really changes the step
    let mut d = run(&tiny_model_config(), tc(4));
    assert_eq!(a.weights(), d.weights());
    for _ in 0..2 {
        let (ra, rb, rd) = (a.step(), b.step(), d.step());
        assert_eq!(ra.losses, rb.losses, "same seed, same dropout masks");
        assert_ne!(ra.losses, rd.losses, "dropout had no effect");
        c.step();
    }
    assert_eq!(a.weights(), b.weights());
}

#[test]
fn train_resume_is_bit_identical_with_dropout_on() {
    let out = std::env::temp_dir().join(format!("gcdance-dropout-resume-{}", std::process::id()));
    for mtl in [MtlMethod::Fixed, MtlMethod::Aligned] {
        let tc = TrainConfig {
            mtl,
            batch_size: 2,
            seed: 11,
            ..TrainConfig::default()
        };
        let mut a = run(&with_dropout(), tc.clone());
        a.step();
        a.step();
        let dir = checkpoint::save(&a.trainer, &with_dropout().to_json(), &out).unwrap();
        let after: Vec<StepReport> = (0..3).map(|_| a.step()).collect();
        // a fresh process: other initial weights (other seed), then the checkpoint
        let mut r = run(
            &with_dropout(),
            TrainConfig {
                seed: 12,
                ..tc.clone()
            },
        );
        r.trainer
            .restore(&checkpoint::load(&dir, &Device::Cpu).unwrap())
            .unwrap();
        for ra in &after {
            let rb = r.step();
            assert_eq!(ra.losses, rb.losses, "{mtl}: losses after resume");
            assert_eq!(ra.weights, rb.weights, "{mtl}: task weights after resume");
        }
        assert_eq!(a.weights(), r.weights(), "{mtl}: weights after resume");
        assert_eq!(a.trainer.rng_state(), r.trainer.rng_state());
        std::fs::remove_dir_all(&out).unwrap();
    }
}
