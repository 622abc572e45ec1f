//! `dancebot generate`: a song and a genre → a dance (official GCDance pickle).
use crate::pipeline::{self, GenerateOptions, SongSource};
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args)]
#[command(
    after_help = "Examples:\n  dancebot generate --music song.ogg --genre popping --out dance.pkl\n  \
dancebot generate --demo --genre \"graceful Chinese classical dance\" --seed 3 --out dance.pkl\n  \
dancebot generate --music song.wav --genre Jazz --checkpoint gcdance.safetensors --wav2clip Wav2CLIP.pt --out dance.pkl"
)]
pub struct GenerateArgs {
    /// Audio file (wav, flac, mp3, ogg).
    #[arg(long)]
    pub music: Option<PathBuf>,
    /// Use the built-in synthesized demo song instead of a file.
    #[arg(long)]
    pub demo: bool,
    /// A FineDance genre name (popping, HanTang, ...) or a free-text description.
    #[arg(long)]
    pub genre: String,
    /// GCDance checkpoint (.safetensors or official .pt); without it the built-in
    /// choreographer dances.
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
    /// DDIM steps for GCDance.
    #[arg(long, default_value_t = 50)]
    pub steps: usize,
    /// Random seed: the same seed gives the same dance.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Wav2CLIP encoder weights (official Wav2CLIP.pt or safetensors with its names), for
    /// checkpoints whose music condition includes Wav2CLIP (the official one does).
    #[arg(long, value_name = "WEIGHTS")]
    pub wav2clip: Option<PathBuf>,
    /// Without --wav2clip, feed zeros where the checkpoint expects Wav2CLIP (degraded).
    #[arg(long, conflicts_with = "wav2clip")]
    pub zero_wav2clip: bool,
    /// Output pickle (GCDance/EDGE format: smpl_poses, smpl_trans, full_pose).
    #[arg(long)]
    pub out: PathBuf,
}

pub fn run(a: GenerateArgs, json: bool) -> Result<ExitCode> {
    // candle runs large element-wise ops on its own thread pool, whose caller spin-waits
    // for the workers; on a busy machine that made a guided step several times slower
    // (benches/sample.rs). Matrix products keep all cores (rayon, RAYON_NUM_THREADS).
    // Set before any model work (the pool starts once); an explicit setting wins.
    if std::env::var_os("CANDLE_NUM_THREADS").is_none() {
        std::env::set_var("CANDLE_NUM_THREADS", "1");
    }
    let source = SongSource::from_args(a.music, a.demo)?;
    let genre = pipeline::resolve_genre(&a.genre)?;
    let song = source.load()?;
    let opts = GenerateOptions {
        checkpoint: a.checkpoint,
        seed: a.seed,
        steps: a.steps,
    };
    let w2c = pipeline::Wav2ClipSource {
        weights: a.wav2clip,
        zeros: a.zero_wav2clip,
    };
    let (motion, generator) = pipeline::generate_with(&song, genre.genre, &opts, &w2c)?;
    pipeline::write_atomic(
        &a.out,
        &dancebot_motion::formats::gcdance_pickle_bytes(&motion),
    )?;
    if json {
        let v = serde_json::json!({
            "music": source.label(),
            "genre": genre,
            "generator": generator,
            "frames": motion.len(),
            "fps": motion.fps,
            "duration_s": motion.duration_s(),
            "out": a.out,
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!("generator: {} — {}", generator.name, generator.detail);
        println!(
            "genre:     {} ({}, {:.0} %)",
            genre.genre,
            genre.how,
            genre.confidence * 100.0
        );
        println!(
            "music:     {} ({:.1} s, {:.1} BPM)",
            source.label(),
            song.duration_s,
            song.tempo_bpm
        );
        println!(
            "wrote {}: {} frames at {} fps ({:.1} s)",
            a.out.display(),
            motion.len(),
            motion.fps,
            motion.duration_s()
        );
    }
    Ok(ExitCode::SUCCESS)
}
