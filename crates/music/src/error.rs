//! The one error type of the crate. Every variant names the file (or the in-memory name)
//! it is about, so a caller can print it as is.

use std::path::PathBuf;

/// Everything that can go wrong while turning audio into a [`crate::Song`].
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MusicError {
    /// The file could not be opened or read.
    #[error("{path}: cannot open the file")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// No demuxer/decoder recognises the container or codec.
    #[error("{path}: unsupported audio format: {detail}")]
    Unsupported { path: PathBuf, detail: String },
    /// The container was recognised but the stream is damaged.
    #[error("{path}: corrupt audio: {detail}")]
    Corrupt { path: PathBuf, detail: String },
    /// The stream decoded to zero samples.
    #[error("{path}: no audio samples")]
    Empty { path: PathBuf },
    /// Too little audio to analyse (fewer than the minimum duration).
    #[error("{path}: audio is too short: {duration_s:.3} s, need at least {min_s} s")]
    TooShort {
        path: PathBuf,
        duration_s: f64,
        min_s: f64,
    },
    /// A sample rate of zero or an absurd value.
    #[error("{path}: invalid sample rate {rate} Hz")]
    SampleRate { path: PathBuf, rate: u32 },
    /// NaN or infinite samples.
    #[error("{path}: audio contains non-finite samples")]
    NonFinite { path: PathBuf },
    /// The resampler refused the input.
    #[error("{path}: resampling {from} Hz -> {to} Hz failed: {detail}")]
    Resample {
        path: PathBuf,
        from: u32,
        to: u32,
        detail: String,
    },
    /// A beat file line that is not a beat (`line` is 1-based).
    #[error("{path}:{line}: {problem}")]
    BeatFile {
        path: PathBuf,
        line: usize,
        problem: String,
    },
    /// A beat file with no beats in it.
    #[error("{path}: no beats in the file (expected one time in seconds per line)")]
    NoBeats { path: PathBuf },
    /// An analysis option out of range (`--bpm 0`, a NaN offset).
    #[error("{what}")]
    Option { what: String },
}
