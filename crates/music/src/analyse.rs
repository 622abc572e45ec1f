//! The pipeline behind [`Song::from_file`] and [`Song::from_samples`].

use crate::bars::bars_and_phrases;
use crate::beat::{beat_track, BeatOptions};
use crate::onset::{energy_envelope, log_mel_spectrogram, onset_from_log_mel, Aggregate, N_MELS};
use crate::song::{Song, FPS, HOP, MODEL_SR};
use crate::stft::{n_frames, stft_real};
use crate::{decode, resample, MusicError};
use std::path::Path;

/// Shortest audio we analyse: two seconds give the tempo estimator at least a few beats.
pub const MIN_DURATION_S: f64 = 2.0;
/// Highest sample rate accepted (anything above is a broken header).
pub const MAX_SAMPLE_RATE: u32 = 768_000;

/// Decode, mix to mono, resample to 15 360 Hz and analyse.
pub fn analyse_file(path: &Path) -> Result<Song, MusicError> {
    let d = decode::decode_file(path)?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| path.display().to_string());
    analyse(&d.samples, d.sample_rate, &name, path)
}

/// Analyse mono samples at `sample_rate`; `path` labels errors.
pub fn analyse(
    samples: &[f32],
    sample_rate: u32,
    name: &str,
    path: &Path,
) -> Result<Song, MusicError> {
    if sample_rate == 0 || sample_rate > MAX_SAMPLE_RATE {
        return Err(MusicError::SampleRate {
            path: path.to_path_buf(),
            rate: sample_rate,
        });
    }
    if samples.is_empty() {
        return Err(MusicError::Empty {
            path: path.to_path_buf(),
        });
    }
    if samples.iter().any(|s| !s.is_finite()) {
        return Err(MusicError::NonFinite {
            path: path.to_path_buf(),
        });
    }
    let duration_s = samples.len() as f64 / sample_rate as f64;
    if duration_s < MIN_DURATION_S {
        return Err(MusicError::TooShort {
            path: path.to_path_buf(),
            duration_s,
            min_s: MIN_DURATION_S,
        });
    }
    let y = resample::resample(samples, sample_rate, MODEL_SR, path)?;
    Ok(analyse_model_rate(y, sample_rate, duration_s, name))
}

/// Everything after resampling; `y` is mono at 15 360 Hz.
pub fn analyse_model_rate(y: Vec<f32>, source_rate: u32, duration_s: f64, name: &str) -> Song {
    let sr = MODEL_SR as f64;
    let t_n = n_frames(y.len(), HOP);
    let stft = stft_real(&y);
    let log_mel = log_mel_spectrogram(&y, sr, HOP);
    let onset_env = onset_from_log_mel(&log_mel, N_MELS, HOP, Aggregate::Mean);
    let energy = energy_envelope(&y, HOP);
    let (tempo_bpm, beat_frames) = beat_track(&onset_env, sr, HOP, &BeatOptions::default());
    let (downbeats, phrases) = bars_and_phrases(&beat_frames, &log_mel, N_MELS, t_n);
    let beat_times_s: Vec<f64> = beat_frames.iter().map(|&b| b as f64 / FPS).collect();
    let downbeat_times_s = downbeats.iter().map(|&i| beat_times_s[i]).collect();
    Song {
        name: name.to_string(),
        source_sample_rate: source_rate,
        duration_s,
        samples: y,
        n_frames: t_n,
        stft_real: stft,
        onset_env,
        energy,
        tempo_bpm,
        beat_frames,
        beat_times_s,
        downbeats,
        downbeat_times_s,
        phrases,
    }
}
