use crate::common::{self, lean, mujoco, rest};
use dancebot_retarget::external::nalgebra::{Isometry3, Translation3, UnitQuaternion};
use dancebot_retarget::Robot;
use dancebot_sim::mujoco::Simulation;
use dancebot_sim::{check_mujoco, robot_mjcf, Backend, CheckOptions, MjcfOptions};

#[test]
fn sole_sites_match_the_retargeter_forward_kinematics() {
    let mj = mujoco();
    for name in ["op3", "sts18"] {
        let robot = Robot::load(name).unwrap();
        let m = robot_mjcf(&robot, &MjcfOptions::default()).unwrap();
        let mut sim = Simulation::from_xml(&mj, &m.xml, std::path::Path::new(""), name).unwrap();
        // An asymmetric pose inside the limits, and a tilted, shifted base.
        let q: Vec<f64> = robot
            .joints
            .iter()
            .enumerate()
            .map(|(i, j)| {
                let (lo, hi) = j.limits_rad;
                lo + (hi - lo) * (0.3 + 0.4 * ((i * 7 % 11) as f64 / 10.0))
            })
            .collect();
        let rot = UnitQuaternion::from_euler_angles(0.1, -0.2, 0.3);
        let base = Isometry3::from_parts(Translation3::new(0.1, -0.05, 0.3), rot);
        let mut qpos = vec![0.1, -0.05, 0.3, rot.w, rot.i, rot.j, rot.k];
        qpos.extend(m.hinge_order.iter().map(|&d| q[d]));
        sim.set_qpos(&qpos);
        sim.forward();
        for s in 0..2 {
            let pose = robot.link_pose(&base, &q, &robot.feet[s].link).unwrap();
            let want = robot.sole_corners(&pose, s);
            for (k, c) in want.iter().enumerate() {
                let got = sim.site_xpos(sim.site_id(&m.sole_sites[s][k + 1]).unwrap());
                let d = ((got[0] - c.x).powi(2) + (got[1] - c.y).powi(2) + (got[2] - c.z).powi(2))
                    .sqrt();
                assert!(d < 1e-9, "{name} foot {s} corner {k}: {got:?} vs {c:?}");
            }
        }
    }
}

#[test]
fn standing_in_the_rest_pose_passes_in_mujoco() {
    let mj = mujoco();
    for name in ["op3", "sts18"] {
        let robot = Robot::load(name).unwrap();
        let r = check_mujoco(&mj, &rest(&robot, 3.0), &robot, &CheckOptions::default()).unwrap();
        assert_eq!(r.backend, Backend::Mujoco);
        assert_eq!(r.fell, Some(false), "{name}: {r:#?}");
        assert!(r.passed, "{name}: {:?}", r.failures);
        assert!(r.max_tilt_deg.unwrap() < 5.0, "{name}: {r:#?}");
        assert!(r.foot_slip_mm_max < 1.0, "{name}: {r:#?}");
    }
}

#[test]
fn leaning_past_the_support_polygon_falls_in_mujoco() {
    let mj = mujoco();
    for name in ["op3", "sts18"] {
        let robot = Robot::load(name).unwrap();
        for delta in [0.6, -0.6] {
            let r = check_mujoco(
                &mj,
                &lean(&robot, delta, 1.5, 4.0),
                &robot,
                &CheckOptions::default(),
            )
            .unwrap();
            assert_eq!(r.fell, Some(true), "{name} lean {delta}: {r:#?}");
            assert!(!r.passed);
            assert!(
                r.failures.iter().any(|f| f.starts_with("fell at")),
                "{:?}",
                r.failures
            );
        }
    }
}

#[test]
fn a_fall_reports_the_same_figures_whether_or_not_the_run_goes_on() {
    let mj = mujoco();
    let robot = Robot::load("sts18").unwrap();
    let traj = lean(&robot, 0.6, 1.5, 4.0);
    let a = check_mujoco(&mj, &traj, &robot, &CheckOptions::default()).unwrap();
    let b = check_mujoco(
        &mj,
        &traj,
        &robot,
        &CheckOptions {
            stop_on_fall: false,
            ..CheckOptions::default()
        },
    )
    .unwrap();
    assert_eq!(a.fell_at_s, b.fell_at_s);
    assert_eq!(a.foot_slip_mm_max, b.foot_slip_mm_max);
    assert_eq!(a.tracking_error_deg_max, b.tracking_error_deg_max);
    assert_eq!(a.failures, b.failures);
}

#[test]
fn an_arm_driven_into_the_torso_is_a_named_self_contact() {
    let mj = mujoco();
    let robot = Robot::load("op3").unwrap();
    let j = robot
        .joints
        .iter()
        .position(|j| j.name == "l_sho_roll")
        .unwrap();
    let (lo, hi) = robot.joints[j].limits_rad;
    // One end of the shoulder's roll range swings the left arm across the chest; which end
    // depends on the axis convention, so try both: one must touch, and be named.
    let mut found = None;
    for end in [lo, hi] {
        let n = 90;
        let angles: Vec<Vec<f64>> = (0..n)
            .map(|i| {
                let mut q = robot.rest_pose.clone();
                let s = (i as f64 / 45.0).min(1.0);
                q[j] += (end - q[j]) * s * s * (3.0 - 2.0 * s);
                q
            })
            .collect();
        let r = check_mujoco(
            &mj,
            &common::planted(&robot, angles, 30.0),
            &robot,
            &CheckOptions::default(),
        )
        .unwrap();
        if r.self_collision_contacts > 0 {
            found = Some(r);
        }
    }
    let r = found.expect("the left arm at either roll limit touches nothing");
    assert!(!r.passed);
    assert!(!r.self_collision_events.is_empty(), "{r:#?}");
    assert!(
        r.self_collision_events.len() <= r.self_collision_contacts,
        "{r:#?}"
    );
    let first = &r.self_collision_events[0];
    // "A / B at T s": a left-arm link against another link, after the arm started moving.
    assert!(first.contains(" / ") && first.contains("l_"), "{first}");
    let t: f64 = first
        .rsplit(" at ")
        .next()
        .unwrap()
        .trim_end_matches(" s")
        .parse()
        .unwrap();
    assert!(t > 0.0 && t <= 3.0, "{first}");
    let line = r
        .failures
        .iter()
        .find(|f| f.contains("self-collision"))
        .unwrap();
    assert!(line.contains(first.as_str()), "{line}");
}
