//! Every clip in shared/data/motion: loads, becomes a plausible key-segment view, fits
//! to SMPL-X with small bone-direction errors, and round-trips through the writers.

use crate::common::shared;
use dancebot_motion::bvh::{Bvh, NonRootTranslation};
use dancebot_motion::fit::FitReport;
use dancebot_motion::rig::{rest_direction, RigOptions, SignedAxis};
use dancebot_motion::{load, load_segments_with, Segment, SegmentView, SEGMENTS};
use std::path::PathBuf;

/// (file, expected up axis, expected unit → metres). Units and up axes as SOURCES.md
/// describes them (jesse: Y-up cm; CMU clips: Z-up inches; AMP: Z-up metres).
fn clips() -> Vec<(PathBuf, SignedAxis, f64)> {
    let m = shared().join("data/motion");
    vec![
        (
            m.join("animated_drawings/jesse_dance.bvh"),
            SignedAxis::PosY,
            0.01,
        ),
        (
            m.join("animated_drawings_history/cmu_1006_dance.bvh"),
            SignedAxis::PosZ,
            0.0254,
        ),
        (
            m.join("animated_drawings_history/cmu_1006_dance_ballet.bvh"),
            SignedAxis::PosZ,
            0.0254,
        ),
        (
            m.join("animated_drawings_history/cmu_new2_Indian_Dance_Odissi005.bvh"),
            SignedAxis::PosZ,
            0.0254,
        ),
        (
            m.join("animated_drawings_history/cmu_new2_dance.bvh"),
            SignedAxis::PosZ,
            0.0254,
        ),
        (
            m.join("isaacgymenvs/amp_humanoid_dance.npy"),
            SignedAxis::PosZ,
            1.0,
        ),
    ]
}

/// Plausible adult segment lengths (metres, clip mean): thigh and shin 0.3-0.55, upper
/// arm 0.2-0.4, forearm 0.18-0.35, hand 0.04-0.2, foot 0.06-0.25, pelvis to head top
/// (pelvis + chest + head) 0.4-0.85; left and right within 6 % (SMPL-X's own legs differ by 4.6 %); rigid limb bones keep
/// their length within 1 % over the clip; the head is above the pelvis and the pelvis
/// 0.6-1.3 m above the floor on average (z-up, floor at 0).
pub fn check_plausible(name: &str, v: &SegmentView) {
    use Segment::*;
    let len = |s| v.mean_length(s);
    let within = |s: Segment, lo: f64, hi: f64| {
        let l = len(s);
        assert!(
            (lo..=hi).contains(&l),
            "{name}: {s:?} mean length {l:.3} m not in [{lo}, {hi}]"
        );
    };
    for (l, r) in [(LeftThigh, RightThigh), (LeftShin, RightShin)] {
        within(l, 0.3, 0.55);
        within(r, 0.3, 0.55);
    }
    for (s, lo, hi) in [
        (LeftUpperArm, 0.2, 0.4),
        (RightUpperArm, 0.2, 0.4),
        (LeftLowerArm, 0.18, 0.35),
        (RightLowerArm, 0.18, 0.35),
        (LeftHand, 0.04, 0.2),
        (RightHand, 0.04, 0.2),
        (LeftFoot, 0.06, 0.25),
        (RightFoot, 0.06, 0.25),
    ] {
        within(s, lo, hi);
    }
    let torso = len(Pelvis) + len(Chest) + len(Head);
    assert!(
        (0.4..=0.85).contains(&torso),
        "{name}: pelvis-to-head {torso:.3}"
    );
    for (l, r) in [
        (LeftThigh, RightThigh),
        (LeftShin, RightShin),
        (LeftUpperArm, RightUpperArm),
        (LeftLowerArm, RightLowerArm),
        (LeftFoot, RightFoot),
    ] {
        let (a, b) = (len(l), len(r));
        assert!(
            (a - b).abs() <= 0.06 * a.max(b),
            "{name}: {l:?} {a:.3} vs {r:?} {b:.3}"
        );
    }
    for s in [
        LeftThigh,
        LeftShin,
        LeftUpperArm,
        LeftLowerArm,
        RightThigh,
        RightShin,
    ] {
        let mean = len(s);
        for (t, f) in v.frames.iter().enumerate() {
            let p = f.get(s);
            let l = (p.end - p.start).norm();
            assert!(
                (l - mean).abs() <= 0.01 * mean,
                "{name}: {s:?} length {l:.4} at frame {t}, mean {mean:.4}"
            );
        }
    }
    let pelvis_z: f64 =
        v.frames.iter().map(|f| f.get(Pelvis).start.z).sum::<f64>() / v.len() as f64;
    assert!(
        (0.6..=1.3).contains(&pelvis_z),
        "{name}: mean pelvis height {pelvis_z:.3}"
    );
    let head_above = v
        .frames
        .iter()
        .filter(|f| f.get(Head).end.z > f.get(Pelvis).start.z)
        .count();
    assert!(
        head_above as f64 >= 0.95 * v.len() as f64,
        "{name}: head below the pelvis too often"
    );
    for f in &v.frames {
        for s in SEGMENTS {
            let p = f.get(s);
            assert!(p
                .start
                .coords
                .iter()
                .chain(p.end.coords.iter())
                .all(|x| x.is_finite()));
        }
    }
}

