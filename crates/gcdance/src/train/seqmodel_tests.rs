//! Training the real SeqModel (small config) on real dance: two 4-s windows cut from the
//! BVH clips in `shared/data/motion`, converted to 319-d frames through dancebot-motion.

use super::dataset::{motion_frames, window_starts, Clip, Dataset, DatasetOptions, NFEATS};
use super::mtl::MtlMethod;
use super::session::{new_model, small_model_config};
use super::testutil::shared;
use super::trainer::{TrainConfig, Trainer};
use super::OptimConfig;
use crate::genre::GenreTable;
use candle_core::Device;
use dancebot_motion::genre::Genre;

/// Two 120-frame windows (one per clip), with a fixed pseudo-music condition.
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

fn overfit(mtl: MtlMethod, steps: usize) -> (f64, f64) {
    let dev = Device::Cpu;
    let cfg = small_model_config();
    let data = two_windows(cfg.cond_feature_dim);
    let table = GenreTable::placeholder(cfg.text_dim(), 3);
    let text = |g: Genre| table.row(g).to_vec();
    let (model, params) = new_model(&cfg, &dev).unwrap();
    let tc = TrainConfig {
        mtl,
        batch_size: 2,
        optimizer: OptimConfig {
            lr: 2e-3,
            ..OptimConfig::adan()
        },
        seed: 1,
        ..TrainConfig::default()
    };
    let mut tr = Trainer::new(model, params, tc, &dev).unwrap();
    let mut totals = Vec::new();
    for _ in 0..steps {
        let idx = tr.next_indices(data.len()).unwrap();
        let b = data.batch(&idx, &text, &dev).unwrap();
        let r = tr.step(&b).unwrap();
        // progress is measured on the fixed-weight objective whatever the balancer
        totals.push(
            r.losses
                .iter()
                .zip(super::EDGE_WEIGHTS)
                .map(|(l, w)| l * w)
                .sum::<f64>(),
        );
    }
    let head = totals[..8].iter().sum::<f64>() / 8.0;
    let tail = totals[steps - 8..].iter().sum::<f64>() / 8.0;
    (head, tail)
}

#[test]
fn train_small_seqmodel_overfits_two_real_bvh_windows() {
    let (head, tail) = overfit(MtlMethod::Fixed, 150);
    assert!(
        head / tail >= 10.0,
        "loss fell only {:.1}x: {head:.4} -> {tail:.4}",
        head / tail
    );
}

#[test]
fn train_small_seqmodel_learns_with_aligned_and_nash() {
    for mtl in [MtlMethod::Aligned, MtlMethod::Nash] {
        let (head, tail) = overfit(mtl, 40);
        assert!(
            head / tail >= 1.5,
            "{mtl}: loss fell only {:.1}x: {head:.4} -> {tail:.4}",
            head / tail
        );
    }
}
