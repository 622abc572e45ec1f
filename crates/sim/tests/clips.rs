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
/// `human_foot_lifts`); then dynamic steps (the ZMP crossing foot to foot in a short double
/// support), the knee-limited lift, self-collision of pairs close by design, slip counted
/// from touch-down and the stabilizer's single-support share moved every number; then quick
/// steps stretched to the shortest swing and step length capped by the servos' acceleration;
/// then the MuJoCo report names the servos that saturate, in `worst_joints`; then a tap of
/// the same foot needs only a 0.1 s touch).
const FINGERPRINTS: &[(&str, &str, [u64; 4])] = &[
    (
        "jesse_dance.bvh",
        "op3",
        [
            0x709a84898b8061d6,
            0x266eeb6678955254,
            0xc6e5a8a458b7d296,
            0xf5b54a5227a5a811,
        ],
    ),
    (
        "jesse_dance.bvh",
        "sts18",
        [
            0x9e06930263773c2e,
            0x7481c955158389d3,
            0x42110e4f3fc54019,
            0x5951bef46b730745,
        ],
    ),
    (
        "cmu_1006_dance.bvh",
        "op3",
        [
            0x031213a5c522fe59,
            0x912090f3f0f29ec4,
            0x2a7c6e71a3a31f2f,
            0x0cb4f288bd8025d0,
        ],
    ),
    (
        "cmu_1006_dance.bvh",
        "sts18",
        [
            0xa7c59ba95f73e31a,
            0xb231e3d6f73c7d3e,
            0x860f3d3b76c51512,
            0x745d53bdfdcb24d2,
        ],
    ),
    (
        "cmu_1006_dance_ballet.bvh",
        "op3",
        [
            0xdcc351cd3cfc414c,
            0xe1010f21596fb892,
            0x9e4ac99805108bf7,
            0xa44bf86ef4d4727b,
        ],
    ),
    (
        "cmu_1006_dance_ballet.bvh",
        "sts18",
        [
            0x3440877e94a5bb38,
            0x7784144bc03a0a51,
            0xae667c865e75df15,
            0x9300cb12a86737de,
        ],
    ),
    (
        "cmu_new2_Indian_Dance_Odissi005.bvh",
        "op3",
        [
            0xabbf4c6388d2a60f,
            0xc05ab6412118d6b4,
            0x2f035902dcd6d8e5,
            0x923cbcbe13b1d4e5,
        ],
    ),
    (
        "cmu_new2_Indian_Dance_Odissi005.bvh",
        "sts18",
        [
            0x723457a3b4e8c647,
            0x7e989441841a9dc5,
            0xb1d64a265f523fdb,
            0xb7de440bd031e484,
        ],
    ),
    (
        "cmu_new2_dance.bvh",
        "op3",
        [
            0x6ded4b38a8d89a8c,
            0x9b7df18c3f9210d4,
            0x9a3f72e68de871d5,
            0xe57c29522b7d651b,
        ],
    ),
    (
        "cmu_new2_dance.bvh",
        "sts18",
        [
            0xbd187c14cc01d709,
            0x84245ff301c5c5e1,
            0x965fdce10d3c40ab,
            0x4c46d7ab3b06ebc6,
        ],
    ),
    (
        "amp_humanoid_dance.npy",
        "op3",
        [
            0xb169c22a5108f8e6,
            0x19b0eb99368cc8f5,
            0xad67def911e7344c,
            0x308fde721a3aaf6f,
        ],
    ),
    (
        "amp_humanoid_dance.npy",
        "sts18",
        [
            0x9396901fc69bac05,
            0x6f48f1afda027c21,
            0xd0d34bcce17f5d9c,
            0xffbedcfe6705cf43,
        ],
    ),
    (
        "Tristan.bvh",
        "op3",
        [
            0x1f61b436f30942b0,
            0xf793378c01e7ab0d,
            0x092fe909764a58b4,
            0xe8d7a0b8689e0a8a,
        ],
    ),
    (
        "Tristan.bvh",
        "sts18",
        [
            0x0f21201f17d6872b,
            0x572178182a9b6bdf,
            0xe8a5cffdfdc0817f,
            0xe86812511b350a1b,
        ],
    ),
    (
        "A_test.bvh",
        "op3",
        [
            0xfda1effb6b370096,
            0xc7cf11471f93102f,
            0xb3dc33dbc098c8dd,
            0xeb3942e6a7ad5cfe,
        ],
    ),
    (
        "A_test.bvh",
        "sts18",
        [
            0xda9d1593d006ce6a,
            0x123d93e53bb05881,
            0xcff1fb15f853c336,
            0xc1f340852b134383,
        ],
    ),
    (
        "hiplet_99.bvh",
        "op3",
        [
            0x4ad6043f47333a93,
            0xb8f904ec47dbd76e,
            0x591618a9fa005b8d,
            0xf4c6903ab046d722,
        ],
    ),
    (
        "hiplet_99.bvh",
        "sts18",
        [
            0x9b62346637fad2d4,
            0x4f5477911cced8e7,
            0xa8478c748a3c0712,
            0x238339df657e2361,
        ],
    ),
    (
        "S02-Trial-Walk-1.bvh",
        "op3",
        [
            0xe8b6e6407946e5bb,
            0xa962b9a204878c0c,
            0x7fb97f9767276db8,
            0x8f8faf4a59e096f5,
        ],
    ),
    (
        "S02-Trial-Walk-1.bvh",
        "sts18",
        [
            0xa2477a0e250c6071,
            0xbee55e62bd1fafd4,
            0x98e17682ad4533cf,
            0x14c67f328a85eeaa,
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
