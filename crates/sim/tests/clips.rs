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
/// then the MuJoCo report names the servos that saturate, in `worst_joints`).
const FINGERPRINTS: &[(&str, &str, [u64; 4])] = &[
    (
        "jesse_dance.bvh",
        "op3",
        [
            0x709a84898b8061d6,
            0x58f6333344739a28,
            0xc6e5a8a458b7d296,
            0xf5b54a5227a5a811,
        ],
    ),
    (
        "jesse_dance.bvh",
        "sts18",
        [
            0x9e06930263773c2e,
            0xa8bdb35fb13766d0,
            0x42110e4f3fc54019,
            0x5951bef46b730745,
        ],
    ),
    (
        "cmu_1006_dance.bvh",
        "op3",
        [
            0xbc31926497174429,
            0xed8e8783d26ef797,
            0x2dbfb78f9fdfda9e,
            0xe4407f4bda6d3749,
        ],
    ),
    (
        "cmu_1006_dance.bvh",
        "sts18",
        [
            0x3f98ef0f1cb81526,
            0x5a7ee13d70679d81,
            0xea80eecc4698297d,
            0xac37e7665933c647,
        ],
    ),
    (
        "cmu_1006_dance_ballet.bvh",
        "op3",
        [
            0xc98dc61eed6cb553,
            0xc827679ab33d0312,
            0xcbac584bf747946e,
            0x30c1415f73774e52,
        ],
    ),
    (
        "cmu_1006_dance_ballet.bvh",
        "sts18",
        [
            0x4da9a0352ad5f58a,
            0xc0b43a976e8ac2c6,
            0xdfb885ec15766b36,
            0x048d460ad3c893f6,
        ],
    ),
    (
        "cmu_new2_Indian_Dance_Odissi005.bvh",
        "op3",
        [
            0x16a4ab3478315aca,
            0x34612a7db2075035,
            0xf2c98f871287f900,
            0x9e2339b039679ea9,
        ],
    ),
    (
        "cmu_new2_Indian_Dance_Odissi005.bvh",
        "sts18",
        [
            0xe31506ab1567ac4a,
            0x627c156d3dd20328,
            0x0707b850849276f4,
            0xb3fc14ac325bc710,
        ],
    ),
    (
        "cmu_new2_dance.bvh",
        "op3",
        [
            0x6ded4b38a8d89a8c,
            0x6d7b4f649e92a8d3,
            0x9a3f72e68de871d5,
            0xe57c29522b7d651b,
        ],
    ),
    (
        "cmu_new2_dance.bvh",
        "sts18",
        [
            0xbd187c14cc01d709,
            0x615e9adf9259de30,
            0x965fdce10d3c40ab,
            0x4c46d7ab3b06ebc6,
        ],
    ),
    (
        "amp_humanoid_dance.npy",
        "op3",
        [
            0xb169c22a5108f8e6,
            0xdb2772a8ca2aa971,
            0xad67def911e7344c,
            0x308fde721a3aaf6f,
        ],
    ),
    (
        "amp_humanoid_dance.npy",
        "sts18",
        [
            0x9396901fc69bac05,
            0x7d7d49243c1213d4,
            0xd0d34bcce17f5d9c,
            0xffbedcfe6705cf43,
        ],
    ),
    (
        "Tristan.bvh",
        "op3",
        [
            0x6b34aba3743fbf12,
            0xa642fd157bbbacd8,
            0x1837c7c181072a14,
            0x2118fda23d24234f,
        ],
    ),
    (
        "Tristan.bvh",
        "sts18",
        [
            0x678e833adef1a8dd,
            0xd86ae476468e52fe,
            0xe514919cbd83e155,
            0x86764a54d8b81088,
        ],
    ),
    (
        "A_test.bvh",
        "op3",
        [
            0xab3fe1815a700023,
            0xec5383bd3206a883,
            0x4ea35f124d431c9f,
            0x03f68eaa0d83792e,
        ],
    ),
    (
        "A_test.bvh",
        "sts18",
        [
            0x6b59fc961b182c90,
            0x6c7ed0f6f2a42f60,
            0x958b4df34267c970,
            0x0a41885341108280,
        ],
    ),
    (
        "hiplet_99.bvh",
        "op3",
        [
            0x8c6ded4b4f97043b,
            0x2ae37471f12d1b7f,
            0x7afe2dad02d7f856,
            0xc9a577aa360834b4,
        ],
    ),
    (
        "hiplet_99.bvh",
        "sts18",
        [
            0xa073ae14ed73cf20,
            0x18e266bcc0c786eb,
            0x0fe1f7edbe140a64,
            0x8967066a035b38eb,
        ],
    ),
    (
        "S02-Trial-Walk-1.bvh",
        "op3",
        [
            0xe8b6e6407946e5bb,
            0x4ddd36968ebb9edb,
            0x7fb97f9767276db8,
            0x8f8faf4a59e096f5,
        ],
    ),
    (
        "S02-Trial-Walk-1.bvh",
        "sts18",
        [
            0xa2477a0e250c6071,
            0xca9efd98bcbfdf8f,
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
