//! The built-in check: kinematic and quasi-static, no MuJoCo. Joint limits and speed
//! against the servo table (with the joint to blame); acceleration, planted-foot slip,
//! floor penetration, centre-of-mass margin and capsule self-collision from
//! `dancebot_retarget::check` (one implementation of those, shared with the retargeter);
//! the zero-moment point (cart-table model on the COM path) against the stance feet, since
//! a COM inside the feet can still tip the robot when it accelerates; static gravity torque
//! per joint from the URDF masses against the servo's stall torque.

use dancebot_retarget::geometry::{convex_hull, signed_distance};
use std::time::Instant;

use dancebot_retarget::external::nalgebra::{Point2, Point3, Vector3};
use dancebot_retarget::{RetargetOptions, Robot, Trajectory};

use crate::physics::check_columns;
use crate::report::{Backend, Report, Thresholds};
use crate::SimError;

/// Feet closer than this to the floor count as support when no stance flag is set (m).
const SUPPORT_HEIGHT_M: f64 = 0.005;

/// Model link index of each foot.
fn foot_links(robot: &Robot) -> Result<[usize; 2], SimError> {
    let foot = |s: usize| {
        robot
            .model
            .link(&robot.feet[s].link)
            .ok_or_else(|| SimError::Model {
                what: robot.urdf_path.display().to_string(),
                problem: format!("foot link {:?} is not in the URDF", robot.feet[s].link),
            })
    };
    Ok([foot(0)?, foot(1)?])
}

/// Run the built-in check.
pub fn check_builtin(
    traj: &Trajectory,
    robot: &Robot,
    thresholds: &Thresholds,
) -> Result<Report, SimError> {
    let wall = Instant::now();
    check_columns(traj, robot)?;
    let feet = foot_links(robot)?;
    let t = thresholds;
    let n = traj.frames();
    let mut r = Report::new(Backend::Builtin, &robot.name, n, traj.duration_s(), t);

    // Limits, speed and acceleration per joint.
    let tol = t.joint_limit_tolerance_deg.to_radians();
    let (mut violations, mut excess_max) = (0usize, 0.0f64);
    let mut speed_max = 0.0f64;
    let mut worst = [None::<(f64, usize)>; 3];
    let note = |slot: &mut Option<(f64, usize)>, v: f64, j: usize| {
        if slot.is_none_or(|(b, _)| v > b) {
            *slot = Some((v, j));
        }
    };
    for (j, spec) in robot.joints.iter().enumerate() {
        let (lo, hi) = spec.limits_rad;
        let v_lim = robot.no_load_speed_rad_s(j);
        for i in 0..n {
            let q = traj.angles[i][j];
            let ex = (lo - q).max(q - hi);
            if ex > tol {
                violations += 1;
                excess_max = excess_max.max(ex.to_degrees());
                note(&mut worst[0], ex, j);
            }
            if i + 1 < n {
                let s = (traj.angles[i + 1][j] - q).abs() * traj.fps / v_lim;
                speed_max = speed_max.max(s);
                note(&mut worst[1], s, j);
            }
        }
    }

    let fig = builtin_figures(traj, robot);

    // Per frame: tilt and static gravity torque.
    let stall: Vec<f64> = robot
        .joints
        .iter()
        .map(|s| s.servo.torque_at(robot.supply_voltage_v))
        .collect();
    let (mut tilt_max, mut torque_max, mut zmp_min) = (0.0f64, 0.0f64, f64::INFINITY);
    // Cart-table ZMP from the COM path; accelerations over ±40 ms so frame noise does not
    // pass for dynamics.
    let com: Vec<Point3<f64>> = (0..n)
        .map(|i| robot.com(&traj.base_pose(i), &traj.angles[i]))
        .collect();
    let k = ((0.04 * traj.fps).round() as usize).max(1);
    let h = k as f64 / traj.fps;
    for i in 0..n {
        let base = traj.base_pose(i);
        let poses = robot.fk(&base, &traj.angles[i]);
        let up = base.rotation * Vector3::z();
        tilt_max = tilt_max.max(up.z.clamp(-1.0, 1.0).acos().to_degrees());
        let mut stance = traj.stance[i];
        if !stance[0] && !stance[1] {
            // No planted foot flagged: whatever sole is on the floor carries the robot.
            for s in 0..2 {
                stance[s] = robot
                    .sole_corners(&poses[feet[s]], s)
                    .iter()
                    .any(|c| c.z < SUPPORT_HEIGHT_M);
            }
        }

        let support: Vec<Point2<f64>> = (0..2)
            .filter(|&s| stance[s])
            .flat_map(|s| {
                robot
                    .sole_corners(&poses[feet[s]], s)
                    .map(|c| Point2::new(c.x, c.y))
            })
            .collect();
        let acc = if i >= k && i + k < n {
            (com[i + k].coords - 2.0 * com[i].coords + com[i - k].coords) / (h * h)
        } else {
            Vector3::zeros()
        };
        let zmp = Point2::new(com[i].x, com[i].y) - acc.xy() * (com[i].z / (9.81 + acc.z).max(0.1));
        zmp_min = zmp_min.min(signed_distance(&convex_hull(&support), &zmp));

        // Static torque against the servo's stall torque.
        let tau = robot.gravity_torques(&poses, stance);
        for (j, t) in tau.iter().enumerate() {
            let frac = t.abs() / stall[j];
            torque_max = torque_max.max(frac);
            note(&mut worst[2], frac, j);
        }
    }

    r.max_tilt_deg = Some(tilt_max);
    r.foot_slip_mm_max = fig.foot_slip_mm_max;
    r.self_collision_contacts = fig.self_collision_frames;
    r.joint_limit_violations = Some(violations);
    r.joint_limit_excess_deg_max = Some(excess_max);
    r.speed_fraction_max = Some(speed_max);
    r.accel_fraction_max = Some(fig.accel_fraction_max);
    // No support at all comes back as -1 m, which the threshold catches.
    r.com_margin_mm_min = Some(fig.com_margin_mm_min);
    r.penetration_mm_max = Some(fig.penetration_mm_max);
    r.zmp_margin_mm_min = Some(zmp_min.max(-1.0) * 1000.0);
    r.gravity_torque_fraction_max = Some(torque_max);
    let labels = ["limit", "speed", "gravity torque"];
    r.worst_joints = worst
        .iter()
        .zip(labels)
        .filter_map(|(w, l)| w.map(|(_, j)| format!("{l}: {}", robot.joints[j].name)))
        .collect();
    r.realtime_factor = traj.duration_s() / wall.elapsed().as_secs_f64().max(1e-9);
    r.judge();
    Ok(r)
}

/// Planted feet, penetration, COM margin and self-collision: the retargeter's own figures
/// (its capsules and support polygon), judged at the servo's full limits, as the built-in
/// check judges them.
pub(crate) fn builtin_figures(traj: &Trajectory, robot: &Robot) -> dancebot_retarget::CheckFigures {
    let ro = RetargetOptions {
        speed_fraction: 1.0,
        accel_fraction: 1.0,
        min_link_distance_m: 0.0,
        ..RetargetOptions::default()
    };
    dancebot_retarget::check(traj, robot, &ro)
}
