//! The physical check of a trajectory on a robot ([`check`]), from the trajectory alone
//! (forward kinematics from its base poses and angles), never from solver state.

use crate::collide::{self, Collider};
use crate::filter::{torque_fraction, torque_model};
use crate::geometry::{convex_hull, signed_distance};
use crate::options::RetargetOptions;
use crate::report::CheckFigures;
use crate::robot::Robot;
use crate::stance::{LimbPaths, Stance};
use crate::trajectory::Trajectory;
use nalgebra::{Point2, Point3};

/// Checks a trajectory against the robot: limits, speeds, accelerations (bounds from
/// `o`), planted feet (slip, flatness), ground penetration, COM margin, self-collision.
/// The trajectory's joint columns must be the robot's joints in profile order.
pub fn check(t: &Trajectory, robot: &Robot, o: &RetargetOptions) -> CheckFigures {
    let joints = joint_figures(t, robot, o);
    let poses = pose_figures(t, robot, o);
    CheckFigures {
        joint_limit_violations: joints.limit_violations,
        speed_violations: joints.speed_violations,
        accel_violations: joints.accel_violations,
        speed_fraction_max: joints.speed_fraction_max,
        accel_fraction_max: joints.accel_fraction_max,
        torque_fraction_max: joints.torque_fraction_max,
        torque_frames: joints.torque_frames,
        foot_slip_mm_max: poses.slip_mm,
        penetration_mm_max: poses.penetration_mm.max(0.0),
        stance_height_mm_max: poses.flat_mm,
        com_margin_mm_min: poses
            .com_margins
            .iter()
            .cloned()
            .fold(f64::INFINITY, f64::min)
            * 1000.0,
        com_margin_per_frame: poses.com_margins,
        zmp_margin_mm_min: poses
            .zmp_margins
            .iter()
            .cloned()
            .fold(f64::INFINITY, f64::min)
            * 1000.0,
        zmp_margin_per_frame: poses.zmp_margins,
        self_collision_frames: poses.collision_frames,
        link_distance_mm_min: if poses.min_distance_m.is_finite() {
            poses.min_distance_m
        } else {
            0.0
        } * 1000.0,
        closest_links: poses.closest_links,
    }
}

/// What the joint angles alone say: limits, speed, acceleration, torque fraction.
struct JointFigures {
    limit_violations: usize,
    speed_violations: usize,
    accel_violations: usize,
    speed_fraction_max: f64,
    accel_fraction_max: f64,
    torque_fraction_max: f64,
    torque_frames: usize,
}

fn joint_figures(t: &Trajectory, robot: &Robot, o: &RetargetOptions) -> JointFigures {
    let n = t.frames();
    let dt = 1.0 / t.fps;
    let nj = robot.joints.len();
    let vmax: Vec<f64> = robot
        .joints
        .iter()
        .map(|j| j.servo.speed_at(robot.supply_voltage_v) * o.speed_fraction)
        .collect();
    let amax: Vec<f64> = robot
        .joints
        .iter()
        .map(|j| j.servo.max_accel_rad_s2 * o.accel_fraction)
        .collect();
    let (mut lv, mut sv, mut av) = (0, 0, 0);
    let (mut sr, mut ar): (f64, f64) = (0.0, 0.0);
    let (v0, a0) = torque_model(robot);
    let (mut tmax, mut tframes): (f64, usize) = (0.0, 0);
    for i in 0..n {
        let mut over = false;
        for j in 0..nj.min(t.angles[i].len()) {
            let (l, u) = robot.joints[j].limits_rad;
            let x = t.angles[i][j];
            if x < l - 1e-9 || x > u + 1e-9 {
                lv += 1;
            }
            if i >= 1 {
                let r = (x - t.angles[i - 1][j]).abs() / dt / vmax[j];
                sr = sr.max(r);
                if r > 1.0 + 1e-6 {
                    sv += 1;
                }
            }
            if i >= 1 && i + 1 < n {
                let a = (t.angles[i + 1][j] - 2.0 * x + t.angles[i - 1][j]).abs() / (dt * dt);
                let r = a / amax[j];
                ar = ar.max(r);
                if r > 1.0 + 1e-6 {
                    av += 1;
                }
                let v = (t.angles[i + 1][j] - t.angles[i - 1][j]) / (2.0 * dt);
                let f = torque_fraction(v, a, v0[j], a0[j]);
                tmax = tmax.max(f);
                over |= o.torque_budget > 0.0 && f > o.torque_budget + 1e-6;
            }
        }
        tframes += over as usize;
    }
    JointFigures {
        limit_violations: lv,
        speed_violations: sv,
        accel_violations: av,
        speed_fraction_max: sr,
        accel_fraction_max: ar,
        torque_fraction_max: tmax,
        torque_frames: tframes,
    }
}

/// The collider the check uses: the robot's capsules, pairs touching in the zero pose or
/// the nominal stance (from `o`'s limit margin and crouch) left out; `None` where the
/// robot's chains are too long for the IK that finds the nominal stance.
fn check_collider(robot: &Robot, o: &RetargetOptions) -> Option<Collider> {
    let paths = LimbPaths::new(robot).ok()?;
    let stance = Stance::new(robot, &paths, o.limit_margin_rad, o.crouch);
    let [p0, pn] = stance.pose_samples(&robot.model);
    Some(collide::robot_collider(
        robot,
        &[&p0, &pn],
        o.min_link_distance_m,
    ))
}

