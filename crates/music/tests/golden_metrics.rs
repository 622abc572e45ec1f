//! BAS (spec §7) against golden/metrics, and the BAS music-beat path on essentia's audio.

use crate::common::*;
use dancebot_music::*;

fn values() -> serde_json::Value {
    let p = shared().join("golden/metrics/values.json");
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

#[test]
fn bas_matches_the_official_code_given_its_beats() {
    let m = shared().join("golden/metrics");
    let v = values();
    let mut scores = Vec::new();
    for clip in 0..3 {
        let music = frames(&m.join(format!("bas_music_clip{clip}_beats.npy")));
        let motion = frames(&m.join(format!("bas_clip{clip}_motion_beats.npy")));
        let got = beat_alignment_score(&music, &motion).unwrap();
        let want = v["bas_per_clip"][clip].as_f64().unwrap();
        assert!(
            (got - want).abs() <= 1e-6 * want,
            "clip {clip}: {got} vs {want}"
        );
        scores.push(got);
    }
    let mean = scores.iter().sum::<f64>() / 3.0;
    let want = v["bas_mean"].as_f64().unwrap();
    assert!((mean - want).abs() <= 1e-6 * want);
}

#[test]
fn bas_music_path_on_essentia_audio_matches_the_438d_feature() {
    let m = shared().join("golden/metrics");
    for clip in 0..3 {
        let (_, y) = npy_f32(&m.join(format!("bas_music_clip{clip}_essentia_audio_15360.npy")));
        let (_, want_env) = npy_f32(&m.join(format!("bas_music_clip{clip}_onset_env_col52.npy")));
        let env = percussive_onset_strength(&y, MODEL_SR as f64, HOP);
        let d = max_abs_diff(&env, &want_env);
        println!("clip {clip}: onset col52 max |diff| {d:.3e}");
        assert!(d < 1e-4, "clip {clip}: {d}");
        let want = frames(&m.join(format!("bas_music_clip{clip}_beats.npy")));
        assert_eq!(bas_music_beats(&y, 119), want, "clip {clip}");
    }
}

/// End to end: the motion crate's kinematic beats of the golden joint positions, then our
/// BAS, against the official values.
#[test]
fn bas_with_motion_crate_kinematic_beats_matches_the_official_values() {
    let m = shared().join("golden/metrics");
    let (shape, pose) = npy_f32(&m.join("motions_full_pose.npy"));
    assert_eq!(shape, vec![3, 120, 55, 3]);
    let v = values();
    for clip in 0..3 {
        let joints: Vec<[[f64; 3]; 55]> = (0..120)
            .map(|t| {
                let mut f = [[0f64; 3]; 55];
                for (j, p) in f.iter_mut().enumerate() {
                    for (a, c) in p.iter_mut().enumerate() {
                        *c = pose[((clip * 120 + t) * 55 + j) * 3 + a] as f64;
                    }
                }
                f
            })
            .collect();
        let motion = dancebot_motion::metrics::kinematic_beats(&joints);
        assert_eq!(
            motion,
            frames(&m.join(format!("bas_clip{clip}_motion_beats.npy")))
        );
        let music = frames(&m.join(format!("bas_music_clip{clip}_beats.npy")));
        let got = beat_alignment_score(&music, &motion).unwrap();
        let want = v["bas_per_clip"][clip].as_f64().unwrap();
        assert!(
            (got - want).abs() <= 1e-6 * want,
            "clip {clip}: {got} vs {want}"
        );
    }
}
