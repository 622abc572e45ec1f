//! Whole-pipeline tests: decoding real files, the resampler against librosa's, and the Song.

use crate::common::*;
use dancebot_music::demo::demo_song;
use dancebot_music::*;

fn source_of(case: &std::path::Path) -> std::path::PathBuf {
    let name = case.file_name().unwrap().to_str().unwrap();
    let meta = meta();
    let src = if name == "synthetic" {
        "golden/music/synthetic_120bpm.wav".to_string()
    } else {
        meta["files"][name]["source"].as_str().unwrap().to_string()
    };
    shared().join(src)
}

#[test]
fn decodes_every_bundled_file_with_the_right_length() {
    let meta = meta();
    for case in golden_cases().into_iter().skip(1) {
        let name = case.file_name().unwrap().to_str().unwrap();
        let d = decode_file(&source_of(&case)).unwrap();
        let want = meta["files"][name]["native_duration_s"].as_f64();
        let rate = meta["files"][name]["native_sr"].as_u64().unwrap();
        assert_eq!(d.sample_rate as u64, rate, "{name}");
        if let Some(want) = want {
            let got = d.samples.len() as f64 / d.sample_rate as f64;
            assert!((got - want).abs() < 1e-3, "{name}: {got} vs {want}");
        }
        assert!(d.samples.iter().all(|s| s.is_finite() && s.abs() <= 1.5));
    }
}

/// librosa.load(sr=15360, duration=10) of the bundled files versus ours: decode, first
/// 10 s, rubato. Not sample-equal (soxr vs rubato): the bound is on the RMS difference
/// (-32 dB; measured -33.6 dB at worst, on madmom's sample at 44.1 kHz, -36 dB on the
/// drum-and-bass clip with strong hi-hats, -50 to -64 dB on the others).
#[test]
fn resampler_is_close_to_soxr_hq() {
    for case in golden_cases() {
        let d = decode_file(&source_of(&case)).unwrap();
        let n10 = (10 * d.sample_rate as usize).min(d.samples.len());
        let y = resample(&d.samples[..n10], d.sample_rate, MODEL_SR, &case).unwrap();
        let (_, want) = npy_f32(&case.join("y_15360.npy"));
        assert_eq!(y.len(), want.len(), "{}", case.display());
        let max = max_abs_diff(&y, &want);
        let rms = (y
            .iter()
            .zip(&want)
            .map(|(a, b)| (*a as f64 - *b as f64).powi(2))
            .sum::<f64>()
            / y.len() as f64)
            .sqrt();
        let sig = (want.iter().map(|v| (*v as f64).powi(2)).sum::<f64>() / y.len() as f64).sqrt();
        println!(
            "{}: resample vs soxr_hq max |diff| {max:.3e}, rms {rms:.3e} (signal rms {sig:.3e}, {:.1} dB)",
            case.file_name().unwrap().to_str().unwrap(),
            20.0 * (rms / sig).log10()
        );
        assert!(rms < 0.025 * sig, "{}", case.display());
    }
}

#[test]
fn song_from_file_agrees_with_librosa_beats_within_one_frame() {
    for case in golden_cases() {
        let d = decode_file(&source_of(&case)).unwrap();
        let n10 = (10 * d.sample_rate as usize).min(d.samples.len());
        let song = Song::from_samples_with(
            &d.samples[..n10],
            d.sample_rate,
            "clip",
            &AnalysisOptions::librosa(),
        )
        .unwrap();
        let want = frames(&case.join("beats.npy"));
        let frac = fraction_within(&want, &song.beat_frames, 1);
        println!(
            "{}: {:.0}% of librosa beats within ±1 frame",
            case.display(),
            100.0 * frac
        );
        assert!(
            frac >= 0.8,
            "{}: {:?} vs {:?}",
            case.display(),
            song.beat_frames,
            want
        );
    }
}

