use dancebot_retarget::{Provenance, Robot, Trajectory};
use dancebot_servo::bus::{self, BusOptions, ServoBus};
use dancebot_servo::emulator::{Emulator, FaultSpec};
use dancebot_servo::{player, Clock, VirtualClock};
use std::sync::Arc;
use std::time::Duration;

pub fn robot(name: &str) -> Robot {
    Robot::load(name).unwrap()
}

pub fn emulator(robot: &Robot, faults: &[&str], clock: Arc<dyn Clock>) -> Emulator {
    let faults: Vec<FaultSpec> = faults.iter().map(|f| f.parse().unwrap()).collect();
    Emulator::for_robot(robot, faults, None, clock).unwrap()
}

pub fn open(robot: &Robot, emu: &Emulator) -> Box<dyn ServoBus> {
    let mut opts = BusOptions::new(robot.baud);
    opts.response_timeout = Duration::from_millis(60);
    bus::open(
        player::protocol_of(robot.bus),
        std::path::Path::new(emu.path()),
        opts,
    )
    .unwrap()
}

pub fn virtual_clock() -> Arc<VirtualClock> {
    Arc::new(VirtualClock::new())
}

/// A smooth 30 fps dance inside every joint's limits and well under its speed limit:
/// each joint swings around the middle of its range with its own phase.
pub fn dance(robot: &Robot, seconds: f64) -> Trajectory {
    let fps = 30.0;
    let n = (seconds * fps) as usize;
    let angles = (0..n)
        .map(|k| {
            let t = k as f64 / fps;
            robot
                .joints
                .iter()
                .enumerate()
                .map(|(j, s)| {
                    let (lo, hi) = s.limits_rad;
                    let mid = 0.5 * (lo + hi);
                    let amp = 0.3 * (hi - lo).min(1.5);
                    mid + amp
                        * (2.0 * std::f64::consts::PI * (0.4 + 0.05 * j as f64) * t + j as f64)
                            .sin()
                })
                .collect()
        })
        .collect();
    Trajectory {
        joint_names: robot.joint_names(),
        fps,
        angles,
        base_position: vec![[0.0, 0.0, 0.3]; n],
        base_orientation: vec![[1.0, 0.0, 0.0, 0.0]; n],
        stance: vec![[true, true]; n],
        com_margin_m: vec![0.01; n],
        beats: vec![],
        provenance: Provenance {
            source: "test".into(),
            robot: robot.name.clone(),
            generator: "servo tests".into(),
            notes: vec![],
        },
    }
}
