//! `dancebot music FILE`: what the beat tracker hears in a song.
use clap::Args;
use dancebot_music::Song;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args)]
#[command(after_help = "Examples:\n  dancebot music song.ogg\n  dancebot music song.mp3 --json")]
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
    // MusicError already names the file.
    let song = Song::from_file(&args.file)?;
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
        return emit(&(serde_json::to_string_pretty(&s)? + "\n"));
    }
    let mut out = String::new();
    let list = |v: &[f64]| {
        v.iter()
            .map(|t| format!("{t:.3}"))
            .collect::<Vec<_>>()
            .join(" ")
    };
    writeln!(out, "file         {}", s.file)?;
    writeln!(out, "duration     {:.3} s", s.duration_s)?;
    writeln!(
        out,
        "sample rate  {} Hz (analysed at {} Hz)",
        s.sample_rate, s.model_sample_rate
    )?;
    writeln!(out, "frames       {} at 30 fps", s.frames)?;
    writeln!(out, "tempo        {:.2} BPM", s.tempo_bpm)?;
    writeln!(
        out,
        "beats ({})   {}",
        s.beat_times_s.len(),
        list(s.beat_times_s)
    )?;
    writeln!(
        out,
        "downbeats ({}) {}",
        s.downbeat_times_s.len(),
        list(s.downbeat_times_s)
    )?;
    writeln!(out, "phrases ({}):", s.phrases.len())?;
    for p in s.phrases {
        writeln!(
            out,
            "  {:8.3} - {:8.3} s  {} beats from beat {}",
            p.start_s, p.end_s, p.n_beats, p.first_beat
        )?;
    }
    emit(&out)
}

/// Print, treating a closed pipe (`dancebot music x.ogg | head`) as success.
fn emit(text: &str) -> anyhow::Result<ExitCode> {
    match std::io::stdout().lock().write_all(text.as_bytes()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(ExitCode::SUCCESS),
        r => {
            r?;
            Ok(ExitCode::SUCCESS)
        }
    }
}
