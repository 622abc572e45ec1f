//! The built-in check: kinematic and quasi-static, no MuJoCo. Joint limits, speed and
//! acceleration against the servo table; centre-of-mass margin over the stance feet; foot
//! slip and floor penetration from forward kinematics; static gravity torque per joint
//! from the URDF masses against the servo's stall torque at the profile's voltage.

use std::time::Instant;

use dancebot_retarget::external::nalgebra::{
    Isometry3, Point2, Point3, Translation3, UnitQuaternion, Vector3,
};
use dancebot_retarget::{Robot, Trajectory};

use crate::mjcf::urdf_text;
use crate::physics::check_columns;
use crate::report::{Backend, Report, Thresholds};
use crate::SimError;

/// Feet closer than this to the floor count as support when no stance flag is set (m).
const SUPPORT_HEIGHT_M: f64 = 0.005;

/// Mass properties and joint axes read from the URDF, indexed for the torque sums.
struct MassModel {
    /// Link names with mass (kg) and centre of mass in the link frame.
    links: Vec<(String, f64, Point3<f64>)>,
    /// Per profile joint: child link index and axis in the child (joint) frame.
    joints: Vec<(usize, Vector3<f64>)>,
    /// `below[j][l]`: link l is in the subtree moved by profile joint j.
    below: Vec<Vec<bool>>,
    /// Index of each foot link.
    feet: [usize; 2],
}

impl MassModel {
    fn new(robot: &Robot) -> Result<MassModel, SimError> {
        let text = urdf_text(robot)?;
        let what = robot.urdf_path.display().to_string();
        let urdf = urdf_rs::read_from_string(&text).map_err(|e| SimError::Model {
            what: what.clone(),
            problem: e.to_string(),
        })?;
        let links: Vec<(String, f64, Point3<f64>)> = urdf
            .links
            .iter()
            .map(|l| {
                (
                    l.name.clone(),
                    l.inertial.mass.value,
                    Point3::from(l.inertial.origin.xyz.0),
                )
            })
            .collect();
        let idx = |n: &str| links.iter().position(|l| l.0 == n);
        let parent = |l: usize| -> Option<usize> {
            urdf.joints
                .iter()
                .find(|j| j.child.link == links[l].0)
                .and_then(|j| idx(&j.parent.link))
        };
        let mut joints = Vec::new();
        let mut below = Vec::new();
        for spec in &robot.joints {
            let j = urdf
                .joints
                .iter()
                .find(|j| j.name == spec.name)
                .ok_or_else(|| SimError::Model {
                    what: what.clone(),
                    problem: format!("joint {:?} is not in the URDF", spec.name),
                })?;
            let child = idx(&j.child.link).ok_or_else(|| SimError::Model {
                what: what.clone(),
                problem: format!("no link {:?}", j.child.link),
            })?;
            joints.push((child, Vector3::from(j.axis.xyz.0).normalize()));
            let under: Vec<bool> = (0..links.len())
                .map(|l| {
                    let mut cur = Some(l);
                    while let Some(c) = cur {
                        if c == child {
                            return true;
                        }
                        cur = parent(c);
                    }
                    false
                })
                .collect();
            below.push(under);
        }
        let foot = |s: usize| {
            idx(&robot.feet[s].link).ok_or_else(|| SimError::Model {
                what: what.clone(),
                problem: format!("foot link {:?} is not in the URDF", robot.feet[s].link),
            })
        };
        Ok(MassModel {
            feet: [foot(0)?, foot(1)?],
            links,
            joints,
            below,
        })
    }
}

fn cross(o: &Point2<f64>, a: &Point2<f64>, b: &Point2<f64>) -> f64 {
    (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x)
}

