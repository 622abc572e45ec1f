use crate::common::lean;
use dancebot_retarget::Robot;
use dancebot_sim::{trajectory_poses, write_side_by_side_gif, write_stick_gif, write_timeline};
use std::path::Path;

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

#[test]
fn side_by_side_animation_shows_the_human_beside_the_robot() {
    let robot = Robot::load("op3").unwrap();
    let traj = lean(&robot, 0.2, 1.0, 1.5);
    let clip = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/motion/animated_drawings/jesse_dance.bvh");
    let human = dancebot_motion::load_segments(&clip).unwrap();
    let dir = std::env::temp_dir().join(format!("dancebot-sim-side-{}", std::process::id()));
    let gif = dir.join("side.gif");
    write_side_by_side_gif(&gif, &robot, &trajectory_poses(&traj), traj.fps, &human).unwrap();
    let g = std::fs::read(&gif).unwrap();
    assert_eq!(&g[..3], b"GIF");
    // Two 480-pixel panels side by side (logical screen width, little-endian).
    assert_eq!(u16::from_le_bytes([g[6], g[7]]), 960);
    assert_eq!(u16::from_le_bytes([g[8], g[9]]), 480);
    assert!(g.iter().filter(|&&b| b == 0x2C).count() > 5);
    // A motion without frames is an error naming the file, not a panic.
    let empty = dancebot_motion::SegmentView {
        fps: 30.0,
        frames: vec![],
    };
    let e = write_side_by_side_gif(&gif, &robot, &trajectory_poses(&traj), traj.fps, &empty)
        .unwrap_err()
        .to_string();
    assert!(e.contains("side.gif") && e.contains("no frames"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}
