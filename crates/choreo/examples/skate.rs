//! Foot skate of the choreographer's dance per genre, as `dancebot motion info` prints it
//! for `dance-out/motion.pkl` (the GCDance pickle carries no contact flags, so the foot
//! contacts are detected from the feet's own speed and height), beside the skate under
//! the choreographer's own contact flags, and the foot lifts (runs of frames with a
//! foot's flag off).
//!
//! `cargo run --release -p dancebot-choreo --example skate [SEED] [SONG...]`
//! (no songs: the `dance --demo` song, 120 BPM, 8 bars).

use dancebot_choreo::{choreograph, Genre};
use dancebot_motion::formats::write_gcdance_pickle;
use dancebot_motion::metrics::foot_skate;
use dancebot_motion::rig::RigOptions;
use dancebot_motion::{motion_info, Motion};
use dancebot_music::Song;

/// Runs of frames with a foot's contact flag off, both feet.
fn lifts(m: &Motion) -> usize {
    (0..2)
        .map(|side| {
            let off: Vec<bool> = m.contacts.iter().map(|c| c[side] < 0.5).collect();
            off.windows(2).filter(|w| w[1] && !w[0]).count() + usize::from(off[0])
        })
        .sum()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let seed: u64 = args.first().map(|s| s.parse()).transpose()?.unwrap_or(0);
    let songs: Vec<Song> = if args.len() > 1 {
        args[1..]
            .iter()
            .map(Song::from_file)
            .collect::<Result<_, _>>()?
    } else {
        let d = dancebot_music::demo::demo_song(120.0, 8);
        vec![Song::from_samples(&d.samples, d.sample_rate, "demo")?]
    };
    let tmp = std::env::temp_dir().join(format!("choreo-skate-{}.pkl", std::process::id()));
    let mut worst: f64 = 0.0;
    for song in &songs {
        println!("== {} (seed {seed})", song.name);
        println!(
            "  {:<13} {:>12} {:>8} {:>12} {:>6}",
            "genre", "info mm/st", "stances", "flags mm/st", "lifts"
        );
        for g in Genre::ALL {
            let m = choreograph(song, g, seed)?;
            write_gcdance_pickle(&m, &tmp)?;
            let info = motion_info(&tmp, &RigOptions::default())?;
            let flagged = foot_skate(&m.segment_view());
            worst = worst.max(info.foot_skate_mm_per_stance);
            println!(
                "  {:<13} {:>12.2} {:>8} {:>12.3} {:>6}",
                g.to_string(),
                info.foot_skate_mm_per_stance,
                info.stances,
                flagged.mean_mm_per_stance,
                lifts(&m)
            );
        }
    }
    let _ = std::fs::remove_file(&tmp);
    println!("worst: {worst:.2} mm per stance");
    Ok(())
}
