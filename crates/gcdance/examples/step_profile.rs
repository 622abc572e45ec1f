//! Runs the sampler's guided step of the full-size model (random weights) in a loop, for a
//! profiler: `perf record -D <ms> target/release/examples/step_profile 40`. Prints the
//! setup time (to pass as -D) and the mean step time.

use candle_core::{Device, Tensor};
use dancebot_gcdance::config::{ModelConfig, NFEATS};
use dancebot_gcdance::model::SeqModel;
use std::time::Instant;

fn main() -> candle_core::Result<()> {
    let steps: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(20);
    let batch: usize = std::env::args()
        .nth(2)
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    let t0 = Instant::now();
    let dev = Device::Cpu;
    let cfg = ModelConfig::official();
    let vb = dancebot_gcdance::prng::random_varbuilder(&cfg, 1, &dev)?;
    let model = SeqModel::new(&cfg, vb)?;
    let x = Tensor::randn(0f32, 1.0, (batch, cfg.seq_len, NFEATS), &dev)?;
    let cond = Tensor::randn(0f32, 0.3, (batch, cfg.seq_len, cfg.cond_feature_dim), &dev)?;
    let text = Tensor::randn(0f32, 0.4, (batch, 512), &dev)?;
    let t = vec![500i64; batch];
    let prep = model.prepare_guided(&cond, &text)?;
    model.guided_forward(&x, &t, &prep, 2.7)?;
    println!("setup {:.0} ms", t0.elapsed().as_secs_f64() * 1e3);
    let t1 = Instant::now();
    for _ in 0..steps {
        model.guided_forward(&x, &t, &prep, 2.7)?;
    }
    println!(
        "{steps} guided steps, batch {batch}: {:.1} ms per step",
        t1.elapsed().as_secs_f64() * 1e3 / steps as f64
    );
    Ok(())
}
