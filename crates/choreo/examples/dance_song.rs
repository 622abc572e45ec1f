//! Dances one audio file in one genre and prints the plan and simple figures.
//! `cargo run -p dancebot-choreo --example dance_song -- FILE GENRE [SEED]`

use dancebot_choreo::{choreograph_detailed, Genre};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let path = args.get(1).ok_or("usage: dance_song FILE GENRE [SEED]")?;
    let genre: Genre = args
        .get(2)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(Genre::Hiphop);
    let seed: u64 = args.get(3).map(|s| s.parse()).transpose()?.unwrap_or(0);
    let t0 = Instant::now();
    let song = dancebot_music::Song::from_file(path)?;
    let t1 = Instant::now();
    let c = choreograph_detailed(&song, genre, seed)?;
    let t2 = Instant::now();
    println!(
        "{}: {:.1} s, {:.1} BPM, {} beats, {} phrases; analysis {:.2} s, dance {:.3} s",
        song.name,
        song.duration_s,
        song.tempo_bpm,
        song.beat_times_s.len(),
        song.phrases.len(),
        (t1 - t0).as_secs_f64(),
        (t2 - t1).as_secs_f64()
    );
    for m in &c.moves {
        println!(
            "  {:6.2}-{:6.2} s  {:18} {} energy {:.2} intensity {:.2}",
            m.start_s,
            m.end_s,
            m.name,
            if m.mirrored { "M" } else { " " },
            m.energy,
            m.intensity
        );
    }
    println!("{} frames", c.motion.len());
    Ok(())
}
