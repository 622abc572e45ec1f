//! `dancebot music FILE`: what the beat tracker hears in a song.
use anyhow::Context;
use clap::Args;
use dancebot_music::Song;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args)]
pub struct MusicArgs {
    /// An audio file (wav, flac, mp3, ogg).
    pub file: PathBuf,
}

#[derive(serde::Serialize)]
struct Summary<'a> {
    file: String,
    duration_s: f64,
    sample_rate: u32,
    model_sample_rate: u32,
    frames: usize,
    tempo_bpm: f64,
    beat_times_s: &'a [f64],
    downbeat_times_s: &'a [f64],
    phrases: &'a [dancebot_music::Phrase],
}

pub fn run(args: MusicArgs, json: bool) -> anyhow::Result<ExitCode> {
    let song = Song::from_file(&args.file)
        .with_context(|| format!("analysing {}", args.file.display()))?;
    let s = Summary {
        file: args.file.display().to_string(),
        duration_s: song.duration_s,
        sample_rate: song.source_sample_rate,
        model_sample_rate: dancebot_music::MODEL_SR,
        frames: song.n_frames,
        tempo_bpm: song.tempo_bpm,
        beat_times_s: &song.beat_times_s,
        downbeat_times_s: &song.downbeat_times_s,
        phrases: &song.phrases,
    };
    if json {
        println!("{}", serde_json::to_string_pretty(&s)?);
        return Ok(ExitCode::SUCCESS);
    }
    let list = |v: &[f64]| {
        v.iter()
            .map(|t| format!("{t:.3}"))
            .collect::<Vec<_>>()
            .join(" ")
    };
    println!("file         {}", s.file);
    println!("duration     {:.3} s", s.duration_s);
    println!(
        "sample rate  {} Hz (analysed at {} Hz)",
        s.sample_rate, s.model_sample_rate
    );
    println!("frames       {} at 30 fps", s.frames);
    println!("tempo        {:.2} BPM", s.tempo_bpm);
    println!(
        "beats ({})   {}",
        s.beat_times_s.len(),
        list(s.beat_times_s)
    );
    println!(
        "downbeats ({}) {}",
        s.downbeat_times_s.len(),
        list(s.downbeat_times_s)
    );
    println!("phrases ({}):", s.phrases.len());
    for p in s.phrases {
        println!(
            "  {:8.3} - {:8.3} s  {} beats from beat {}",
            p.start_s, p.end_s, p.n_beats, p.first_beat
        );
    }
    Ok(ExitCode::SUCCESS)
}
