//! Every real clip in ../shared/data/motion, retargeted to both robots, passes both checks.
use crate::common::mujoco_or_skip;
use dancebot_retarget::{retarget, RetargetOptions, Robot};
use dancebot_sim::{check_builtin, check_mujoco, CheckOptions, Thresholds};
use std::path::{Path, PathBuf};

fn clips() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/motion");
    let mut out = Vec::new();
    for dir in std::fs::read_dir(&root).unwrap_or_else(|e| panic!("{}: {e}", root.display())) {
        for f in std::fs::read_dir(dir.unwrap().path()).unwrap() {
            let p = f.unwrap().path();
            if matches!(p.extension().and_then(|e| e.to_str()), Some("bvh" | "npy")) {
                out.push(p);
            }
        }
    }
    out.sort();
    assert!(out.len() >= 6, "expected the 6 shared clips, found {out:?}");
    out
}

// The retargeter's acceptance bar in physics: no fall, stance slip <= 5 mm, no self-contact
// (the MuJoCo report fails on any), on every shared clip and both robots. Debug builds run
// it too, slowly; `cargo test --release -p dancebot-sim --test main clips -- --nocapture`
// prints one line per run.
#[test]
fn every_real_clip_on_both_robots_passes_both_checks() {
    let mj = mujoco_or_skip("every_real_clip_passes_mujoco");
    let mut failures = Vec::new();
    for clip in clips() {
        let view = dancebot_motion::load_segments(&clip).unwrap_or_else(|e| panic!("{e}"));
        for name in ["op3", "sts18"] {
            let robot = Robot::load(name).unwrap();
            let o = RetargetOptions {
                source: clip.display().to_string(),
                ..RetargetOptions::default()
            };
            let traj = retarget(&view, &robot, &o).unwrap().trajectory;
            let clip_name = clip.file_name().unwrap().to_string_lossy();
            let b = check_builtin(&traj, &robot, &Thresholds::default()).unwrap();
            eprintln!(
                "{clip_name} on {name}: builtin {} {:?}",
                b.passed, b.failures
            );
            if !b.passed {
                failures.push(format!("{clip_name} on {name}: builtin: {:?}", b.failures));
            }
            if let Some(mj) = &mj {
                let r = check_mujoco(mj, &traj, &robot, &CheckOptions::default()).unwrap();
                eprintln!(
                    "{clip_name} on {name}: mujoco {} fell {:?} slip {:.2} mm tilt {:.1} track {:.2}/{:.2} sat {:.3} self {} rt {:.0}x {:?}",
                    r.passed,
                    r.fell,
                    r.foot_slip_mm_max,
                    r.max_tilt_deg.unwrap(),
                    r.tracking_error_deg_mean.unwrap(),
                    r.tracking_error_deg_max.unwrap(),
                    r.torque_saturation_fraction.unwrap(),
                    r.self_collision_contacts,
                    r.realtime_factor,
                    r.failures
                );
                if !r.passed
                    || r.fell != Some(false)
                    || r.foot_slip_mm_max > 5.0
                    || r.self_collision_contacts > 0
                {
                    failures.push(format!("{clip_name} on {name}: mujoco: {:?}", r.failures));
                }
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}
