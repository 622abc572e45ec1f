//! Beat and downbeat accuracy against every human-annotated file in ../shared/data/music
//! (madmom's sample, the GTZAN excerpts in beats_dev/), for the bar-pointer tracker (the
//! default) and the librosa DP: beat F-measure (±70 ms), CMLt, AMLt, downbeat F, tempo.
//!
//! mir_eval's rules: beats before 5 s are dropped (`mir_eval.beat.evaluate`), except on
//! madmom's 2.8-s sample, where that would drop every beat: it is scored untrimmed.
//!
//! `cargo run --release -p dancebot-music --example beat_eval [-- --percussive] [--dw W]
//! [--lambda L]`

use dancebot_music::*;
use std::path::{Path, PathBuf};

fn shared() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/music")
}

struct Scores {
    f: f64,
    cmlt: f64,
    amlt: f64,
    down_f: Option<f64>,
    bpm: f64,
}

fn score(ann: &UserBeats, beats: &[f64], downbeats: &[f64], bpm: f64, trim: bool) -> Scores {
    let t = |v: &[f64]| {
        if trim {
            trim_beats(v, MIR_EVAL_MIN_BEAT_TIME_S)
        } else {
            v.to_vec()
        }
    };
    let (r, e) = (t(&ann.times_s), t(beats));
    let (_, cmlt, _, amlt) = continuity(&r, &e);
    let down_f = ann
        .downbeat_times_s()
        .map(|d| beat_f_measure(&t(&d), &t(downbeats), F_MEASURE_WINDOW_S));
    Scores {
        f: beat_f_measure(&r, &e, F_MEASURE_WINDOW_S),
        cmlt,
        amlt,
        down_f,
        bpm,
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut opts = AnalysisOptions::default();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--percussive" => opts.tracker.percussive = true,
            "--dw" => opts.tracker.downbeat_weight = it.next().unwrap().parse().unwrap(),
            "--sigma" => opts.tracker.prior.sigma_octaves = it.next().unwrap().parse().unwrap(),
            "--dlow" => opts.tracker.downbeat_low_share = it.next().unwrap().parse().unwrap(),
            "--lambda" => opts.tracker.transition_lambda = it.next().unwrap().parse().unwrap(),
            other => panic!("unknown argument {other}"),
        }
    }
    let dir = shared();
    let mut files: Vec<(PathBuf, PathBuf, bool)> = vec![(
        dir.join("madmom/audio/sample.wav"),
        dir.join("madmom/annotations/sample.beats"),
        false,
    )];
    let dev = dir.join("beats_dev");
    let mut wavs: Vec<PathBuf> = std::fs::read_dir(&dev)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "wav"))
        .collect();
    wavs.sort();
    for w in wavs {
        let stem = w.file_stem().unwrap().to_string_lossy().replace('.', "_");
        files.push((w.clone(), dev.join(format!("gtzan_{stem}.beats")), true));
    }
    let librosa = AnalysisOptions {
        beat_method: BeatMethod::Librosa,
        ..opts.clone()
    };
    println!(
        "| file | ann. BPM | new F | CMLt | AMLt | down F | BPM | librosa F | CMLt | AMLt | down F | BPM |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut sums = [0f64; 8];
    let mut n_down = 0.0;
    for (wav, ann_path, trim) in &files {
        let ann = read_beats_file(ann_path).unwrap();
        let mut ibis: Vec<f64> = ann.times_s.windows(2).map(|w| w[1] - w[0]).collect();
        ibis.sort_by(|a, b| a.total_cmp(b));
        let ann_bpm = 60.0 / ibis[ibis.len() / 2];
        let mut row = Vec::new();
        for o in [&opts, &librosa] {
            let song = Song::from_file_with(wav, o).unwrap();
            row.push(score(
                &ann,
                &song.beat_times_s,
                &song.downbeat_times_s,
                song.tempo_bpm,
                *trim,
            ));
        }
        let fmt = |d: Option<f64>| d.map_or("–".to_string(), |v| format!("{v:.3}"));
        println!(
            "| {} | {:.1} | {:.3} | {:.3} | {:.3} | {} | {:.1} | {:.3} | {:.3} | {:.3} | {} | {:.1} |",
            wav.file_name().unwrap().to_string_lossy(),
            ann_bpm,
            row[0].f,
            row[0].cmlt,
            row[0].amlt,
            fmt(row[0].down_f),
            row[0].bpm,
            row[1].f,
            row[1].cmlt,
            row[1].amlt,
            fmt(row[1].down_f),
            row[1].bpm
        );
        for (k, s) in row.iter().enumerate() {
            sums[4 * k] += s.f;
            sums[4 * k + 1] += s.cmlt;
            sums[4 * k + 2] += s.amlt;
            sums[4 * k + 3] += s.down_f.unwrap_or(0.0);
        }
        if row[0].down_f.is_some() {
            n_down += 1.0;
        }
    }
    let n = files.len() as f64;
    println!(
        "| **mean** ({} files; downbeat F over {}) | | {:.3} | {:.3} | {:.3} | {:.3} | | {:.3} | {:.3} | {:.3} | {:.3} | |",
        files.len(),
        n_down,
        sums[0] / n,
        sums[1] / n,
        sums[2] / n,
        sums[3] / n_down,
        sums[4] / n,
        sums[5] / n,
        sums[6] / n,
        sums[7] / n_down
    );
}
