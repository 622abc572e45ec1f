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
/// the same foot needs only a 0.1 s touch; then the weight shift from rest takes 0.6 s).
const FINGERPRINTS: &[(&str, &str, [u64; 4])] = &[
    (
        "jesse_dance.bvh",
        "op3",
        [
            0x4f9414ca96e67e08,
            0x526f6ea6ee4f7017,
            0xedcc6a703c7bb6e1,
            0xac919689d84cc6a8,
        ],
    ),
    (
        "jesse_dance.bvh",
        "sts18",
        [
            0xf9fd381e3acc6cfe,
            0x6a57116dc7b11c8b,
            0x8ce348c4da1c60bb,
            0x3d2ce9556aa48568,
        ],
    ),
    (
        "cmu_1006_dance.bvh",
        "op3",
        [
            0xebce278d7762766c,
            0xa92699721cc14c96,
            0xfab4b152ad93e179,
            0x88cc5b03c6fad4d4,
        ],
    ),
    (
        "cmu_1006_dance.bvh",
        "sts18",
        [
            0xedf75ddc5c378d08,
            0x6824d77895997be1,
            0xfafa3c1a2c2d6103,
            0x64fc921b1c7cbbd0,
        ],
    ),
    (
        "cmu_1006_dance_ballet.bvh",
        "op3",
        [
            0x85ea39ae6cb7f6c3,
            0x96a4c707e0f3d3fd,
            0xcf225573de49305f,
            0xdecc02914efaf49e,
        ],
    ),
    (
        "cmu_1006_dance_ballet.bvh",
        "sts18",
        [
            0xecbe1025a655f996,
            0x4b33c98b8ae17ef1,
            0x163a3326861db018,
            0xdc880fcbea962164,
        ],
    ),
    (
        "cmu_new2_Indian_Dance_Odissi005.bvh",
        "op3",
        [
            0x78c939e9b774ecd3,
            0x842e0f01ae374faa,
            0xbeecc9e314001654,
            0x8150f254f0a45d9e,
        ],
    ),
    (
        "cmu_new2_Indian_Dance_Odissi005.bvh",
        "sts18",
        [
            0x572ea1a3a91adf58,
            0xbfa3027d6bbd2951,
            0x8f979f45aea4ff0f,
            0x0aa2e388a45547f1,
        ],
    ),
    (
        "cmu_new2_dance.bvh",
        "op3",
        [
            0xa17ea678994f3ecf,
            0x51a08637ac645f0f,
            0x5bfff2a0af8715ce,
            0x7767a0bb0546edd6,
        ],
    ),
    (
        "cmu_new2_dance.bvh",
        "sts18",
        [
            0xbf902683e91ce29c,
            0x2c5d4301d1739268,
            0x6a44391addeb7790,
            0x3747f5a05d248ab2,
        ],
    ),
    (
        "amp_humanoid_dance.npy",
        "op3",
        [
            0x9536ce56612e9fb7,
            0x7bfd5e452e6b0893,
            0x22156dd35787d879,
            0x7cc7399cd1874b6c,
        ],
    ),
    (
        "amp_humanoid_dance.npy",
        "sts18",
        [
            0x310a211f4b4e6af9,
            0xc3476148a7f77e8e,
            0x8dcd91fc3a5f9880,
            0xac1cc213cd45740f,
        ],
    ),
    (
        "Tristan.bvh",
        "op3",
        [
            0xdc642d7ac39eb6e2,
            0x87837f3297de5d0a,
            0xf142b58c5f712e08,
            0x0115b5b1ae97b8bb,
        ],
    ),
    (
        "Tristan.bvh",
        "sts18",
        [
            0xca2e231b23386ca7,
            0xaf4dbe1a84ef57ac,
            0xfe7abc2d360345f7,
            0x1f8b625037013754,
        ],
    ),
    (
        "A_test.bvh",
        "op3",
        [
            0x77d2e1c56b05d587,
            0x15f0ee48159948f3,
            0x042967d0b3d3c6d3,
            0x4911febae736fb2a,
        ],
    ),
    (
        "A_test.bvh",
        "sts18",
        [
            0x960c3571eac0fdd1,
            0xa5aaa0485f422859,
            0xd77a50bf3623d24f,
            0xfe28690c2ec7a3c4,
        ],
    ),
    (
        "hiplet_99.bvh",
        "op3",
        [
            0xc26cc2b5a43e83e6,
            0x0622b3f224a37197,
            0x64f3b7e016bb1f8e,
            0x416f970f755915b9,
        ],
    ),
    (
        "hiplet_99.bvh",
        "sts18",
        [
            0x7916481df717cb24,
            0x632539cb414fa910,
            0x055d1be968cc6558,
            0xdb26f45ab1074389,
        ],
    ),
    (
        "S02-Trial-Walk-1.bvh",
        "op3",
        [
            0xcbd0417b525b2994,
            0xc642749b6b070adc,
            0xf1b7daf8c54e607e,
            0x8a1aff595d36af65,
        ],
    ),
    (
        "S02-Trial-Walk-1.bvh",
        "sts18",
        [
            0xec633bf4ae672ee2,
            0x3b6ec8d787e6b664,
            0xf0c570bf79e1aaee,
            0xe68b2fdcd9fa8c3a,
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
