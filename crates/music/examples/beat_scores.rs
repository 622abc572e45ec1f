//! Prints the figures for every clip in ../shared/data/music:
//! beat F-measure against human annotations (madmom sample), agreement with librosa's
//! beats (golden 10-s excerpts at 15 360 Hz, and the full-file reference at 22 050 Hz),
//! and tempo errors.
//!
//! `cargo run --release -p dancebot-music --example beat_scores`

use dancebot_music::*;
use std::path::{Path, PathBuf};

fn shared() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared")
}

fn read_json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).expect("read json")).expect("parse json")
}

fn npy_i64(p: &Path) -> Vec<usize> {
    let bytes = std::fs::read(p).expect("read npy");
    let v: Vec<i64> = npyz::NpyFile::new(&bytes[..]).unwrap().into_vec().unwrap();
    v.into_iter().map(|x| x as usize).collect()
}

fn main() {
    let shared = shared();
    let reference =
        read_json(&shared.join("data/music/reference/librosa_0.11.0_computed_here.json"));
    let meta = read_json(&shared.join("golden/music/meta.json"));
    println!("# Full files: Song::from_file (15 360 Hz, mean onset) and the librosa-default call at 22 050 Hz (median onset)");
    for clip in reference["clips"].as_array().unwrap() {
        let rel = clip["file"].as_str().unwrap();
        let path = shared.join("data/music").join(rel);
        let song = Song::from_file(&path).expect("analyse");
        let ref_times: Vec<f64> = clip["beat_times_s"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        let ref_bpm = clip["beat_track_tempo_bpm"].as_f64().unwrap();
        // librosa.beat.beat_track(y=librosa.load(path)) : 22 050 Hz, median onset.
        let d = decode_file(&path).unwrap();
        let y22 = resample(&d.samples, d.sample_rate, 22_050, &path).unwrap();
        let env = onset_strength(&y22, 22_050.0, 512, Aggregate::Median);
        let (bpm22, beats22) = beat_track(&env, 22_050.0, 512, &BeatOptions::default());
        let ref_frames22: Vec<usize> = ref_times
            .iter()
            .map(|t| (t * 22_050.0 / 512.0).round() as usize)
            .collect();
        let ref_frames30: Vec<usize> = ref_times
            .iter()
            .map(|t| (t * 30.0).round() as usize)
            .collect();
        let t22: Vec<f64> = beats22
            .iter()
            .map(|&b| b as f64 * 512.0 / 22_050.0)
            .collect();
        println!(
            "{rel}\n  duration {:.3} s; Song: {:.2} BPM, {} beats, {} downbeats, {} phrases",
            song.duration_s,
            song.tempo_bpm,
            song.beat_frames.len(),
            song.downbeats.len(),
            song.phrases.len()
        );
        println!(
            "  librosa-default call here: {:.3} BPM (librosa {:.3}, err {:+.3}), {} beats (librosa {}); \
             {:.1}% of librosa's beats within ±1 frame (23 ms); F(70 ms, untrimmed) {:.4}",
            bpm22,
            ref_bpm,
            bpm22 - ref_bpm,
            beats22.len(),
            ref_times.len(),
            100.0 * fraction_within(&ref_frames22, &beats22, 1),
            beat_f_measure(&ref_times, &t22, F_MEASURE_WINDOW_S)
        );
        println!(
            "  Song beats vs that reference: {:.1}% within ±1 frame (33 ms), F(70 ms) {:.4}, tempo ratio {:.3}",
            100.0 * fraction_within(&ref_frames30, &song.beat_frames, 1),
            beat_f_measure(&ref_times, &song.beat_times_s, F_MEASURE_WINDOW_S),
            song.tempo_bpm / ref_bpm
        );
    }

    println!("\n# Golden 10-s excerpts: Song::from_samples on our decode of the first 10 s vs librosa (soxr) beats");
    let mut hit = 0.0;
    let mut total = 0.0;
    for (name, f) in meta["files"].as_object().unwrap() {
        let src = if name == "synthetic" {
            shared.join("golden/music/synthetic_120bpm.wav")
        } else {
            shared.join(f["source"].as_str().unwrap())
        };
        let dir = if name == "synthetic" {
            shared.join("golden/music/synthetic")
        } else {
            shared.join("golden/music/real").join(name)
        };
        let d = decode_file(&src).unwrap();
        let n10 = (10 * d.sample_rate as usize).min(d.samples.len());
        let song = Song::from_samples(&d.samples[..n10], d.sample_rate, name).unwrap();
        let want = npy_i64(&dir.join("beats.npy"));
        let want_bpm = f["tempo"].as_f64().unwrap();
        let frac = fraction_within(&want, &song.beat_frames, 1);
        let exact = fraction_within(&want, &song.beat_frames, 0);
        hit += frac * want.len() as f64;
        total += want.len() as f64;
        println!(
            "  {name}: tempo {:.4} (librosa {want_bpm:.4}, err {:+.4}); {}/{} beats; {:.1}% within ±1 frame, {:.1}% exact",
            song.tempo_bpm,
            song.tempo_bpm - want_bpm,
            song.beat_frames.len(),
            want.len(),
            100.0 * frac,
            100.0 * exact
        );
    }
    println!(
        "  all excerpts: {:.1}% of librosa's beats within ±1 frame",
        100.0 * hit / total
    );

    println!("\n# Human annotations (madmom sample.wav, 2.8 s; mir_eval's 5-s trim would drop every beat, so untrimmed)");
    let wav = shared.join("data/music/madmom/audio/sample.wav");
    let ann: Vec<f64> =
        std::fs::read_to_string(shared.join("data/music/madmom/annotations/sample.beats"))
            .unwrap()
            .lines()
            .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
            .map(|l| l.split_whitespace().next().unwrap().parse().unwrap())
            .collect();
    let song = Song::from_file(&wav).unwrap();
    let d = decode_file(&wav).unwrap();
    let y22 = resample(&d.samples, d.sample_rate, 22_050, &wav).unwrap();
    let env = onset_strength(&y22, 22_050.0, 512, Aggregate::Median);
    let (bpm22, beats22) = beat_track(&env, 22_050.0, 512, &BeatOptions::default());
    let t22: Vec<f64> = beats22
        .iter()
        .map(|&b| b as f64 * 512.0 / 22_050.0)
        .collect();
    println!(
        "  Song: {:.2} BPM (human 87.5), beats {:?}; F(70 ms) {:.4}; mir_eval.evaluate-style (trimmed) {:.4}",
        song.tempo_bpm,
        song.beat_times_s,
        beat_f_measure(&ann, &song.beat_times_s, F_MEASURE_WINDOW_S),
        mir_eval_f_measure(&ann, &song.beat_times_s)
    );
    println!(
        "  librosa-default call: {:.2} BPM, beats {:?}; F(70 ms) {:.4}",
        bpm22,
        t22,
        beat_f_measure(&ann, &t22, F_MEASURE_WINDOW_S)
    );
    println!("  human beats {ann:?}");
}
