//! Decode + resample + features + beat tracking on the 61-s Vibe Ace clip, single thread.
//! Seconds of audio per CPU second = 61.46 s / the reported time.

use criterion::{criterion_group, criterion_main, Criterion};
use dancebot_music::*;
use std::hint::black_box;
use std::path::{Path, PathBuf};

fn clip() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/music/librosa_data/Kevin_MacLeod_-_Vibe_Ace.ogg")
}

fn bench(c: &mut Criterion) {
    let path = clip();
    let mut g = c.benchmark_group("vibe_ace_61s");
    g.sample_size(20);
    g.bench_function("song_from_file", |b| {
        b.iter(|| Song::from_file(black_box(&path)).unwrap())
    });
    let d = decode_file(&path).unwrap();
    g.bench_function("decode", |b| {
        b.iter(|| decode_file(black_box(&path)).unwrap())
    });
    g.bench_function("resample", |b| {
        b.iter(|| resample(black_box(&d.samples), d.sample_rate, MODEL_SR, &path).unwrap())
    });
    let y = resample(&d.samples, d.sample_rate, MODEL_SR, &path).unwrap();
    g.bench_function("stft_real", |b| b.iter(|| stft_real(black_box(&y))));
    g.bench_function("onset", |b| {
        b.iter(|| onset_strength(black_box(&y), MODEL_SR as f64, HOP, Aggregate::Mean))
    });
    let env = onset_strength(&y, MODEL_SR as f64, HOP, Aggregate::Mean);
    g.bench_function("beat_track", |b| {
        b.iter(|| {
            beat_track(
                black_box(&env),
                MODEL_SR as f64,
                HOP,
                &BeatOptions::default(),
            )
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
