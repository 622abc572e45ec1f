use dancebot_retarget::{retarget, RetargetOptions, Robot};
use dancebot_sim::mujoco::Mujoco;
use dancebot_sim::{run_mujoco, CheckOptions};
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let clip = std::path::Path::new(&args[1]);
    let robot = Robot::load(&args[2]).unwrap();
    let view = dancebot_motion::load_segments(clip).unwrap();
    let rt = retarget(&view, &robot, &RetargetOptions::default()).unwrap();
    let traj = rt.trajectory;
    eprintln!("report: {}", serde_json::to_string(&rt.report).unwrap());
    let mj = Mujoco::load().unwrap();
    let opts = CheckOptions {
        record_fps: 10.0,
        ..CheckOptions::default()
    };
    let (r, rec) = run_mujoco(&mj, &traj, &robot, &opts).unwrap();
    eprintln!("{:?}", r.failures);
    for (k, (base, _q)) in rec.poses.iter().enumerate() {
        let t = k as f64 / 10.0;
        let i = ((t * traj.fps) as usize).min(traj.frames() - 1);
        let tb = traj.base_position[i];
        let rot = base.rotation.euler_angles();
        println!("t {t:.1} stance {:?} margin {:.1}mm sim base {:.3} {:.3} {:.3} rpy {:.2} {:.2} {:.2} | traj base {:.3} {:.3} {:.3}", traj.stance[i], traj.com_margin_m[i]*1000.0, base.translation.x, base.translation.y, base.translation.z, rot.0, rot.1, rot.2, tb[0], tb[1], tb[2]);
    }
}
