//! dancebot-music: everything the pipeline needs from a song.
//!
//! Owns decoding (symphonia), resampling to the model rate 15 360 Hz, GCDance's STFT
//! feature, onset strength, tempo, the beat tracker, downbeats and 8-count phrases, beat
//! metrics (F-measure, BAS), and the [`Song`] value the generators consume.

mod error;
mod song;

pub use error::MusicError;
pub use song::{Phrase, Song, BEATS_PER_BAR, BEATS_PER_PHRASE, FPS, HOP, MODEL_SR, STFT_DIM};

impl Song {
    /// Decode an audio file (wav, flac, mp3, ogg/vorbis), mix to mono, resample to
    /// 15 360 Hz and analyse it.
    pub fn from_file(path: impl AsRef<std::path::Path>) -> Result<Song, MusicError> {
        let path = path.as_ref();
        Err(MusicError::Unsupported {
            path: path.to_path_buf(),
            detail: "analysis not implemented yet".into(),
        })
    }

    /// Analyse mono samples at any rate; `name` labels errors and the result.
    pub fn from_samples(samples: &[f32], sample_rate: u32, name: &str) -> Result<Song, MusicError> {
        let _ = (samples, sample_rate);
        Err(MusicError::Unsupported {
            path: name.into(),
            detail: "analysis not implemented yet".into(),
        })
    }
}
