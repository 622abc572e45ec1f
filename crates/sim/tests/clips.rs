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
/// from touch-down and the stabilizer's single-support share moved every number).
const FINGERPRINTS: &[(&str, &str, [u64; 4])] = &[
    (
        "jesse_dance.bvh",
        "op3",
        [
            0xd968ce92c8397cc2,
            0xd601ba03a4aaf6dc,
            0xeb1fe3b09babe20a,
            0x36f50abf962d5fd6,
        ],
    ),
    (
        "jesse_dance.bvh",
        "sts18",
        [
            0x32c38c1b28a20d56,
            0xa2b3af880d7c8eeb,
            0xdb69fb285da2dd71,
            0x7ee281c27048040f,
        ],
    ),
    (
        "cmu_1006_dance.bvh",
        "op3",
        [
            0x2959522798d1f9e7,
            0x13b009d7cc2bac99,
            0xbbeb8e8ddc0a0343,
            0xf01bd44387c0587d,
        ],
    ),
    (
        "cmu_1006_dance.bvh",
        "sts18",
        [
            0x6b34daab860e946e,
            0xe6845478b05bf789,
            0xd6d9fb63985c5520,
            0x714c9cae4e311afd,
        ],
    ),
    (
        "cmu_1006_dance_ballet.bvh",
        "op3",
        [
            0xaa15bac5316fb39d,
            0xa20ec0c32efb86c7,
            0x7226526e1de09f08,
            0x59807766ebdc0250,
        ],
    ),
    (
        "cmu_1006_dance_ballet.bvh",
        "sts18",
        [
            0x00614cd192813e7f,
            0x06df99c20317fdd6,
            0x64a8a8d5b5f10705,
            0x38f528d394cd5f4a,
        ],
    ),
    (
        "cmu_new2_Indian_Dance_Odissi005.bvh",
        "op3",
        [
            0x1a1f26ba1f3f29c3,
            0x18806bad19968571,
            0xe4b50b8557d91c2b,
            0x3b8aff1e3f531aac,
        ],
    ),
    (
        "cmu_new2_Indian_Dance_Odissi005.bvh",
        "sts18",
        [
            0x755f809fcc55044c,
            0xb29530dddf63d122,
            0x2fa6c12b2bfa85fa,
            0x436ff3ee085c6f5c,
        ],
    ),
    (
        "cmu_new2_dance.bvh",
        "op3",
        [
            0x785d105d4e4e6434,
            0xcf2c18edb77d9fc1,
            0x035185870d9c8757,
            0xc5c06dbf09021ebd,
        ],
    ),
    (
        "cmu_new2_dance.bvh",
        "sts18",
        [
            0x121c0af425865619,
            0xf214073bd0d19cfa,
            0x8d47cf817566efb7,
            0x37f35ec8fe33ca54,
        ],
    ),
    (
        "amp_humanoid_dance.npy",
        "op3",
        [
            0x70460ad3bc3c75c0,
            0x001a8941abd33645,
            0x845c133727a4a4b2,
            0xed4309efdf177190,
        ],
    ),
    (
        "amp_humanoid_dance.npy",
        "sts18",
        [
            0x2dea0a4e10f74298,
            0x45a8f62881ba95b9,
            0xe34f087c306684af,
            0x6672c038eda2c7c4,
        ],
    ),
    (
        "Tristan.bvh",
        "op3",
        [
            0xe2703e2fb9ebec77,
            0x4b20c5ce8fcea013,
            0xb60cf5b8f2d15995,
            0x08d5bab56b2a93d8,
        ],
    ),
    (
        "Tristan.bvh",
        "sts18",
        [
            0x0b62a8aa6150d58b,
            0xf6a86617202475ed,
            0x9305da59ecff851a,
            0xb5540e583e134a08,
        ],
    ),
    (
        "A_test.bvh",
        "op3",
        [
            0x2995a758f5c0e10f,
            0xfcabeeb1ba633f9c,
            0xfb92534bbf6be230,
            0x5fbc065bf7261b3d,
        ],
    ),
    (
        "A_test.bvh",
        "sts18",
        [
            0x374f040a6536dfee,
            0xcb8578437457da98,
            0x79595c8b7f93c740,
            0x265d662ec28aa23e,
        ],
    ),
    (
        "hiplet_99.bvh",
        "op3",
        [
            0x20ab8f46d8728e25,
            0x84c39773751287a4,
            0x778d4a5fcfd1eb2f,
            0x46b6ea967dc12032,
        ],
    ),
    (
        "hiplet_99.bvh",
        "sts18",
        [
            0x22a3ae041117e0a5,
            0x7b9e68c4c3d3785e,
            0x2293c17df295f59b,
            0x723e39f77a87a56f,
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
