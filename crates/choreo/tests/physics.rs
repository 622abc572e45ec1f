//! PFC and foot skate of the choreographer against the real dance clips in
//! `../shared/data/motion`, every source through the same motion-crate code (key-segment
//! view, 120-frame slices for PFC).

use crate::common::{dance, shared, song};
use crate::metrics::{pfc_sliced, skate_flagged_and_detected};
use dancebot_choreo::Genre;
use dancebot_motion::load_segments;
use dancebot_motion::metrics::foot_skate;

/// The real clips: four CMU-derived BVHs, the AnimatedDrawings dance and the AMP dance.
fn real_clips() -> Vec<(String, f64, f64)> {
    let dir = shared().join("data/motion");
    let mut paths = vec![
        dir.join("animated_drawings/jesse_dance.bvh"),
        dir.join("isaacgymenvs/amp_humanoid_dance.npy"),
    ];
    let hist = dir.join("animated_drawings_history");
    let mut more: Vec<_> = std::fs::read_dir(&hist)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "bvh"))
        .collect();
    more.sort();
    paths.extend(more);
    paths
        .iter()
        .map(|p| {
            let v = load_segments(p).unwrap_or_else(|e| panic!("{e}"));
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            (name, pfc_sliced(&v), foot_skate(&v).mean_mm_s)
        })
        .collect()
}

#[test]
fn pfc_and_foot_skate_at_or_below_real_dance_clips() {
    let real = real_clips();
    for (n, p, s) in &real {
        println!("real   {n:<40} PFC {p:8.3}  skate {s:7.1} mm/s");
    }
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let real_pfc = median(real.iter().map(|r| r.1).collect());
    let real_skate = median(real.iter().map(|r| r.2).collect());
    let (mut ours_pfc, mut ours_skate, mut ours_detected) = (Vec::new(), Vec::new(), Vec::new());
    for s in ["Choice", "Hungarian", "Vibe_Ace"] {
        for g in [
            Genre::Breaking,
            Genre::Popping,
            Genre::ShenYun,
            Genre::DunHuang,
            Genre::Miao,
            Genre::Wei,
        ] {
            let m = dance(song(s), g, 1).motion;
            let p = pfc_sliced(&m.segment_view());
            let (flag, det) = skate_flagged_and_detected(&m);
            println!(
                "choreo {s:<10} {g:<9} PFC {p:8.3}  skate {:7.1} mm/s (flags), {:7.1} mm/s (detected)",
                flag.mean_mm_s, det.mean_mm_s
            );
            ours_pfc.push(p);
            ours_skate.push(flag.mean_mm_s);
            ours_detected.push(det.mean_mm_s);
        }
    }
    let max = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
    println!(
        "median real: PFC {real_pfc:.3}, skate {real_skate:.1} mm/s; choreo max: PFC {:.3}, skate {:.1} (flags) / {:.1} (detected) mm/s",
        max(&ours_pfc),
        max(&ours_skate),
        max(&ours_detected)
    );
    // Every dance at or below the typical real clip.
    assert!(
        max(&ours_pfc) <= real_pfc,
        "PFC {} vs real {real_pfc}",
        max(&ours_pfc)
    );
    assert!(
        max(&ours_detected) <= real_skate,
        "skate {} vs real {real_skate}",
        max(&ours_detected)
    );
    // With its own flags a planted foot does not move at all.
    assert!(
        max(&ours_skate) < 1e-3,
        "flagged skate {}",
        max(&ours_skate)
    );
}
