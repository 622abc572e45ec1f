//! The kinetic features implemented in `metrics.rs` (and the kinematic beats BAS uses)
//! against the official outputs in `../shared/golden/metrics`.

use crate::metrics::kinetic_features;
use dancebot_motion::metrics::kinematic_beats;

fn npy<T: npyz::Deserialize>(rel: &str) -> (Vec<u64>, Vec<T>) {
    let path = crate::common::shared().join("golden/metrics").join(rel);
    let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let f = npyz::NpyFile::new(&bytes[..]).unwrap();
    let shape = f.shape().to_vec();
    (shape, f.into_vec().unwrap())
}

/// The golden synthetic motions' `full_pose` (3, 120, 55, 3).
fn golden_clips() -> Vec<Vec<[[f64; 3]; 55]>> {
    let (shape, v) = npy::<f32>("motions_full_pose.npy");
    assert_eq!(shape, [3, 120, 55, 3]);
    v.chunks(120 * 55 * 3)
        .map(|clip| {
            clip.chunks(55 * 3)
                .map(|f| std::array::from_fn(|j| std::array::from_fn(|k| f64::from(f[j * 3 + k]))))
                .collect()
        })
        .collect()
}

#[test]
fn kinematic_beats_used_for_bas_match_the_official_code() {
    for (c, clip) in golden_clips().iter().enumerate() {
        let (_, beats) = npy::<i64>(&format!("bas_clip{c}_motion_beats.npy"));
        let want: Vec<usize> = beats.into_iter().map(|b| b as usize).collect();
        assert_eq!(kinematic_beats(clip), want, "clip {c}");
    }
}

#[test]
fn kinetic_features_match_the_official_code() {
    for (c, clip) in golden_clips().iter().enumerate() {
        let (_, want) = npy::<f32>(&format!("kinetic_clip{c}_body.npy"));
        let got = kinetic_features(clip);
        for (d, (a, b)) in got.iter().zip(&want).enumerate() {
            let b = f64::from(*b);
            assert!(
                (a - b).abs() <= 1e-3 * b.abs().max(1.0),
                "clip {c} dim {d}: {a} vs {b}"
            );
        }
    }
}
