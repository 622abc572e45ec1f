//! [`Song`]: the one value the generators (GCDance, choreographer) consume.

use crate::beatfile::UserBeats;
use crate::tempo_comb::TempoCandidate;
use crate::tracker::TrackerOptions;
use serde::{Deserialize, Serialize};

/// The model sample rate: 30 frames/s × hop 512 (GCDance `librosa.load(sr=15360)`).
pub const MODEL_SR: u32 = 15_360;
/// Hop between feature frames at [`MODEL_SR`]; one frame per motion frame.
pub const HOP: usize = 512;
/// Feature frames per second (= motion frames per second).
pub const FPS: f64 = 30.0;
/// Width of GCDance's STFT-real feature: n_fft 384 → 193 bins.
pub const STFT_DIM: usize = 193;
/// Beats per bar assumed by the librosa method's downbeat / phrase grouping, and the
/// common meter (dance music is 4/4).
pub const BEATS_PER_BAR: usize = 4;
/// Beats per phrase in 4/4: a dancer's "8-count" (a phrase is two bars).
pub const BEATS_PER_PHRASE: usize = 8;

/// Which beat tracker analyses a song.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BeatMethod {
    /// The bar-pointer model over SuperFlux features (meters 3/4 and 4/4, confidences).
    #[default]
    BarPointer,
    /// librosa's `beat_track` (Ellis 2007 dynamic programming), bit for bit; downbeats by
    /// the accent heuristic of [`crate::bars_and_phrases`], 4/4 only.
    Librosa,
}

impl BeatMethod {
    /// The name used on the command line and in JSON.
    pub fn name(self) -> &'static str {
        match self {
            BeatMethod::BarPointer => "bar-pointer",
            BeatMethod::Librosa => "librosa",
        }
    }
}

/// Where a song's beats came from, for every output that shows beats.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum BeatSource {
    /// Tracked from the audio.
    Tracked { method: BeatMethod },
    /// Tracked at the user's tempo.
    UserTempo { method: BeatMethod, bpm: f64 },
    /// Read from the user's beat file.
    UserFile { path: String },
}

impl Default for BeatSource {
    fn default() -> Self {
        BeatSource::Tracked {
            method: BeatMethod::default(),
        }
    }
}

impl std::fmt::Display for BeatSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BeatSource::Tracked { method } => write!(f, "tracked ({})", method.name()),
            BeatSource::UserTempo { method, bpm } => {
                write!(f, "tracked at the given {bpm} BPM ({})", method.name())
            }
            BeatSource::UserFile { path } => write!(f, "read from {path}"),
        }
    }
}

/// How a song is analysed: the beat tracker and what the user knows better.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct AnalysisOptions {
    /// Beat tracker (ignored when `beats` is given).
    pub beat_method: BeatMethod,
    /// Bar-pointer tracker settings (its tempo prior: e.g. a genre's range).
    pub tracker: TrackerOptions,
    /// The user's tempo, BPM: the trackers keep to it.
    pub bpm: Option<f64>,
    /// The user's beats: used as they are, not tracked.
    pub beats: Option<UserBeats>,
    /// Shift applied to every beat, milliseconds (positive: later).
    pub beat_offset_ms: f64,
}

impl AnalysisOptions {
    /// librosa's beat tracker, nothing else changed.
    pub fn librosa() -> AnalysisOptions {
        AnalysisOptions {
            beat_method: BeatMethod::Librosa,
            ..AnalysisOptions::default()
        }
    }
}

/// One 8-count phrase: two bars (eight beats in 4/4) starting on a downbeat. The first phrase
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
    /// Start time, seconds: the time of its first beat.
    pub start_s: f64,
    /// End time, seconds: the next phrase's start, or `end_frame / 30` for the last.
    pub end_s: f64,
    /// Mean confidence of its beats, 0..=1 (see [`Song::beat_confidence`]).
    #[serde(default)]
    pub confidence: f64,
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
    /// Global tempo, beats per minute: the median beat interval of the bar-pointer
    /// tracker's beats (or of the user's); librosa's tempogram estimate with the librosa
    /// method.
    pub tempo_bpm: f64,
    /// Tempo hypotheses with their weights, best first (the comb filter's candidates; the
    /// one tempo used when the librosa method or the user decides it).
    #[serde(default)]
    pub tempo_candidates: Vec<TempoCandidate>,
    /// Where the beats came from (tracker and method, the user's tempo, or a beat file).
    #[serde(default)]
    pub beat_source: BeatSource,
    /// The user's shift of every beat, milliseconds (0 when none).
    #[serde(default)]
    pub beat_offset_ms: f64,
    /// Beat positions as feature-frame indices (the nearest frame to each beat time),
    /// increasing.
    pub beat_frames: Vec<usize>,
    /// Beat times, seconds (60-fps resolution from the bar-pointer tracker, `beat_frames[i]
    /// / 30` from librosa's, as given from a beat file).
    pub beat_times_s: Vec<f64>,
    /// Confidence of each beat, 0..=1 (1 for the user's beats): how clearly an onset
    /// stands out at the beat against the frames between beats, lowered where the beat
    /// interval departs from its neighbours'.
    #[serde(default)]
    pub beat_confidence: Vec<f64>,
    /// Beats per bar (3 or 4 from the bar-pointer tracker; 4 with the librosa method).
    #[serde(default = "default_meter")]
    pub meter: usize,
    /// Indices into `beat_frames` of the downbeats (beat "1" of each bar): from the bar
    /// position of the bar-pointer model, the beat numbers of a beat file, or (librosa
    /// method, unnumbered beat files) every fourth beat from the phase with the strongest
    /// bass onsets and harmonic changes.
    pub downbeats: Vec<usize>,
    /// Downbeat times, seconds.
    pub downbeat_times_s: Vec<f64>,
    /// 8-count phrases, in order, covering the beats from the first downbeat on.
    pub phrases: Vec<Phrase>,
}

fn default_meter() -> usize {
    BEATS_PER_BAR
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
