//! [`Song`]: the one value the generators (GCDance, choreographer) consume.

use serde::{Deserialize, Serialize};

/// The model sample rate: 30 frames/s × hop 512 (GCDance `librosa.load(sr=15360)`).
pub const MODEL_SR: u32 = 15_360;
/// Hop between feature frames at [`MODEL_SR`]; one frame per motion frame.
pub const HOP: usize = 512;
/// Feature frames per second (= motion frames per second).
pub const FPS: f64 = 30.0;
/// Width of GCDance's STFT-real feature: n_fft 384 → 193 bins.
pub const STFT_DIM: usize = 193;
/// Beats per bar assumed by the downbeat / phrase grouping (dance music is 4/4).
pub const BEATS_PER_BAR: usize = 4;
/// Beats per phrase: a dancer's "8-count".
pub const BEATS_PER_PHRASE: usize = 8;

/// One 8-count phrase: eight beats (two 4/4 bars) starting on a downbeat. The first phrase
/// is a shorter "pickup" when beats precede the first phrase start, and the last phrase
/// may be cut short by the end of the song. How they are found: see [`crate::bars_and_phrases`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Phrase {
    /// Index into [`Song::beat_frames`] of the phrase's first beat (a downbeat).
    pub first_beat: usize,
    /// Number of beats in the phrase (8, except a leading pickup and the last phrase).
    pub n_beats: usize,
    /// Feature frame where the phrase starts (its first beat).
    pub start_frame: usize,
    /// Feature frame where it ends (exclusive): the next phrase's first beat, or the end
    /// of the song for the last phrase.
    pub end_frame: usize,
    /// Start time, seconds.
    pub start_s: f64,
    /// End time, seconds.
    pub end_s: f64,
}

/// A song analysed for dancing: features at 30 fps aligned to motion frames, beats, tempo,
/// bars and phrases.
///
/// Frame `t` of every per-frame field is centred at time `t / 30` s (sample `t · 512` at
/// 15 360 Hz), i.e. it lines up with motion frame `t` of a 30-fps motion starting with
/// the song. All per-frame fields have [`Song::n_frames`] entries,
/// `n_frames = 1 + floor(n_samples / 512)` (librosa's centred framing).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Song {
    /// File name (or the name given to [`Song::from_samples`]).
    pub name: String,
    /// Sample rate of the source before resampling, Hz.
    pub source_sample_rate: u32,
    /// Duration of the audio, seconds.
    pub duration_s: f64,
    /// Mono signal resampled to [`MODEL_SR`] (15 360 Hz), f32 in [-1, 1]. Not written
    /// to JSON (it is large); empty after deserialising.
    #[serde(skip)]
    pub samples: Vec<f32>,
    /// Number of feature frames (30 per second).
    pub n_frames: usize,
    /// GCDance's 193-d "basic" feature: real part of the STFT (n_fft 384, hop 512,
    /// periodic Hann, centred, zero padding), row-major `n_frames × 193`. Use
    /// [`Song::stft_frame`] for one row.
    pub stft_real: Vec<f32>,
    /// librosa-compatible onset strength per frame (mean over 128 mel bands of the
    /// half-wave-rectified first difference of the log-power mel spectrogram).
    pub onset_env: Vec<f32>,
    /// Loudness envelope per frame in [0, 1]: RMS over a 2048-sample centred window,
    /// divided by the song's maximum RMS. Use it to scale movement size.
    pub energy: Vec<f32>,
    /// Global tempo estimate, beats per minute (librosa's tempogram method, log-normal
    /// prior centred at 120 BPM).
    pub tempo_bpm: f64,
    /// Beat positions as feature-frame indices (librosa `beat_track`: Ellis DP,
    /// tightness 100, trimmed), increasing.
    pub beat_frames: Vec<usize>,
    /// Beat times, seconds (`beat_frames[i] / 30`).
    pub beat_times_s: Vec<f64>,
    /// Indices into `beat_frames` of the downbeats (beat "1" of each 4-beat bar), every
    /// fourth beat from the phase with the strongest bass onsets and harmonic changes.
    pub downbeats: Vec<usize>,
    /// Downbeat times, seconds.
    pub downbeat_times_s: Vec<f64>,
    /// 8-count phrases, in order, covering the beats from the first downbeat on.
    pub phrases: Vec<Phrase>,
}

impl Song {
    /// Row `t` of the STFT-real feature (193 values), or `None` past the end.
    pub fn stft_frame(&self, t: usize) -> Option<&[f32]> {
        self.stft_real.get(t * STFT_DIM..(t + 1) * STFT_DIM)
    }

    /// Time of feature frame `t`, seconds.
    pub fn frame_time_s(t: usize) -> f64 {
        t as f64 / FPS
    }
}
