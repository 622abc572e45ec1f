//! Beat and downbeat accuracy against every human-annotated file in ../shared/data/music
//! (madmom's sample, the GTZAN excerpts in beats_dev/), for the bar-pointer tracker (the
//! default) and the librosa DP: beat F-measure (±70 ms), CMLt, AMLt, downbeat F, tempo.
//!
//! mir_eval's rules: beats before 5 s are dropped (`mir_eval.beat.evaluate`), except on
//! madmom's 2.8-s sample, where that would drop every beat: it is scored untrimmed.
//!
//! Second table, the short-excerpt benchmark: every GTZAN excerpt cut into 3-s windows every
//! 1.5 s (and the sample, whole), each analysed on its own and scored untrimmed like the
//! sample, so that a change made for the 2.8-s sample is judged on a hundred short clips of
//! other music, not on that one file.
//!
//! `cargo run --release -p dancebot-music --example beat_eval [-- --percussive] [--dw W]
//! [--lambda L] [--sigma S] [--dlow D] [--windows-only] [--verbose]`

use dancebot_music::*;
use std::path::{Path, PathBuf};

fn shared() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/music")
}

/// Length and hop of the short-excerpt windows, seconds.
const WINDOW_S: f64 = 3.0;
const WINDOW_HOP_S: f64 = 1.5;

struct Scores {
    f: f64,
    cmlt: f64,
    amlt: f64,
    down_f: Option<f64>,
    bpm: f64,
}

fn score(
    ref_beats: &[f64],
    ref_down: Option<&[f64]>,
    beats: &[f64],
    downbeats: &[f64],
    bpm: f64,
    trim: bool,
) -> Scores {
    let t = |v: &[f64]| {
        if trim {
            trim_beats(v, MIR_EVAL_MIN_BEAT_TIME_S)
        } else {
            v.to_vec()
        }
    };
    let (r, e) = (t(ref_beats), t(beats));
    let (_, cmlt, _, amlt) = continuity(&r, &e);
    let down_f = ref_down.map(|d| beat_f_measure(&t(d), &t(downbeats), F_MEASURE_WINDOW_S));
    Scores {
        f: beat_f_measure(&r, &e, F_MEASURE_WINDOW_S),
        cmlt,
        amlt,
        down_f,
        bpm,
    }
}

/// Mean of the scores; downbeat F over those that have one.
fn means(rows: &[Scores]) -> [f64; 4] {
    let n = rows.len().max(1) as f64;
    let d: Vec<f64> = rows.iter().filter_map(|s| s.down_f).collect();
    [
        rows.iter().map(|s| s.f).sum::<f64>() / n,
        rows.iter().map(|s| s.cmlt).sum::<f64>() / n,
        rows.iter().map(|s| s.amlt).sum::<f64>() / n,
        d.iter().sum::<f64>() / d.len().max(1) as f64,
    ]
}

/// Table cells of four means.
fn cells(m: &[f64; 4]) -> String {
    m.iter()
        .map(|v| format!("{v:.3}"))
        .collect::<Vec<_>>()
        .join(" | ")
}

