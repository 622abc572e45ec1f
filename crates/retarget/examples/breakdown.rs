//! Where a clip's tracking error and attenuation come from, stage by stage and per joint.
//!
//! `cargo run --release -p dancebot-retarget --example breakdown -- [--beats-bpm B] ROBOT MOTION...`
//! (ROBOT: a shipped name or a profile path; MOTION: any file dancebot-motion reads).
use dancebot_retarget::{retarget, RetargetOptions, Robot};

fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let mut bpm = None;
    if args.first().map(|a| a == "--beats-bpm").unwrap_or(false) {
        bpm = Some(args[1].parse::<f64>().expect("--beats-bpm takes a number"));
        args.drain(..2);
    }
    let Some((robot, clips)) = args.split_first() else {
        eprintln!("usage: breakdown [--beats-bpm B] ROBOT MOTION...");
        std::process::exit(1);
    };
    let r = Robot::load(robot).expect("robot");
    for clip in clips {
        let view = dancebot_motion::load_segments(std::path::Path::new(clip)).expect("motion");
        let dur = (view.frames.len() as f64 - 1.0) / view.fps;
        let beats_s = bpm
            .map(|b| {
                (0..)
                    .map(|k| k as f64 * 60.0 / b)
                    .take_while(|&s| s <= dur)
                    .collect()
            })
            .unwrap_or_default();
        let o = RetargetOptions {
            source: clip.clone(),
            beats_s,
            ..Default::default()
        };
        let out = retarget(&view, &r, &o).expect("retarget");
        let rep = &out.report;
        let b = &rep.breakdown;
        println!(
            "== {} {}: {} frames, tracking {:.1}/{:.1} deg (vs reachable {:.1}/{:.1}), attenuated {} (speed {} accel {} torque {} lower {} negligible {}), upper amplitude {:.2}, torque max {:.2} over {}, net {} frames, coll {} frames, viol {}/{}/{}",
            r.name,
            std::path::Path::new(clip).file_name().unwrap().to_string_lossy(),
            rep.frames,
            rep.tracking_error_deg_mean,
            rep.tracking_error_deg_max,
            b.vs_reachable_deg_mean,
            b.vs_reachable_deg_max,
            rep.attenuated_frames,
            b.attenuated_by.speed,
            b.attenuated_by.accel,
            b.attenuated_by.torque,
            b.attenuated_by.lower_body,
            b.attenuated_by.negligible,
            b.upper_amplitude_mean,
            rep.figures.torque_fraction_max,
            rep.figures.torque_frames,
            rep.safety_net_frames,
            rep.figures.self_collision_frames,
            rep.figures.joint_limit_violations,
            rep.figures.speed_violations,
            rep.figures.accel_violations,
        );
        for s in &b.stages {
            println!(
                "   {:<20} arms {:5.1}/{:5.1}  legs {:5.1}/{:5.1}",
                s.stage, s.arms_deg_mean, s.arms_deg_max, s.legs_deg_mean, s.legs_deg_max
            );
        }
        println!("   lower body limits {:?}", rep.lower_body_limits);
        let mut js: Vec<_> = b.joints.iter().collect();
        js.sort_by(|a, b| {
            let t = |j: &dancebot_retarget::JointBreakdown| {
                j.collision_push_deg + j.amplitude_reduction_deg + j.safety_net_deg + j.arm_push_deg
            };
            t(b).total_cmp(&t(a))
        });
        for j in js.iter().take(8) {
            println!(
                "   {:<14} push {:5.1} reduce {:5.1} net {:5.1} armpush {:5.1} offending {}",
                j.joint,
                j.collision_push_deg,
                j.amplitude_reduction_deg,
                j.safety_net_deg,
                j.arm_push_deg,
                j.offending
            );
        }
    }
}
