//! Decode + resample + features + beat tracking on the 61-s Vibe Ace clip, single thread.
//! Seconds of audio per CPU second = 61.46 s / the reported time.
//!
//! `three_minutes`: the whole analysis of issue 19's benchmark — decode, resample,
//! features, tempo, beats, downbeats — of 3 min 1 s of real music (the Nutcracker and Vibe
//! Ace clips decoded and joined), with the bar-pointer tracker (the default) and with the
//! librosa method. × real time = 181.3 s / the reported time.

use criterion::{criterion_group, criterion_main, Criterion};
use dancebot_music::*;
use std::hint::black_box;
use std::path::{Path, PathBuf};

fn clip() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/music/librosa_data/Kevin_MacLeod_-_Vibe_Ace.ogg")
}

fn librosa_clip(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/music/librosa_data")
        .join(name)
}

const THREE_MINUTES: [&str; 2] = [
    "Kevin_MacLeod_-_P_I_Tchaikovsky_Dance_of_the_Sugar_Plum_Fairy.ogg",
    "Kevin_MacLeod_-_Vibe_Ace.ogg",
];

/// Decode both clips and analyse them as one song.
fn three_minute_song(opts: &AnalysisOptions) -> Song {
    let mut samples = Vec::new();
    let mut rate = 0;
    for name in THREE_MINUTES {
        let d = decode_file(&librosa_clip(name)).unwrap();
        rate = d.sample_rate;
        samples.extend_from_slice(&d.samples);
    }
    Song::from_samples_with(&samples, rate, "three_minutes", opts).unwrap()
}

fn bench_three_minutes(c: &mut Criterion) {
    let mut g = c.benchmark_group("three_minutes");
    g.sample_size(10);
    let song = three_minute_song(&AnalysisOptions::default());
    println!("three_minutes: {:.1} s of audio", song.duration_s);
    g.bench_function("decode_and_analyse_bar_pointer", |b| {
        b.iter(|| three_minute_song(black_box(&AnalysisOptions::default())))
    });
    g.bench_function("decode_and_analyse_librosa", |b| {
        b.iter(|| three_minute_song(black_box(&AnalysisOptions::librosa())))
    });
    g.finish();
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

criterion_group!(benches, bench_three_minutes, bench);
criterion_main!(benches);