/// Convex hull, counter-clockwise (Andrew's monotone chain).
fn convex_hull(points: &[Point2<f64>]) -> Vec<Point2<f64>> {
    let mut p: Vec<Point2<f64>> = points.to_vec();
    p.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    if p.len() < 3 {
        return p;
    }
    let mut hull: Vec<Point2<f64>> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &Point2<f64>>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for q in iter {
            while hull.len() >= start + 2
                && cross(&hull[hull.len() - 2], &hull[hull.len() - 1], q) <= 0.0
            {
                hull.pop();
            }
            hull.push(*q);
        }
        hull.pop();
    }
    hull
}

/// Signed distance from `x` to the boundary of a CCW convex polygon: positive inside.
fn signed_distance(poly: &[Point2<f64>], x: &Point2<f64>) -> f64 {
    let n = poly.len();
    if n == 0 {
        return f64::NEG_INFINITY;
    }
    let mut inside = n >= 3;
    let mut best = f64::INFINITY;
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        if cross(&a, &b, x) < 0.0 {
            inside = false;
        }
        let ab = b - a;
        let t = if ab.norm_squared() > 0.0 {
            ((x - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0)
        } else {
            0.0
        };
        best = best.min((x - (a + ab * t)).norm());
    }
    if inside {
        best
    } else {
        -best
    }
}

fn base_pose(traj: &Trajectory, i: usize) -> Isometry3<f64> {
    let p = traj.base_position[i];
    let q = traj.base_orientation[i];
    let rot = UnitQuaternion::from_quaternion(
        dancebot_retarget::external::nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]),
    );
    Isometry3::from_parts(Translation3::new(p[0], p[1], p[2]), rot)
}

