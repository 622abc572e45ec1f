//! `dancebot generate`: a song and a genre → a dance (official GCDance pickle).
use crate::args::{GenreArgs, ModelArgs, SongArgs};
use crate::pipeline;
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
    #[command(flatten)]
    pub song: SongArgs,
    #[command(flatten)]
    pub genre: GenreArgs,
    #[command(flatten)]
    pub model: ModelArgs,
    /// Random seed: the same seed gives the same dance.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output pickle (GCDance/EDGE format: smpl_poses, smpl_trans, full_pose).
    #[arg(long)]
    pub out: PathBuf,
}

pub fn run(a: GenerateArgs, json: bool) -> Result<ExitCode> {
    let source = a.song.source()?;
    let genre = pipeline::resolve_genre(&a.genre.genre)?;
    let song = source.load()?;
    let opts = a.model.options(a.seed);
    let (motion, generator) = pipeline::generate(&song, genre.genre, &opts)?;
    pipeline::write_atomic(
        &a.out,
        &dancebot_motion::formats::gcdance_pickle_bytes(&motion),
    )?;
    if json {
        let v = serde_json::json!({
            "music": source.label(),
            "beat_source": song.beat_source,
            "beat_offset_ms": song.beat_offset_ms,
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
            "music:     {} ({:.1} s, {:.1} BPM, beats {})",
            source.label(),
            song.duration_s,
            song.tempo_bpm,
            pipeline::beats_used(&song.beat_source, song.beat_offset_ms)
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
