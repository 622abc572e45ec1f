//! golden/metrics: PFC (official z-up reading of y-up data), kinematic velocity, its
//! σ=5 reflect filter, the motion beats and BAS, from the saved full_pose.

use crate::common::npy;
use crate::frame319::golden_motion;
use dancebot_motion::metrics::*;

fn full_pose(clip: usize) -> Vec<[[f64; 3]; 55]> {
    golden_motion(clip).1
}

#[test]
fn pfc_matches_official_per_clip() {
    let want = [10.473687239147424, 17.701899527194108, 0.01315230290231466];
    let mut mean = 0.0;
    for (clip, w) in want.iter().enumerate() {
        // Official: up index 2 although the data are y-up; body joints only matter.
        let got = pfc(&pfc_points_from_joints(&full_pose(clip)), 2);
        eprintln!(
            "pfc golden clip {clip}: {got} (rel {:e})",
            (got - w).abs() / w
        );
        assert!((got - w).abs() <= 1e-5 * w, "clip {clip}: {got} vs {w}");
        mean += got / 3.0;
    }
    assert!((mean - 9.396246356414615).abs() < 1e-5 * 9.4);
    // Our own FK of the saved poses gives the same score, through Motion::pfc.
    let (m, _) = golden_motion(1);
    let got = m.pfc(PfcUp::Official);
    assert!((got - want[1]).abs() <= 1e-5 * want[1], "{got}");
    // The correct-up variant is a different number on y-up data.
    assert!((m.pfc(PfcUp::Correct) - got).abs() > 1e-3);
}

#[test]
fn kinematic_beats_and_bas_match_official() {
    let bas = [0.14628299768837086, 0.4342025222675604, 0.2838000527321971];
    for (clip, bas_want) in bas.iter().enumerate() {
        let joints: Vec<[[f64; 3]; 55]> = full_pose(clip).into_iter().take(120).collect();
        let (raw, _) = npy(&format!("metrics/bas_clip{clip}_kinetic_vel_raw.npy"));
        let (filt, _) = npy(&format!("metrics/bas_clip{clip}_kinetic_vel_filtered.npy"));
        let (beats, _) = npy(&format!("metrics/bas_clip{clip}_motion_beats.npy"));
        let (music, _) = npy(&format!("metrics/bas_music_clip{clip}_beats.npy"));
        let v = kinetic_velocity(&joints);
        assert_eq!(v.len(), 119);
        for (a, b) in v.iter().zip(&raw) {
            assert!(
                (a - b).abs() <= 1e-5 * b.abs().max(1e-3),
                "clip {clip} raw {a} vs {b}"
            );
        }
        let f = gaussian_filter_reflect(&v, 5.0);
        for (a, b) in f.iter().zip(&filt) {
            assert!(
                (a - b).abs() <= 1e-5 * b.abs().max(1e-3),
                "clip {clip} filtered {a} vs {b}"
            );
        }
        let ours = kinematic_beats(&joints);
        let want: Vec<usize> = beats.iter().map(|&b| b as usize).collect();
        assert_eq!(ours, want, "clip {clip} motion beats");
        let music: Vec<usize> = music.iter().map(|&b| b as usize).collect();
        let ba = beat_alignment(&music, &ours);
        eprintln!(
            "bas golden clip {clip}: {ba} (rel {:e})",
            (ba - bas_want).abs() / bas_want
        );
        assert!(
            (ba - bas_want).abs() <= 1e-6 * bas_want,
            "clip {clip} BAS {ba} vs {bas_want}"
        );
    }
}

#[test]
fn foot_skate_of_a_standing_motion_is_small_and_of_a_sliding_one_large() {
    use dancebot_motion::{Motion, MotionFormat};
    let still = Motion {
        fps: 30.0,
        poses: vec![[[0.0; 3]; 52]; 60],
        trans: vec![[0.0; 3]; 60],
        contacts: Vec::new(),
        format: MotionFormat::Generated {
            generator: "test".into(),
        },
    };
    let s = foot_skate(&still.segment_view());
    assert_eq!(s.contact_ratio, [1.0, 1.0]);
    assert_eq!(s.stances, 2);
    assert!(s.mean_mm_s < 1e-9);
    // Sliding at 0.2 m/s: below the 0.3 m/s detection limit, so still "in contact".
    let mut slide = still.clone();
    for (t, tr) in slide.trans.iter_mut().enumerate() {
        tr[2] = 0.2 * t as f64 / 30.0;
    }
    let s = foot_skate(&slide.segment_view());
    assert!((s.mean_mm_s - 200.0).abs() < 1e-6, "{}", s.mean_mm_s);
    assert!(
        (s.mean_mm_per_stance - 200.0 * 59.0 / 30.0).abs() < 1e-6,
        "{}",
        s.mean_mm_per_stance
    );
}

#[test]
fn kinetic_features_match_bailando_body_and_hand() {
    use nalgebra::Vector3;
    for clip in 0..3 {
        let fp = full_pose(clip);
        for (set, first, last) in [("body", 0usize, 22usize), ("hand", 25, 55)] {
            let origin = Vector3::from(fp[0][first]);
            let pos: Vec<Vec<Vector3<f64>>> = fp
                .iter()
                .map(|f| {
                    (first..last)
                        .map(|j| Vector3::from(f[j]) - origin)
                        .collect()
                })
                .collect();
            let ours = kinetic_features(&pos);
            let (want, _) = npy(&format!("metrics/kinetic_clip{clip}_{set}.npy"));
            assert_eq!(ours.len(), want.len());
            let rel = ours
                .iter()
                .zip(&want)
                .map(|(a, b)| (a - b).abs() / b.abs().max(1e-6))
                .fold(0.0, f64::max);
            eprintln!("kinetic golden clip {clip} {set}: max rel {rel:e}");
            for (i, (a, b)) in ours.iter().zip(&want).enumerate() {
                assert!(
                    (a - b).abs() <= 1e-4 * b.abs().max(1e-6),
                    "clip {clip} {set}[{i}]: {a} vs {b}"
                );
            }
        }
    }
}
