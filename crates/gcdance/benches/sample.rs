//! Full-size GCDance (87.6 M parameters, random weights) on the CPU: seconds per 4-s clip
//! with 50 guided DDIM steps, achieved GFLOP/s against a measured matmul peak, and what
//! batching buys (guided/unguided passes in one batch; long-form windows in one batch) and
//! what the fused CPU kernels buy over candle's plain ops.
//!
//! `cargo bench -p dancebot-gcdance --bench sample` (set GCDANCE_BENCH_QUICK=1 to skip the
//! full 50-step clip). Timings on a shared VM are noisy: each figure is the best of a few,
//! and the load average is printed with them. On a busy machine run it with
//! `CANDLE_NUM_THREADS=1` (what `dancebot generate` sets): candle's element-wise thread
//! pool spin-waits for its workers, which costs far more than it saves when the cores are
//! shared; matrix products still use every core (rayon).

use candle_core::{DType, Device, Tensor};
use dancebot_gcdance::config::{
    ModelConfig, BODY_FEATS, COND_HAND_WIDTH, HAND_FEATS, NFEATS, STFT_WIDTH,
};
use dancebot_gcdance::diffusion::Schedule;
use dancebot_gcdance::model::SeqModel;
use dancebot_gcdance::sample::{sample, Method, SampleOptions};
use std::time::Instant;

// The reference guided forwards (uncached one 2B batch: what the sampler's cached memory,
// `SeqModel::prepare_guided`, saves; two passes as the official code: what batching buys)
// are the parity tests' own.
#[path = "../tests/common/mod.rs"]
mod common;
use common::{guided_sequential, guided_uncached};

/// Multiply-add FLOPs (2 per MAC) of one forward pass for batch 1 (matmuls only; the
/// element-wise work is a few percent).
fn forward_flops(c: &ModelConfig) -> f64 {
    let (d, f, l, m) = (
        c.latent_dim as f64,
        c.ff_size as f64,
        c.seq_len as f64,
        c.memory_len() as f64,
    );
    let mm = |a: f64, b: f64, k: f64| 2.0 * a * b * k;
    let layer = mm(l, 2.0 * d, d) + mm(l, d, d) + 2.0 * mm(l, l, d) + mm(l, d, d) // self-attn
        + mm(l, d, d) + 2.0 * mm(m, d, d) + 2.0 * mm(l, m, d) + mm(l, d, d) // cross-attn
        + mm(l, f, d) + mm(l, d, f) // feed-forward
        + 3.0 * mm(1.0, 2.0 * d, d); // FiLMs
    let dec = |inp: f64, cond_in: f64| {
        c.num_layers as f64 * layer
            + mm(l, d, inp)
            + mm(l, inp, d)
            + mm(l, d, cond_in)
            + mm(l, d, d)
            + mm(1.0, 4.0 * d, d)
            + mm(1.0, d, 4.0 * d)
            + mm(1.0, 2.0 * d, 4.0 * d)
            + 2.0 * mm(1.0, d, d)
    };
    dec(BODY_FEATS as f64, d)
        + mm(l, d, STFT_WIDTH as f64)
        + dec(HAND_FEATS as f64, (BODY_FEATS + COND_HAND_WIDTH) as f64)
        + mm(l, COND_HAND_WIDTH as f64, c.cond_feature_dim as f64)
}

/// `/proc/loadavg`'s 1/5/15-minute figures: timings on a shared VM depend on them.
fn loadavg() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "unknown".into())
}

/// CPU time of this process so far (all threads, /proc/self/task/*/schedstat), seconds:
/// the work done, which depends far less on other jobs than wall time does (spin-waiting
/// counts as work, though).
fn cpu_s() -> f64 {
    let Ok(dir) = std::fs::read_dir("/proc/self/task") else {
        return f64::NAN;
    };
    dir.filter_map(|e| e.ok())
        .filter_map(|e| std::fs::read_to_string(e.path().join("schedstat")).ok())
        .filter_map(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .sum::<f64>()
        * 1e-9
}

/// A memory figure of this process from /proc/self/status ("VmHWM:" peak resident,
/// "VmRSS:" resident now), MiB.
fn mem_mib(key: &str) -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with(key))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        })
        .map_or(f64::NAN, |kib| kib / 1024.0)
}

fn best_of<F: FnMut()>(n: usize, mut f: F) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..n {
        let t = Instant::now();
        f();
        best = best.min(t.elapsed().as_secs_f64());
    }
    best
}

