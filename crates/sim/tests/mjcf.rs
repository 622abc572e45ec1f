use crate::common::mujoco_or_skip;
use dancebot_retarget::Robot;
use dancebot_sim::mujoco::Simulation;
use dancebot_sim::{robot_mjcf, MjcfOptions};

#[test]
fn shipped_robots_compile_in_mujoco_with_one_actuator_per_joint() {
    let Some(mj) = mujoco_or_skip("shipped_robots_compile_in_mujoco") else {
        return;
    };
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
