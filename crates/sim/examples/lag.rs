//! Each joint's lag behind the plan in MuJoCo over one or more trajectories (the identified
//! servo model, stabilizer on; see `dancebot_sim::measure_lag`). With the robot's own
//! command lead (the default) this is what is left of the lag; LEAD=0 (ms) measures the
//! servos' lag itself, which the profile's `command_lead_ms` is.
//! `cargo run --release -p dancebot-sim --example lag -- ROBOT TRAJECTORY.json...`
use dancebot_retarget::{Robot, Trajectory};
use dancebot_sim::{measure_lag, mujoco::load_or_setup, CheckOptions};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let robot = Robot::load(&a[1]).unwrap();
    let mj = load_or_setup().unwrap();
    let opts = CheckOptions {
        command_lead_s: std::env::var("LEAD")
            .ok()
            .and_then(|v| v.parse::<f64>().ok())
            .map(|ms| ms / 1e3),
        ..CheckOptions::default()
    };
    let mut per_joint: Vec<Vec<f64>> = vec![Vec::new(); robot.joints.len()];
    let (mut upper, mut legs) = (Vec::new(), Vec::new());
    for path in &a[2..] {
        let traj = Trajectory::load_json(std::path::Path::new(path)).unwrap();
        let lag = measure_lag(&mj, &traj, &robot, &opts).unwrap();
        for (j, (_, d)) in lag.joints.iter().enumerate() {
            per_joint[j].extend(d);
        }
        upper.extend(lag.upper_body_ms);
        legs.extend(lag.legs_ms);
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
    };
    for (spec, v) in robot.joints.iter().zip(per_joint.iter_mut()) {
        println!(
            "{:24} lag {:6.1} ms (median of {})",
            spec.name,
            median(v),
            v.len()
        );
    }
    println!(
        "arms and head {:.1} ms, legs {:.1} ms (medians over {} trajectories)",
        median(&mut upper),
        median(&mut legs),
        a.len() - 2
    );
}
