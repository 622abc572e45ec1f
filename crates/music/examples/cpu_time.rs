//! CPU time (user + system, from /proc/self/stat; Linux only) of each pipeline stage on a
//! clip, averaged over runs. Wall-clock benches (criterion) are unreliable on a shared VM;
//! CPU time is what "seconds of audio per CPU second" asks for.
//!
//! `cargo run --release -p dancebot-music --example cpu_time [FILE] [RUNS]`

use dancebot_music::*;
use std::path::PathBuf;

fn cpu_s() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").expect("linux /proc");
    // Fields after the ")" of the command name: utime is field 14, stime 15 (1-based).
    let rest = &stat[stat.rfind(')').unwrap() + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f[11].parse::<f64>().unwrap() + f[12].parse::<f64>().unwrap();
    ticks / 100.0
}

fn time<T>(runs: usize, mut f: impl FnMut() -> T) -> f64 {
    let t0 = cpu_s();
    for _ in 0..runs {
        std::hint::black_box(f());
    }
    (cpu_s() - t0) / runs as f64
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = args.get(1).map(PathBuf::from).unwrap_or_else(|| {
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../../../shared/data/music/librosa_data/Kevin_MacLeod_-_Vibe_Ace.ogg")
    });
    let runs: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(20);
    let d = decode_file(&path).unwrap();
    let dur = d.samples.len() as f64 / d.sample_rate as f64;
    let y = resample(&d.samples, d.sample_rate, MODEL_SR, &path).unwrap();
    let env = onset_strength(&y, MODEL_SR as f64, HOP, Aggregate::Mean);
    let stages: Vec<(&str, f64)> = vec![
        ("decode", time(runs, || decode_file(&path).unwrap())),
        (
            "resample",
            time(runs, || {
                resample(&d.samples, d.sample_rate, MODEL_SR, &path).unwrap()
            }),
        ),
        ("stft_real", time(runs, || stft_real(&y))),
        (
            "onset (mel 2048)",
            time(runs, || {
                onset_strength(&y, MODEL_SR as f64, HOP, Aggregate::Mean)
            }),
        ),
        (
            "tempo",
            time(runs, || {
                tempo(&env, MODEL_SR as f64, HOP, &TempoOptions::default())
            }),
        ),
        (
            "beat_track (incl. tempo)",
            time(runs, || {
                beat_track(&env, MODEL_SR as f64, HOP, &BeatOptions::default())
            }),
        ),
        ("energy", time(runs, || energy_envelope(&y, HOP))),
        (
            "SuperFlux features",
            time(runs, || onset_features(&y, MODEL_SR as f64, false)),
        ),
        (
            "bar-pointer tracker (all)",
            time(runs, || {
                track_beats(&y, MODEL_SR as f64, &TrackerOptions::default())
            }),
        ),
        (
            "Song (librosa method)",
            time(runs, || {
                Song::from_file_with(&path, &AnalysisOptions::librosa()).unwrap()
            }),
        ),
        (
            "Song::from_file (all)",
            time(runs, || Song::from_file(&path).unwrap()),
        ),
    ];
    println!(
        "{} ({dur:.2} s of audio), {runs} runs, CPU seconds per run:",
        path.display()
    );
    for (name, s) in stages {
        println!(
            "  {name:26} {:8.4} s  ({:7.0}x real time)",
            s,
            dur / s.max(1e-9)
        );
    }
}
