use crate::common::mujoco;
use crate::common::rest;
use dancebot_retarget::Robot;
use dancebot_sim::mujoco::Simulation;
use dancebot_sim::{check_mujoco, robot_mjcf, CheckOptions, MjcfOptions};

#[test]
fn shipped_robots_compile_in_mujoco_with_one_actuator_per_joint() {
    let mj = mujoco();
    for name in ["op3", "sts18"] {
        let robot = Robot::load(name).unwrap();
        let m = robot_mjcf(&robot, &MjcfOptions::default()).unwrap();
        let sim = Simulation::from_xml(&mj, &m.xml, std::path::Path::new(""), name)
            .unwrap_or_else(|e| panic!("{name}: {e}\n{}", m.xml));
        assert_eq!(sim.nu, robot.joints.len(), "{name}");
        assert_eq!(sim.nq, 7 + robot.joints.len(), "{name}");
        for s in m.sole_sites.iter().flatten() {
            sim.site_id(s).unwrap();
        }
    }
}

/// A robot built from its profile and URDF texts alone (no file is read: the paths it
/// carries do not exist) generates the same MJCF as the shipped one and runs the MuJoCo
/// check with the same figures.
#[test]
fn a_robot_built_from_strings_runs_the_mujoco_check() {
    let from_text = Robot::from_texts(
        include_str!("../../../robots/op3.toml"),
        include_str!("../../../urdf/op3.urdf"),
    )
    .unwrap();
    assert!(!from_text.urdf_path.exists() && !from_text.profile_path.exists());
    let shipped = Robot::load("op3").unwrap();
    let opts = MjcfOptions::default();
    assert_eq!(
        robot_mjcf(&from_text, &opts).unwrap().xml,
        robot_mjcf(&shipped, &opts).unwrap().xml
    );
    let mj = mujoco();
    let run = |robot: &Robot| {
        check_mujoco(&mj, &rest(robot, 2.0), robot, &CheckOptions::default()).unwrap()
    };
    let (a, b) = (run(&from_text), run(&shipped));
    assert!(a.passed && a.fell == Some(false), "{:?}", a.failures);
    assert_eq!(a.foot_slip_mm_max, b.foot_slip_mm_max);
    assert_eq!(a.max_tilt_deg, b.max_tilt_deg);
    assert_eq!(a.tracking_error_deg_mean, b.tracking_error_deg_mean);
}
