//! Retargets one clip and writes the side-by-side preview (human left, robot right).
//! `cargo run --release -p dancebot-sim --example side -- CLIP ROBOT OUT.gif`
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let view = dancebot_motion::load_segments(std::path::Path::new(&a[1])).unwrap();
    let robot = dancebot_retarget::Robot::load(&a[2]).unwrap();
    let r = dancebot_retarget::retarget(&view, &robot, &Default::default()).unwrap();
    let poses = dancebot_sim::trajectory_poses(&r.trajectory);
    dancebot_sim::write_side_by_side_gif(
        std::path::Path::new(&a[3]),
        &robot,
        &poses,
        r.trajectory.fps,
        &view,
    )
    .unwrap();
}
