//! The shared steps of `generate`, `dance` and `validate`: find the song, resolve the genre,
//! pick the generator. Each step returns plain values and errors that name their input.

use anyhow::{bail, Context, Result};
use dancebot_gcdance::GeneratorSpec;
use dancebot_motion::genre::Genre;
use dancebot_motion::Motion;
use dancebot_music::{AnalysisOptions, Song};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Tempo and length of the song `--demo` synthesizes.
pub const DEMO_TEMPO_BPM: f64 = 120.0;
pub const DEMO_BARS: usize = 8;

/// Where the music comes from.
#[derive(Debug, Clone)]
pub enum SongInput {
    File(PathBuf),
    /// The song the program synthesizes itself (`--demo`).
    Demo,
}

/// A song to analyse and how (the beat tracker, the user's tempo or beats).
#[derive(Debug, Clone)]
pub struct SongSource {
    pub input: SongInput,
    pub analysis: AnalysisOptions,
}

impl SongSource {
    pub fn from_args(
        music: Option<PathBuf>,
        demo: bool,
        analysis: AnalysisOptions,
    ) -> Result<SongSource> {
        let input = match (music, demo) {
            (Some(_), true) => bail!("give either --music FILE or --demo, not both"),
            (Some(p), false) => SongInput::File(p),
            (None, true) => SongInput::Demo,
            (None, false) => bail!("no music: give --music FILE (wav, flac, mp3, ogg) or --demo"),
        };
        Ok(SongSource { input, analysis })
    }

    pub fn label(&self) -> String {
        match &self.input {
            SongInput::File(p) => p.display().to_string(),
            SongInput::Demo => format!("demo song ({DEMO_TEMPO_BPM} BPM, {DEMO_BARS} bars)"),
        }
    }

    /// Decodes and analyses the song (beats, phrases, features).
    pub fn load(&self) -> Result<Song> {
        match &self.input {
            SongInput::File(p) => Ok(Song::from_file_with(p, &self.analysis)?),
            SongInput::Demo => {
                let d = dancebot_music::demo::demo_song(DEMO_TEMPO_BPM, DEMO_BARS);
                Ok(Song::from_samples_with(
                    &d.samples,
                    d.sample_rate,
                    "demo",
                    &self.analysis,
                )?)
            }
        }
    }
}

/// "tracked (bar-pointer)", "from the beat file x.beats, shifted +20 ms": which beats a
/// song's dance follows.
pub fn beats_used(source: &dancebot_music::BeatSource, offset_ms: f64) -> String {
    if offset_ms != 0.0 {
        format!("{source}, shifted {offset_ms:+} ms")
    } else {
        source.to_string()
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

/// Generation options shared by `generate`, `dance` and `validate`
/// ([`crate::args::ModelArgs::options`]).
#[derive(Debug, Clone)]
pub struct GenerateOptions {
    /// GCDance and what completes its checkpoint; `None`: the built-in choreographer.
    pub model: Option<GeneratorSpec>,
    pub seed: u64,
    /// DDIM steps for GCDance.
    pub steps: usize,
}

/// Runs GCDance when a checkpoint is given, else the built-in choreographer.
pub fn generate(
    song: &Song,
    genre: Genre,
    opts: &GenerateOptions,
) -> Result<(Motion, GeneratorInfo)> {
    match &opts.model {
        Some(spec) => {
            if opts.steps == 0 {
                bail!("--steps must be at least 1");
            }
            let gen = spec.load()?;
            let motion = gen.generate(song, genre, opts.steps, opts.seed)?;
            Ok((
                motion,
                GeneratorInfo {
                    name: "gcdance",
                    detail: gen.describe(opts.steps),
                    seed: opts.seed,
                },
            ))
        }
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
