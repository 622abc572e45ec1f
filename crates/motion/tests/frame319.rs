//! golden/metrics/motions_319.npy: the official 319-d packing (contacts from v < 0.01,
//! root, ax_to_6v) of three synthetic motions, with their poses and FK joints.

use crate::common::{max_abs_diff, npy};
use dancebot_motion::frame319::{detect_contacts, FRAME_DIM};
use dancebot_motion::{Motion, MotionFormat};

pub fn golden_motion(clip: usize) -> (Motion, Vec<[[f64; 3]; 55]>) {
    let (p, shape) = npy("metrics/motions_poses156.npy");
    assert_eq!(shape, vec![3, 120, 156]);
    let (r, _) = npy("metrics/motions_root.npy");
    let (fp, _) = npy("metrics/motions_full_pose.npy");
    let poses = (0..120)
        .map(|t| {
            std::array::from_fn(|j| std::array::from_fn(|k| p[(clip * 120 + t) * 156 + 3 * j + k]))
        })
        .collect();
    let trans = (0..120)
        .map(|t| std::array::from_fn(|k| r[(clip * 120 + t) * 3 + k]))
        .collect();
    let full_pose = (0..120)
        .map(|t| {
            std::array::from_fn(|j| {
                std::array::from_fn(|k| fp[((clip * 120 + t) * 55 + j) * 3 + k])
            })
        })
        .collect();
    let m = Motion {
        fps: 30.0,
        poses,
        trans,
        contacts: Vec::new(),
        format: MotionFormat::Generated {
            generator: "golden".into(),
        },
    };
    (m, full_pose)
}

#[test]
fn pack_matches_official_319_and_contacts() {
    let (g, shape) = npy("metrics/motions_319.npy");
    assert_eq!(shape, vec![3, 120, 319]);
    for clip in 0..3 {
        let (m, full_pose) = golden_motion(clip);
        let reference = &g[clip * 120 * FRAME_DIM..(clip + 1) * 120 * FRAME_DIM];
        // Contacts from the saved joints reproduce the official flags exactly.
        let c = detect_contacts(&full_pose);
        for t in 0..120 {
            for k in 0..4 {
                assert_eq!(
                    f64::from(c[t][k]),
                    reference[t * FRAME_DIM + k],
                    "clip {clip} t {t} contact {k}"
                );
            }
        }
        // Our own FK gives the same flags, and packing gives the same 319 numbers.
        let ours: Vec<f64> = m
            .to_frames319()
            .iter()
            .flatten()
            .map(|&v| f64::from(v))
            .collect();
        let d = max_abs_diff(&ours, reference);
        assert!(d < 1e-6, "clip {clip}: packed frames off by {d:e}");
    }
}

#[test]
fn unpack_then_fk_reproduces_full_pose() {
    let (g, _) = npy("metrics/motions_319.npy");
    for clip in 0..3 {
        let frames: Vec<[f32; FRAME_DIM]> = (0..120)
            .map(|t| std::array::from_fn(|k| g[(clip * 120 + t) * FRAME_DIM + k] as f32))
            .collect();
        let m =
            Motion::from_frames319(&frames, 30.0, MotionFormat::GcdanceSlice, "golden").unwrap();
        let (_, full_pose) = golden_motion(clip);
        let ours: Vec<f64> = m.joints().into_iter().flatten().flatten().collect();
        let want: Vec<f64> = full_pose.into_iter().flatten().flatten().collect();
        let d = max_abs_diff(&ours, &want);
        assert!(d < 1e-5, "clip {clip}: joints off by {d:e}");
        assert_eq!(m.contacts.len(), 120);
    }
}

#[test]
fn unpack_rejects_nan_and_degenerate_6d() {
    let mut f = [[0f32; FRAME_DIM]; 2];
    let err =
        Motion::from_frames319(&f, 30.0, MotionFormat::GcdanceSlice, "zeros.pkl").unwrap_err();
    assert!(
        err.to_string().contains("zeros.pkl") && err.to_string().contains("degenerate"),
        "{err}"
    );
    for row in f.iter_mut() {
        for j in 0..52 {
            row[7 + 6 * j] = 1.0;
            row[7 + 6 * j + 4] = 1.0;
        }
    }
    assert!(Motion::from_frames319(&f, 30.0, MotionFormat::GcdanceSlice, "ok").is_ok());
    f[1][100] = f32::NAN;
    let err = Motion::from_frames319(&f, 30.0, MotionFormat::GcdanceSlice, "nan.pkl").unwrap_err();
    assert!(
        err.to_string().contains("nan.pkl") && err.to_string().contains("frame 1"),
        "{err}"
    );
}
