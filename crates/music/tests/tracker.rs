//! The bar-pointer tracker on synthetic audio with a known beat and bar grid, the user's
//! tempo and beats, and the confidence of beats that are not there.

use dancebot_music::*;

const SR: u32 = 15_360;

use dancebot_music::demo::Noise;

/// Adds a 15-ms decaying noise click of `amp` at `t_s`.
fn click(y: &mut [f32], t_s: f64, amp: f32, noise: &mut Noise) {
    let start = (t_s * SR as f64).round() as usize;
    for i in 0..(0.015 * SR as f64) as usize {
        if let Some(v) = y.get_mut(start + i) {
            *v += amp * noise.sample() * (-(i as f32) / 60.0).exp();
        }
    }
}

/// Clicks on every beat from `first_s` at `bpm`, and a sustained tone whose pitch changes on
/// every bar line of `meter` beats (a chord change). Returns samples, beats, downbeats.
fn click_track(bpm: f64, meter: usize, dur_s: f64, first_s: f64) -> (Vec<f32>, Vec<f64>, Vec<f64>) {
    let n = (dur_s * SR as f64) as usize;
    let mut y = vec![0f32; n];
    let mut noise = Noise(0x1234_5678);
    let period = 60.0 / bpm;
    let beats: Vec<f64> = (0..)
        .map(|k| first_s + k as f64 * period)
        .take_while(|&t| t < dur_s - 0.1)
        .collect();
    let downbeats: Vec<f64> = beats.iter().step_by(meter).copied().collect();
    let pitches = [220.0f64, 293.7, 329.6, 261.6];
    let mut phase = 0f64;
    for (i, v) in y.iter_mut().enumerate() {
        let t = i as f64 / SR as f64;
        let bar = ((t - first_s) / (period * meter as f64)).floor().max(0.0) as usize;
        phase += std::f64::consts::TAU * pitches[bar % 4] / SR as f64;
        *v = 0.15 * phase.sin() as f32;
    }
    for &b in &beats {
        click(&mut y, b, 0.8, &mut noise);
    }
    (y, beats, downbeats)
}

fn nearest(v: &[f64], t: f64) -> f64 {
    v.iter()
        .map(|x| (x - t).abs())
        .fold(f64::INFINITY, f64::min)
}

fn song(y: &[f32], opts: &AnalysisOptions) -> Song {
    Song::from_samples_with(y, SR, "clicks", opts).unwrap()
}

#[test]
fn click_track_in_four_four_gives_its_beats_downbeats_and_tempo() {
    let (y, beats, downbeats) = click_track(128.0, 4, 24.0, 0.3);
    let s = song(&y, &AnalysisOptions::default());
    assert_eq!(
        s.beat_source,
        BeatSource::Tracked {
            method: BeatMethod::BarPointer
        }
    );
    assert_eq!(s.meter, 4);
    assert!((s.tempo_bpm - 128.0).abs() < 1.0, "{}", s.tempo_bpm);
    assert!(
        (s.tempo_candidates[0].bpm - 128.0).abs() < 2.0,
        "{:?}",
        s.tempo_candidates
    );
    // Every beat found within 20 ms, none extra (the click's onset sits within a frame).
    for &b in &beats[1..] {
        assert!(
            nearest(&s.beat_times_s, b) < 0.02,
            "beat {b}: {:?}",
            s.beat_times_s
        );
    }
    assert!(s.beat_times_s.len() <= beats.len(), "{:?}", s.beat_times_s);
    assert_eq!(
        beat_f_measure(&downbeats, &s.downbeat_times_s, 0.07),
        1.0,
        "{:?}",
        s.downbeat_times_s
    );
    // Downbeats every four beats; 8-counts start on downbeats.
    assert!(s.downbeats.windows(2).all(|w| w[1] - w[0] == 4));
    for p in s.phrases.iter().skip(1) {
        assert!(s.downbeats.contains(&p.first_beat));
    }
    // Clicks on every beat: confident.
    let mean = s.beat_confidence.iter().sum::<f64>() / s.beat_confidence.len() as f64;
    assert!(mean > 0.7, "{:?}", s.beat_confidence);
}

