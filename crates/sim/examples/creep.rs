//! Stance-foot slip over time of a trajectory in MuJoCo (stabilizer on; OFF=1: off; COMPLY sets the
//! sag feed-forward's gain; SOLE the soles' contact time constant, TIMESTEP the physics step,
//! FRICTION the floor's μ; DUMP=FILE writes every tick's trace as JSON lines): one line every
//! STEP seconds with each foot's stance, its slip since its stance began and the base
//! error, to tell creep (slip growing through a long stance) from one event.
//! `cargo run --release -p dancebot-sim --example creep -- TRAJECTORY.json ROBOT [STEP]`
use dancebot_retarget::{Robot, Trajectory};
use dancebot_sim::{mujoco::load_or_setup, run_mujoco, CheckOptions};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let traj = Trajectory::load_json(std::path::Path::new(&a[1])).unwrap();
    let mut robot = Robot::load(&a[2]).unwrap();
    if let Some(v) = std::env::var("COMPLY").ok().and_then(|v| v.parse().ok()) {
        robot.balance.compliance_gain = v;
    }
    let every: f64 = a.get(3).and_then(|v| v.parse().ok()).unwrap_or(10.0);
    let mj = load_or_setup().unwrap();
    let mut opts = CheckOptions {
        trace: true,
        stabilizer: std::env::var_os("OFF").is_none(),
        ..CheckOptions::default()
    };
    if let Some(v) = std::env::var("TIMESTEP").ok().and_then(|v| v.parse().ok()) {
        opts.mjcf.timestep_s = v;
    }
    if let Some(v) = std::env::var("SOLE").ok().and_then(|v| v.parse().ok()) {
        opts.mjcf.sole_timeconst_s = v;
    }
    if let Some(v) = std::env::var("FRICTION").ok().and_then(|v| v.parse().ok()) {
        opts.mjcf.floor_friction = v;
    }
    let (m, rec) = run_mujoco(&mj, &traj, &robot, &opts).unwrap();
    if let Some(path) = std::env::var_os("DUMP") {
        // Every tick as JSON lines, for plotting slip against the feet's forces.
        let mut out = String::new();
        for row in &rec.trace {
            out += &serde_json::to_string(row).unwrap();
            out.push('\n');
        }
        std::fs::write(path, out).unwrap();
    }
    let mut next = 0.0;
    for row in &rec.trace {
        if row.t_s >= next {
            println!(
                "{:7.1} s  stance {}{}  slip {:5.2} {:5.2} mm (x, y: {:7.4} {:7.4} | {:7.4} {:7.4})  base error {:6.1} {:6.1} mm",
                row.t_s,
                row.stance[0] as u8,
                row.stance[1] as u8,
                row.slip_mm[0],
                row.slip_mm[1],
                row.slip_xy_mm[0][0],
                row.slip_xy_mm[0][1],
                row.slip_xy_mm[1][0],
                row.slip_xy_mm[1][1],
                row.base_error_mm[0],
                row.base_error_mm[1],
            );
            next += every;
        }
    }
    println!(
        "fell {:?}, worst slip {:.2} mm (over at most {:.0} s of a stance), creep {:?} mm/min, friction use {:.3}, {}",
        m.fell_at_s,
        m.foot_slip_mm_max,
        m.thresholds.foot_slip_window_s,
        m.foot_creep_mm_per_min.map(|c| (c * 100.0).round() / 100.0),
        m.friction_use_max.unwrap_or(f64::NAN),
        if m.passed { "PASS".to_string() } else { format!("FAIL: {}", m.failures.join("; ")) }
    );
}
