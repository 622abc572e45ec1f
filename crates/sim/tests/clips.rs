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
/// the head is now kept clear of the torso (A_test had 82 frames with the head in the body).
const FINGERPRINTS: &[(&str, &str, [u64; 4])] = &[
    (
        "jesse_dance.bvh",
        "op3",
        [
            0xf3ba3761631d4b60,
            0xef917b372aaf2228,
            0x4f542b84e587ce34,
            0xdb03028d0016dd1b,
        ],
    ),
    (
        "jesse_dance.bvh",
        "sts18",
        [
            0xe0c1e588d7b8597f,
            0xa06bedb0bd167463,
            0x007b5b26ab4f07c5,
            0xea583d96fe6ea8d1,
        ],
    ),
    (
        "cmu_1006_dance.bvh",
        "op3",
        [
            0xbbdd40144343a861,
            0x794bf3115f56428c,
            0x49cd6b8c523e2ddb,
            0xf39c2bf40a9edad3,
        ],
    ),
    (
        "cmu_1006_dance.bvh",
        "sts18",
        [
            0x693aeb25c06d076f,
            0xc2753d1c3d81355a,
            0x9393086608594a44,
            0xcabed2ad74c7dcb7,
        ],
    ),
    (
        "cmu_1006_dance_ballet.bvh",
        "op3",
        [
            0x01e3c0bfaf135a1a,
            0x088ea7f02c6528e6,
            0x41a08009ce96cb01,
            0x511478f7ff7bc270,
        ],
    ),
    (
        "cmu_1006_dance_ballet.bvh",
        "sts18",
        [
            0xd428491ebf6f7b22,
            0x8507ee0d118b346f,
            0xba6a8589076d6029,
            0x77774ea33802b25a,
        ],
    ),
    (
        "cmu_new2_Indian_Dance_Odissi005.bvh",
        "op3",
        [
            0xa6174d33599b5284,
            0x990b0a59174999ed,
            0x98fefc04407fca2b,
            0x997286e4d0a9b6a1,
        ],
    ),
    (
        "cmu_new2_Indian_Dance_Odissi005.bvh",
        "sts18",
        [
            0x911be955143bd8f7,
            0x247979d88749d3c1,
            0x0a584c4138ebfbaf,
            0x6bae2dea10071e1f,
        ],
    ),
    (
        "cmu_new2_dance.bvh",
        "op3",
        [
            0x5d9784ec44f2ad3e,
            0xfbf98d372c853a1d,
            0x75e4afbcf6e370ee,
            0x0e078ab5eaae22e2,
        ],
    ),
    (
        "cmu_new2_dance.bvh",
        "sts18",
        [
            0x9898b38e3674d984,
            0x8bc03c4bf72bd923,
            0x574719c5ab1de047,
            0xce0614103de24ef3,
        ],
    ),
    (
        "amp_humanoid_dance.npy",
        "op3",
        [
            0xae23c19e8c2a5cb6,
            0xf02c5e020047d51e,
            0x995c5547d93ffc2d,
            0xcad4e884df336dc6,
        ],
    ),
    (
        "amp_humanoid_dance.npy",
        "sts18",
        [
            0x998baa8a770758b7,
            0xd684b0ad214bfabd,
            0x8200642844e37555,
            0xd588a045e15b0ae7,
        ],
    ),
    (
        "Tristan.bvh",
        "op3",
        [
            0x9387f819d99902d4,
            0x20e19ca8439ca79f,
            0x237a92cc3db37fa4,
            0xc28debc09203a4d5,
        ],
    ),
    (
        "Tristan.bvh",
        "sts18",
        [
            0xac171742e65b299d,
            0x15f8836029f880d4,
            0xa5fe6931c0cc6b15,
            0x458776511377a2b8,
        ],
    ),
    (
        "A_test.bvh",
        "op3",
        [
            0x07e63cb935895855,
            0x1cb78aab9ef6bf45,
            0xda077b045d72a25f,
            0x9e5874917ea64724,
        ],
    ),
    (
        "A_test.bvh",
        "sts18",
        [
            0xb59697bc4654a010,
            0xc2a59842c0696832,
            0x1cb51237808228f1,
            0x278b1adba58406ab,
        ],
    ),
    (
        "hiplet_99.bvh",
        "op3",
        [
            0xa2e0c0b4a0e76daf,
            0xc02d571a26325695,
            0x73d737dd44560243,
            0x336c6254304045e7,
        ],
    ),
    (
        "hiplet_99.bvh",
        "sts18",
        [
            0x70a1db60150061bc,
            0x4f3b83cb3e8b0f94,
            0x6ba6d3760f485c1e,
            0x2c9544e91ca021c0,
        ],
    ),
    (
        "S02-Trial-Walk-1.bvh",
        "op3",
        [
            0xc407ab1116b308fd,
            0x5593de4cd350f8e2,
            0x9cf1e687ce3f83b8,
            0x8a5ab235c9df5888,
        ],
    ),
    (
        "S02-Trial-Walk-1.bvh",
        "sts18",
        [
            0xe9dcf9e3e439af05,
            0x4f4dfa8e9934d001,
            0xb1b164462d78966f,
            0x245f85c69ad2ffba,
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
