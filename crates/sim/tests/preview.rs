use crate::common::lean;
use dancebot_retarget::Robot;
use dancebot_sim::{trajectory_poses, write_stick_gif, write_timeline};

#[test]
fn timeline_and_stick_animation_are_written() {
    let robot = Robot::load("op3").unwrap();
    let traj = lean(&robot, 0.3, 1.0, 1.5);
    let dir = std::env::temp_dir().join(format!("dancebot-sim-preview-{}", std::process::id()));
    let files = write_timeline(&dir, &traj, &robot).unwrap();
    let png = std::fs::read(&files[0]).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let svg = std::fs::read_to_string(&files[1]).unwrap();
    assert!(
        svg.contains("<svg") && svg.contains("l_knee"),
        "the legend names the joints"
    );
    let gif = dir.join("stick.gif");
    write_stick_gif(&gif, &robot, &trajectory_poses(&traj), traj.fps).unwrap();
    let g = std::fs::read(&gif).unwrap();
    assert_eq!(&g[..3], b"GIF");
    // More than one frame: the GIF has several image descriptors.
    assert!(g.iter().filter(|&&b| b == 0x2C).count() > 5);
    std::fs::remove_dir_all(&dir).unwrap();
}
