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
            // Any case: mocopi writes `.BVH`.
            let ext = p
                .extension()
                .and_then(|e| e.to_str())
                .map(str::to_ascii_lowercase);
            if matches!(ext.as_deref(), Some("bvh" | "npy")) {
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
/// the same foot needs only a 0.1 s touch; then the weight shift from rest takes 0.6 s;
/// then the base height smoothed at 0.1 s, the soft base yaw and tilt clamps, the sin² lift,
/// 0.2–0.25 s swings with 0.06–0.12 s double supports and 0.06 s touches, the IK solved
/// to 1e-11 m, the identified servo's speed and torque line in the bounds and the slower
/// arm reduction; then the mocopi clip, readable since issue 17, joined the table; then the
/// soles' stiff contact, slip over at most 5 minutes of a stance, the creep rate, friction
/// use and the arms' and head's command lead (the servos' lag) in the MuJoCo report, and
/// the slip window in every report's thresholds).
const FINGERPRINTS: &[(&str, &str, [u64; 4])] = &[
    (
        "jesse_dance.bvh",
        "op3",
        [
            0x02e0ef6e597c4967,
            0x88e9a15466840a0d,
            0x8fead97b4da8cbdb,
            0xbec3a51613196b91,
        ],
    ),
    (
        "jesse_dance.bvh",
        "sts18",
        [
            0xa4f895629db60a5e,
            0x55af66c86157c785,
            0x4a898fe720ac2fec,
            0x33bd5d0a18842de1,
        ],
    ),
    (
        "cmu_1006_dance.bvh",
        "op3",
        [
            0xd8de5d2a8962f887,
            0xdc858798dec04ca0,
            0x8857ade56a4d4611,
            0x5df728ee93029b24,
        ],
    ),
    (
        "cmu_1006_dance.bvh",
        "sts18",
        [
            0xf98088b4ae802dc8,
            0x27014d421988740f,
            0x50f4408acb92bf61,
            0xfd6c6138bab471aa,
        ],
    ),
    (
        "cmu_1006_dance_ballet.bvh",
        "op3",
        [
            0x4dc0cdc5dbc3ea0c,
            0xafdf83f4e7817602,
            0x88e9291782f91e64,
            0x769248bac1fee7b2,
        ],
    ),
    (
        "cmu_1006_dance_ballet.bvh",
        "sts18",
        [
            0xe9a7b941cc19323b,
            0xec7c92d46f729480,
            0x9f006b9a94d7ef63,
            0x301f8a9188ad75f6,
        ],
    ),
    (
        "cmu_new2_Indian_Dance_Odissi005.bvh",
        "op3",
        [
            0x2dbb709c0555d1a1,
            0xd211e9309d19e6de,
            0xc7f1ff6d7d313ea5,
            0x88a8b0433c020c3a,
        ],
    ),
    (
        "cmu_new2_Indian_Dance_Odissi005.bvh",
        "sts18",
        [
            0xe619b420a383226f,
            0x20607dc8b630ac99,
            0x9a23bf7d4b7c9492,
            0x368675ef31166332,
        ],
    ),
    (
        "cmu_new2_dance.bvh",
        "op3",
        [
            0xea48c5c7a79b60c7,
            0x4bac723045f5d1e8,
            0x639449de39ce51a0,
            0xaf4b551b9b9e721c,
        ],
    ),
    (
        "cmu_new2_dance.bvh",
        "sts18",
        [
            0xf05c6665ace4e471,
            0xb74abbacc09bb7c1,
            0x6dcd11a440bfcb6b,
            0x910a5f8f6a05b1bc,
        ],
    ),
    (
        "amp_humanoid_dance.npy",
        "op3",
        [
            0x753116495e245545,
            0xa6d9c414d8967a11,
            0xaa79c50d8ac6d756,
            0xd29a9e5ca1768c59,
        ],
    ),
    (
        "amp_humanoid_dance.npy",
        "sts18",
        [
            0x52d24c43eb7a3b72,
            0x29d61744a4eb0106,
            0xbe7bb93c7ee0d8c4,
            0x66c63d66d6b6c601,
        ],
    ),
    (
        "MCPM_20230806_154429.BVH",
        "op3",
        [
            0x3faade56ec60f3ee,
            0x2a07d6bed2f4976c,
            0x4c136fa9e398525b,
            0x88c937caf1db6dfc,
        ],
    ),
    (
        "MCPM_20230806_154429.BVH",
        "sts18",
        [
            0x3001b7eb245caf0d,
            0xab4fcd63761431b8,
            0x03017374e9689d5c,
            0x1a76478011ee3535,
        ],
    ),
    (
        "Tristan.bvh",
        "op3",
        [
            0x3f2d6424a7497fd3,
            0x0dbfe85215917fa7,
            0x62d267dafa70ab35,
            0xbe48a943a32e6bf7,
        ],
    ),
    (
        "Tristan.bvh",
        "sts18",
        [
            0xb68e2cf6da2aba94,
            0x171c95e307149069,
            0x7012c51040be7489,
            0xd76233b13a8b72d8,
        ],
    ),
    (
        "A_test.bvh",
        "op3",
        [
            0x0c72430bf0287fb7,
            0x2301303a5d531492,
            0x939d175af7ac4381,
            0x077866b2b35c9241,
        ],
    ),
    (
        "A_test.bvh",
        "sts18",
        [
            0xa55c92179cbf5bb1,
            0xd59a8fe4951b3be5,
            0xf339ab2f7af96d0d,
            0xf5d838c49f2fa3dd,
        ],
    ),
    (
        "hiplet_99.bvh",
        "op3",
        [
            0x044115ba12ad0c09,
            0xeeb0bb0cacead9da,
            0x9368e15ab6890d9e,
            0x1cd5a0c451f67c14,
        ],
    ),
    (
        "hiplet_99.bvh",
        "sts18",
        [
            0x0ea836b68d0764f0,
            0x48dfcf1a6b7e54da,
            0x7f61a1ab1aac2fd8,
            0x932f40c0a4250034,
        ],
    ),
    (
        "S02-Trial-Walk-1.bvh",
        "op3",
        [
            0x10c61ab23eb0a0f7,
            0x2e917b15cff113fe,
            0x4ea236c50dc01b70,
            0x4c6fa8115eaedd5b,
        ],
    ),
    (
        "S02-Trial-Walk-1.bvh",
        "sts18",
        [
            0x050ef14fdb2662ef,
            0x92d8a890705b6a32,
            0xd5dcf38af89357eb,
            0x76695656901bdf29,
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
