//! Every real clip in ../shared/data/motion, retargeted to both robots: both checks pass,
//! and every trajectory and report is bit-identical to its recorded fingerprint.
use crate::common::mujoco;
use dancebot_retarget::{retarget, RetargetOptions, RetargetReport, Robot, Trajectory};
use dancebot_sim::{check_builtin, check_mujoco, fingerprint, CheckOptions, Report, Thresholds};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

fn clips() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/motion");
    let mut out = Vec::new();
    for dir in std::fs::read_dir(&root).unwrap_or_else(|e| panic!("{}: {e}", root.display())) {
        for f in std::fs::read_dir(dir.unwrap().path()).unwrap() {
            let p = f.unwrap().path();
            if matches!(p.extension().and_then(|e| e.to_str()), Some("bvh" | "npy")) {
                out.push(p);
            }
        }
    }
    out.sort();
    assert!(out.len() >= 6, "expected the 6 shared clips, found {out:?}");
    out
}

/// One clip on one robot: the retargeted trajectory, its report and both checks.
struct Run {
    clip: String,
    robot: &'static str,
    trajectory: Trajectory,
    retarget: RetargetReport,
    builtin: Report,
    mujoco: Report,
}

/// Every clip on both robots, computed once for the tests below.
fn runs() -> &'static [Run] {
    static RUNS: OnceLock<Vec<Run>> = OnceLock::new();
    RUNS.get_or_init(|| {
        let mj = mujoco();
        let mut out = Vec::new();
        for clip in clips() {
            let view = dancebot_motion::load_segments(&clip).unwrap_or_else(|e| panic!("{e}"));
            let name = clip.file_name().unwrap().to_string_lossy().to_string();
            for robot_name in ["op3", "sts18"] {
                let robot = Robot::load(robot_name).unwrap();
                // The source label is the file name, so fingerprints do not depend on where
                // the checkout lives.
                let o = RetargetOptions {
                    source: name.clone(),
                    ..RetargetOptions::default()
                };
                let r = retarget(&view, &robot, &o).unwrap();
                let builtin = check_builtin(&r.trajectory, &robot, &Thresholds::default()).unwrap();
                let mujoco =
                    check_mujoco(&mj, &r.trajectory, &robot, &CheckOptions::default()).unwrap();
                out.push(Run {
                    clip: name.clone(),
                    robot: robot_name,
                    trajectory: r.trajectory,
                    retarget: r.report,
                    builtin,
                    mujoco,
                });
            }
        }
        out
    })
}

