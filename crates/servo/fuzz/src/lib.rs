//! The fuzz harnesses: one function per parser, each fed arbitrary bytes. A panic (or an
//! abort) is a crash; everything a function returns is ignored. The `src/bin` targets wrap
//! them in `afl::fuzz!`, and `replay` runs any input file through one of them, for turning
//! a crash into a regression test.

use dancebot_servo::protocol::{dynamixel, dynamixel1, feetech};
use std::path::Path;

/// Every harness by target name.
pub const TARGETS: &[(&str, fn(&[u8]))] = &[
    ("dynamixel_packet", dynamixel_packet),
    ("feetech_frame", feetech_frame),
    ("state_block", state_block),
    ("pickle", pickle),
    ("npy", npy),
    ("bvh", bvh),
    ("robot_profile", robot_profile),
    ("robot_urdf", robot_urdf),
    ("mesh_stl", mesh_stl),
    ("mesh_obj", mesh_obj),
    ("mesh_dae", mesh_dae),
];

/// Garbage on a Dynamixel 2.0 line: the packet finder and unstuffing never panic and the
/// scan always makes progress.
pub fn dynamixel_packet(data: &[u8]) {
    let _ = dynamixel::unstuff(data);
    let mut buf = data.to_vec();
    loop {
        let before = buf.len();
        match dynamixel::find_packet(&buf) {
            dynamixel::Found::Packet { end, .. } => drop(buf.drain(..end)),
            dynamixel::Found::Corrupt { start, .. } => drop(buf.drain(..=start)),
            dynamixel::Found::NeedMore { garbage } => {
                buf.drain(..garbage);
                break;
            }
        }
        assert!(buf.len() < before, "find_packet made no progress");
    }
}

/// Garbage on a Feetech or Dynamixel 1.0 line (the same framing): the frame finder and
/// decoders, the 1.0 status and bulk-read parameters, never panic and the scan progresses.
pub fn feetech_frame(data: &[u8]) {
    let _ = feetech::decode_frame(data);
    let _ = dynamixel1::decode_status(data);
    let _ = dynamixel1::decode_bulk_read(data);
    let mut buf = data.to_vec();
    loop {
        let before = buf.len();
        match feetech::find_frame(&buf) {
            feetech::Found::Frame { end, .. } => drop(buf.drain(..end)),
            feetech::Found::Corrupt { start, .. } => drop(buf.drain(..=start)),
            feetech::Found::NeedMore { garbage } => {
                buf.drain(..garbage);
                break;
            }
        }
        assert!(buf.len() < before, "find_frame made no progress");
    }
}

/// Any bytes as a status packet's state block, for every servo model.
pub fn state_block(data: &[u8]) {
    let status = data.first().copied().unwrap_or(0);
    for t in dancebot_servo::table::all() {
        if let Some(s) = t.decode_state(1, data, status) {
            let _ = t.faults(s.fault_bits);
        }
    }
}

/// The motion loader on bytes in memory, as `dancebot` reads a file of that extension: a
/// scratch file per input cost a create, write and read each time (a third of the time).
fn motion(ext: &str, data: &[u8]) {
    let _ = dancebot_motion::load_bytes(Path::new(&format!("input.{ext}")), data);
}

/// Python pickles (SMPL-X / GCDance motion files): the unpickler, through the motion loader.
pub fn pickle(data: &[u8]) {
    motion("pkl", data);
}

/// NumPy .npy files (FineDance motions, object arrays): through the motion loader.
pub fn npy(data: &[u8]) {
    motion("npy", data);
}

/// BVH text: the parser, then what the loader does with a parsed file.
pub fn bvh(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    if let Ok(b) = dancebot_motion::bvh::Bvh::parse(&text) {
        for t in 0..b.frames().min(4) {
            let _ = b.frame(t);
        }
        let _ = b.fps();
        let _ = b.rig_clip(dancebot_motion::bvh::NonRootTranslation::Auto);
    }
}

const OP3_PROFILE: &str = include_str!("../../../../robots/op3.toml");
const OP3_URDF: &str = include_str!("../../../../urdf/op3.urdf");

/// A robot profile (TOML) with the shipped OP3 URDF.
pub fn robot_profile(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    let _ = dancebot_retarget::Robot::from_texts(&text, OP3_URDF);
}

/// A URDF with the shipped OP3 profile.
pub fn robot_urdf(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    let _ = dancebot_retarget::Robot::from_texts(OP3_PROFILE, &text);
}

/// A mesh file of a CAD-exported URDF, read and then fitted (the primitive for its
/// capsules, the hull points MuJoCo gets) as loading a robot does.
fn mesh(data: &[u8], format: dancebot_retarget::mesh::Format) {
    if let Ok(m) = dancebot_retarget::mesh::parse(data, format) {
        let _ = dancebot_retarget::mesh::fit::fit(&m.vertices);
        let _ = dancebot_retarget::mesh::fit::hull_points(&m.vertices, 64);
    }
}

/// STL, binary or ASCII.
pub fn mesh_stl(data: &[u8]) {
    mesh(data, dancebot_retarget::mesh::Format::Stl)
}

/// Wavefront OBJ.
pub fn mesh_obj(data: &[u8]) {
    mesh(data, dancebot_retarget::mesh::Format::Obj)
}

/// COLLADA .dae.
pub fn mesh_dae(data: &[u8]) {
    mesh(data, dancebot_retarget::mesh::Format::Dae)
}
