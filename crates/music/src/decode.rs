//! Decoding any supported file (wav, flac, mp3, ogg/vorbis) to mono f32 with symphonia 0.6.

use crate::MusicError;
use std::fs::File;
use std::path::Path;
use symphonia::core::codecs::audio::AudioDecoderOptions;
use symphonia::core::errors::Error as SymError;
use symphonia::core::formats::probe::Hint;
use symphonia::core::formats::{FormatOptions, TrackType};
use symphonia::core::io::MediaSourceStream;
use symphonia::core::meta::MetadataOptions;

/// Decoded audio: mono samples (channel mean, as librosa's `to_mono`) at the file's rate.
#[derive(Debug, Clone)]
pub struct Decoded {
    pub samples: Vec<f32>,
    pub sample_rate: u32,
    pub channels: usize,
}

/// Decode a whole file to mono f32.
pub fn decode_file(path: &Path) -> Result<Decoded, MusicError> {
    let file = File::open(path).map_err(|source| MusicError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let unsupported = |detail: String| MusicError::Unsupported {
        path: path.to_path_buf(),
        detail,
    };
    let corrupt = |detail: String| MusicError::Corrupt {
        path: path.to_path_buf(),
        detail,
    };
    let mss = MediaSourceStream::new(Box::new(file), Default::default());
    let mut hint = Hint::new();
    if let Some(ext) = path.extension().and_then(|e| e.to_str()) {
        hint.with_extension(ext);
    }
    let mut format = symphonia::default::get_probe()
        .probe(
            &hint,
            mss,
            FormatOptions::default(),
            MetadataOptions::default(),
        )
        .map_err(|e| match e {
            SymError::IoError(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => {
                MusicError::Empty {
                    path: path.to_path_buf(),
                }
            }
            SymError::Unsupported(what) => {
                unsupported(format!("no demuxer recognises it ({what})"))
            }
            other => corrupt(other.to_string()),
        })?;
    let track = format
        .default_track(TrackType::Audio)
        .ok_or_else(|| unsupported("no audio track".into()))?;
    let track_id = track.id;
    let params = track
        .codec_params
        .as_ref()
        .and_then(|p| p.audio())
        .ok_or_else(|| unsupported("track has no audio codec parameters".into()))?
        .clone();
    let mut decoder = symphonia::default::get_codecs()
        .make_audio_decoder(&params, &AudioDecoderOptions::default())
        .map_err(|e| unsupported(format!("no decoder for the codec ({e})")))?;

    let mut mono: Vec<f32> = Vec::new();
    let mut interleaved: Vec<f32> = Vec::new();
    let mut rate = params.sample_rate.unwrap_or(0);
    let mut channels = 0usize;
    let mut decode_errors = 0usize;
    loop {
        let packet = match format.next_packet() {
            Ok(Some(p)) => p,
            Ok(None) => break,
            // A truncated file ends with an unexpected EOF: keep what was decoded.
            Err(SymError::IoError(io)) if io.kind() == std::io::ErrorKind::UnexpectedEof => break,
            Err(SymError::ResetRequired) => break,
            Err(e) => return Err(corrupt(e.to_string())),
        };
        if packet.track_id != track_id {
            continue;
        }
        match decoder.decode(&packet) {
            Ok(buf) => {
                let spec = buf.spec();
                rate = spec.rate();
                let ch = spec.channels().count().max(1);
                channels = ch;
                buf.copy_to_vec_interleaved(&mut interleaved);
                if ch == 1 {
                    mono.extend_from_slice(&interleaved);
                } else {
                    let inv = 1.0 / ch as f32;
                    mono.extend(
                        interleaved
                            .chunks_exact(ch)
                            .map(|f| f.iter().sum::<f32>() * inv),
                    );
                }
            }
            // Skip a damaged packet as players do, but not a file that is all damage.
            Err(SymError::DecodeError(_)) => {
                decode_errors += 1;
                if decode_errors > 100 && mono.is_empty() {
                    return Err(corrupt("every packet fails to decode".into()));
                }
            }
            Err(e) => return Err(corrupt(e.to_string())),
        }
    }
    if rate == 0 {
        return Err(MusicError::SampleRate {
            path: path.to_path_buf(),
            rate,
        });
    }
    if mono.is_empty() {
        return Err(MusicError::Empty {
            path: path.to_path_buf(),
        });
    }
    if mono.iter().any(|s| !s.is_finite()) {
        return Err(MusicError::NonFinite {
            path: path.to_path_buf(),
        });
    }
    Ok(Decoded {
        samples: mono,
        sample_rate: rate,
        channels,
    })
}