fn main() {
    let dev = Device::Cpu;
    let threads = std::env::var("CANDLE_NUM_THREADS")
        .or_else(|_| std::env::var("RAYON_NUM_THREADS"))
        .unwrap_or_else(|_| "default".into());
    println!(
        "candle CPU backend, threads: {threads} (available parallelism {:?}); load average at start: {}",
        std::thread::available_parallelism(),
        loadavg()
    );

    // Matmul peak: the shapes the model runs (240×512 · 512×1536 = the batched q/k/v
    // projection) and a square 512² reference.
    for (m, k, n) in [
        (512usize, 512usize, 512usize),
        (240, 512, 1536),
        (1024, 1024, 1024),
    ] {
        let a = Tensor::randn(0f32, 1.0, (m, k), &dev).unwrap();
        let b = Tensor::randn(0f32, 1.0, (k, n), &dev).unwrap();
        let s = best_of(20, || {
            a.matmul(&b).unwrap();
        });
        println!(
            "matmul {m}x{k}x{n}: {:.3} ms, {:.1} GFLOP/s",
            s * 1e3,
            2.0 * (m * k * n) as f64 / s / 1e9
        );
    }

    let cfg = ModelConfig::official();
    let vb = dancebot_gcdance::prng::random_varbuilder(&cfg, 1, &dev).unwrap();
    let model = SeqModel::new(&cfg, vb).unwrap();
    let fl = forward_flops(&cfg);
    println!(
        "full model: {} parameters, {:.2} GFLOP per forward (batch 1, matmuls); resident after loading {:.0} MiB (peak {:.0} MiB: the random weights and their transposed copies)",
        cfg.parameter_count(),
        fl / 1e9,
        mem_mib("VmRSS:"),
        mem_mib("VmHWM:")
    );

    let mk = |b: usize| {
        (
            Tensor::randn(0f32, 1.0, (b, 120, NFEATS), &dev).unwrap(),
            Tensor::randn(0f32, 0.3, (b, 120, cfg.cond_feature_dim), &dev).unwrap(),
            Tensor::randn(0f32, 0.4, (b, 512), &dev).unwrap(),
        )
    };
    let (x, cond, text) = mk(1);
    let t = [500i64];
    let s1 = best_of(3, || {
        model.forward(&x, &cond, &t, &text, true).unwrap();
    });
    println!(
        "one forward, batch 1: {:.3} s, {:.1} GFLOP/s",
        s1,
        fl / s1 / 1e9
    );
    // The sampler's step: condition prepared once, per step only x and t change.
    let prep = model.prepare_guided(&cond, &text).unwrap();
    let sb = best_of(3, || {
        model.guided_forward(&x, &t, &prep, 2.7).unwrap();
    });
    let su = best_of(3, || {
        guided_uncached(&model, &x, &cond, &t, &text, 2.7).unwrap();
    });
    println!(
        "guided step, batched: with the step-invariant memory cached {:.3} s vs recomputed every step {:.3} s -> x{:.2}",
        sb,
        su,
        su / sb
    );
    // The same step through candle's plain (differentiable) ops instead of the fused CPU
    // kernels (attention, GELU, FiLM residual, dense with bias): what the fusion buys.
    let mut plain = model.clone();
    plain.set_ops(dancebot_gcdance::model::Ops {
        differentiable: true,
        dropout: None,
    });
    let sp = best_of(2, || {
        plain.guided_forward(&x, &t, &prep, 2.7).unwrap();
    });
    drop(plain);
    println!(
        "guided step: fused CPU kernels {:.3} s vs candle's plain ops {:.3} s -> x{:.2}",
        sb,
        sp,
        sp / sb
    );
    let ss = best_of(3, || {
        guided_sequential(&model, &x, &cond, &t, &text, 2.7).unwrap();
    });
    println!(
        "guided step: batched cond+uncond {:.3} s ({:.1} GFLOP/s) vs two passes {:.3} s -> batching x{:.2}",
        sb,
        2.0 * fl / sb / 1e9,
        ss,
        ss / sb
    );

    {
        let b = 4usize;
        let (xb, cb, tb) = mk(b);
        let tt = vec![500i64; b];
        let pb = model.prepare_guided(&cb, &tb).unwrap();
        let sw = best_of(2, || {
            model.guided_forward(&xb, &tt, &pb, 2.7).unwrap();
        });
        println!(
            "long-form guided step, {b} windows in one batch: {:.3} s vs {b} x one window {:.3} s -> x{:.2} ({:.1} GFLOP/s)",
            sw,
            b as f64 * sb,
            b as f64 * sb / sw,
            2.0 * b as f64 * fl / sw / 1e9
        );
    }

    if std::env::var("GCDANCE_BENCH_QUICK").is_err() {
        let schedule = Schedule::cosine(1000);
        let opts = SampleOptions {
            method: Method::Ddim {
                steps: 50,
                eta: 1.0,
            },
            ..Default::default()
        };
        let tclip = Instant::now();
        let c0 = cpu_s();
        let out = sample(&model, &schedule, &cond, &text, &opts, None, false).unwrap();
        let s = tclip.elapsed().as_secs_f64();
        let cpu = cpu_s() - c0;
        assert_eq!(out.dims(), &[1, 120, NFEATS]);
        assert_eq!(out.dtype(), DType::F32);
        println!(
            "one 4-s clip, 50 guided DDIM steps: {:.2} s ({:.1} GFLOP/s effective), {:.2} CPU-seconds; official PyTorch on this machine: 15.4 s; load average now: {}",
            s,
            100.0 * fl / s / 1e9,
            cpu,
            loadavg()
        );
    }
    println!("peak resident memory: {:.0} MiB", mem_mib("VmHWM:"));
}
