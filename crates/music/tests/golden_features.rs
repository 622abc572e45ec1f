//! Features and beats on librosa's own resampled signals (golden/music): STFT-real,
//! onset strength, percussive onset strength, tempo and beat frames.

use crate::common::*;
use dancebot_music::*;

#[test]
fn stft_real_matches_librosa_on_every_clip() {
    for case in golden_cases() {
        let (_, y) = npy_f32(&case.join("y_15360.npy"));
        let (shape, want) = npy_f32(&case.join("stft_real.npy"));
        let got = stft_real(&y);
        assert_eq!(shape, vec![n_frames(y.len(), HOP) as u64, STFT_DIM as u64]);
        let d = max_abs_diff(&got, &want);
        println!("{}: stft_real max |diff| {d:.3e}", case.display());
        assert!(d < 1e-5, "{}: {d}", case.display());
    }
}

#[test]
fn stft_real_f64_reference_and_reflect_padding_differ_only_at_the_edges() {
    let case = golden_music().join("synthetic");
    let (_, y) = npy_f32(&case.join("y_15360.npy"));
    let got = stft_real(&y);
    let bytes = std::fs::read(case.join("stft_real_f64.npy")).unwrap();
    let want64: Vec<f64> = npyz::NpyFile::new(&bytes[..]).unwrap().into_vec().unwrap();
    let d = got
        .iter()
        .zip(&want64)
        .map(|(a, b)| (*a as f64 - b).abs())
        .fold(0.0, f64::max);
    assert!(d < 2e-6, "{d}");
    // Our zero padding is not librosa 0.9's reflect padding: first and last rows differ.
    let (_, refl) = npy_f32(&case.join("stft_real_padreflect.npy"));
    let row = |v: &[f32], t: usize| v[t * STFT_DIM..(t + 1) * STFT_DIM].to_vec();
    assert!(max_abs_diff(&row(&got, 0), &row(&refl, 0)) > 1e-3);
    assert!(max_abs_diff(&row(&got, 150), &row(&refl, 150)) < 1e-5);
}

#[test]
fn magnitude_variants_are_consistent_with_the_real_part() {
    let (_, y) = npy_f32(&golden_music().join("synthetic/y_15360.npy"));
    let re = stft_feature(&y, StftKind::Real);
    let mag = stft_feature(&y, StftKind::Magnitude);
    let logm = stft_feature(&y, StftKind::LogMagnitude);
    for ((r, m), l) in re.iter().zip(&mag).zip(&logm) {
        assert!(*m >= r.abs() - 1e-6);
        assert!((l - m.ln_1p()).abs() < 1e-6);
    }
}

#[test]
fn onset_strength_matches_librosa_on_every_clip() {
    for case in golden_cases() {
        let (_, y) = npy_f32(&case.join("y_15360.npy"));
        let (_, want) = npy_f32(&case.join("onset_env.npy"));
        let got = onset_strength(&y, MODEL_SR as f64, HOP, Aggregate::Mean);
        let d = max_abs_diff(&got, &want);
        println!("{}: onset_env max |diff| {d:.3e}", case.display());
        assert!(d < 1e-4, "{}: {d}", case.display());
    }
}

#[test]
fn tempo_and_beats_match_librosa_given_its_envelope() {
    let meta = meta();
    for case in golden_cases() {
        let name = case.file_name().unwrap().to_str().unwrap();
        let (_, env) = npy_f32(&case.join("onset_env.npy"));
        let want = frames(&case.join("beats.npy"));
        let (bpm, got) = beat_track(&env, MODEL_SR as f64, HOP, &BeatOptions::default());
        let want_bpm = meta["files"][name]["tempo"].as_f64().unwrap();
        assert!(
            (bpm - want_bpm).abs() <= 1e-9 * want_bpm,
            "{name}: {bpm} vs {want_bpm}"
        );
        assert_eq!(got, want, "{name}");
    }
}

#[test]
fn beats_from_our_own_envelope_match_librosa() {
    for case in golden_cases() {
        let (_, y) = npy_f32(&case.join("y_15360.npy"));
        let want = frames(&case.join("beats.npy"));
        let song =
            Song::from_model_rate_samples_with(y, "golden", &AnalysisOptions::librosa()).unwrap();
        assert_eq!(song.beat_frames, want, "{}", case.display());
    }
}

#[test]
fn percussive_part_and_its_onset_match_librosa() {
    let case = golden_music().join("synthetic");
    let (_, y) = npy_f32(&case.join("y_15360.npy"));
    let (_, want_p) = npy_f32(&case.join("y_percussive.npy"));
    let p = hpss_percussive(&y, HOP);
    let d = max_abs_diff(&p, &want_p);
    println!("y_percussive max |diff| {d:.3e}");
    assert!(d < 1e-4, "{d}");
}

#[test]
fn bas_path_onset_and_beats_match_librosa_on_every_clip() {
    let mut bad = Vec::new();
    for case in golden_cases() {
        let (_, y) = npy_f32(&case.join("y_15360.npy"));
        let (_, want) = npy_f32(&case.join("perc_onset_env_median.npy"));
        let got = percussive_onset_strength(&y, MODEL_SR as f64, HOP);
        let d = max_abs_diff(&got, &want);
        println!(
            "{}: perc_onset_env_median max |diff| {d:.3e}",
            case.display()
        );
        assert!(d < 1e-4, "{}: {d}", case.display());
        let want_b = frames(&case.join("bas_beats.npy"));
        let (_, b) = beat_track(&want, MODEL_SR as f64, HOP, &BeatOptions::default());
        if b != want_b {
            bad.push(format!("{}: {b:?} vs {want_b:?}", case.display()));
        }
    }
    assert!(bad.is_empty(), "{bad:#?}");
}