/// Limb segments whose end joint is the start joint's child obey
/// `rotation * SMPL-X rest direction = bone direction` (the view's rotation contract).
pub fn check_rotation_contract(name: &str, v: &SegmentView, segs: &[Segment]) {
    let mut worst = 0f64;
    for f in &v.frames {
        for &s in segs {
            let p = f.get(s);
            let d = (p.end - p.start).normalize();
            let r = p.rotation * rest_direction(s);
            worst = worst.max(d.angle(&r).to_degrees());
        }
    }
    assert!(worst < 0.5, "{name}: rotation contract off by {worst:.3}°");
}

/// The SMPL-X fit of a clip, computed once per test run (debug builds are slow).
fn fitted(path: &std::path::Path) -> (dancebot_motion::Motion, FitReport) {
    use std::collections::HashMap;
    use std::sync::{Mutex, OnceLock};
    static CACHE: OnceLock<Mutex<HashMap<PathBuf, (dancebot_motion::Motion, FitReport)>>> =
        OnceLock::new();
    let cache = CACHE.get_or_init(|| Mutex::new(HashMap::new()));
    if let Some(hit) = cache.lock().unwrap().get(path) {
        return hit.clone();
    }
    let fit = dancebot_motion::fit_file(path, &RigOptions::default()).unwrap();
    // load() is the same fit without the report.
    cache
        .lock()
        .unwrap()
        .insert(path.to_path_buf(), fit.clone());
    fit
}

#[test]
fn every_clip_becomes_a_plausible_segment_view() {
    use Segment::*;
    for (path, up, unit) in clips() {
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let (v, report) = load_segments_with(&path, &RigOptions::default()).unwrap();
        let report = report.expect("non-SMPL sources report their detection");
        assert_eq!(report.up, up, "{name}: up axis");
        assert!(
            (report.scale_to_m - unit).abs() < 1e-12,
            "{name}: unit {}",
            report.scale_to_m
        );
        check_plausible(&name, &v);
        check_rotation_contract(
            &name,
            &v,
            &[
                LeftUpperArm,
                LeftLowerArm,
                RightUpperArm,
                RightLowerArm,
                LeftThigh,
                LeftShin,
                RightThigh,
                RightShin,
            ],
        );
        // Each foot is on the ground some of the time, and neither all of the time.
        for foot in 0..2 {
            let ratio = v.frames.iter().filter(|f| f.contact[foot]).count() as f64 / v.len() as f64;
            assert!(
                ratio > 0.02 && ratio < 0.99,
                "{name}: foot {foot} contact ratio {ratio:.2}"
            );
        }
    }
}

#[test]
fn every_clip_fits_smplx_with_small_bone_direction_error() {
    for (path, _, _) in clips() {
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let (m, report) = fitted(&path);
        assert!(m.len() > 100, "{name}");
        for b in &report.bones {
            eprintln!(
                "{name}: {} {} mean {:.3}° max {:.3}°",
                if b.matched { "matched" } else { "reported" },
                b.name,
                b.mean_deg,
                b.max_deg
            );
            if b.matched {
                assert!(
                    b.max_deg < 0.01,
                    "{name}: {} error {:.4}°",
                    b.name,
                    b.max_deg
                );
            } else {
                // Proportion differences (a Rokoko hip offset is horizontal, SMPL-X's points
                // down): a constant offset. The spread shows the rotation transfer is rigid.
                assert!(
                    b.mean_deg < 75.0,
                    "{name}: {} error {:.2}°",
                    b.name,
                    b.mean_deg
                );
                assert!(
                    b.max_deg - b.mean_deg < 20.0,
                    "{name}: {} error varies {:.2}..{:.2}°",
                    b.name,
                    b.mean_deg,
                    b.max_deg
                );
            }
        }
        // The fitted SMPL-X body is itself a plausible dancer.
        check_plausible(&format!("{name} (SMPL-X fit)"), &m.segment_view());
    }
}

