//! Sampling with a randomly initialised small model: shapes, editing constraints,
//! long-form length and seams.

use candle_core::{Device, Tensor};
use dancebot_gcdance::config::{ModelConfig, NFEATS, STFT_WIDTH};
use dancebot_gcdance::edit::EditMask;
use dancebot_gcdance::generate::{GcDance, GenerateOptions, MusicFeatures};
use dancebot_gcdance::genre::{Genre, GenreTable};
use dancebot_gcdance::model::SeqModel;
use dancebot_gcdance::sample::{chain_windows, stitch_windows, Method, SampleOptions};

fn small_model() -> GcDance {
    let cfg = ModelConfig {
        latent_dim: 32,
        ff_size: 64,
        num_layers: 1,
        num_heads: 2,
        cond_feature_dim: 32 + STFT_WIDTH,
        ..ModelConfig::official()
    };
    let dev = Device::Cpu;
    let vb = dancebot_gcdance::prng::random_varbuilder(&cfg, 7, &dev).unwrap();
    let model = SeqModel::new(&cfg, vb).unwrap();
    GcDance {
        model,
        schedule: dancebot_gcdance::diffusion::Schedule::cosine(1000),
        genres: Some(GenreTable::placeholder(32, 1)),
    }
}

fn music(frames: usize) -> MusicFeatures {
    MusicFeatures {
        stft: (0..frames * STFT_WIDTH)
            .map(|i| ((i as f32) * 0.37).sin())
            .collect(),
        wav2clip: Some(
            (0..frames * 32)
                .map(|i| ((i as f32) * 0.11).cos() * 0.5)
                .collect(),
        ),
    }
}

fn fast(steps: usize) -> GenerateOptions {
    GenerateOptions {
        sample: SampleOptions {
            method: Method::Ddim { steps, eta: 1.0 },
            seed: 3,
            ..Default::default()
        },
        ..Default::default()
    }
}

#[test]
fn random_model_samples_a_valid_motion() {
    let g = small_model();
    let frames = g
        .generate_frames(&music(150), Genre::Popping, &fast(5))
        .unwrap();
    assert_eq!(frames.len(), 120);
    assert!(
        frames
            .iter()
            .flatten()
            .all(|v| v.is_finite() && v.abs() <= 1.0),
        "clamped x0"
    );
    let m = dancebot_gcdance::generate::frames_to_motion(&frames).unwrap();
    assert_eq!(m.len(), 120);
    assert_eq!(m.contacts.len(), 120);
    assert!(m.contacts.iter().flatten().all(|c| (0.0..=1.0).contains(c)));
    // Same seed, same dance; another seed, another dance.
    let again = g
        .generate_frames(&music(150), Genre::Popping, &fast(5))
        .unwrap();
    assert_eq!(frames, again);
    let mut o = fast(5);
    o.sample.seed = 4;
    assert_ne!(
        frames,
        g.generate_frames(&music(150), Genre::Popping, &o).unwrap()
    );
    // The genre matters (different text vector).
    assert_ne!(
        frames,
        g.generate_frames(&music(150), Genre::Kun, &fast(5))
            .unwrap()
    );
}

#[test]
fn missing_features_and_tables_are_clear_errors() {
    let mut g = small_model();
    let mut m = music(130);
    m.wav2clip = None;
    let e = g
        .generate_frames(&m, Genre::Jazz, &fast(2))
        .unwrap_err()
        .to_string();
    assert!(e.contains("Wav2clip") && e.contains("--wav2clip"), "{e}");
    let mut o = fast(2);
    o.zero_missing_wav2clip = true;
    assert_eq!(g.generate_frames(&m, Genre::Jazz, &o).unwrap().len(), 120);
    g.genres = None;
    let e = g
        .generate_frames(&music(130), Genre::Jazz, &fast(2))
        .unwrap_err()
        .to_string();
    assert!(e.contains("genre-embedding table"), "{e}");
    assert!(g.set_genre_table(GenreTable::placeholder(8, 0)).is_err());
}

fn known_motion() -> Vec<[f32; NFEATS]> {
    (0..120)
        .map(|t| std::array::from_fn(|d| (((t * 7 + d * 13) % 17) as f32 / 17.0) - 0.5))
        .collect()
}