// The retargeter's acceptance bar in physics: no fall, stance slip <= 5 mm, no self-contact
// (the MuJoCo report fails on any), on every shared clip and both robots.
// `cargo test --release -p dancebot-sim --test main clips -- --nocapture` prints one line
// per run.
#[test]
fn every_real_clip_on_both_robots_passes_both_checks() {
    let mut failures = Vec::new();
    for run in runs() {
        let (clip_name, name, b, r) = (&run.clip, run.robot, &run.builtin, &run.mujoco);
        eprintln!(
            "{clip_name} on {name}: builtin {} {:?}",
            b.passed, b.failures
        );
        if !b.passed {
            failures.push(format!("{clip_name} on {name}: builtin: {:?}", b.failures));
        }
        eprintln!(
            "{clip_name} on {name}: mujoco {} fell {:?} slip {:.2} mm tilt {:.1} track {:.2}/{:.2} sat {:.3} self {} rt {:.0}x {:?}",
            r.passed,
            r.fell,
            r.foot_slip_mm_max,
            r.max_tilt_deg.unwrap(),
            r.tracking_error_deg_mean.unwrap(),
            r.tracking_error_deg_max.unwrap(),
            r.torque_saturation_fraction.unwrap(),
            r.self_collision_contacts,
            r.realtime_factor,
            r.failures
        );
        if !r.passed
            || r.fell != Some(false)
            || r.foot_slip_mm_max > 5.0
            || r.self_collision_contacts > 0
        {
            failures.push(format!("{clip_name} on {name}: mujoco: {:?}", r.failures));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

/// Fingerprints ([`dancebot_sim::fingerprint`]) of the trajectory, the retarget report, the
/// built-in check and the MuJoCo check, per clip and robot, recorded before the restructuring
/// of issue #15 (old report names mapped to the new ones: the same numbers under one name
/// and unit each). A change meant to move no number must leave them all as they are; a
/// change that moves numbers on purpose updates this table from the test's failure message
/// and says why in its commit. Changed since: jesse_dance and A_test (Perfume) on op3, where
/// the head is now kept clear of the torso (A_test had 82 frames with the head in the body);
/// then every run for issue 16: both robots now step (they have an IMU), the COM comes from
/// preview control, and the MuJoCo check runs the stabilizer at 125 Hz (whose tilt then
/// ignores the IMU's heading: the MuJoCo column moved again; the retarget report then gained
/// `human_foot_lifts`).
const FINGERPRINTS: &[(&str, &str, [u64; 4])] = &[
    (
        "jesse_dance.bvh",
        "op3",
        [
            0x74b47e634c9d189f,
            0x5f1a553f7347f3b2,
            0xacce4be6f3fc7e55,
            0x9792d9a1beb99e1f,
        ],
    ),
    (
        "jesse_dance.bvh",
        "sts18",
        [
            0xb9732b06170bb060,
            0x2a0909539e923bb8,
            0xb2ceaa5733bf1758,
            0x03b3bfeeea004e83,
        ],
    ),
    (
        "cmu_1006_dance.bvh",
        "op3",
        [
            0xc7c688c42069503a,
            0x3a8ee04b0fca14f3,
            0x08b489b39d40cbbb,
            0x3c02941ce411ec4e,
        ],
    ),
    (
        "cmu_1006_dance.bvh",
        "sts18",
        [
            0x80533578a80efe9e,
            0xe3e5c88dd100f90d,
            0xbd6809d44dbcd065,
            0x8d9e02fc8c03122c,
        ],
    ),
    (
        "cmu_1006_dance_ballet.bvh",
        "op3",
        [
            0x5a79e9e472931198,
            0x46ec815e9f087fbd,
            0x7bf445897d5e62b2,
            0x2ddbcac0a9fe00e1,
        ],
    ),
    (
        "cmu_1006_dance_ballet.bvh",
        "sts18",
        [
            0x6eb47637142bb9db,
            0x0519378b3cd1409a,
            0x86f1c87d2ae475da,
            0xdb2fecd50a4f204d,
        ],
    ),
    (
        "cmu_new2_Indian_Dance_Odissi005.bvh",
        "op3",
        [
            0x5516ee013b05ec81,
            0x2dc0ce8996c123c9,
            0x5f00987fdbd21d23,
            0xce9ab7b8c5934f5e,
        ],
    ),
    (
        "cmu_new2_Indian_Dance_Odissi005.bvh",
        "sts18",
        [
            0x6adff69b5299a0bd,
            0xe2a4a9aacf6b9292,
            0x7a4db024ead376d1,
            0xe06313208ea69d91,
        ],
    ),
    (
        "cmu_new2_dance.bvh",
        "op3",
        [
            0x3c2db451d4042c02,
            0xd409452c892c037f,
            0x22e8ac9b21fbf68f,
            0x5fe900c97d5ca0ff,
        ],
    ),
    (
        "cmu_new2_dance.bvh",
        "sts18",
        [
            0xc7206713398c8949,
            0xf3e5724cb3ee9547,
            0x4d4ee28b3b31dec0,
            0x6d7fa0604a5126b9,
        ],
    ),
    (
        "amp_humanoid_dance.npy",
        "op3",
        [
            0x1ea8b481ac59bf2a,
            0x286e031d90e8a586,
            0xdb1599ac236f4f92,
            0x4dfd41ed3c463426,
        ],
    ),
    (
        "amp_humanoid_dance.npy",
        "sts18",
        [
            0xad35476dddbc34c7,
            0x58c575456072df3a,
            0x2db621b7e540d06a,
            0xf1f6d67b71c3ba87,
        ],
    ),
    (
        "Tristan.bvh",
        "op3",
        [
            0x9cf0db2cb7329b45,
            0x65e3d93fa5369874,
            0x0f39dd5c967faf42,
            0x91179068debdf112,
        ],
    ),
    (
        "Tristan.bvh",
        "sts18",
        [
            0xde948d061d3758b3,
            0x01d5a8e6e5aaf737,
            0x91a25728229b9d82,
            0x1b102c645b64e8f5,
        ],
    ),
    (
        "A_test.bvh",
        "op3",
        [
            0x56b4304c051cb933,
            0xf914d3c9cfd09be1,
            0x7c5fa448f11b7fcc,
            0xd7756909506d4f2e,
        ],
    ),
    (
        "A_test.bvh",
        "sts18",
        [
            0xd9cc5d8c99d096e3,
            0x57a6e974138028d4,
            0x1e418fe9975020d7,
            0xe54ca6da6531b216,
        ],
    ),
    (
        "hiplet_99.bvh",
        "op3",
        [
            0xb61672c4ef916428,
            0x00d3ca0307e4e2c5,
            0xa60f195f40d66fa0,
            0xd1a4757608171a80,
        ],
    ),
    (
        "hiplet_99.bvh",
        "sts18",
        [
            0x7a07a13551935bb3,
            0xb015c23dfccc229c,
            0x4192ce54e35d2100,
            0xaf440a5d7c0a6d15,
        ],
    ),
    (
        "S02-Trial-Walk-1.bvh",
        "op3",
        [
            0x9804dd4b5ee6806f,
            0x6e59730eb2618cfa,
            0x2b73e95d39dc7056,
            0xd5fb2c6d25a7ab9f,
        ],
    ),
    (
        "S02-Trial-Walk-1.bvh",
        "sts18",
        [
            0x84c6ab9677158e0f,
            0x114c21c7541e3e72,
            0xf98cf8944203dbc7,
            0x7a48899ab26ba667,
        ],
    ),
];

#[test]
fn every_trajectory_and_report_is_bit_identical_to_its_fingerprint() {
    let mut table = String::new();
    let mut differ = Vec::new();
    for run in runs() {
        let now = [
            fingerprint(&run.trajectory),
            fingerprint(&run.retarget),
            fingerprint(&run.builtin),
            fingerprint(&run.mujoco),
        ];
        table.push_str(&format!(
            "    (\"{}\", \"{}\", [{:#018x}, {:#018x}, {:#018x}, {:#018x}]),\n",
            run.clip, run.robot, now[0], now[1], now[2], now[3]
        ));
        let want = FINGERPRINTS
            .iter()
            .find(|(c, r, _)| *c == run.clip && *r == run.robot)
            .map(|f| f.2);
        if want != Some(now) {
            let what = [
                "trajectory",
                "retarget report",
                "builtin check",
                "mujoco check",
            ];
            let changed: Vec<&str> = match want {
                Some(w) => (0..4)
                    .filter(|&k| w[k] != now[k])
                    .map(|k| what[k])
                    .collect(),
                None => vec!["no recorded fingerprint"],
            };
            differ.push(format!(
                "{} on {}: {}",
                run.clip,
                run.robot,
                changed.join(", ")
            ));
        }
    }
    assert!(
        differ.is_empty() && FINGERPRINTS.len() == runs().len(),
        "not bit-identical: {differ:#?}\n({} recorded, {} runs)\nnow:\n{table}",
        FINGERPRINTS.len(),
        runs().len()
    );
}
