//! Every real clip in ../shared/data/motion on both shipped robots.

use dancebot_retarget::{retarget, RetargetOptions, Robot};
use std::path::{Path, PathBuf};

fn shared() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared")
}

fn clips() -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![shared().join("data/motion")];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if matches!(p.extension().and_then(|e| e.to_str()), Some("bvh" | "npy" | "pkl")) {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

#[test]
fn every_real_clip_on_both_robots_is_safe() {
    let clips = clips();
    assert!(clips.len() >= 6, "expected the shared clips, found {clips:?}");
    for robot in ["op3", "sts18"] {
        let r = Robot::load(robot).unwrap();
        for clip in &clips {
            let view = dancebot_motion::load_segments(clip).unwrap();
            let o = RetargetOptions { source: clip.display().to_string(), ..Default::default() };
            let out = retarget(&view, &r, &o).unwrap();
            let rep = &out.report;
            eprintln!(
                "{robot} {}: frames {} lim {} spd {} acc {} spd_ratio {:.2} slip {:.2} mm pen {:.2} mm flat {:.2} mm com_min {:.4} coll {} (min {:.4}) track {:.1}/{:.1} att {} steps {}/{} net {} ik {:.2} mm pfc {:.3}/{:.3}",
                clip.file_name().unwrap().to_string_lossy(),
                rep.frames, rep.limit_violations, rep.speed_violations, rep.accel_violations, rep.max_speed_ratio,
                rep.foot_slip_mm_max, rep.ground_penetration_mm_max, rep.stance_height_mm_max, rep.com_margin_min_m,
                rep.self_collision_frames, rep.min_link_distance_m, rep.tracking_error_deg_mean, rep.tracking_error_deg_max,
                rep.attenuated_frames, rep.steps_kept, rep.steps_detected, rep.safety_net_frames, rep.leg_ik_error_mm_max,
                rep.pfc_human, rep.pfc_robot
            );
            let what = format!("{robot} {}", clip.display());
            assert_eq!(rep.limit_violations, 0, "{what}");
            assert_eq!(rep.speed_violations, 0, "{what}");
            assert_eq!(rep.accel_violations, 0, "{what}");
            assert!(rep.foot_slip_mm_max <= 5.0, "{what}: slip {}", rep.foot_slip_mm_max);
            assert!(rep.ground_penetration_mm_max <= 1.0, "{what}: penetration {}", rep.ground_penetration_mm_max);
            assert!(rep.com_margin_min_m >= 0.0, "{what}: COM margin {}", rep.com_margin_min_m);
            assert!(out.trajectory.com_margin_m.iter().all(|&m| m >= 0.0));
            assert_eq!(rep.self_collision_frames, 0, "{what}");
            assert!(rep.tracking_error_deg_mean.is_finite() && rep.tracking_error_deg_mean > 0.0);
            assert!(rep.pfc_robot <= rep.pfc_human + 1e-9, "{what}: PFC robot {} human {}", rep.pfc_robot, rep.pfc_human);
            out.trajectory.validate(&what).unwrap();
        }
    }
}
