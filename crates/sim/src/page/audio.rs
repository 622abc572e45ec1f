//! The song beside the page: the user's file copied as it is (the browser decodes wav,
//! flac, mp3 and ogg), or samples the program made (the demo song) written as 16-bit WAV.

use std::path::{Path, PathBuf};

use super::{perr, write_atomic};
use crate::SimError;

/// Where the page's song comes from.
pub enum PageAudio<'a> {
    None,
    /// An audio file, copied next to the page as `song.<its extension>`.
    File(&'a Path),
    /// Mono samples in [-1, 1] at `rate` Hz, written as `song.wav`.
    Samples {
        samples: &'a [f32],
        rate: u32,
    },
}

pub(super) fn write_audio(dir: &Path, a: &PageAudio) -> Result<Option<PathBuf>, SimError> {
    match a {
        PageAudio::None => Ok(None),
        PageAudio::File(src) => {
            let ext = src
                .extension()
                .map(|e| e.to_string_lossy().to_lowercase())
                .unwrap_or_else(|| "audio".into());
            let out = dir.join(format!("song.{ext}"));
            let bytes = std::fs::read(src).map_err(|e| perr(src, e))?;
            write_atomic(&out, &bytes)?;
            Ok(Some(out))
        }
        PageAudio::Samples { samples, rate } => {
            let out = dir.join("song.wav");
            write_atomic(&out, &wav(samples, *rate))?;
            Ok(Some(out))
        }
    }
}

/// A canonical 44-byte-header PCM WAV (mono, 16-bit).
pub fn wav(samples: &[f32], rate: u32) -> Vec<u8> {
    let data_len = (samples.len() * 2) as u32;
    let mut b = Vec::with_capacity(44 + data_len as usize);
    b.extend_from_slice(b"RIFF");
    b.extend_from_slice(&(36 + data_len).to_le_bytes());
    b.extend_from_slice(b"WAVEfmt ");
    b.extend_from_slice(&16u32.to_le_bytes()); // fmt chunk size
    b.extend_from_slice(&1u16.to_le_bytes()); // PCM
    b.extend_from_slice(&1u16.to_le_bytes()); // mono
    b.extend_from_slice(&rate.to_le_bytes());
    b.extend_from_slice(&(rate * 2).to_le_bytes()); // bytes per second
    b.extend_from_slice(&2u16.to_le_bytes()); // block align
    b.extend_from_slice(&16u16.to_le_bytes()); // bits per sample
    b.extend_from_slice(b"data");
    b.extend_from_slice(&data_len.to_le_bytes());
    for s in samples {
        let v = (s.clamp(-1.0, 1.0) * 32767.0).round() as i16;
        b.extend_from_slice(&v.to_le_bytes());
    }
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wav_header_describes_the_samples() {
        let w = wav(&[0.0, 1.0, -1.0, 0.5], 15360);
        assert_eq!(w.len(), 44 + 8);
        assert_eq!(&w[..4], b"RIFF");
        assert_eq!(u32::from_le_bytes(w[4..8].try_into().unwrap()), 44 + 8 - 8);
        assert_eq!(u32::from_le_bytes(w[24..28].try_into().unwrap()), 15360);
        assert_eq!(i16::from_le_bytes([w[46], w[47]]), 32767);
        assert_eq!(i16::from_le_bytes([w[48], w[49]]), -32767);
    }
}