#[test]
fn a_waltz_is_tracked_in_three_four() {
    let (y, beats, downbeats) = click_track(150.0, 3, 24.0, 0.5);
    let s = song(&y, &AnalysisOptions::default());
    assert_eq!(s.meter, 3);
    assert!(beat_f_measure(&beats, &s.beat_times_s, 0.07) > 0.97);
    assert!(
        beat_f_measure(&downbeats, &s.downbeat_times_s, 0.07) > 0.95,
        "{:?}",
        s.downbeat_times_s
    );
    assert!(s.downbeats.windows(2).all(|w| w[1] - w[0] == 3));
    // Phrases are two bars.
    assert!(s
        .phrases
        .iter()
        .skip(1)
        .rev()
        .skip(1)
        .all(|p| p.n_beats == 6));
}

/// Kick on every beat at 100 BPM and quieter hi-hat clicks between: 100 and 200 BPM are
/// both plausible, the evidence says 100.
fn kick_and_hats() -> (Vec<f32>, Vec<f64>) {
    let dur = 20.0;
    let mut y = vec![0f32; (dur * SR as f64) as usize];
    let mut noise = Noise(42);
    let period = 0.6;
    let mut beats = Vec::new();
    let mut t = 0.2;
    while t < dur - 0.2 {
        beats.push(t);
        // Kick: 60 Hz decaying sine.
        let start = (t * SR as f64) as usize;
        for i in 0..(0.15 * SR as f64) as usize {
            if let Some(v) = y.get_mut(start + i) {
                let tt = i as f64 / SR as f64;
                *v += 0.9 * ((std::f64::consts::TAU * 60.0 * tt).sin() * (-tt * 25.0).exp()) as f32;
            }
        }
        click(&mut y, t, 0.3, &mut noise);
        click(&mut y, t + period / 2.0, 0.15, &mut noise);
        t += period;
    }
    (y, beats)
}

#[test]
fn octave_ambiguity_is_decided_by_the_accents_and_the_user_wins() {
    let (y, beats) = kick_and_hats();
    let s = song(&y, &AnalysisOptions::default());
    assert!(
        (s.tempo_bpm - 100.0).abs() < 1.5,
        "{} {:?}",
        s.tempo_bpm,
        s.tempo_candidates
    );
    assert!(beat_f_measure(&beats, &s.beat_times_s, 0.07) > 0.97);
    // The double tempo is on the list, with less weight.
    let c = &s.tempo_candidates;
    let dbl = c
        .iter()
        .find(|c| (c.bpm - 200.0).abs() < 4.0)
        .expect("200 BPM listed");
    assert!(dbl.weight < c[0].weight, "{c:?}");
    // The user says 200: beats on the eighths.
    let opts = AnalysisOptions {
        bpm: Some(200.0),
        ..AnalysisOptions::default()
    };
    let s2 = song(&y, &opts);
    assert_eq!(
        s2.beat_source,
        BeatSource::UserTempo {
            method: BeatMethod::BarPointer,
            bpm: 200.0
        }
    );
    assert!((s2.tempo_bpm - 200.0).abs() < 3.0, "{}", s2.tempo_bpm);
    let eighths: Vec<f64> = beats.iter().flat_map(|&b| [b, b + 0.3]).collect();
    assert!(beat_f_measure(&eighths, &s2.beat_times_s, 0.07) > 0.95);
    // ...and with the librosa method too.
    let opts = AnalysisOptions {
        bpm: Some(200.0),
        ..AnalysisOptions::librosa()
    };
    let s3 = song(&y, &opts);
    assert_eq!(
        s3.beat_source,
        BeatSource::UserTempo {
            method: BeatMethod::Librosa,
            bpm: 200.0
        }
    );
    assert!(beat_f_measure(&eighths, &s3.beat_times_s, 0.07) > 0.9);
}

