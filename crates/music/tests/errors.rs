//! Bad input gives an error that names the file, never a panic.

use dancebot_music::{MusicError, Song};
use std::path::{Path, PathBuf};

fn tmp(name: &str, bytes: &[u8]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dancebot-music-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

/// A 16-bit PCM mono WAV.
pub fn wav_bytes(samples: &[f32], sr: u32) -> Vec<u8> {
    let data_len = (samples.len() * 2) as u32;
    let mut b = Vec::new();
    b.extend_from_slice(b"RIFF");
    b.extend_from_slice(&(36 + data_len).to_le_bytes());
    b.extend_from_slice(b"WAVEfmt ");
    b.extend_from_slice(&16u32.to_le_bytes());
    b.extend_from_slice(&1u16.to_le_bytes());
    b.extend_from_slice(&1u16.to_le_bytes());
    b.extend_from_slice(&sr.to_le_bytes());
    b.extend_from_slice(&(sr * 2).to_le_bytes());
    b.extend_from_slice(&2u16.to_le_bytes());
    b.extend_from_slice(&16u16.to_le_bytes());
    b.extend_from_slice(b"data");
    b.extend_from_slice(&data_len.to_le_bytes());
    for s in samples {
        b.extend_from_slice(&((s.clamp(-1.0, 1.0) * 32767.0).round() as i16).to_le_bytes());
    }
    b
}

fn assert_names(e: &MusicError, p: &Path) {
    let msg = e.to_string();
    assert!(msg.contains(&p.display().to_string()), "{msg}");
}

#[test]
fn missing_file_is_an_io_error() {
    let p = Path::new("/nonexistent/dir/song.wav");
    let e = Song::from_file(p).unwrap_err();
    assert!(matches!(e, MusicError::Io { .. }), "{e:?}");
    assert_names(&e, p);
}

#[test]
fn empty_file_is_rejected() {
    let p = tmp("empty.wav", b"");
    let e = Song::from_file(&p).unwrap_err();
    assert!(
        matches!(e, MusicError::Empty { .. } | MusicError::Unsupported { .. }),
        "{e:?}"
    );
    assert_names(&e, &p);
}

#[test]
fn garbage_and_text_are_unsupported_or_corrupt() {
    let junk: Vec<u8> = (0..4000u32).map(|i| (i * 7919 % 251) as u8).collect();
    for (name, bytes) in [
        ("junk.mp3", &junk[..]),
        ("notes.txt", &b"hello, not audio"[..]),
    ] {
        let p = tmp(name, bytes);
        let e = Song::from_file(&p).unwrap_err();
        assert!(
            matches!(
                e,
                MusicError::Unsupported { .. } | MusicError::Corrupt { .. }
            ),
            "{name}: {e:?}"
        );
        assert_names(&e, &p);
    }
}

#[test]
fn truncated_header_is_rejected() {
    let full = wav_bytes(&vec![0.1; 44100], 22050);
    let p = tmp("truncated.wav", &full[..30]);
    let e = Song::from_file(&p).unwrap_err();
    assert_names(&e, &p);
}

#[test]
fn wav_with_a_header_but_no_samples_is_empty() {
    let p = tmp("nodata.wav", &wav_bytes(&[], 22050));
    let e = Song::from_file(&p).unwrap_err();
    assert!(
        matches!(e, MusicError::Empty { .. } | MusicError::Corrupt { .. }),
        "{e:?}"
    );
    assert_names(&e, &p);
}

#[test]
fn too_short_audio_is_rejected() {
    let p = tmp("short.wav", &wav_bytes(&vec![0.1; 11025], 22050));
    let e = Song::from_file(&p).unwrap_err();
    assert!(matches!(e, MusicError::TooShort { .. }), "{e:?}");
    assert_names(&e, &p);
    let e = Song::from_samples(&[0.0; 100], 15360, "tiny").unwrap_err();
    assert!(matches!(e, MusicError::TooShort { .. }));
}

#[test]
fn bad_samples_and_rates_from_memory_are_rejected() {
    let e = Song::from_samples(&[f32::NAN; 40000], 15360, "nan-song").unwrap_err();
    assert!(matches!(e, MusicError::NonFinite { .. }));
    assert!(e.to_string().contains("nan-song"));
    let e = Song::from_samples(&[0.0; 40000], 0, "zero-rate").unwrap_err();
    assert!(matches!(e, MusicError::SampleRate { .. }));
    let e = Song::from_samples(&[], 15360, "nothing").unwrap_err();
    assert!(matches!(e, MusicError::Empty { .. }));
}

#[test]
fn silence_is_a_valid_song_without_beats() {
    let song = Song::from_samples(&vec![0.0; 15360 * 3], 15360, "silence").unwrap();
    assert!(song.beat_frames.is_empty());
    assert_eq!(song.tempo_bpm, 0.0);
    assert!(song.phrases.is_empty());
    assert!(song.energy.iter().all(|&e| e == 0.0));
}
