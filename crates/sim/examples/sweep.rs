//! Every shared clip on both robots through the retargeter and both checks, one line each:
//! the figures issue 7's clip test gates on, plus the retargeter's tracking error.
//! `cargo run --release -p dancebot-sim --example sweep [-- FILTER]`
use dancebot_retarget::{retarget, RetargetOptions, Robot};
use dancebot_sim::{check_builtin, check_mujoco, mujoco::Mujoco, CheckOptions, Thresholds};

fn main() {
    let filter = std::env::args().nth(1).unwrap_or_default();
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/motion");
    let mut clips = Vec::new();
    for d in std::fs::read_dir(&root).unwrap() {
        for f in std::fs::read_dir(d.unwrap().path()).unwrap() {
            let p = f.unwrap().path();
            if matches!(p.extension().and_then(|e| e.to_str()), Some("bvh" | "npy")) {
                clips.push(p);
            }
        }
    }
    clips.sort();
    let mj = Mujoco::load().unwrap();
    let env = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<f64>().ok());
    for clip in clips {
        let name = clip.file_name().unwrap().to_string_lossy().to_string();
        if !name.contains(&filter) {
            continue;
        }
        let view = dancebot_motion::load_segments(&clip).unwrap();
        for r in ["op3", "sts18"] {
            let robot = Robot::load(r).unwrap();
            let mut o = RetargetOptions::default();
            if let Some(v) = env("ZMP") {
                o.zmp_margin_m = v;
            }
            if let Some(v) = env("SHIFT") {
                o.weight_shift_s = v;
            }
            if let Some(v) = env("COM") {
                o.com_margin_m = v;
            }
            if let Some(v) = env("DWELL") {
                o.dwell_s = v;
            }
            if let Some(v) = env("SWAYM") {
                o.sway_margin_m = v;
            }
            if let Some(v) = env("SWAYS") {
                o.sway_smoothing_s = v;
            }
            if let Some(v) = env("MINSWING") {
                o.min_swing_s = v;
            }
            if let Some(v) = env("STEPS") {
                o.steps = Some(v > 0.0);
            }
            if let Some(v) = env("GAIN") {
                o.sway_gain = v;
            }
            let out = retarget(&view, &robot, &o).unwrap();
            let rep = &out.report;
            let b = check_builtin(&out.trajectory, &robot, &Thresholds::default()).unwrap();
            let m = check_mujoco(&mj, &out.trajectory, &robot, &CheckOptions::default()).unwrap();
            println!(
                "{name:36} {r:5} | retarget track {:5.1}/{:5.1} att {:4}/{:4} steps {:2}/{:2} zmp {:5.1} mm selfF {:2} | builtin {} | mujoco {} fell {:5} slip {:5.1} self {} tilt {:4.1} track {:.2}/{:.2}",
                rep.tracking_error_deg_mean, rep.tracking_error_deg_max, rep.attenuated_frames, rep.frames,
                rep.steps_kept, rep.steps_detected, rep.figures.zmp_margin_mm_min, rep.figures.self_collision_frames,
                if b.passed { "ok  " } else { "FAIL" },
                if m.passed { "ok  " } else { "FAIL" },
                m.fell_at_s.map(|t| format!("{t:.2}")).unwrap_or("-".into()),
                m.foot_slip_mm_max, m.self_collision_contacts, m.max_tilt_deg.unwrap(),
                m.tracking_error_deg_mean.unwrap(), m.tracking_error_deg_max.unwrap(),
            );
        }
    }
}
