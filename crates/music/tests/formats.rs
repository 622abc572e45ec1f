//! The four container/codec paths on the crate's own fixtures (tests/data/README.md):
//! left channel a 440 Hz tone, right channel 3 kHz clicks at 120 BPM.

use dancebot_music::*;
use std::path::PathBuf;

fn fixture(ext: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("tests/data/tone_clicks.{ext}"))
}

#[test]
fn every_format_decodes_to_the_same_mono_mix() {
    let wav = decode_file(&fixture("wav")).unwrap();
    assert_eq!((wav.sample_rate, wav.channels), (22_050, 2));
    assert_eq!(wav.samples.len(), 3 * 22_050);
    // Mono is the channel mean: at the first click the tone is ~0 and the click is 0.6 sin.
    let max = wav.samples.iter().fold(0f32, |m, v| m.max(v.abs()));
    assert!((0.3..0.5).contains(&max), "{max}");
    for ext in ["flac", "ogg", "mp3"] {
        let d = decode_file(&fixture(ext)).unwrap();
        assert_eq!((d.sample_rate, d.channels), (22_050, 2), "{ext}");
        assert_eq!(d.samples.len(), wav.samples.len(), "{ext}: length");
        if ext == "flac" {
            // Lossless: equal up to the integer-to-float scaling of the two decoders.
            let max = d
                .samples
                .iter()
                .zip(&wav.samples)
                .map(|(a, b)| (a - b).abs())
                .fold(0f32, f32::max);
            assert!(max < 1e-4, "flac differs from wav by {max}");
            continue;
        }
        let rms = (d
            .samples
            .iter()
            .zip(&wav.samples)
            .map(|(a, b)| ((a - b) as f64).powi(2))
            .sum::<f64>()
            / wav.samples.len() as f64)
            .sqrt();
        println!("{ext}: rms difference to the wav {rms:.2e}");
        assert!(rms < 0.01, "{ext}: rms {rms}");
    }
}

#[test]
fn every_format_gives_the_click_tempo_and_beats() {
    for ext in ["wav", "flac", "ogg", "mp3"] {
        let song = Song::from_file(fixture(ext)).unwrap();
        assert_eq!(song.source_sample_rate, 22_050);
        assert!((song.duration_s - 3.0).abs() < 1e-9, "{ext}");
        assert!(
            (song.tempo_bpm - 120.0).abs() < 0.5,
            "{ext}: {}",
            song.tempo_bpm
        );
        assert!(song.beat_frames.len() >= 4, "{ext}: {:?}", song.beat_frames);
        for &b in &song.beat_frames {
            let r = (b as f64 - 7.5).rem_euclid(15.0);
            assert!(!(1.6..=13.4).contains(&r), "{ext}: beat {b}");
        }
        // The tone sits in STFT bin 440 / 40 = 11.
        let row = song.stft_frame(45).unwrap();
        let mag = stft_feature(&song.samples, StftKind::Magnitude);
        let row_m = &mag[45 * STFT_DIM..46 * STFT_DIM];
        let argmax = row_m
            .iter()
            .enumerate()
            .fold((0, 0f32), |a, (i, &v)| if v > a.1 { (i, v) } else { a })
            .0;
        assert_eq!(argmax, 11, "{ext}");
        assert_eq!(row.len(), STFT_DIM);
    }
}
