//! The pipeline behind [`Song::from_file`] and [`Song::from_samples`].

use crate::bars::{bars_and_phrases, phrases_from_downbeats};
use crate::beat::{beat_track, BeatOptions};
use crate::onset::{energy_envelope, log_mel_spectrogram, onset_from_log_mel, Aggregate, N_MELS};
use crate::song::{
    AnalysisOptions, BeatMethod, BeatSource, Song, BEATS_PER_BAR, FPS, HOP, MODEL_SR,
};
use crate::stft::{n_frames, stft_real};
use crate::tempo_comb::TempoCandidate;
use crate::tracker::{beat_confidence, track, TrackerOptions};
use crate::{decode, resample, MusicError};
use std::path::Path;

/// Shortest audio we analyse: two seconds give the tempo estimator at least a few beats.
pub const MIN_DURATION_S: f64 = 2.0;
/// Highest sample rate accepted (anything above is a broken header).
pub const MAX_SAMPLE_RATE: u32 = 768_000;

/// Decode, mix to mono, resample to 15 360 Hz and analyse.
pub fn analyse_file(path: &Path, opts: &AnalysisOptions) -> Result<Song, MusicError> {
    check_options(opts)?;
    let d = decode::decode_file(path)?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| path.display().to_string());
    analyse(&d.samples, d.sample_rate, &name, path, opts)
}

/// Options that cannot be analysed with are errors before any decoding.
pub fn check_options(opts: &AnalysisOptions) -> Result<(), MusicError> {
    if let Some(bpm) = opts.bpm {
        if !(bpm.is_finite() && (10.0..=400.0).contains(&bpm)) {
            return Err(MusicError::Option {
                what: format!("tempo {bpm} BPM is out of range (give 10 to 400 BPM)"),
            });
        }
    }
    if !opts.beat_offset_ms.is_finite() {
        return Err(MusicError::Option {
            what: format!("beat offset {} ms is not a number", opts.beat_offset_ms),
        });
    }
    Ok(())
}

/// Analyse mono samples at `sample_rate`; `path` labels errors.
pub fn analyse(
    samples: &[f32],
    sample_rate: u32,
    name: &str,
    path: &Path,
    opts: &AnalysisOptions,
) -> Result<Song, MusicError> {
    check_options(opts)?;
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
    Ok(analyse_model_rate(y, sample_rate, duration_s, name, opts))
}

/// Beats before the user's offset and the downbeat/phrase grouping.
struct Beats {
    times_s: Vec<f64>,
    /// 1-based position in the bar of every beat, when known.
    beat_in_bar: Option<Vec<usize>>,
    meter: usize,
    confidence: Vec<f64>,
    tempo_bpm: f64,
    candidates: Vec<TempoCandidate>,
    source: BeatSource,
}

fn median_tempo(times: &[f64]) -> Option<f64> {
    let mut ibis: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
    if ibis.is_empty() {
        return None;
    }
    ibis.sort_by(|a, b| a.total_cmp(b));
    Some(60.0 / ibis[ibis.len() / 2])
}

fn find_beats(y: &[f32], onset_env: &[f32], opts: &AnalysisOptions) -> Beats {
    let sr = MODEL_SR as f64;
    if let Some(user) = &opts.beats {
        let tempo_bpm = median_tempo(&user.times_s).unwrap_or(0.0);
        let beat_in_bar = user
            .beat_numbers
            .as_ref()
            .map(|n| n.iter().map(|&k| k as usize).collect::<Vec<_>>());
        let meter = beat_in_bar
            .as_ref()
            .and_then(|b| b.iter().copied().max())
            .filter(|&m| m >= 2)
            .unwrap_or(BEATS_PER_BAR);
        return Beats {
            confidence: vec![1.0; user.times_s.len()],
            times_s: user.times_s.clone(),
            beat_in_bar,
            meter,
            tempo_bpm,
            candidates: vec![TempoCandidate {
                bpm: tempo_bpm,
                weight: 1.0,
            }],
            source: BeatSource::UserFile {
                path: user.path.display().to_string(),
            },
        };
    }
    let method = opts.beat_method;
    let source = match opts.bpm {
        Some(bpm) => BeatSource::UserTempo { method, bpm },
        None => BeatSource::Tracked { method },
    };
    match method {
        BeatMethod::Librosa => {
            let bo = BeatOptions {
                bpm: opts.bpm,
                ..BeatOptions::default()
            };
            let (tempo_bpm, frames) = beat_track(onset_env, sr, HOP, &bo);
            let times_s = frames.iter().map(|&b| b as f64 / FPS).collect();
            Beats {
                confidence: beat_confidence(onset_env, &frames),
                times_s,
                beat_in_bar: None,
                meter: BEATS_PER_BAR,
                tempo_bpm,
                candidates: vec![TempoCandidate {
                    bpm: tempo_bpm,
                    weight: 1.0,
                }],
                source,
            }
        }
        BeatMethod::BarPointer => {
            let to = TrackerOptions {
                bpm: opts.bpm,
                ..opts.tracker.clone()
            };
            let t = track(y, sr, &to);
            Beats {
                times_s: t.beat_times_s,
                beat_in_bar: Some(t.beat_in_bar),
                meter: t.meter,
                confidence: t.confidence,
                tempo_bpm: t.tempo_bpm,
                candidates: t.tempo_candidates,
                source,
            }
        }
    }
}

