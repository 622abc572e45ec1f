//! A CAD-exported URDF through the binary (issue 23 item 4): the sts18_meshes fixture (sts18
//! with its boxes and cylinders as STL, OBJ and DAE files under `package://sts18_meshes`)
//! found with `--package-path`, and the demo dance through the MuJoCo check on it passing
//! with the primitive sts18's figures.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use crate::support::{scratch, text};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn profile() -> String {
    repo()
        .join("tests/fixtures/sts18_meshes/sts18_meshes.toml")
        .to_string_lossy()
        .into_owned()
}

fn run(name: &str, args: &[&str], mujoco: Option<&Path>) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_dancebot"));
    c.args(args)
        .current_dir(scratch(name))
        // The figures must not depend on the machine's ROS setup.
        .env_remove("ROS_PACKAGE_PATH");
    if let Some(lib) = mujoco {
        c.env(dancebot_sim::mujoco::LIB_ENV, lib);
    }
    c.output().expect("run dancebot")
}

#[test]
fn robots_finds_the_meshes_with_package_path_or_ros_package_path_and_warns_without() {
    let fixtures = repo().join("tests/fixtures");
    let o = run(
        "meshes-robots",
        &[
            "robots",
            &profile(),
            "--package-path",
            fixtures.to_str().unwrap(),
        ],
        None,
    );
    assert!(o.status.success(), "{}", text(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.starts_with("sts18_meshes:") && !out.contains("warning"),
        "{}",
        text(&o)
    );
    // ROS_PACKAGE_PATH is searched too (a ROS workspace's src folder, say).
    let o = Command::new(env!("CARGO_BIN_EXE_dancebot"))
        .args(["robots", &profile()])
        .current_dir(scratch("meshes-robots-ros"))
        .env(
            "ROS_PACKAGE_PATH",
            format!("/nonexistent:{}", fixtures.display()),
        )
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        !String::from_utf8_lossy(&o.stdout).contains("warning"),
        "{}",
        text(&o)
    );
    let o = run(
        "meshes-robots-json",
        &["--json", "robots", &profile()],
        None,
    );
    assert!(o.status.success(), "{}", text(&o));
    let cards: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let warnings = cards[0]["warnings"].as_array().unwrap();
    assert_eq!(warnings.len(), 19, "{warnings:?}");
    assert!(warnings.iter().any(|w| {
        let w = w.as_str().unwrap();
        w.starts_with("link torso: mesh not found: package://sts18_meshes/meshes/torso.obj")
            && w.contains("--package-path")
            && w.ends_with("it collides as the box of its inertial, 70 × 100 × 110 mm")
    }));
}

#[test]
fn the_demo_dance_passes_the_mujoco_check_on_the_mesh_robot_like_on_sts18() {
    let mj = dancebot_sim::mujoco::load_or_setup()
        .unwrap_or_else(|e| panic!("this test runs the MuJoCo check: {e}"));
    let fixtures = repo().join("tests/fixtures");
    let o = run(
        "meshes-validate",
        &[
            "--json",
            "validate",
            "--demo",
            "--genre",
            "popping",
            "--robot",
            "sts18",
            &profile(),
            "--package-path",
            fixtures.to_str().unwrap(),
            "--check",
            "mujoco",
        ],
        Some(mj.path()),
    );
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        !String::from_utf8_lossy(&o.stderr).contains("warning"),
        "{}",
        text(&o)
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let rows = v["rows"].as_array().unwrap();
    let row = |name: &str| rows.iter().find(|r| r["robot"] == name).unwrap();
    let (plain, meshy) = (row("sts18"), row("sts18_meshes"));
    for r in [plain, meshy] {
        assert_eq!(r["passed"], true, "{r}");
        assert_eq!(r["fell"], false, "{r}");
    }
    // Same capsules (to f32) and the same contacts in MuJoCo: the same dance and physics.
    for k in [
        "slip_mm_max",
        "tracking_deg_mean",
        "sim_tracking_deg_mean",
        "tilt_deg_max",
    ] {
        let (a, b) = (plain[k].as_f64().unwrap(), meshy[k].as_f64().unwrap());
        assert!(
            (a - b).abs() <= 0.01 * a.abs().max(0.1),
            "{k}: sts18 {a}, meshes {b}"
        );
    }
    assert_eq!(
        plain["self_collision_frames"],
        meshy["self_collision_frames"]
    );
    assert_eq!(plain["violations"], meshy["violations"]);
}