#[test]
fn beats_where_the_music_has_none_are_doubtful() {
    // Clicks for 8 s, 6 s of steady noise, clicks again.
    let (mut y, beats, _) = click_track(120.0, 4, 22.0, 0.25);
    let mut noise = Noise(7);
    let (a, b) = (8 * SR as usize, 14 * SR as usize);
    for v in &mut y[a..b] {
        *v = 0.15 * noise.sample();
    }
    // Put the clicks back only outside the gap.
    let mut clean = y.clone();
    let (yc, _, _) = click_track(120.0, 4, 22.0, 0.25);
    clean[..a].copy_from_slice(&yc[..a]);
    clean[b..].copy_from_slice(&yc[b..]);
    let s = song(&clean, &AnalysisOptions::default());
    let conf_in = |lo: f64, hi: f64| {
        let v: Vec<f64> = s
            .beat_times_s
            .iter()
            .zip(&s.beat_confidence)
            .filter(|(t, _)| (lo..hi).contains(*t))
            .map(|(_, c)| *c)
            .collect();
        v.iter().sum::<f64>() / v.len().max(1) as f64
    };
    let gap = conf_in(9.0, 13.0);
    let clicks = conf_in(1.0, 7.5);
    assert!(gap < 0.5 * clicks, "gap {gap} vs clicks {clicks}");
    // The beat goes on through the gap and is on time after it.
    for &t in beats.iter().filter(|&&t| t > 15.0) {
        assert!(nearest(&s.beat_times_s, t) < 0.03, "{t}");
    }
}

#[test]
fn the_users_beat_file_is_used_as_given_and_shifted() {
    let (y, _, _) = click_track(120.0, 4, 12.0, 0.25);
    let path = std::env::temp_dir().join(format!("dancebot_beats_{}.txt", std::process::id()));
    // Audacity labels numbered 1-4, starting on beat 2.
    let text: String = (0..20)
        .map(|k| {
            let t = 0.75 + 0.5 * k as f64;
            format!("{t:.6}\t{t:.6}\t{}\n", (k + 1) % 4 + 1)
        })
        .collect();
    std::fs::write(&path, text).unwrap();
    let user = read_beats_file(&path).unwrap();
    std::fs::remove_file(&path).ok();
    let opts = AnalysisOptions {
        beats: Some(user.clone()),
        beat_offset_ms: 40.0,
        ..AnalysisOptions::default()
    };
    let s = song(&y, &opts);
    assert_eq!(
        s.beat_source,
        BeatSource::UserFile {
            path: path.display().to_string()
        }
    );
    assert_eq!(s.beat_offset_ms, 40.0);
    assert_eq!(s.beat_times_s.len(), 20);
    for (got, want) in s.beat_times_s.iter().zip(&user.times_s) {
        assert!((got - (want + 0.04)).abs() < 1e-12);
    }
    // Beat numbers 1 are the downbeats: the 4th, 8th, ... beat of the file.
    assert_eq!(s.downbeats, vec![3, 7, 11, 15, 19]);
    assert_eq!(s.meter, 4);
    assert!(s.beat_confidence.iter().all(|&c| c == 1.0));
    assert!((s.tempo_bpm - 120.0).abs() < 1e-6);
}

#[test]
fn bad_options_are_errors() {
    let (y, _, _) = click_track(120.0, 4, 4.0, 0.25);
    let opts = AnalysisOptions {
        bpm: Some(0.0),
        ..AnalysisOptions::default()
    };
    let e = Song::from_samples_with(&y, SR, "x", &opts)
        .unwrap_err()
        .to_string();
    assert!(e.contains("tempo 0 BPM is out of range"), "{e}");
}
