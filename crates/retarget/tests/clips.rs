//! Every real clip in ../shared/data/motion on the shipped robots and cad25 (a robot in the
//! style of a CAD export, tests/fixtures/cad25).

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
            } else if matches!(
                // Any case: mocopi writes `.BVH`.
                p.extension()
                    .and_then(|e| e.to_str())
                    .map(str::to_ascii_lowercase)
                    .as_deref(),
                Some("bvh" | "npy" | "pkl")
            ) {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// A shipped robot, or `cad25`, the test robot in the style of a CAD export (its meshes
/// found through the package path).
fn load(robot: &str) -> Robot {
    if robot != "cad25" {
        return Robot::load(robot).unwrap();
    }
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/fixtures");
    let opts = dancebot_retarget::LoadOptions {
        package_paths: vec![fixtures.clone()],
        ignore_ros_package_path: true,
    };
    let r = Robot::load_with(fixtures.join("cad25/cad25.toml").to_str().unwrap(), &opts).unwrap();
    assert!(r.warnings.is_empty(), "{:?}", r.warnings);
    r
}

#[test]
fn every_real_clip_on_every_shipped_robot_is_safe() {
    let clips = clips();
    assert!(
        clips.len() >= 6,
        "expected the shared clips, found {clips:?}"
    );
    let mut failures: Vec<String> = Vec::new();
    // Per clip, the chest's error on sts18 (no spine: how far the dancer turns the chest
    // relative to the pelvis) and on sts22 (its waist reproduces the turn).
    let mut chest: std::collections::BTreeMap<String, [f64; 2]> = Default::default();
    for robot in ["op3", "sts18", "sts22", "cad25"] {
        let r = load(robot);
        let mut tracking = Vec::new();
        let mut steps = [0usize; 2];
        for clip in &clips {
            let view = dancebot_motion::load_segments(clip).unwrap();
            let o = RetargetOptions {
                source: clip.display().to_string(),
                ..Default::default()
            };
            let out = retarget(&view, &r, &o).unwrap();
            let rep = &out.report;
            eprintln!(
                "{robot} {}: frames {} lim {} spd {} acc {} spd_ratio {:.2} slip {:.2} mm pen {:.2} mm flat {:.2} mm com_min {:.1} mm zmp_min {:.1} mm coll {} (min {:.1} mm {:?}) track {:.1}/{:.1} chest {:.1}/{:.1} att {} steps {}/{} net {} ik {:.2} mm pfc {:.3}/{:.3} why {:?} passes {}",
                clip.file_name().unwrap().to_string_lossy(),
                rep.frames, rep.figures.joint_limit_violations, rep.figures.speed_violations, rep.figures.accel_violations, rep.figures.speed_fraction_max,
                rep.figures.foot_slip_mm_max, rep.figures.penetration_mm_max, rep.figures.stance_height_mm_max, rep.figures.com_margin_mm_min, rep.figures.zmp_margin_mm_min,
                rep.figures.self_collision_frames, rep.figures.link_distance_mm_min, rep.figures.closest_links, rep.tracking_error_deg_mean, rep.tracking_error_deg_max,
                rep.chest_tracking_deg_mean, rep.chest_tracking_deg_max, rep.attenuated_frames, rep.steps_kept, rep.steps_detected, rep.safety_net_frames, rep.leg_ik_error_mm_max,
                rep.pfc_human, rep.pfc_robot, rep.lower_body_limits, rep.lower_body_passes
            );
            let what = format!("{robot} {}", clip.file_name().unwrap().to_string_lossy());
            let checks = [
                (rep.figures.joint_limit_violations == 0, "limit violations"),
                (rep.figures.speed_violations == 0, "speed violations"),
                (rep.figures.accel_violations == 0, "accel violations"),
                (rep.figures.foot_slip_mm_max <= 5.0, "slip > 5 mm"),
                (rep.figures.penetration_mm_max <= 1.0, "penetration > 1 mm"),
                (rep.figures.com_margin_mm_min >= 0.0, "COM outside support"),
                (rep.figures.zmp_margin_mm_min >= 0.0, "ZMP outside support"),
                (
                    out.trajectory.com_margin_m.iter().all(|&m| m >= 0.0),
                    "COM margin < 0 on a frame",
                ),
                // Every link pair keeps the 1 cm minimum distance on every frame.
                (
                    rep.figures.self_collision_frames == 0,
                    "self-collision frames",
                ),
                (
                    rep.figures.link_distance_mm_min >= 9.9,
                    "links closer than the 1 cm minimum",
                ),
                (
                    rep.tracking_error_deg_mean.is_finite() && rep.tracking_error_deg_mean > 0.0,
                    "tracking error not reported",
                ),
                (
                    rep.pfc_robot <= rep.pfc_human + 1e-9,
                    "robot PFC worse than human",
                ),
            ];
            let b = &rep.breakdown;
            let tracking_checks = [
                // What speed, acceleration, balance and collision handling cost against the
                // limit-clamped target (measured ≤ 12.7° mean per clip).
                (
                    b.vs_reachable_deg_mean <= 16.0,
                    "tracking vs the reachable target > 16 deg mean",
                ),
                (
                    rep.attenuated_frames + b.attenuated_by.negligible <= rep.frames,
                    "attenuated + negligible frames > frames",
                ),
                // The torque budget holds except where the safety net has to act (measured
                // ≤ 46 of 1875 frames).
                (
                    rep.figures.torque_frames * 20 <= rep.frames,
                    "torque budget broken on > 5 % of frames",
                ),
                (b.stages.len() == 5, "breakdown stages missing"),
                // Every foot lift of the dancer is accounted for: copied, or left out for
                // a stated reason (a robot that keeps its feet planted, cad25 without an
                // ankle roll, copies none and says why in its steps policy).
                (
                    if !r.legs_roll() {
                        rep.steps_kept == 0 && rep.steps_policy.contains("no ankle roll")
                    } else {
                        let d = &rep.steps_dropped;
                        rep.steps_kept
                            + d.merged
                            + d.flicker
                            + d.too_quick
                            + d.same_foot
                            + d.at_edge
                            + d.cancelled
                            == rep.human_foot_lifts
                    },
                    "kept and dropped steps do not add up to the dancer's lifts",
                ),
            ];
            for (ok, msg) in checks.into_iter().chain(tracking_checks) {
                if !ok {
                    failures.push(format!("{what}: {msg}"));
                }
            }
            tracking.push(rep.tracking_error_deg_mean);
            let name = clip.file_name().unwrap().to_string_lossy().to_string();
            match robot {
                "sts18" => chest.entry(name).or_default()[0] = rep.chest_tracking_deg_mean,
                "sts22" => chest.entry(name).or_default()[1] = rep.chest_tracking_deg_mean,
                _ => {}
            }
            steps[0] += rep.steps_kept;
            steps[1] += rep.human_steps;
            out.trajectory.validate(&what).unwrap();
        }
        // The robot steps where the dancer does: measured 0.84 (op3) and 0.83 (sts18) of
        // the dancers' 274 steps over the shared clips (0.68 and 0.58 with 0.16 s double
        // supports, 0.25 s swings and the base height smoothed at 0.05 s; 0.26 and 0.24
        // with quasi-static steps); most of the rest are quicker than the leg servos can
        // lift and set down a foot.
        let share = steps[0] as f64 / steps[1].max(1) as f64;
        if share < 0.75 && r.legs_roll() {
            failures.push(format!(
                "{robot}: copies {} of the dancers' {} steps",
                steps[0], steps[1]
            ));
        }
        // Mean tracking error over the clips (measured: op3 23.5°, sts18 19.5°; op3 was
        // 27.6° with its arms hanging at the zero pose and a plain projected IK).
        let mean = tracking.iter().sum::<f64>() / tracking.len() as f64;
        let bound = if robot == "op3" { 25.0 } else { 21.0 };
        // sts22 has sts18's limbs.
        if mean > bound {
            failures.push(format!(
                "{robot}: mean tracking {mean:.1} deg > {bound} over the clips"
            ));
        }
    }
    // The waist turns sts22's chest as the dancer turns theirs, around the dancer's mean
    // posture: never further off than the spineless sts18 (whose error is the dancer's bend
    // itself), and over the clips that bend at least 2° on average, at most 0.65 of it.
    // The waist has yaw and pitch but no roll, so a sideways bend stays (AMP: 13.5° →
    // 12.3°). Measured: 53.9° over 90.9° summed over the ten clips that bend (0.59;
    // cad25, whose spine also rolls, keeps 1.7° per clip on average).
    let (mut bent, mut kept) = (0.0, 0.0);
    for (clip, [bend, left]) in &chest {
        eprintln!("{clip}: chest vs pelvis, sts18 {bend:.1} deg, sts22 {left:.1} deg");
        if !(bend.is_finite() && *left <= bend + 0.5) {
            failures.push(format!(
                "{clip}: sts22's chest {left:.1} deg off the dancer's, sts18's {bend:.1} deg"
            ));
        }
        if *bend >= 2.0 {
            bent += bend;
            kept += left;
        }
    }
    if !(bent > 20.0 && kept <= 0.65 * bent) {
        failures.push(format!(
            "sts22's chest {kept:.1} deg off the dancer's over the bending clips, sts18's {bent:.1} deg"
        ));
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn op3_holds_its_arms_out_sideways_like_the_dancer() {
    // The AMP clip holds both arms out sideways and barely moves them: with the arms
    // pointing sideways at zero (ROBOTIS's convention) the robot follows (15.1° mean,
    // arms and legs), with the old hanging-arm zero its roll limit stopped the arm at 54°
    // (26.0°).
    let clip = shared().join("data/motion/isaacgymenvs/amp_humanoid_dance.npy");
    let view = dancebot_motion::load_segments(&clip).unwrap();
    let r = Robot::load("op3").unwrap();
    // About the arms: with the feet planted, so the legs' step amplitude stays out of the
    // comparison with the reachable target.
    let o = RetargetOptions {
        steps: Some(false),
        ..RetargetOptions::default()
    };
    let out = retarget(&view, &r, &o).unwrap();
    let rep = &out.report;
    assert!(
        rep.tracking_error_deg_mean < 19.0,
        "{}",
        rep.tracking_error_deg_mean
    );
    let reach = &rep.breakdown.stages[0];
    assert_eq!(reach.stage, "reachable");
    assert!(reach.arms_deg_mean < 15.0, "{reach:?}");
    // Slow arms: the servo limits take nothing from them.
    assert_eq!(rep.breakdown.attenuated_by.speed, 0);
    assert!(
        rep.breakdown.vs_reachable_deg_mean < 2.0,
        "{:?}",
        rep.breakdown
    );
}

/// Re-timing (`RetargetOptions::retime`, off by default) on a real clip with a beat grid:
/// the arms' fast moves take time from the slower frames of their beat interval, so they
/// keep more of their amplitude, no frame is shown further from its own time than a beat
/// interval, and every bound still holds.
#[test]
fn retiming_keeps_more_amplitude_within_every_bound() {
    let clip = shared().join("data/motion/animated_drawings/jesse_dance.bvh");
    let view = dancebot_motion::load_segments(&clip).unwrap();
    let beat_s = 0.5;
    let beats: Vec<f64> = (0..200).map(|k| k as f64 * beat_s).collect();
    for robot in ["op3", "sts18"] {
        let r = Robot::load(robot).unwrap();
        let run = |retime| {
            let o = RetargetOptions {
                beats_s: beats.clone(),
                retime,
                ..Default::default()
            };
            retarget(&view, &r, &o).unwrap().report
        };
        let (plain, timed) = (run(false), run(true));
        assert_eq!(plain.retimed.frames, 0, "{robot}: re-timed while off");
        let rt = timed.retimed;
        assert!(rt.intervals > 0 && rt.frames > 0, "{robot}: {rt:?}");
        assert!(rt.shift_ms_max < beat_s * 1e3, "{robot}: {rt:?}");
        let f = &timed.figures;
        assert_eq!(
            (
                f.joint_limit_violations,
                f.speed_violations,
                f.accel_violations
            ),
            (0, 0, 0),
            "{robot}"
        );
        let (a0, a1) = (
            plain.breakdown.upper_amplitude_mean,
            timed.breakdown.upper_amplitude_mean,
        );
        eprintln!("{robot}: upper amplitude {a0:.3} -> {a1:.3} re-timed, {rt:?}");
        assert!(
            a1 > a0,
            "{robot}: amplitude {a0:.3} -> {a1:.3} with re-timing"
        );
    }
}
