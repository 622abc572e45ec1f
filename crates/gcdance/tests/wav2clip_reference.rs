//! Wav2CLIP against the official encoder (PyPI `wav2clip` 0.1.0 `ResNetExtractor`, torch
//! 2.15 / torchaudio 2.11) run with splitmix64 weights: see fixtures/wav2clip/make_reference.py.
//! The weights are regenerated here from the committed manifest.

use candle_core::{Device, Tensor};
use dancebot_gcdance::prng::splitmix_values;
use dancebot_gcdance::wav2clip::{self, Wav2Clip, BINS, COLS};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/wav2clip")
        .join(name)
}

fn npy(name: &str) -> Tensor {
    Tensor::read_npy(fixture(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn vec_f32(t: &Tensor) -> Vec<f32> {
    t.flatten_all().unwrap().to_vec1().unwrap()
}

/// max |a − b| / max |b|.
fn rel_err(a: &[f32], b: &[f32]) -> f64 {
    assert_eq!(a.len(), b.len());
    let scale = b.iter().fold(0f64, |m, &v| m.max(v.abs() as f64));
    let d = a
        .iter()
        .zip(b)
        .fold(0f64, |m, (&x, &y)| m.max((x as f64 - y as f64).abs()));
    d / scale
}

/// The official-named tensors, regenerated and checked against the manifest.
fn weights() -> HashMap<String, Tensor> {
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(fixture("manifest.json")).unwrap()).unwrap();
    let mut out = HashMap::new();
    for t in m["tensors"].as_array().unwrap() {
        if t["kind"] == "buffer_kept" {
            continue; // window and num_batches_tracked keep torch's values
        }
        let shape: Vec<usize> = t["shape"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap() as usize)
            .collect();
        let n = shape.iter().product();
        let v = splitmix_values(
            t["seed"].as_u64().unwrap(),
            n,
            t["offset"].as_f64().unwrap(),
            t["scale"].as_f64().unwrap(),
        );
        for (i, want) in t["check_first"].as_array().unwrap().iter().enumerate() {
            assert_eq!(v[i], want.as_f64().unwrap() as f32, "{}", t["key"]);
        }
        let sum: f64 = v.iter().map(|&x| x as f64).sum();
        let want = t["check_sum_f64"].as_f64().unwrap();
        assert!(
            (sum - want).abs() <= 1e-9 * want.abs().max(1.0),
            "{}",
            t["key"]
        );
        out.insert(
            t["key"].as_str().unwrap().to_string(),
            Tensor::from_vec(v, shape, &Device::Cpu).unwrap(),
        );
    }
    out
}

fn model() -> Wav2Clip {
    Wav2Clip::from_tensors(Path::new("manifest"), weights(), &Device::Cpu).unwrap()
}

fn audio() -> Vec<f32> {
    vec_f32(&npy("audio.npy"))
}

#[test]
fn spectrogram_and_normalisation_match_torchaudio() {
    let m = model();
    let y = audio();
    let mut spec = vec![0f32; BINS * COLS];
    m.spectrogram().frame(&y[..512], &mut spec);
    let want = vec_f32(&npy("spec_frame0.npy"));
    let e = rel_err(&spec, &want);
    assert!(e < 1e-5, "spectrogram rel err {e}");

    let stats: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(fixture("stats.json")).unwrap()).unwrap();
    let (z, mean, std) = wav2clip::log_normalized(m.spectrogram(), &y).unwrap();
    assert_eq!(z.len(), 60 * BINS * COLS);
    let (wm, ws) = (
        stats["logspec_mean"].as_f64().unwrap(),
        stats["logspec_std_unbiased"].as_f64().unwrap(),
    );
    assert!((mean - wm).abs() < 1e-5 * wm.abs(), "mean {mean} vs {wm}");
    assert!((std - ws).abs() < 1e-5 * ws, "std {std} vs {ws}");
    let e = rel_err(&z[..BINS * COLS], &vec_f32(&npy("lognorm_frame0.npy")));
    assert!(e < 1e-5, "normalised log-spectrogram rel err {e}");
}

#[test]
fn stem_trunk_and_embedding_match_the_official_encoder() {
    let m = model();
    let y = audio();
    let (z, _, _) = wav2clip::log_normalized(m.spectrogram(), &y).unwrap();
    let z0 = Tensor::from_slice(&z[..BINS * COLS], (1, 1, BINS, COLS), &Device::Cpu).unwrap();
    let stem = m.stem(&z0).unwrap();
    assert_eq!(stem.dims(), &[1, 64, 65, 1]);
    let e = rel_err(&vec_f32(&stem), &vec_f32(&npy("stem_frame0.npy")));
    assert!(e < 1e-5, "stem rel err {e}");

    let trunk = m.embed_trunk(&y).unwrap();
    assert_eq!(trunk.dims(), &[60, 512]);
    let e = rel_err(&vec_f32(&trunk), &vec_f32(&npy("trunk.npy")));
    assert!(e < 1e-4, "trunk rel err {e}");

    let emb = m.embed(&y).unwrap();
    let want = vec_f32(&npy("embedding.npy"));
    let e = rel_err(&emb, &want);
    println!("wav2clip embedding (60 x 512) max rel err vs official: {e:.2e}");
    assert!(e < 1e-4, "embedding rel err {e}");
}

#[test]
fn loads_official_names_from_safetensors_and_normalises_per_file() {
    let dir = std::env::temp_dir().join(format!("w2c-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("wav2clip.safetensors");
    candle_core::safetensors::save(&weights(), &path).unwrap();
    let m = Wav2Clip::load(&path).unwrap();
    let y = audio();
    let full = m.embed(&y).unwrap();
    assert_eq!(full.len(), 60 * 512);
    let e = rel_err(&full, &vec_f32(&npy("embedding.npy")));
    assert!(e < 1e-4, "{e}");
    // The normalisation is batch-wide: the first 10 frames on their own get other
    // statistics, so their embeddings differ from the same frames inside the whole file.
    let part = m.embed(&y[..10 * 512]).unwrap();
    assert_eq!(part.len(), 10 * 512);
    assert!(rel_err(&part, &full[..10 * 512]) > 1e-3);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn song_features_feed_wav2clip_into_generation() {
    use dancebot_gcdance::config::{ModelConfig, STFT_WIDTH};
    use dancebot_gcdance::generate::{GcDance, GenerateOptions, MusicFeatures};
    use dancebot_gcdance::genre::{Genre, GenreTable};
    use dancebot_gcdance::sample::{Method, SampleOptions};
    let y = audio();
    let song = dancebot_music::Song::from_model_rate_samples(y.clone(), "fixture").unwrap();
    let enc = model();
    let m = MusicFeatures::from_song_with_wav2clip(&song, &enc).unwrap();
    let w = m.wav2clip.as_ref().unwrap();
    assert_eq!(w.len(), wav2clip::n_frames(y.len()) * 512);
    assert!(
        w == &enc.embed(&y).unwrap(),
        "the song's own 15 360 Hz samples are embedded"
    );
    assert!(rel_err(w, &vec_f32(&npy("embedding.npy"))) < 1e-4);
    // STFT has one frame more (centred framing); the shortest feature decides.
    assert_eq!(song.stft_real.len() / STFT_WIDTH, 61);
    assert_eq!(m.frames(512), 60);

    // A latent-512 model (Wav2CLIP width = latent width), one layer to stay cheap.
    let cfg = ModelConfig {
        num_layers: 1,
        ff_size: 64,
        ..ModelConfig::official()
    };
    let vb = dancebot_gcdance::prng::random_varbuilder(&cfg, 3, &Device::Cpu).unwrap();
    let g = GcDance {
        model: dancebot_gcdance::model::SeqModel::new(&cfg, vb).unwrap(),
        schedule: dancebot_gcdance::diffusion::Schedule::cosine(1000),
        genres: Some(GenreTable::placeholder(512, 2)),
    };
    assert!(g.needs_wav2clip());
    let mut opts = GenerateOptions {
        sample: SampleOptions {
            method: Method::Ddim { steps: 1, eta: 1.0 },
            ..Default::default()
        },
        ..Default::default()
    };
    let with = g.generate_frames(&m, Genre::Jazz, &opts).unwrap();
    assert_eq!(with.len(), 120);
    let zeros = MusicFeatures::from_song(&song);
    opts.zero_missing_wav2clip = true;
    let without = g.generate_frames(&zeros, Genre::Jazz, &opts).unwrap();
    assert!(
        with != without,
        "the Wav2CLIP embeddings must reach the model"
    );
}
