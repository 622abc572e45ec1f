//! Phrase-level sequencing: determinism, seeds, phrases, repeats, energy matching,
//! beat alignment (BAS) and errors.

use crate::common::{dance, song, songs};
use crate::metrics::{bas_sliced, slice_music_beats};
use dancebot_choreo::{choreograph, plan, steady_through_doubt, ChoreoError, Genre};

#[test]
fn same_seed_same_dance_and_seeds_vary() {
    let s = song("Choice");
    let a = dance(s, Genre::Hiphop, 3);
    let b = dance(s, Genre::Hiphop, 3);
    assert_eq!(a, b);
    let plans: Vec<Vec<(&str, bool)>> = (0..4)
        .map(|seed| {
            plan(s, Genre::Hiphop, seed)
                .unwrap()
                .iter()
                .map(|m| (m.name, m.mirrored))
                .collect()
        })
        .collect();
    let distinct = (0..4)
        .filter(|&i| (0..i).all(|k| plans[k] != plans[i]))
        .count();
    assert!(
        distinct >= 3,
        "seeds give too few distinct plans: {plans:?}"
    );
    assert_ne!(a.motion.poses, dance(s, Genre::Hiphop, 4).motion.poses);
    // The plan alone is the plan of the full dance.
    assert_eq!(plan(s, Genre::Hiphop, 3).unwrap(), a.moves);
}

#[test]
fn one_move_per_phrase_never_twice_in_a_row_from_the_genre_mix() {
    let vocab = dancebot_choreo::vocabulary();
    for s in songs() {
        for g in Genre::ALL {
            let c = plan(s, g, 5).unwrap();
            assert!(!c.is_empty(), "{}", s.name);
            for w in c.windows(2) {
                assert_ne!(
                    w[0].name, w[1].name,
                    "{} {g}: repeat at {} s",
                    s.name, w[1].start_s
                );
                assert!((w[0].end_s - w[1].start_s).abs() < 1e-9);
            }
            for m in &c {
                let (_, _, users) = vocab.iter().find(|v| v.0 == m.name).unwrap();
                assert!(users.contains(&g), "{g} danced {} outside its mix", m.name);
            }
            // Moves change on the tracked phrase starts (a pickup shorter than two
            // beats is not danced: the dancer starts on the next phrase); a phrase whose
            // first beat the tracker doubts starts where the steady groove puts it. A
            // phrase needs two whole beats: one of two beats that ends the song, with less
            // than a beat of audio after its last beat (madmom's 2.8-s sample at 88 BPM),
            // is danced on by the move before it.
            let steady = steady_through_doubt(&s.beat_times_s, &s.beat_confidence);
            let n_tracked = s.beat_times_s.len();
            for p in s
                .phrases
                .iter()
                .filter(|p| p.n_beats > 2 || (p.n_beats == 2 && p.first_beat + 2 < n_tracked))
            {
                let start_s = steady[p.first_beat];
                assert!(
                    c.iter().any(|m| (m.start_s - start_s).abs() < 1e-6),
                    "{} {g}: no move starts on the phrase at {} s",
                    s.name,
                    p.start_s
                );
            }
        }
    }
}

#[test]
fn louder_phrases_get_bigger_moves() {
    let (mut loud, mut quiet) = (Vec::new(), Vec::new());
    for s in songs() {
        for g in Genre::ALL {
            for seed in 0..3 {
                for m in plan(s, g, seed).unwrap() {
                    if m.energy > 0.65 {
                        loud.push(m.intensity);
                    } else if m.energy < 0.35 {
                        quiet.push(m.intensity);
                    }
                }
            }
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    println!(
        "mean move intensity: loud phrases {:.3} (n={}), quiet phrases {:.3} (n={})",
        mean(&loud),
        loud.len(),
        mean(&quiet),
        quiet.len()
    );
    assert!(loud.len() > 50 && quiet.len() > 50);
    assert!(mean(&loud) > mean(&quiet) + 0.1);
}

#[test]
fn accents_land_on_the_beats_bas_at_least_the_finedance_level() {
    // One genre per family on the two strongly rhythmic songs (the slice beat tracker
    // is slow in debug builds; `cargo run --release --example measure` covers every
    // song).
    let mut all = Vec::new();
    for s in [song("Choice"), song("Hungarian")] {
        let music = slice_music_beats(s);
        for g in [Genre::Hiphop, Genre::HanTang, Genre::Dai] {
            let (bas, n) = bas_sliced(&music, &dance(s, g, 0).motion);
            println!("BAS {:<70} {g:<9} {bas:.3} over {n} slices", s.name);
            assert!(n > 0);
            // Per dance: well above chance for an unsynchronised dance.
            assert!(bas > 0.15, "{} {g}: BAS {bas}", s.name);
            all.push(bas);
        }
    }
    let mean = all.iter().sum::<f64>() / all.len() as f64;
    println!("mean BAS over {} dances: {mean:.3}", all.len());
    assert!(mean >= 0.23, "mean BAS {mean}");
}

#[test]
fn unusable_songs_are_errors_naming_the_song() {
    let mut s = song("Choice").clone();
    s.beat_times_s[3] = f64::NAN;
    let e = choreograph(&s, Genre::Jazz, 0).unwrap_err();
    assert!(matches!(e, ChoreoError::BeatTime { beat: 3, .. }));
    assert!(
        e.to_string().contains("Choice") && e.to_string().contains("beat 3"),
        "{e}"
    );

    let mut s = song("Choice").clone();
    s.beat_times_s.swap(4, 5);
    let e = choreograph(&s, Genre::Jazz, 0).unwrap_err();
    assert!(e.to_string().contains("not increasing"), "{e}");

    let mut s = song("Choice").clone();
    s.duration_s = 0.0;
    assert!(choreograph(&s, Genre::Jazz, 0)
        .unwrap_err()
        .to_string()
        .contains("duration"));
}

#[test]
fn a_song_without_beats_still_dances_on_a_steady_grid() {
    let mut s = song("Choice").clone();
    s.beat_times_s.clear();
    s.beat_frames.clear();
    s.downbeats.clear();
    s.phrases.clear();
    let c = dance(&s, Genre::Kun, 1);
    assert_eq!(c.motion.len(), s.n_frames);
    assert!(c.moves.len() >= 2);
}
