//! The shared steps of `generate`, `dance` and `validate`: find the song, resolve the genre,
//! pick the generator. Each step returns plain values and errors that name their input.

use anyhow::{bail, Context, Result};
use dancebot_motion::genre::Genre;
use dancebot_motion::Motion;
use dancebot_music::Song;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Tempo and length of the song `--demo` synthesizes.
pub const DEMO_TEMPO_BPM: f64 = 120.0;
pub const DEMO_BARS: usize = 8;

/// Where the music comes from.
#[derive(Debug, Clone)]
pub enum SongSource {
    File(PathBuf),
    /// The song the program synthesizes itself (`--demo`).
    Demo,
}

impl SongSource {
    pub fn from_args(music: Option<PathBuf>, demo: bool) -> Result<SongSource> {
        match (music, demo) {
            (Some(_), true) => bail!("give either --music FILE or --demo, not both"),
            (Some(p), false) => Ok(SongSource::File(p)),
            (None, true) => Ok(SongSource::Demo),
            (None, false) => bail!("no music: give --music FILE (wav, flac, mp3, ogg) or --demo"),
        }
    }

    pub fn label(&self) -> String {
        match self {
            SongSource::File(p) => p.display().to_string(),
            SongSource::Demo => format!("demo song ({DEMO_TEMPO_BPM} BPM, {DEMO_BARS} bars)"),
        }
    }

    /// Decodes and analyses the song (beats, phrases, features).
    pub fn load(&self) -> Result<Song> {
        match self {
            SongSource::File(p) => Ok(Song::from_file(p)?),
            SongSource::Demo => {
                let d = dancebot_music::demo::demo_song(DEMO_TEMPO_BPM, DEMO_BARS);
                Ok(Song::from_samples(&d.samples, d.sample_rate, "demo")?)
            }
        }
    }
}

/// How a genre was chosen from the user's text.
#[derive(Debug, Clone, Serialize)]
pub struct GenreChoice {
    pub genre: Genre,
    /// The text the user gave.
    pub text: String,
    /// `"name"` for an exact genre name, `"classifier"` for free text.
    pub how: &'static str,
    /// Classifier probability of the chosen genre (1 for an exact name).
    pub confidence: f64,
}

/// A genre name ("popping", "HanTang") or a free-text description ("graceful Chinese
/// classical dance") → one of the 16 FineDance genres. Text that matches nothing well is an
/// error listing the closest genres, never a silent guess.
pub fn resolve_genre(text: &str) -> Result<GenreChoice> {
    if let Ok(g) = text.parse::<Genre>() {
        return Ok(GenreChoice {
            genre: g,
            text: text.to_string(),
            how: "name",
            confidence: 1.0,
        });
    }
    let c = dancebot_gcdance::genre::classify(text);
    match c.genre {
        Some(g) => Ok(GenreChoice {
            genre: g,
            text: text.to_string(),
            how: "classifier",
            confidence: c.confidence,
        }),
        None => {
            let closest: Vec<String> = c
                .closest(3)
                .iter()
                .map(|(g, p)| format!("{g} ({:.0} %)", p * 100.0))
                .collect();
            bail!(
                "genre {text:?} matches no genre well; closest: {}. Use one of: {} \
                 (see `dancebot genres`)",
                closest.join(", "),
                Genre::names()
            )
        }
    }
}

/// Which generator made a motion, for every output.
#[derive(Debug, Clone, Serialize)]
pub struct GeneratorInfo {
    /// `"gcdance"` or `"choreo"`.
    pub name: &'static str,
    /// A human-readable line: checkpoint path or "built-in choreographer".
    pub detail: String,
    pub seed: u64,
}

/// Generation options shared by `generate`, `dance` and `validate`.
#[derive(Debug, Clone)]
pub struct GenerateOptions {
    pub checkpoint: Option<PathBuf>,
    pub seed: u64,
    pub steps: usize,
    pub wav2clip: Wav2ClipSource,
    /// A genre-embedding table that replaces (or supplies) the checkpoint's own.
    pub genre_table: Option<PathBuf>,
    /// Clamp the predicted clean sample to [−1, 1] at every step (the official sampler).
    pub clamp_x0: bool,
}

