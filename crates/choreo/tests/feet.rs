//! The choreographer's own feet (issue 16): foot skate as `dancebot motion info` prints
//! it for `dance-out/motion.pkl`, in every genre, and steps that a small robot can copy.
//!
//! The GCDance pickle carries no contact flags, so `motion info` detects contacts from
//! the feet themselves (the slower of ankle and toe under 0.3 m/s, the lower within
//! 0.1 m of the floor): a swing foot that creeps along low and slow counts as a standing
//! foot that skates. These tests read the pickle back the same way.

use crate::common::{dance, songs};
use dancebot_choreo::Genre;
use dancebot_motion::formats::write_gcdance_pickle;
use dancebot_motion::metrics::foot_skate;
use dancebot_motion::rig::RigOptions;
use dancebot_motion::skeleton::smplx_rest_joints_f64;
use dancebot_motion::{motion_info, Motion};
use dancebot_music::Song;
use std::sync::OnceLock;

/// The song `dancebot dance --demo` synthesizes (120 BPM, 8 bars).
fn demo() -> &'static Song {
    static SONG: OnceLock<Song> = OnceLock::new();
    SONG.get_or_init(|| {
        let d = dancebot_music::demo::demo_song(120.0, 8);
        Song::from_samples(&d.samples, d.sample_rate, "demo").unwrap_or_else(|e| panic!("{e}"))
    })
}

/// Foot skate (mm per stance) and stances that `motion info` prints for the motion
/// written as a GCDance pickle.
fn info_skate(m: &Motion, tag: &str) -> (f64, usize) {
    let path = std::env::temp_dir().join(format!(
        "dancebot-choreo-feet-{}-{tag}.pkl",
        std::process::id()
    ));
    write_gcdance_pickle(m, &path).unwrap_or_else(|e| panic!("{e}"));
    let info = motion_info(&path, &RigOptions::default()).unwrap_or_else(|e| panic!("{e}"));
    let _ = std::fs::remove_file(&path);
    (info.foot_skate_mm_per_stance, info.stances)
}

const MAX_SKATE_MM_PER_STANCE: f64 = 5.0;

fn check_skate(song: &Song, seed: u64) {
    let mut worst = (0.0, Genre::ALL[0]);
    for g in Genre::ALL {
        let m = dance(song, g, seed).motion;
        let (skate, stances) = info_skate(&m, &format!("{}-{g}-{seed}", song.name));
        let flagged = foot_skate(&m.segment_view()).mean_mm_per_stance;
        println!(
            "{:<12} {g:<13} seed {seed}: {skate:6.2} mm per stance ({stances} stances), \
             {flagged:.4} with its own flags",
            song.name.chars().take(12).collect::<String>()
        );
        assert!(stances > 0, "{}/{g}: no stance found", song.name);
        // With its own flags a planted foot does not move at all.
        assert!(flagged < 1e-3, "{}/{g}: flagged skate {flagged}", song.name);
        if skate > worst.0 {
            worst = (skate, g);
        }
    }
    assert!(
        worst.0 <= MAX_SKATE_MM_PER_STANCE,
        "{}: {} skates {:.2} mm per stance",
        song.name,
        worst.1,
        worst.0
    );
}

#[test]
fn every_genre_skates_at_most_5_mm_per_stance_on_the_demo_song() {
    for seed in [0, 1] {
        check_skate(demo(), seed);
    }
}

#[test]
fn every_genre_skates_at_most_5_mm_per_stance_on_the_shared_songs() {
    for song in songs() {
        check_skate(song, 0);
    }
}

/// Genres whose mix has moves that step (every genre but popping, which only steps
/// between its stances).
fn stepping() -> impl Iterator<Item = Genre> {
    Genre::ALL.into_iter().filter(|g| *g != Genre::Popping)
}

/// Runs of frames with a foot's contact flag off, (side, first, last), but those cut by
/// the start or end of the song.
fn lifts(m: &Motion) -> Vec<(usize, usize, usize)> {
    let mut out = Vec::new();
    for side in 0..2 {
        let mut t = 0;
        while t < m.len() {
            if m.contacts[t][side] < 0.5 {
                let first = t;
                while t < m.len() && m.contacts[t][side] < 0.5 {
                    t += 1;
                }
                if first > 0 && t < m.len() {
                    out.push((side, first, t - 1));
                }
            } else {
                t += 1;
            }
        }
    }
    out
}

#[test]
fn stepping_genres_lift_their_feet_in_well_formed_steps() {
    let rest = smplx_rest_joints_f64();
    let horizontal = |a: &[f64; 3], b: &[f64; 3]| (a[0] - b[0]).hypot(a[2] - b[2]);
    for g in stepping() {
        // Two seeds: with the bar-pointer tracker's beats (issue 19) seed 0 dances Hiphop's
        // demo mostly with non-stepping moves (2 lifts), so one seed alone checks too few.
        let mut n_lifts = 0;
        let (mut peak_min, mut longest_step) = (f64::INFINITY, 0.0f64);
        for seed in [0, 1] {
            let m = dance(demo(), g, seed).motion;
            let j = m.joints();
            let runs = lifts(&m);
            n_lifts += runs.len();
            for &(side, first, last) in &runs {
                let (ankle, toe) = ([7, 8][side], [10, 11][side]);
                let up = |t: usize, k: usize| j[t][k][1] - rest[k][1];
                let peak = (first..=last).map(|t| up(t, ankle)).fold(0.0, f64::max);
                peak_min = peak_min.min(peak);
                assert!(
                    peak >= 0.03,
                    "{g}: lift of foot {side} at frames {first}..={last} rises only {peak} m"
                );
                assert!(
                    peak <= 0.45,
                    "{g}: lift of foot {side} at frame {first} rises {peak} m"
                );
                // Lift, travel, land: near the floor the foot goes straight up or down,
                // and it is flat there (its toes as high as its ankle rose).
                let low = |t: usize| up(t, ankle).min(up(t, toe));
                for t in first - 1..=last + 1 {
                    if t < last + 1 && low(t).max(low(t + 1)) < 0.02 {
                        for k in [ankle, toe] {
                            let d = horizontal(&j[t][k], &j[t + 1][k]);
                            assert!(
                                d < 1e-3,
                                "{g}: foot {side} slides {d} m at frame {t}, {} m up",
                                low(t)
                            );
                        }
                    }
                    if up(t, ankle) < 0.03 {
                        let tilt = (up(t, toe) - up(t, ankle)).abs();
                        assert!(tilt < 2e-3, "{g}: foot {side} not flat at frame {t}");
                    }
                }
                // A modest step: from where the foot stood to where it lands.
                longest_step =
                    longest_step.max(horizontal(&j[first - 1][ankle], &j[last + 1][ankle]));
            }
        }
        println!(
            "{g:<13} {n_lifts} lifts (seeds 0, 1), lowest peak {peak_min:.3} m, longest step {longest_step:.3} m"
        );
        assert!(n_lifts >= 3, "{g}: only {n_lifts} foot lifts");
        assert!(longest_step <= 0.5, "{g}: a step of {longest_step} m");
    }
}