fn annotated_bpm(ann: &UserBeats) -> f64 {
    let mut ibis: Vec<f64> = ann.times_s.windows(2).map(|w| w[1] - w[0]).collect();
    ibis.sort_by(|a, b| a.total_cmp(b));
    60.0 / ibis[ibis.len() / 2]
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut opts = AnalysisOptions::default();
    let mut windows_only = false;
    let mut verbose = false;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut num = || it.next().unwrap().parse::<f64>().unwrap();
        match a.as_str() {
            "--percussive" => opts.tracker.percussive = true,
            "--dw" => opts.tracker.downbeat_weight = num() as f32,
            "--sigma" => opts.tracker.prior.sigma_octaves = num(),
            "--centre" => opts.tracker.prior.centre_bpm = num(),
            "--dlow" => opts.tracker.downbeat_low_share = num() as f32,
            "--lambda" => opts.tracker.transition_lambda = num(),
            "--windows-only" => windows_only = true,
            "--verbose" => verbose = true,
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
    let methods = [&opts, &librosa];
    let fmt = |d: Option<f64>| d.map_or("–".to_string(), |v| format!("{v:.3}"));
    if !windows_only {
        println!(
            "| file | ann. BPM | new F | CMLt | AMLt | down F | BPM | librosa F | CMLt | AMLt | down F | BPM |"
        );
        println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
        let mut rows: [Vec<Scores>; 2] = [Vec::new(), Vec::new()];
        for (wav, ann_path, trim) in &files {
            let ann = read_beats_file(ann_path).unwrap();
            let ann_down = ann.downbeat_times_s();
            let mut row = Vec::new();
            for o in methods {
                let song = Song::from_file_with(wav, o).unwrap();
                row.push(score(
                    &ann.times_s,
                    ann_down.as_deref(),
                    &song.beat_times_s,
                    &song.downbeat_times_s,
                    song.tempo_bpm,
                    *trim,
                ));
            }
            println!(
                "| {} | {:.1} | {:.3} | {:.3} | {:.3} | {} | {:.1} | {:.3} | {:.3} | {:.3} | {} | {:.1} |",
                wav.file_name().unwrap().to_string_lossy(),
                annotated_bpm(&ann),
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
            for (k, s) in row.into_iter().enumerate() {
                rows[k].push(s);
            }
        }
        let (a, b) = (means(&rows[0]), means(&rows[1]));
        println!(
            "| **mean** ({} files) | | {} | | {} | |",
            files.len(),
            cells(&a),
            cells(&b)
        );
        println!();
    }
    // The short-excerpt benchmark.
    println!(
        "| windows ({WINDOW_S} s every {WINDOW_HOP_S} s) | n | new F | CMLt | AMLt | down F | librosa F | CMLt | AMLt | down F |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    let mut all: [Vec<Scores>; 2] = [Vec::new(), Vec::new()];
    for (wav, ann_path, _) in &files {
        let ann = read_beats_file(ann_path).unwrap();
        let ann_down = ann.downbeat_times_s();
        let d = decode_file(wav).unwrap();
        let y = resample(&d.samples, d.sample_rate, MODEL_SR, wav).unwrap();
        let sr = MODEL_SR as f64;
        let dur = y.len() as f64 / sr;
        let mut starts = Vec::new();
        if dur < WINDOW_S + WINDOW_HOP_S {
            starts.push(0.0);
        } else {
            let mut s = 0.0;
            while s + WINDOW_S <= dur {
                starts.push(s);
                s += WINDOW_HOP_S;
            }
        }
        let mut per_file: [Vec<Scores>; 2] = [Vec::new(), Vec::new()];
        for &s in &starts {
            let (a, b) = (
                (s * sr).round() as usize,
                (((s + WINDOW_S) * sr).round() as usize).min(y.len()),
            );
            let end = b as f64 / sr;
            let cut = |v: &[f64]| -> Vec<f64> {
                v.iter()
                    .filter(|&&t| t >= s && t < end)
                    .map(|&t| t - s)
                    .collect()
            };
            let r = cut(&ann.times_s);
            let rd = ann_down.as_ref().map(|d| cut(d));
            for (k, o) in methods.iter().enumerate() {
                let song =
                    Song::from_model_rate_samples_with(y[a..b].to_vec(), "window", o).unwrap();
                let sc = score(
                    &r,
                    rd.as_deref(),
                    &song.beat_times_s,
                    &song.downbeat_times_s,
                    song.tempo_bpm,
                    false,
                );
                if verbose && k == 0 {
                    println!(
                        "  {} @{s:.1}: F {:.3} down {} BPM {:.1} (cands {:?})",
                        wav.file_name().unwrap().to_string_lossy(),
                        sc.f,
                        fmt(sc.down_f),
                        sc.bpm,
                        song.tempo_candidates
                            .iter()
                            .take(3)
                            .map(|c| (c.bpm.round(), (c.weight * 100.0).round()))
                            .collect::<Vec<_>>()
                    );
                }
                per_file[k].push(sc);
            }
        }
        let (a, b) = (means(&per_file[0]), means(&per_file[1]));
        println!(
            "| {} | {} | {} | {} |",
            wav.file_name().unwrap().to_string_lossy(),
            starts.len(),
            cells(&a),
            cells(&b)
        );
        for (k, v) in per_file.into_iter().enumerate() {
            all[k].extend(v);
        }
    }
    let (a, b) = (means(&all[0]), means(&all[1]));
    println!(
        "| **mean over windows** | {} | {} | {} |",
        all[0].len(),
        cells(&a),
        cells(&b)
    );
}