#[test]
fn bvh_text_round_trips() {
    for (path, _, _) in clips()
        .into_iter()
        .filter(|c| c.0.extension().unwrap() == "bvh")
    {
        let a = Bvh::read(&path).unwrap();
        let b = Bvh::parse(&a.to_text()).unwrap();
        assert_eq!(a.joints.len(), b.joints.len());
        assert_eq!(a.frames(), b.frames());
        let (ca, cb) = (
            a.rig_clip(NonRootTranslation::Auto),
            b.rig_clip(NonRootTranslation::Auto),
        );
        let mut worst = 0f64;
        for t in (0..a.frames()).step_by(97) {
            for (j, name) in ca.rig.names.iter().enumerate() {
                let k = cb.rig.names.iter().position(|n| n == name).unwrap();
                worst = worst.max((ca.positions[t][j] - cb.positions[t][k]).norm());
            }
        }
        // 6 decimals in the text: positions agree to well under a millimetre of a unit.
        assert!(worst < 1e-3, "{}: {worst:e}", path.display());
    }
}

#[test]
fn fitted_motion_round_trips_through_both_writers() {
    let dir = std::env::temp_dir().join(format!("dancebot-motion-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (path, _, _) in clips() {
        let name = path.file_stem().unwrap().to_string_lossy().to_string();
        let (m, _) = fitted(&path);
        let at30 = m.resample(30.0);
        // GCDance pickle: 30 fps, float32.
        let pkl = dir.join(format!("{name}.pkl"));
        dancebot_motion::formats::write_gcdance_pickle(&m, &pkl).unwrap();
        let back = load(&pkl).unwrap();
        assert_eq!(back.len(), at30.len(), "{name}");
        let (ja, jb) = (at30.joints(), back.joints());
        let worst = ja
            .iter()
            .zip(&jb)
            .flat_map(|(a, b)| {
                a.iter()
                    .zip(b)
                    .map(|(x, y)| (0..3).map(|k| (x[k] - y[k]).abs()).fold(0.0, f64::max))
            })
            .fold(0.0, f64::max);
        assert!(
            worst < 1e-5,
            "{name}: pickle round trip moved joints by {worst:e} m"
        );
        // SMPL-X BVH: same joints after reading it back as an arbitrary skeleton.
        let bvh_path = dir.join(format!("{name}.bvh"));
        Bvh::from_motion(&m).write(&bvh_path).unwrap();
        let (v_bvh, report) = load_segments_with(&bvh_path, &RigOptions::default()).unwrap();
        assert_eq!(report.unwrap().up, SignedAxis::PosY);
        let v_direct = m.segment_view();
        let (mut worst_m, mut worst_deg) = (0f64, 0f64);
        for (a, b) in v_bvh.frames.iter().zip(&v_direct.frames) {
            for s in SEGMENTS {
                worst_m = worst_m.max((a.get(s).start - b.get(s).start).norm());
                worst_m = worst_m.max((a.get(s).end - b.get(s).end).norm());
                worst_deg =
                    worst_deg.max(a.get(s).rotation.angle_to(&b.get(s).rotation).to_degrees());
            }
            assert_eq!(a.contact, b.contact, "{name}: contacts differ");
        }
        assert!(
            worst_m < 1e-4,
            "{name}: BVH round trip moved segments by {worst_m:e} m"
        );
        assert!(
            worst_deg < 0.01,
            "{name}: BVH round trip turned segments by {worst_deg:e}°"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn smplx_motion_view_obeys_the_rotation_contract() {
    use Segment::*;
    // The golden synthetic SMPL-X dances (GCDance FK), read as a retargeter would.
    for clip in 0..3 {
        let (m, _) = crate::frame319::golden_motion(clip);
        let v = m.segment_view();
        check_rotation_contract(
            &format!("golden clip {clip}"),
            &v,
            &[
                Chest,
                LeftUpperArm,
                LeftLowerArm,
                LeftHand,
                RightUpperArm,
                RightLowerArm,
                RightHand,
                LeftThigh,
                LeftShin,
                LeftFoot,
                RightThigh,
                RightShin,
                RightFoot,
            ],
        );
        // Rest-pose bone lengths of SMPL-X survive the view exactly.
        assert!((v.mean_length(LeftThigh) - 0.3828).abs() < 1e-3);
        // The floor (10th percentile of the lowest foot point) is under the feet: at most
        // a tenth of the frames dip below it, none by more than 0.1 m (synthetic bounce).
        let lows: Vec<f64> = v
            .frames
            .iter()
            .map(|f| {
                let (l, r) = (f.get(LeftFoot), f.get(RightFoot));
                l.start.z.min(l.end.z).min(r.start.z).min(r.end.z)
            })
            .collect();
        let below = lows.iter().filter(|&&z| z < -1e-9).count();
        assert!(
            below <= v.len() / 10,
            "clip {clip}: {below} frames below the floor"
        );
        assert!(
            lows.iter().all(|&z| z > -0.1),
            "clip {clip}: a foot far below the floor"
        );
        assert!(
            lows.iter().any(|&z| z.abs() < 1e-9),
            "clip {clip}: no foot on the floor"
        );
    }
}