/// What the link poses say: feet, ground, balance, self-collision.
struct PoseFigures {
    slip_mm: f64,
    penetration_mm: f64,
    flat_mm: f64,
    com_margins: Vec<f64>,
    zmp_margins: Vec<f64>,
    collision_frames: usize,
    min_distance_m: f64,
    closest_links: Option<(String, String)>,
}

fn pose_figures(t: &Trajectory, robot: &Robot, o: &RetargetOptions) -> PoseFigures {
    let m = &robot.model;
    let c = &robot.chains;
    let n = t.frames();
    let collider = check_collider(robot, o);
    let mut f = PoseFigures {
        slip_mm: 0.0,
        penetration_mm: 0.0,
        flat_mm: 0.0,
        com_margins: Vec::with_capacity(n),
        zmp_margins: Vec::new(),
        collision_frames: 0,
        min_distance_m: f64::INFINITY,
        closest_links: None,
    };
    let mut anchor: [Option<[Point3<f64>; 4]>; 2] = [None, None];
    let mut coms = Vec::with_capacity(n);
    let mut hulls = Vec::with_capacity(n);
    for i in 0..n {
        let poses = m.fk(&t.base_pose(i), &t.angles[i]);
        let corners = [
            c.feet[0].corners(&poses[c.feet[0].link]),
            c.feet[1].corners(&poses[c.feet[1].link]),
        ];
        let low = lowest_point(robot, &poses, &corners);
        f.penetration_mm = f.penetration_mm.max(-low * 1000.0);
        let mut pts = Vec::new();
        for s in 0..2 {
            if t.stance[i][s] {
                for p in &corners[s] {
                    f.flat_mm = f.flat_mm.max(p.z.abs() * 1000.0);
                    pts.push(Point2::new(p.x, p.y));
                }
                match &anchor[s] {
                    Some(a) => {
                        for (p, q) in corners[s].iter().zip(a) {
                            f.slip_mm = f
                                .slip_mm
                                .max(((p.x - q.x).powi(2) + (p.y - q.y).powi(2)).sqrt() * 1000.0);
                        }
                    }
                    None => anchor[s] = Some(corners[s]),
                }
            } else {
                anchor[s] = None;
            }
        }
        let com = m.com(&poses);
        let hull = convex_hull(&pts);
        f.com_margins
            .push(signed_distance(&hull, &Point2::new(com.x, com.y)).max(-1.0));
        coms.push(com);
        hulls.push(hull);
        if let Some(col) = &collider {
            let (d, pair) = col.min_distance(&poses);
            if d < f.min_distance_m {
                f.min_distance_m = d;
                f.closest_links = pair.map(|(i, j)| {
                    (
                        m.links[col.caps[i].link].name.clone(),
                        m.links[col.caps[j].link].name.clone(),
                    )
                });
            }
            if d < o.min_link_distance_m - 1e-4 {
                f.collision_frames += 1;
            }
        }
    }
    f.zmp_margins = zmp_margins(&coms, &hulls, t.fps);
    f
}

/// Height of the lowest sole corner or link capsule point (not counting the feet's own
/// capsules) in one pose.
fn lowest_point(
    robot: &Robot,
    poses: &[nalgebra::Isometry3<f64>],
    corners: &[[Point3<f64>; 4]; 2],
) -> f64 {
    let m = &robot.model;
    let c = &robot.chains;
    let foot_links = [c.feet[0].link, c.feet[1].link];
    let mut low = f64::INFINITY;
    for s in 0..2 {
        for p in &corners[s] {
            low = low.min(p.z);
        }
    }
    for (li, l) in m.links.iter().enumerate() {
        if foot_links.contains(&li) {
            continue;
        }
        for cap in &l.capsules {
            low = low
                .min((poses[li] * cap.a).z - cap.radius)
                .min((poses[li] * cap.b).z - cap.radius);
        }
    }
    low
}

/// Half-width (frames) of the central difference used for the COM acceleration: ±40 ms,
/// as the simulator's built-in check, so frame noise does not pass for dynamics.
pub(crate) fn zmp_half_width(fps: f64) -> usize {
    ((0.04 * fps).round() as usize).max(1)
}

/// Signed distance (m, positive inside, ≥ −1) of the cart-table zero-moment point
/// `zmp = com_xy − z/(g + a_z) · a_xy` inside each frame's support polygon; the COM
/// acceleration is a central difference over ±40 ms (zero on the first and last 40 ms).
/// The same model as `dancebot-sim`'s built-in check.
pub fn zmp_margins(com: &[Point3<f64>], support: &[Vec<Point2<f64>>], fps: f64) -> Vec<f64> {
    let n = com.len().min(support.len());
    let k = zmp_half_width(fps);
    let h = k as f64 / fps;
    (0..n)
        .map(|i| {
            let acc = if i >= k && i + k < n {
                (com[i + k].coords - 2.0 * com[i].coords + com[i - k].coords) / (h * h)
            } else {
                nalgebra::Vector3::zeros()
            };
            let zmp =
                Point2::new(com[i].x, com[i].y) - acc.xy() * (com[i].z / (9.81 + acc.z).max(0.1));
            signed_distance(&support[i], &zmp).max(-1.0)
        })
        .collect()
}
