//! Every real clip in ../shared/data/motion, retargeted to every shipped robot: both checks pass,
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

/// A shipped robot, or `cad25`, the test robot in the style of a CAD export
/// (tests/fixtures/cad25: a spine, no hand links, no ankle roll, STL meshes found through
/// the package path).
fn load(robot: &str) -> Robot {
    if robot != "cad25" {
        return Robot::load(robot).unwrap();
    }
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/fixtures");
    let opts = dancebot_retarget::LoadOptions {
        package_paths: vec![fixtures.clone()],
        ignore_ros_package_path: true,
    };
    Robot::load_with(fixtures.join("cad25/cad25.toml").to_str().unwrap(), &opts).unwrap()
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

/// Every clip on every shipped robot, computed once for the tests below.
fn runs() -> &'static [Run] {
    static RUNS: OnceLock<Vec<Run>> = OnceLock::new();
    RUNS.get_or_init(|| {
        let mj = mujoco();
        let mut out = Vec::new();
        for clip in clips() {
            let view = dancebot_motion::load_segments(&clip).unwrap_or_else(|e| panic!("{e}"));
            let name = clip.file_name().unwrap().to_string_lossy().to_string();
            for robot_name in ["op3", "sts18", "sts22", "cad25"] {
                let robot = load(robot_name);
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
// (the MuJoCo report fails on any), on every shared clip and every shipped robot.
// `cargo test --release -p dancebot-sim --test main clips -- --nocapture` prints one line
// per run.
#[test]
fn every_real_clip_on_every_shipped_robot_passes_both_checks() {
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
/// the slip window in every report's thresholds; then issue 22: the torque line and the
/// acceleration bounds from inverse dynamics on the URDF, and `retimed` in the report; then
/// issue 23: sts22, the robot with a waist, and cad25, the robot in the style of a CAD
/// export, joined the table and every retarget report gained the chest's tracking, the
/// trajectories and both checks of op3 and sts18 unchanged).
const FINGERPRINTS: &[(&str, &str, [u64; 4])] = &[
    (
        "jesse_dance.bvh",
        "op3",
        [
            0x566f478a7adc8738,
            0x6a23be415990694f,
            0xe864deec59284774,
            0xae09bfc9ce15502c,
        ],
    ),
    (
        "jesse_dance.bvh",
        "sts18",
        [
            0xcc66652bae25e7e1,
            0x5175684f3fa26fb3,
            0xb5937d2396871e49,
            0x124e3393972c43dd,
        ],
    ),
    (
        "jesse_dance.bvh",
        "sts22",
        [
            0x6f11a0a314c2d40e,
            0x8be4e9ad6f7563a2,
            0x4b74f12924cac894,
            0xddafcb56a461a443,
        ],
    ),
    (
        "jesse_dance.bvh",
        "cad25",
        [
            0x21900bc04f019540,
            0x955f447878d06ecb,
            0xa1b897c73d2d656f,
            0x4c8a08bafb5435e0,
        ],
    ),
    (
        "cmu_1006_dance.bvh",
        "op3",
        [
            0x57784df05340db4c,
            0xa54c4bbc9262f0df,
            0xcc4a1f2215100fba,
            0x9cdf6d9945e3ab43,
        ],
    ),
    (
        "cmu_1006_dance.bvh",
        "sts18",
        [
            0x6273a22ccd7c5af1,
            0x5d568c27d451be81,
            0x36ef498105d9513b,
            0xcc90c41ee5ffc0e0,
        ],
    ),
    (
        "cmu_1006_dance.bvh",
        "sts22",
        [
            0xf1c2a43aa0f5d62a,
            0x1ce3ed2f2d6d6987,
            0x3f322ac875d9ecd8,
            0x738800500b38e94b,
        ],
    ),
    (
        "cmu_1006_dance.bvh",
        "cad25",
        [
            0x84b89dfe4ba54c5d,
            0x121d1253e549d133,
            0x4caaa66b639a3690,
            0x3739a48123c9640a,
        ],
    ),
    (
        "cmu_1006_dance_ballet.bvh",
        "op3",
        [
            0x076f42dfe7919aa2,
            0x36b4250a3311cf8b,
            0x4c6d4e2a4c1efef9,
            0x98f8c3d0c2f3beab,
        ],
    ),
    (
        "cmu_1006_dance_ballet.bvh",
        "sts18",
        [
            0xc80bfc8f6ecc840d,
            0xa45339441f9875b2,
            0x564910a07538b76d,
            0x4b19a86ab9a6ec98,
        ],
    ),
    (
        "cmu_1006_dance_ballet.bvh",
        "sts22",
        [
            0xd47230a703862861,
            0xc63d26ca2bcdbffc,
            0x74faa6f433f7732c,
            0x558937ddb0eac11e,
        ],
    ),
    (
        "cmu_1006_dance_ballet.bvh",
        "cad25",
        [
            0x0e9fcf09d90eb01c,
            0x54753521192fe5fa,
            0xea986ee1268f91b0,
            0x2998598ece83564b,
        ],
    ),
    (
        "cmu_new2_Indian_Dance_Odissi005.bvh",
        "op3",
        [
            0x7995310429d2ae98,
            0xe49bec966262c187,
            0x301271cce4d0d2ea,
            0x1f59f784b4781379,
        ],
    ),
    (
        "cmu_new2_Indian_Dance_Odissi005.bvh",
        "sts18",
        [
            0x4f6d6967064f9e66,
            0xf20f0db0c9a45b97,
            0x611c79adfbce1c4b,
            0xdeae99604b11da9a,
        ],
    ),
    (
        "cmu_new2_Indian_Dance_Odissi005.bvh",
        "sts22",
        [
            0xdedf9365b5a8cd7f,
            0xc056c29125dfd585,
            0x0c476b68b0828cc9,
            0xbb68229b2eaed85d,
        ],
    ),
    (
        "cmu_new2_Indian_Dance_Odissi005.bvh",
        "cad25",
        [
            0x5c6cfc0ce56c3f98,
            0xc54fb8591ac8da83,
            0xb1b93d45767e5445,
            0x6f61925169f7a112,
        ],
    ),
    (
        "cmu_new2_dance.bvh",
        "op3",
        [
            0x70ddf9001270c9ad,
            0xa836d2c94a2db11d,
            0x08436a62dc22ab35,
            0x38d5ad4ae168a65f,
        ],
    ),
    (
        "cmu_new2_dance.bvh",
        "sts18",
        [
            0xb737cd4e802837e0,
            0xe89ff8662a2fb2c9,
            0xf1523d519c48ee84,
            0x70300c79e56aff8d,
        ],
    ),
    (
        "cmu_new2_dance.bvh",
        "sts22",
        [
            0xfc5000cf40e0f3ca,
            0x52c8f0cee220051b,
            0x234735e01aaaf5e8,
            0xea7471ac7f61a3f9,
        ],
    ),
    (
        "cmu_new2_dance.bvh",
        "cad25",
        [
            0x4be7534891db690f,
            0x663190d90a96374f,
            0xf894db83b10d7427,
            0xe81667ca0badffdf,
        ],
    ),
    (
        "amp_humanoid_dance.npy",
        "op3",
        [
            0x38f5874ec48a986f,
            0xe6951da6f9dce68b,
            0x2c86435d049b3b98,
            0x6c32c7e796b5fd7c,
        ],
    ),
    (
        "amp_humanoid_dance.npy",
        "sts18",
        [
            0x73b4cf7cae1955dc,
            0xe463b42d19a2d195,
            0xc70a7b154d4d82ae,
            0xb316f0534d1d4ad6,
        ],
    ),
    (
        "amp_humanoid_dance.npy",
        "sts22",
        [
            0x0f6b1988df56098d,
            0xb395135e4cc4ec63,
            0xf7c937cd6d91e3c8,
            0xdd2a66817fcdbd6a,
        ],
    ),
    (
        "amp_humanoid_dance.npy",
        "cad25",
        [
            0x64922c114c402c0a,
            0x54faeddd53d7f0da,
            0xf0f8c5d29ce1d30b,
            0x01e1bc7fd6a6750f,
        ],
    ),
    (
        "MCPM_20230806_154429.BVH",
        "op3",
        [
            0x422227f630805eb3,
            0x2b3ad81f00aa0e9d,
            0x524b60842f525349,
            0x80d0978ef0d3fb92,
        ],
    ),
    (
        "MCPM_20230806_154429.BVH",
        "sts18",
        [
            0x1862d0d75f96421d,
            0x790203fc5f97079a,
            0x99b1f06aeb931e7c,
            0xb36282253360dd3c,
        ],
    ),
    (
        "MCPM_20230806_154429.BVH",
        "sts22",
        [
            0x5191758a06f550e3,
            0x65793b814ea55099,
            0x3c398d4ca1f3fd66,
            0xf41af7493eea9170,
        ],
    ),
    (
        "MCPM_20230806_154429.BVH",
        "cad25",
        [
            0xb97daf80f6f496b5,
            0x666313637f1d4dd1,
            0xa228cc7431f0b6b8,
            0x3e2794e9fb7b5ce5,
        ],
    ),
    (
        "Tristan.bvh",
        "op3",
        [
            0x53a31bcd032aa8b1,
            0xf2d1a129081f68f7,
            0x76b3eabd1d7dd50a,
            0x6dea38100570dc60,
        ],
    ),
    (
        "Tristan.bvh",
        "sts18",
        [
            0xb6cdbedb49571fcd,
            0xf3fb7e5558bd2c2d,
            0x4b14459a0ffc96b0,
            0x90f9b1d888b38e83,
        ],
    ),
    (
        "Tristan.bvh",
        "sts22",
        [
            0xeb2a13320c72b4f1,
            0xdd2a2ec00c9f0249,
            0x49b343d449b64121,
            0x4243bdbe6ddb692b,
        ],
    ),
    (
        "Tristan.bvh",
        "cad25",
        [
            0xac9049353c998112,
            0x82d7036ab26c91d3,
            0x936ee2811c38840c,
            0xfde25557343d098d,
        ],
    ),
    (
        "A_test.bvh",
        "op3",
        [
            0xafbc4edfb0a8d307,
            0x19a6553ff9cb5ec6,
            0x65e73b4de70c5218,
            0x4b9ef8a68b858615,
        ],
    ),
    (
        "A_test.bvh",
        "sts18",
        [
            0xd1847cd34dfc9428,
            0x1b48af2016e0cf5f,
            0xfca054f10ebb41fa,
            0x907ecde79c8960ec,
        ],
    ),
    (
        "A_test.bvh",
        "sts22",
        [
            0x00995cd41799bbba,
            0xfac1e4631d4b0955,
            0xc4008cc397b021fa,
            0xc71f87d0fc4cc02a,
        ],
    ),
    (
        "A_test.bvh",
        "cad25",
        [
            0xce298a538c30ed98,
            0x60542d1aea59d2e6,
            0x7d05a6b65619d4db,
            0x68748ad84df43ea1,
        ],
    ),
    (
        "hiplet_99.bvh",
        "op3",
        [
            0xf65fe87910f0487e,
            0xed7679a03440f265,
            0xecd80fac629706d7,
            0xa04f38e6b6c5666f,
        ],
    ),
    (
        "hiplet_99.bvh",
        "sts18",
        [
            0x4ee22ecdc06468e3,
            0xcce95f9cd5951e92,
            0xb5d47b733026b6af,
            0x0517d97b77b681d9,
        ],
    ),
    (
        "hiplet_99.bvh",
        "sts22",
        [
            0x12360a014a21fe9e,
            0x6f18d2d2275b1c16,
            0x3d13d168f212b31a,
            0x4cca735bae7cb54a,
        ],
    ),
    (
        "hiplet_99.bvh",
        "cad25",
        [
            0xe83ddad65624b285,
            0xefcc988e14e68baa,
            0x967eb0ff3aacace2,
            0x7e43a96e405cefbe,
        ],
    ),
    (
        "S02-Trial-Walk-1.bvh",
        "op3",
        [
            0xccc5470df99dbebd,
            0x179a16d9a9d4e734,
            0x15b6ae56ecb3e881,
            0xa25780e70e58c180,
        ],
    ),
    (
        "S02-Trial-Walk-1.bvh",
        "sts18",
        [
            0x85a2c82189e9380b,
            0x0badac958eb6ae77,
            0x7b691c91f4df5417,
            0x848dc1a7e2932a45,
        ],
    ),
    (
        "S02-Trial-Walk-1.bvh",
        "sts22",
        [
            0x95cc62cd0c5c0ef9,
            0xb05c9afe970f2d86,
            0xde0bc74388e33224,
            0x5f389c3ff540d868,
        ],
    ),
    (
        "S02-Trial-Walk-1.bvh",
        "cad25",
        [
            0x2a3aff8e34e64041,
            0x76ccd00e7f29cb94,
            0xe2a9eada1a7345be,
            0x222000c1fb9f0cf2,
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
