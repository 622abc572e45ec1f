//! The bar-pointer tracker against human beat annotations in ../shared/data/music: madmom's
//! 2.8-s sample, the six GTZAN excerpts whole (the issue's goals), and the same excerpts cut
//! into 3-s windows, so that what makes the short sample right is checked on a hundred other
//! short clips (`examples/beat_eval.rs` prints the tables).

use crate::common::shared;
use dancebot_music::*;
use std::path::PathBuf;

const GTZAN: [&str; 6] = [
    "country.00002",
    "disco.00000",
    "hiphop.00002",
    "pop.00002",
    "reggae.00003",
    "rock.00000",
];

fn gtzan(name: &str) -> (PathBuf, UserBeats) {
    let dir = shared().join("data/music/beats_dev");
    let ann = dir.join(format!("gtzan_{}.beats", name.replace('.', "_")));
    (
        dir.join(format!("{name}.wav")),
        read_beats_file(ann).unwrap(),
    )
}

#[test]
fn madmoms_sample_is_tracked_at_its_annotated_tempo() {
    let dir = shared().join("data/music/madmom");
    let ann = read_beats_file(dir.join("annotations/sample.beats")).unwrap();
    let s = Song::from_file(dir.join("audio/sample.wav")).unwrap();
    // Scored untrimmed: mir_eval's 5-s trim would leave nothing of a 2.8-s clip.
    let f = beat_f_measure(&ann.times_s, &s.beat_times_s, F_MEASURE_WINDOW_S);
    assert!(f >= 0.9, "F {f}: {:?}", s.beat_times_s);
    // sample.tempo: 87.5 BPM (and 175 with less weight); its accents every three
    // sixteenths make 117 the comb's strongest peak.
    assert!((s.tempo_bpm - 87.5).abs() < 3.0, "{}", s.tempo_bpm);
    assert!(
        (s.tempo_candidates[0].bpm - 87.5).abs() < 3.0,
        "{:?}",
        s.tempo_candidates
    );
}

#[test]
fn whole_excerpts_meet_the_issue_goals() {
    let mut sum = 0.0;
    for name in GTZAN {
        let (wav, ann) = gtzan(name);
        let r = trim_beats(&ann.times_s, MIR_EVAL_MIN_BEAT_TIME_S);
        let f = |o: &AnalysisOptions| {
            let s = Song::from_file_with(&wav, o).unwrap();
            let e = trim_beats(&s.beat_times_s, MIR_EVAL_MIN_BEAT_TIME_S);
            beat_f_measure(&r, &e, F_MEASURE_WINDOW_S)
        };
        let (ours, librosa) = (
            f(&AnalysisOptions::default()),
            f(&AnalysisOptions::librosa()),
        );
        assert!(
            ours >= librosa - 0.05,
            "{name}: {ours} vs librosa {librosa}"
        );
        sum += ours;
    }
    let mean = sum / GTZAN.len() as f64;
    assert!(mean >= 0.9, "mean F {mean}");
}

#[test]
fn three_second_windows_of_the_excerpts_keep_their_beats() {
    let sr = MODEL_SR as f64;
    let (mut sum, mut n) = (0.0, 0usize);
    for name in GTZAN {
        let (wav, ann) = gtzan(name);
        let d = decode_file(&wav).unwrap();
        let y = resample(&d.samples, d.sample_rate, MODEL_SR, &wav).unwrap();
        let mut start = 0.0;
        while start + 3.0 <= y.len() as f64 / sr {
            let (a, b) = ((start * sr) as usize, ((start + 3.0) * sr) as usize);
            let r: Vec<f64> = ann
                .times_s
                .iter()
                .filter(|&&t| t >= start && t < start + 3.0)
                .map(|&t| t - start)
                .collect();
            let s = Song::from_model_rate_samples(y[a..b].to_vec(), name).unwrap();
            sum += beat_f_measure(&r, &s.beat_times_s, F_MEASURE_WINDOW_S);
            n += 1;
            start += 1.5;
        }
    }
    let mean = sum / n as f64;
    // 0.805 with half an octave of tempo prior and no metrical-family fit; 0.832 now.
    assert!(mean >= 0.82, "mean F over {n} windows: {mean}");
}
