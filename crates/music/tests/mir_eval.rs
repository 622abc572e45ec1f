//! mir_eval's beat F-measure against its own test fixtures (shared/data/music/mir_eval_beat).

use crate::common::*;
use dancebot_music::*;

fn load(p: &std::path::Path) -> Vec<f64> {
    std::fs::read_to_string(p)
        .unwrap()
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(|s| s.parse().unwrap())
        .collect()
}

#[test]
fn f_measure_matches_mir_eval_outputs() {
    let dir = shared().join("data/music/mir_eval_beat");
    for i in 0..10 {
        let r = load(&dir.join(format!("ref{i:02}.txt")));
        let e = load(&dir.join(format!("est{i:02}.txt")));
        let out: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.join(format!("output{i:02}.json"))).unwrap(),
        )
        .unwrap();
        let want = out["F-measure"].as_f64().unwrap();
        let got = mir_eval_f_measure(&r, &e);
        assert!((got - want).abs() < 1e-12, "case {i}: {got} vs {want}");
        // Without the 5-s trimming the value is different for these fixtures.
        if i == 0 {
            let untrimmed = beat_f_measure(&r, &e, F_MEASURE_WINDOW_S);
            assert!((untrimmed - want).abs() > 1e-6);
        }
    }
}

#[test]
fn continuity_matches_mir_eval_outputs() {
    let dir = shared().join("data/music/mir_eval_beat");
    for i in 0..10 {
        let r = trim_beats(&load(&dir.join(format!("ref{i:02}.txt"))), 5.0);
        let e = trim_beats(&load(&dir.join(format!("est{i:02}.txt"))), 5.0);
        let out: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.join(format!("output{i:02}.json"))).unwrap(),
        )
        .unwrap();
        let (cmlc, cmlt, amlc, amlt) = continuity(&r, &e);
        for (name, got) in [
            ("Correct Metric Level Continuous", cmlc),
            ("Correct Metric Level Total", cmlt),
            ("Any Metric Level Continuous", amlc),
            ("Any Metric Level Total", amlt),
        ] {
            let want = out[name].as_f64().unwrap();
            assert!(
                (got - want).abs() < 1e-12,
                "case {i} {name}: {got} vs {want}"
            );
        }
    }
}
