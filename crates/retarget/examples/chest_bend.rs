//! How each clip's chest turns relative to its pelvis, from the segment rotations, and how
//! well those rotations agree with the bones they stand for: the sources' rigs carry their
//! own rest twists (see `human::spine_bias`).
//!
//! `cargo run --release -p dancebot-retarget --example chest_bend -- CLIP...`
use dancebot_motion::Segment;
use nalgebra::Vector3;

fn main() {
    for path in std::env::args().skip(1) {
        let view = dancebot_motion::load_segments(std::path::Path::new(&path))
            .unwrap_or_else(|e| panic!("{e}"));
        let n = view.frames.len();
        let mut mean_axis = Vector3::zeros();
        for (i, frame) in view.frames.iter().enumerate() {
            let turn =
                frame.get(Segment::Pelvis).rotation.inverse() * frame.get(Segment::Chest).rotation;
            mean_axis += turn.scaled_axis();
            if i % (n / 4).max(1) != 0 {
                continue;
            }
            let (roll, pitch, yaw) = turn.euler_angles();
            println!(
                "{path} frame {i}: chest in pelvis roll {:.1} pitch {:.1} yaw {:.1} deg",
                roll.to_degrees(),
                pitch.to_degrees(),
                yaw.to_degrees()
            );
            for seg in [Segment::Pelvis, Segment::Chest] {
                let pose = frame.get(seg);
                let bone = (pose.end - pose.start).normalize();
                println!(
                    "  {seg:?}: bone {:.1} deg off its rotation's z",
                    bone.angle(&(pose.rotation * Vector3::z())).to_degrees()
                );
            }
        }
        let mean = mean_axis / n.max(1) as f64;
        println!(
            "{path}: mean turn (scaled axis, deg) {:.1} {:.1} {:.1}",
            mean.x.to_degrees(),
            mean.y.to_degrees(),
            mean.z.to_degrees()
        );
    }
}