/// Run the built-in check.
pub fn check_builtin(
    traj: &Trajectory,
    robot: &Robot,
    thresholds: &Thresholds,
) -> Result<Report, SimError> {
    let wall = Instant::now();
    check_columns(traj, robot)?;
    let mm = MassModel::new(robot)?;
    let t = thresholds;
    let n = traj.frames();
    let nj = robot.joints.len();
    let mut r = Report::new(Backend::Builtin, &robot.name, n, traj.duration_s(), t);

    // Limits, speed and acceleration per joint.
    let tol = t.joint_limit_tolerance_deg.to_radians();
    let (mut violations, mut excess_max) = (0usize, 0.0f64);
    let (mut speed_max, mut accel_max) = (0.0f64, 0.0f64);
    let mut worst = [None::<(f64, usize)>; 3];
    let note = |slot: &mut Option<(f64, usize)>, v: f64, j: usize| {
        if slot.is_none_or(|(b, _)| v > b) {
            *slot = Some((v, j));
        }
    };
    for (j, spec) in robot.joints.iter().enumerate() {
        let (lo, hi) = spec.limits_rad;
        let v_lim = robot.no_load_speed_rad_s(j);
        let a_lim = spec.servo.max_accel_rad_s2;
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
            if i + 2 < n {
                let a = (traj.angles[i + 2][j] - 2.0 * traj.angles[i + 1][j] + q).abs()
                    * traj.fps
                    * traj.fps
                    / a_lim;
                accel_max = accel_max.max(a);
            }
        }
    }

    // Per frame: COM margin, slip, penetration, tilt, gravity torque.
    let g = Vector3::new(0.0, 0.0, -9.81);
    let stall: Vec<f64> = robot
        .joints
        .iter()
        .map(|s| s.servo.torque_at(robot.supply_voltage_v))
        .collect();
    let (mut margin_min, mut pen_max, mut tilt_max, mut torque_max) =
        (f64::INFINITY, 0.0f64, 0.0f64, 0.0f64);
    let mut slip_max = 0.0f64;
    let mut anchor: [Option<Point2<f64>>; 2] = [None, None];
    let mut poses: Vec<Isometry3<f64>> = vec![Isometry3::identity(); mm.links.len()];
    for i in 0..n {
        let base = base_pose(traj, i);
        let q = &traj.angles[i];
        for (l, (name, _, _)) in mm.links.iter().enumerate() {
            poses[l] = robot.link_pose(&base, q, name).unwrap_or(base);
        }
        let corners: [[Point3<f64>; 4]; 2] = [
            robot.sole_corners(&poses[mm.feet[0]], 0),
            robot.sole_corners(&poses[mm.feet[1]], 1),
        ];
        let up = base.rotation * Vector3::z();
        tilt_max = tilt_max.max(up.z.clamp(-1.0, 1.0).acos().to_degrees());
        for c in corners.iter().flatten() {
            pen_max = pen_max.max(-c.z * 1000.0);
        }
        let mut stance = traj.stance[i];
        if !stance[0] && !stance[1] {
            for s in 0..2 {
                stance[s] = corners[s].iter().any(|c| c.z < SUPPORT_HEIGHT_M);
            }
        }
        let support: Vec<Point2<f64>> = (0..2)
            .filter(|&s| stance[s])
            .flat_map(|s| corners[s].iter().map(|c| Point2::new(c.x, c.y)))
            .collect();
        let com = robot.com(&base, q);
        margin_min = margin_min.min(signed_distance(
            &convex_hull(&support),
            &Point2::new(com.x, com.y),
        ));

        for s in 0..2 {
            let c = corners[s].iter().fold(Point2::origin(), |acc, p| {
                acc + Vector3::new(p.x, p.y, 0.0).xy() / 4.0
            });
            if traj.stance[i][s] {
                match anchor[s] {
                    None => anchor[s] = Some(c),
                    Some(a) => slip_max = slip_max.max((c - a).norm() * 1000.0),
                }
            } else {
                anchor[s] = None;
            }
        }

        // Static torque: a joint carries what hangs below it, or, on a stance leg, the
        // rest of the robot (shared between both legs in double support).
        let n_stance = stance.iter().filter(|&&s| s).count();
        for (j, (child, axis_local)) in mm.joints.iter().enumerate() {
            let below = &mm.below[j];
            let carries_foot = (0..2).any(|s| stance[s] && below[mm.feet[s]]);
            let origin = poses[*child].translation.vector;
            let axis = poses[*child].rotation * axis_local;
            let mut tau = Vector3::zeros();
            for (l, (_, m, com_l)) in mm.links.iter().enumerate() {
                if below[l] != carries_foot {
                    let p = poses[l] * com_l;
                    tau += (p.coords - origin).cross(&(g * *m));
                }
            }
            let share = if carries_foot && n_stance == 2 {
                0.5
            } else {
                1.0
            };
            let frac = (axis.dot(&tau) * share).abs() / stall[j];
            torque_max = torque_max.max(frac);
            note(&mut worst[2], frac, j);
        }
    }
    let _ = nj;

    r.max_tilt_deg = Some(tilt_max);
    r.foot_slip_mm_max = slip_max;
    r.joint_limit_violations = Some(violations);
    r.joint_limit_excess_deg_max = Some(excess_max);
    r.speed_fraction_max = Some(speed_max);
    r.accel_fraction_max = Some(accel_max);
    r.com_margin_mm_min = Some(if margin_min.is_finite() {
        margin_min * 1000.0
    } else {
        f64::NAN
    });
    r.penetration_mm_max = Some(pen_max);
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn signed_distance_is_positive_inside_a_square() {
        let sq = convex_hull(&[
            Point2::new(0.0, 0.0),
            Point2::new(1.0, 0.0),
            Point2::new(1.0, 1.0),
            Point2::new(0.0, 1.0),
            Point2::new(0.5, 0.5),
        ]);
        assert_eq!(sq.len(), 4);
        assert!((signed_distance(&sq, &Point2::new(0.5, 0.5)) - 0.5).abs() < 1e-12);
        assert!((signed_distance(&sq, &Point2::new(0.5, 0.9)) - 0.1).abs() < 1e-12);
        assert!((signed_distance(&sq, &Point2::new(2.0, 0.5)) + 1.0).abs() < 1e-12);
    }
}