/// The generator flags of `generate`, `dance` and `validate` (flattened into each).
#[derive(clap::Args, Debug, Clone)]
pub struct ModelArgs {
    /// GCDance checkpoint (.safetensors, official .pt, or a `dancebot train` folder);
    /// without it the built-in choreographer dances.
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
    /// DDIM steps for GCDance.
    #[arg(long, default_value_t = 50)]
    pub steps: usize,
    /// Wav2CLIP encoder weights (official Wav2CLIP.pt or safetensors with its names), for
    /// checkpoints whose music condition includes Wav2CLIP (the official one does).
    #[arg(long, value_name = "WEIGHTS", requires = "checkpoint")]
    pub wav2clip: Option<PathBuf>,
    /// Without --wav2clip, feed zeros where the checkpoint expects Wav2CLIP (degraded).
    #[arg(long, conflicts_with = "wav2clip", requires = "checkpoint")]
    pub zero_wav2clip: bool,
    /// Genre-embedding table (16 × text width: .npy, .safetensors or .json) for checkpoints
    /// without one, such as the official .pt (CLIP ViT-B/32 text features of the prompts).
    #[arg(long, value_name = "FILE", requires = "checkpoint")]
    pub genre_table: Option<PathBuf>,
    /// Do not clamp the predicted clean motion to [-1, 1] at each diffusion step. The official
    /// sampler clamps (and its checkpoints were trained to live with it, although their data
    /// are not normalised: root translation saturates at ±1 m); use this for checkpoints
    /// trained on unnormalised data without the clamp.
    #[arg(long, requires = "checkpoint")]
    pub no_clamp: bool,
}

impl ModelArgs {
    pub fn options(&self, seed: u64) -> GenerateOptions {
        GenerateOptions {
            checkpoint: self.checkpoint.clone(),
            seed,
            steps: self.steps,
            wav2clip: Wav2ClipSource {
                weights: self.wav2clip.clone(),
                zeros: self.zero_wav2clip,
            },
            genre_table: self.genre_table.clone(),
            clamp_x0: !self.no_clamp,
        }
    }
}

/// Where GCDance's Wav2CLIP music feature comes from.
#[derive(Debug, Clone, Default)]
pub struct Wav2ClipSource {
    /// Wav2CLIP encoder weights (the official Wav2CLIP.pt, or safetensors with its names).
    pub weights: Option<PathBuf>,
    /// Feed zeros instead when no weights are given (degraded; explicit opt-in).
    pub zeros: bool,
}

/// Runs GCDance when a checkpoint is given, else the built-in choreographer.
pub fn generate(
    song: &Song,
    genre: Genre,
    opts: &GenerateOptions,
) -> Result<(Motion, GeneratorInfo)> {
    match &opts.checkpoint {
        Some(ckpt) => generate_gcdance(song, genre, ckpt, opts),
        None => {
            let motion = dancebot_choreo::choreograph(song, genre, opts.seed)
                .with_context(|| format!("choreographing {}", song.name))?;
            Ok((
                motion,
                GeneratorInfo {
                    name: "choreo",
                    detail: "built-in beat-synced choreographer (no --checkpoint given)".into(),
                    seed: opts.seed,
                },
            ))
        }
    }
}

