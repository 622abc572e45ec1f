//! Optimizer steps per second of GCDance training on CPU, per MTL mode: the full-size
//! official model (87.6 M parameters) at batch 4, and the small config at batch 4.
//! Aligned-MTL and Nash-MTL need one backward pass per task (4) instead of one; the
//! difference between the modes is that cost.
//!
//! `cargo bench -p dancebot-gcdance --bench train` (set `DANCEBOT_BENCH_FULL=0` to skip the
//! full-size model, which takes several seconds per step on 2 cores).

use candle_core::{DType, Device, Tensor};
use criterion::{criterion_group, Criterion, Throughput};
use dancebot_gcdance::config::ModelConfig;
use dancebot_gcdance::train::session::{new_model, small_model_config};
use dancebot_gcdance::train::{
    diffusion_losses, Batch, Denoiser, MtlMethod, SmplxFk, TrainConfig, Trainer, EDGE_WEIGHTS,
};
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
        let (model, params) = new_model(cfg, 0, &dev).unwrap();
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
}

/// The full-size model takes seconds per step, too slow for criterion's 10-sample minimum
/// on 2 cores: time one warm-up step plus `DANCEBOT_BENCH_FULL_STEPS` (default 2) steps per
/// mode by hand and print steps/s, plus the forward (model + losses) and one backward pass
/// on their own, which is what the per-task backward passes of Aligned/Nash multiply.
/// Skip with `DANCEBOT_BENCH_FULL=0`.
fn full_model() {
    if std::env::var("DANCEBOT_BENCH_FULL").is_ok_and(|v| v == "0") {
        return;
    }
    let steps: u32 = std::env::var("DANCEBOT_BENCH_FULL_STEPS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2);
    let load = || {
        std::fs::read_to_string("/proc/loadavg")
            .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
            .unwrap_or_default()
    };
    println!(
        "train_step/official_b4: load average {} at the start",
        load()
    );
    let dev = Device::Cpu;
    let cfg = ModelConfig::official();
    let data = batch(&cfg, 4, &dev);
    {
        let (model, _params) = new_model(&cfg, 0, &dev).unwrap();
        let fk = SmplxFk::new(&dev).unwrap();
        let keep = Tensor::ones(4, DType::F32, &dev).unwrap();
        let t = [10i64, 300, 600, 900];
        let (mut fwd, mut bwd) = (0.0, 0.0);
        for i in 0..=steps {
            let t0 = std::time::Instant::now();
            let pred = model
                .denoise(&data.motion, &data.cond, &t, &data.text, &keep, &keep)
                .unwrap();
            let losses = diffusion_losses(&fk, &pred, &data.motion, None).unwrap();
            let total = losses.weighted_sum(&EDGE_WEIGHTS).unwrap();
            total.to_scalar::<f32>().unwrap();
            let t1 = std::time::Instant::now();
            std::hint::black_box(total.backward().unwrap());
            if i > 0 {
                fwd += (t1 - t0).as_secs_f64();
                bwd += t1.elapsed().as_secs_f64();
            }
        }
        let n = f64::from(steps);
        println!(
            "train_step/official_b4: forward + losses {:.2} s, one backward pass {:.2} s",
            fwd / n,
            bwd / n
        );
    }
    let mut fixed_s = None;
    for mtl in [MtlMethod::Fixed, MtlMethod::Aligned, MtlMethod::Nash] {
        let (model, params) = new_model(&cfg, 0, &dev).unwrap();
        let tc = TrainConfig {
            mtl,
            batch_size: 4,
            ..TrainConfig::default()
        };
        let mut tr = Trainer::new(model, params, tc, &dev).unwrap();
        tr.step(&data).unwrap();
        let t0 = std::time::Instant::now();
        for _ in 0..steps {
            tr.step(&data).unwrap();
        }
        let per = t0.elapsed().as_secs_f64() / f64::from(steps);
        let base = *fixed_s.get_or_insert(per);
        println!(
            "train_step/official_b4/{mtl}: {per:.2} s/step = {:.3} steps/s ({:.2}x the fixed-weight step, +{:.2} s)",
            1.0 / per,
            per / base,
            per - base
        );
    }
    println!("train_step/official_b4: load average {} at the end", load());
}

criterion_group!(train, benches);

fn main() {
    train();
    full_model();
    Criterion::default().configure_from_args().final_summary();
}
