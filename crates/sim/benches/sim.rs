//! Check speed on a 30-s dance (closed loop with the balance stabilizer and open loop) (the first 30 s of the Odissi clip, retargeted) on each
//! robot: the MuJoCo check as a multiple of real time, the built-in check in frames/s.
//! Criterion's throughput line reads "elem/s" = frames/s (MuJoCo: × real time = that
//! divided by the trajectory's fps). MuJoCo parts skip with a message when it is missing.
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use dancebot_retarget::{retarget, RetargetOptions, Robot, Trajectory};
use dancebot_sim::mujoco::Mujoco;
use dancebot_sim::{check_builtin, check_mujoco, CheckOptions, Thresholds};
use std::path::Path;

fn dance(robot: &Robot) -> Trajectory {
    let clip = Path::new(env!("CARGO_MANIFEST_DIR")).join(
        "../../../shared/data/motion/animated_drawings_history/cmu_new2_Indian_Dance_Odissi005.bvh",
    );
    let view = dancebot_motion::load_segments(&clip).expect("clip loads");
    let mut t = retarget(&view, robot, &RetargetOptions::default())
        .expect("retargets")
        .trajectory;
    let n = ((30.0 * t.fps) as usize).min(t.frames());
    t.angles.truncate(n);
    t.base_position.truncate(n);
    t.base_orientation.truncate(n);
    t.stance.truncate(n);
    t.com_margin_m.truncate(n);
    t.beats.retain(|&b| b < n);
    t
}

fn bench(c: &mut Criterion) {
    let mj = Mujoco::load()
        .map_err(|e| eprintln!("MuJoCo benches skipped: {e}"))
        .ok();
    for name in ["op3", "sts18"] {
        let robot = Robot::load(name).unwrap();
        let traj = dance(&robot);
        let mut g = c.benchmark_group(format!("check_{name}_30s"));
        g.sample_size(10);
        g.throughput(Throughput::Elements(traj.frames() as u64));
        g.bench_function("builtin", |b| {
            b.iter(|| check_builtin(&traj, &robot, &Thresholds::default()).unwrap())
        });
        if let Some(mj) = &mj {
            let opts = CheckOptions {
                stop_on_fall: false,
                ..CheckOptions::default()
            };
            let r = check_mujoco(mj, &traj, &robot, &opts).unwrap();
            eprintln!(
                "{name}: {:.1} s dance, MuJoCo {} passed={} realtime_factor {:.1}x (one run, incl. compile + 1 s settle)",
                traj.duration_s(),
                r.mujoco_version.as_deref().unwrap_or("?"),
                r.passed,
                r.realtime_factor
            );
            // Closed loop (the stabilizer at 125 Hz, as the check runs) and the open-loop
            // replay, for what the loop costs.
            g.bench_function("mujoco", |b| {
                b.iter(|| check_mujoco(mj, &traj, &robot, &opts).unwrap())
            });
            let open = CheckOptions {
                stabilizer: false,
                ..opts.clone()
            };
            g.bench_function("mujoco_open_loop", |b| {
                b.iter(|| check_mujoco(mj, &traj, &robot, &open).unwrap())
            });
        }
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