fn generate_gcdance(
    song: &Song,
    genre: Genre,
    ckpt: &Path,
    opts: &GenerateOptions,
) -> Result<(Motion, GeneratorInfo)> {
    let w2c = &opts.wav2clip;
    use dancebot_gcdance::generate::{GcDance, GenerateOptions as GcOptions, MusicFeatures};
    use dancebot_gcdance::sample::{Method, SampleOptions};
    if opts.steps == 0 {
        bail!("--steps must be at least 1");
    }
    // A `dancebot train` checkpoint folder samples from its EMA weights; a model trained
    // without Wav2CLIP features gets zeros there, as in training.
    let ckpt = &dancebot_gcdance::train::checkpoint::inference_weights(ckpt);
    let zero_w2c = dancebot_gcdance::train::checkpoint::trained_without_wav2clip(ckpt);
    let mut model =
        GcDance::load(ckpt).with_context(|| format!("loading checkpoint {}", ckpt.display()))?;
    match &opts.genre_table {
        Some(t) => {
            let table = dancebot_gcdance::genre::GenreTable::load(t)?;
            model
                .set_genre_table(table)
                .with_context(|| format!("{}: genre table for {}", t.display(), ckpt.display()))?;
        }
        None if model.genres.is_none() => bail!(
            "{} carries no genre-embedding table (official .pt checkpoints don't): pass \
             --genre-table FILE (16 × {} CLIP text features of \"This is a {{genre}} type of \
             music.\", as .npy, .safetensors or .json), or bake one in with \
             `dancebot convert {0} model.safetensors --genre-table FILE`",
            ckpt.display(),
            model.config().latent_dim
        ),
        None => {}
    }
    let music = match &w2c.weights {
        Some(w) => {
            let width = dancebot_gcdance::wav2clip::WIDTH;
            if model.config().latent_dim != width {
                bail!(
                    "{}: this model's Wav2CLIP width is {} (latent_dim), but Wav2CLIP gives {width}; drop --wav2clip",
                    ckpt.display(),
                    model.config().latent_dim
                );
            }
            let enc = dancebot_gcdance::wav2clip::Wav2Clip::load(w)
                .with_context(|| format!("loading Wav2CLIP weights {}", w.display()))?;
            MusicFeatures::from_song_with_wav2clip(song, &enc)
                .with_context(|| format!("Wav2CLIP features of {}", song.name))?
        }
        None if model.needs_wav2clip() && !zero_w2c && !w2c.zeros => bail!(
            "{} expects Wav2CLIP music features (condition width {} = {} Wav2CLIP + 193 STFT): \
             pass --wav2clip WAV2CLIP.pt (the official lyrebird-wav2clip weights, or safetensors \
             with the same names), or --zero-wav2clip to feed zeros (degraded output)",
            ckpt.display(),
            model.config().cond_feature_dim,
            model.config().latent_dim
        ),
        None => MusicFeatures::from_song(song),
    };
    let zero_w2c = zero_w2c || (w2c.weights.is_none() && w2c.zeros);
    let gen = GcOptions {
        sample: SampleOptions {
            method: Method::Ddim {
                steps: opts.steps,
                eta: 1.0,
            },
            seed: opts.seed,
            clamp_x0: opts.clamp_x0,
            ..SampleOptions::default()
        },
        long_form: true,
        zero_missing_wav2clip: zero_w2c,
    };
    let motion = model
        .generate(&music, genre, &gen)
        .with_context(|| format!("generating with {}", ckpt.display()))?;
    Ok((
        motion,
        GeneratorInfo {
            name: "gcdance",
            detail: format!(
                "GCDance diffusion model, checkpoint {}, {} DDIM steps{}{}",
                ckpt.display(),
                opts.steps,
                if opts.clamp_x0 { "" } else { ", x0 unclamped" },
                if w2c.weights.is_some() {
                    " with Wav2CLIP features"
                } else if zero_w2c {
                    " (Wav2CLIP features: zeros)"
                } else {
                    ""
                }
            ),
            seed: opts.seed,
        },
    ))
}

/// Writes `bytes` to `path` through a temporary file in the same folder and a rename, so a
/// failure never leaves a half-written file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path.file_name().context("output path has no file name")?;
    let tmp = dir.join(format!(
        ".{}.tmp-{}",
        name.to_string_lossy(),
        std::process::id()
    ));
    std::fs::write(&tmp, bytes).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| {
        let _ = std::fs::remove_file(&tmp);
        format!("writing {}", path.display())
    })
}
