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
/// and says why in its commit.
const FINGERPRINTS: &[(&str, &str, [u64; 4])] = &[
    ("jesse_dance.bvh", "op3", [0x580b63c2cc4f40c3, 0xd6cd6669a309e457, 0x7788c969bac28c72, 0x4967432782a52080]),
    ("jesse_dance.bvh", "sts18", [0x9d9205de61e71aaf, 0x2aeeda9fa4b2fa68, 0x1e59d42bc9ed1716, 0xea583d96fe6ea8d1]),
    ("cmu_1006_dance.bvh", "op3", [0xd145af7954573ca3, 0x31503228f2d08b37, 0x7f2c73453e33ad38, 0x7c08ffd283afdb95]),
    ("cmu_1006_dance.bvh", "sts18", [0x4c9b8a42b8782014, 0xb68b9665d6564800, 0x04cbb18a1ec3328e, 0xd367fbad79af500c]),
    ("cmu_1006_dance_ballet.bvh", "op3", [0x85a17d441bc0fa9f, 0x11d0a677af9da584, 0x9b75712af9c8760c, 0x511478f7ff7bc270]),
    ("cmu_1006_dance_ballet.bvh", "sts18", [0xc409e315602c5f96, 0xd5246a922766348f, 0xba6a8589076d6029, 0x5b7affd273e0c9a5]),
    ("cmu_new2_Indian_Dance_Odissi005.bvh", "op3", [0x95065fab61e37176, 0x4c4ccba4122ca08c, 0x98fefc04407fca2b, 0x997286e4d0a9b6a1]),
    ("cmu_new2_Indian_Dance_Odissi005.bvh", "sts18", [0x04a0f43903f6fdec, 0x2f1dd7badbdceba8, 0x09fecf66b14ad32c, 0x753156ea15a83534]),
    ("cmu_new2_dance.bvh", "op3", [0x8bf985f69fdbbdc0, 0xee11561579b1eb27, 0x75e4afbcf6e370ee, 0x10295c1ad51cafef]),
    ("cmu_new2_dance.bvh", "sts18", [0x07344efb69f3776a, 0x0483215182e695ee, 0x574719c5ab1de047, 0x2b47c31b9426f7f2]),
    ("amp_humanoid_dance.npy", "op3", [0x9d4038594f5ae0ed, 0x88a7592c2a977ef3, 0x995c5547d93ffc2d, 0x0f1b2a63270f3437]),
    ("amp_humanoid_dance.npy", "sts18", [0xfb7f2fea34b84f7f, 0x1c6afb89296b1f10, 0xa0387affd4dacfe3, 0x85a788e64dc08fd1]),
    ("Tristan.bvh", "op3", [0xaf450267bc801416, 0x85bde319581e6099, 0x1ad169cc38cc0c4f, 0xfb3220b0df846026]),
    ("Tristan.bvh", "sts18", [0x60ac621c9a6d127b, 0x40931224accd7454, 0x5c7ea944c9cdcefa, 0x458776511377a2b8]),
    ("A_test.bvh", "op3", [0xb979d13c77c65a44, 0xc192d115dc7153e1, 0x58c41d9bfa3a14ae, 0x665849a74a02d50d]),
    ("A_test.bvh", "sts18", [0xe8afe31b7d90045a, 0x90f2e41e2873c797, 0xa600f14f3212f0a6, 0x429b99d5c4f77b74]),
    ("hiplet_99.bvh", "op3", [0x434b22b98e8f514e, 0x27d81922c17c9377, 0x73d737dd44560243, 0x110bf28cdd34772c]),
    ("hiplet_99.bvh", "sts18", [0x8b689cf4410a4ec1, 0xcacc5595fc291050, 0x8bdc85368e449cb8, 0x2c9544e91ca021c0]),
    ("S02-Trial-Walk-1.bvh", "op3", [0x1b7011b832db89e2, 0x04edceabfc66e36c, 0x9cf1e687ce3f83b8, 0x8a5ab235c9df5888]),
    ("S02-Trial-Walk-1.bvh", "sts18", [0x25b2f26e0198f2f2, 0x5dfb29cebeaaae01, 0x29bd862df8a950a2, 0x129aedbe2d99541e]),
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
            let what = ["trajectory", "retarget report", "builtin check", "mujoco check"];
            let changed: Vec<&str> = match want {
                Some(w) => (0..4).filter(|&k| w[k] != now[k]).map(|k| what[k]).collect(),
                None => vec!["no recorded fingerprint"],
            };
            differ.push(format!("{} on {}: {}", run.clip, run.robot, changed.join(", ")));
        }
    }
    assert!(
        differ.is_empty() && FINGERPRINTS.len() == runs().len(),
        "not bit-identical: {differ:#?}\n({} recorded, {} runs)\nnow:\n{table}",
        FINGERPRINTS.len(),
        runs().len()
    );
}