#[test]
fn inpainting_keeps_the_known_part_exactly() {
    let g = small_model();
    let known = known_motion();
    for mask in [
        EditMask::first_frames(120, 30),
        EditMask::hands_from_body(120),
        EditMask::legs_from_upper_body(120),
        EditMask::official_fixed(120),
    ] {
        for method in [Method::Ddim { steps: 6, eta: 1.0 }] {
            let mut o = fast(6);
            o.sample.method = method;
            let out = g.edit(&music(120), Genre::Dai, &known, &mask, &o).unwrap();
            let mut n_known = 0;
            let mut n_changed = 0;
            for t in 0..120 {
                for d in 0..NFEATS {
                    if mask.is_known(t, d) {
                        assert_eq!(out[t][d], known[t][d], "frame {t} dim {d}");
                        n_known += 1;
                    } else if out[t][d] != known[t][d] {
                        n_changed += 1;
                    }
                }
            }
            assert!(n_known > 0 && n_changed > 0);
        }
    }
    // The official behaviour (no re-imposition at the end) does drift.
    let mut o = fast(6);
    o.sample.reimpose_at_end = false;
    let mask = EditMask::hands_from_body(120);
    let out = g.edit(&music(120), Genre::Dai, &known, &mask, &o).unwrap();
    assert!((0..139).any(|d| out[10][d] != known[10][d]));
}

#[test]
fn ddpm_inpainting_keeps_the_known_part() {
    let g = small_model();
    let known = known_motion();
    let mask = EditMask::first_frames(120, 60);
    let mut o = fast(1);
    o.sample.method = Method::Ddpm;
    let out = g.edit(&music(120), Genre::Wei, &known, &mask, &o).unwrap();
    assert_eq!(&out[..60], &known[..60]);
    assert!(out[60..].iter().flatten().all(|v| v.is_finite()));
}

#[test]
fn long_form_length_and_seams() {
    let g = small_model();
    for frames in [120usize, 121, 300, 390] {
        let b = dancebot_gcdance::sample::n_windows(frames, 120);
        let mut o = fast(6);
        o.long_form = true;
        let out = g
            .generate_frames(&music(frames), Genre::Hiphop, &o)
            .unwrap();
        assert_eq!(out.len(), 120 + 60 * (b - 1), "{frames} frames");
        assert!(out.len() >= frames && out.len() < frames + 60);
        // The Motion ends with the music (the official frames run up to 2 s past it).
        if frames == 390 {
            let m = g.generate(&music(frames), Genre::Hiphop, &o).unwrap();
            assert_eq!(m.len(), frames);
        }
        // Largest frame-to-frame change inside windows vs at seams (window boundaries
        // every 60 frames).
        let step = |t: usize| -> f32 {
            (0..NFEATS)
                .map(|d| (out[t + 1][d] - out[t][d]).abs())
                .fold(0.0, f32::max)
        };
        let seams: Vec<usize> = (1..b)
            .flat_map(|w| [60 * w - 1, 60 * w + 59])
            .filter(|&t| t + 1 < out.len())
            .collect();
        let inner = (0..out.len() - 1)
            .filter(|t| !seams.contains(t))
            .map(step)
            .fold(0.0, f32::max);
        for &s in &seams {
            assert!(step(s) <= inner, "seam at {s}: {} > {inner}", step(s));
        }
    }
}

#[test]
fn stitching_length_blend_and_chain() {
    let dev = Device::Cpu;
    // Three windows whose overlaps disagree: check length and the blend endpoints.
    let b = 3;
    let mut v = vec![0f32; b * 120 * NFEATS];
    for w in 0..b {
        for t in 0..120 {
            let f = &mut v[(w * 120 + t) * NFEATS..(w * 120 + t + 1) * NFEATS];
            f[4] = w as f32; // root x identifies the window
            for j in 0..52 {
                f[7 + 6 * j] = 1.0; // identity rotation rows
                f[7 + 6 * j + 4] = 1.0;
            }
        }
    }
    let x = Tensor::from_vec(v, (b, 120, NFEATS), &dev).unwrap();
    let s = stitch_windows(&x).unwrap();
    assert_eq!(s.len(), 120 + 60 * (b - 1));
    assert_eq!(s[0][4], 0.0);
    assert_eq!(s[60][4], 0.0); // overlap start: previous window, weight 0
    assert_eq!(s[119][4], 1.0); // overlap end: next window, weight 1
    assert!((s[90][4] - 30.0 / 59.0).abs() < 1e-6);
    assert_eq!(s[s.len() - 1][4], 2.0);
    // chain_windows copies window i-1's second half into window i's first half.
    let c = chain_windows(&x).unwrap();
    let cv: Vec<f32> = c.flatten_all().unwrap().to_vec1().unwrap();
    assert_eq!(cv[(120 + 5) * NFEATS + 4], 0.0);
    assert_eq!(cv[(120 + 65) * NFEATS + 4], 1.0);
    assert_eq!(cv[(2 * 120 + 5) * NFEATS + 4], 1.0);
}