/// Everything after resampling; `y` is mono at 15 360 Hz.
pub fn analyse_model_rate(
    y: Vec<f32>,
    source_rate: u32,
    duration_s: f64,
    name: &str,
    opts: &AnalysisOptions,
) -> Song {
    let sr = MODEL_SR as f64;
    let t_n = n_frames(y.len(), HOP);
    let stft = stft_real(&y);
    let log_mel = log_mel_spectrogram(&y, sr, HOP);
    let onset_env = onset_from_log_mel(&log_mel, N_MELS, HOP, Aggregate::Mean);
    let energy = energy_envelope(&y, HOP);
    let b = find_beats(&y, &onset_env, opts);
    // The user's offset, then only beats inside the song.
    let shift = opts.beat_offset_ms / 1000.0;
    let keep: Vec<usize> = (0..b.times_s.len())
        .filter(|&i| {
            let t = b.times_s[i] + shift;
            t >= 0.0 && t <= duration_s
        })
        .collect();
    let beat_times_s: Vec<f64> = keep.iter().map(|&i| b.times_s[i] + shift).collect();
    let beat_confidence: Vec<f64> = keep.iter().map(|&i| b.confidence[i]).collect();
    let last_frame = t_n.saturating_sub(1);
    let mut beat_frames: Vec<usize> = beat_times_s
        .iter()
        .map(|&t| ((t * FPS).round() as usize).min(last_frame))
        .collect();
    // Two beats closer than a 30-fps frame (only from a beat file) stay distinct frames.
    for i in 1..beat_frames.len() {
        if beat_frames[i] <= beat_frames[i - 1] {
            beat_frames[i] = beat_frames[i - 1] + 1;
        }
    }
    let (downbeats, mut phrases) = match &b.beat_in_bar {
        Some(pos) => {
            let downbeats: Vec<usize> = keep
                .iter()
                .enumerate()
                .filter_map(|(k, &i)| (pos[i] == 1).then_some(k))
                .collect();
            let phrases =
                phrases_from_downbeats(&beat_frames, &downbeats, b.meter, &log_mel, N_MELS, t_n);
            (downbeats, phrases)
        }
        None => bars_and_phrases(&beat_frames, &log_mel, N_MELS, t_n),
    };
    // Phrase times are their first beats' times (finer than the 30-fps frame).
    let starts_s: Vec<f64> = phrases.iter().map(|p| beat_times_s[p.first_beat]).collect();
    for (k, p) in phrases.iter_mut().enumerate() {
        p.start_s = starts_s[k];
        if let Some(&next) = starts_s.get(k + 1) {
            p.end_s = next;
        }
        let c = &beat_confidence[p.first_beat..p.first_beat + p.n_beats];
        p.confidence = if c.is_empty() {
            0.0
        } else {
            c.iter().sum::<f64>() / c.len() as f64
        };
    }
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
        tempo_bpm: b.tempo_bpm,
        tempo_candidates: b.candidates,
        beat_source: b.source,
        beat_offset_ms: opts.beat_offset_ms,
        beat_frames,
        beat_times_s,
        beat_confidence,
        meter: b.meter,
        downbeats,
        downbeat_times_s,
        phrases,
    }
}
