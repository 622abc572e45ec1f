//! Optimizer steps per second of GCDance training on CPU, per MTL mode: the full-size
//! official model (87.6 M parameters) at batch 4, and the small config at batch 4.
//! Aligned-MTL and Nash-MTL need one backward pass per task (4) instead of one; the
//! difference between the modes is that cost.
//!
//! `cargo bench -p dancebot-gcdance --bench train` (set `DANCEBOT_BENCH_FULL=0` to skip the
//! full-size model, which takes several seconds per step on 2 cores).

use candle_core::{Device, Tensor};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use dancebot_gcdance::config::ModelConfig;
use dancebot_gcdance::train::session::{new_model, small_model_config};
use dancebot_gcdance::train::{Batch, MtlMethod, TrainConfig, Trainer};
use std::time::Duration;

fn batch(cfg: &ModelConfig, b: usize, dev: &Device) -> Batch {
    let l = cfg.seq_len;
    let wave =
        |n: usize, f: f32| -> Vec<f32> { (0..n).map(|i| ((i as f32) * f).sin() * 0.5).collect() };
    Batch {
        motion: Tensor::from_vec(wave(b * l * 319, 0.013), (b, l, 319), dev).unwrap(),
        cond: Tensor::from_vec(
            wave(b * l * cfg.cond_feature_dim, 0.007),
            (b, l, cfg.cond_feature_dim),
            dev,
        )
        .unwrap(),
        text: Tensor::from_vec(wave(b * cfg.text_dim(), 0.3), (b, cfg.text_dim()), dev).unwrap(),
    }
}

fn bench_cfg(c: &mut Criterion, label: &str, cfg: &ModelConfig, bsz: usize) {
    let dev = Device::Cpu;
    let data = batch(cfg, bsz, &dev);
    let mut g = c.benchmark_group(format!("train_step/{label}_b{bsz}"));
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(5));
    g.throughput(Throughput::Elements(1)); // elements/s = optimizer steps/s
    for mtl in [MtlMethod::Fixed, MtlMethod::Aligned, MtlMethod::Nash] {
        let (model, params) = new_model(cfg, &dev).unwrap();
        let tc = TrainConfig {
            mtl,
            batch_size: bsz,
            ..TrainConfig::default()
        };
        let mut tr = Trainer::new(model, params, tc, &dev).unwrap();
        g.bench_function(mtl.to_string(), |b| b.iter(|| tr.step(&data).unwrap()));
    }
    g.finish();
}

fn benches(c: &mut Criterion) {
    bench_cfg(c, "small", &small_model_config(), 4);
    if std::env::var("DANCEBOT_BENCH_FULL").map_or(true, |v| v != "0") {
        bench_cfg(c, "official", &ModelConfig::official(), 4);
    }
}

criterion_group!(train, benches);
criterion_main!(train);