#[test]
fn song_fields_are_aligned_and_consistent() {
    let song = Song::from_file(golden_music().join("synthetic_120bpm.wav")).unwrap();
    assert_eq!(song.source_sample_rate, 44100);
    assert!((song.duration_s - 10.0).abs() < 1e-9);
    assert_eq!(song.samples.len(), 153_600);
    assert_eq!(song.n_frames, 301);
    assert_eq!(song.stft_real.len(), 301 * STFT_DIM);
    assert_eq!(song.onset_env.len(), 301);
    assert_eq!(song.energy.len(), 301);
    assert!(song.stft_frame(300).is_some() && song.stft_frame(301).is_none());
    assert!((song.tempo_bpm - 120.0).abs() < 0.5, "{}", song.tempo_bpm);
    // Beat frames are the nearest frames to the (finer) beat times.
    assert_eq!(song.beat_frames.len(), song.beat_times_s.len());
    assert_eq!(song.beat_confidence.len(), song.beat_times_s.len());
    for (f, t) in song.beat_frames.iter().zip(&song.beat_times_s) {
        assert!((*f as f64 / 30.0 - t).abs() <= 0.5 / 30.0 + 1e-12);
    }
    // Clicks every 0.5 s from 0.25 s: beats on frames 7.5 + 15k, ±1.
    for &b in &song.beat_frames {
        let r = (b as f64 - 7.5).rem_euclid(15.0);
        assert!(!(1.6..=13.4).contains(&r), "beat {b}");
    }
    assert!(song.energy.iter().all(|&e| (0.0..=1.0).contains(&e)));
    let json = serde_json::to_string(&song).unwrap();
    assert!(!json.contains("\"samples\""));
    let back: Song = serde_json::from_str(&json).unwrap();
    assert_eq!(back.beat_source, song.beat_source);
    assert_eq!(back.tempo_candidates.len(), song.tempo_candidates.len());
    assert!((back.tempo_candidates[0].bpm - song.tempo_candidates[0].bpm).abs() < 1e-9);
    // With the librosa method the beat times are the beat frames' times.
    let lib = Song::from_file_with(
        golden_music().join("synthetic_120bpm.wav"),
        &AnalysisOptions::librosa(),
    )
    .unwrap();
    assert_eq!(lib.tempo_bpm, 120.0);
    for (f, t) in lib.beat_frames.iter().zip(&lib.beat_times_s) {
        assert!((*f as f64 / 30.0 - t).abs() < 1e-12);
    }
}

#[test]
fn downbeats_and_phrases_follow_the_demo_grid() {
    let demo = demo_song(120.0, 16);
    let song = Song::from_samples(&demo.samples, demo.sample_rate, "demo").unwrap();
    assert!((song.tempo_bpm - 120.0).abs() < 1.0, "{}", song.tempo_bpm);
    let grid = &demo.downbeat_times;
    assert!(song.downbeats.len() >= 12, "{:?}", song.downbeat_times_s);
    for t in &song.downbeat_times_s {
        let nearest = grid
            .iter()
            .map(|g| (g - t).abs())
            .fold(f64::INFINITY, f64::min);
        assert!(
            nearest <= 1.5 / 30.0,
            "downbeat at {t} s is off the bar grid"
        );
    }
    // Phrases: whole 8-counts between the pickup and the tail, starting on downbeats.
    let full: Vec<&Phrase> = song.phrases.iter().filter(|p| p.n_beats == 8).collect();
    assert!(full.len() >= 6);
    for p in &full {
        assert!(song.downbeats.contains(&p.first_beat));
    }
    // The demo's progression repeats every 4 bars, so phrases start on an even bar.
    let bar_of = |t: f64| (t / 2.0).round() as i64;
    let parities: std::collections::HashSet<i64> =
        full.iter().map(|p| bar_of(p.start_s) % 2).collect();
    assert_eq!(parities.len(), 1);
}
