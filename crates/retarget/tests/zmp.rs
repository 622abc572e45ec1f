//! Dynamic balance: the cart-table zero-moment point stays inside the support polygon.

use crate::synth::{clip, Dance};
use dancebot_retarget::external::nalgebra::{Point2, Point3};
use dancebot_retarget::geometry::{convex_hull, signed_distance};
use dancebot_retarget::{check, retarget, zmp_margins, RetargetOptions, Robot};

fn square(half: f64) -> Vec<Point2<f64>> {
    convex_hull(&[
        Point2::new(-half, -half),
        Point2::new(half, -half),
        Point2::new(half, half),
        Point2::new(-half, half),
    ])
}

#[test]
fn zmp_follows_the_cart_table_model() {
    let fps = 50.0;
    let z = 0.25;
    // At rest over the middle of a 10 cm square: the ZMP is the COM, 5 cm inside.
    let still: Vec<Point3<f64>> = (0..50).map(|_| Point3::new(0.0, 0.0, z)).collect();
    let poly = vec![square(0.05); 50];
    for m in zmp_margins(&still, &poly, fps) {
        assert!((m - 0.05).abs() < 1e-12, "{m}");
    }
    // Accelerating at a along x: the ZMP sits z/g·a behind the COM (here 8 cm, outside).
    let a = 0.08 * 9.81 / z;
    let moving: Vec<Point3<f64>> = (0..50)
        .map(|i| {
            let t = i as f64 / fps;
            Point3::new(0.5 * a * (t * t - 0.25), 0.0, z)
        })
        .collect();
    let m = zmp_margins(&moving, &poly, fps);
    // Frame 25 (t = 0.5 s): COM at x = 0, ZMP 8 cm behind it, 3 cm outside the square.
    let want = 0.05 - 0.08;
    assert!((m[25] - want).abs() < 1e-9, "{} vs {want}", m[25]);
    assert!(m[25] < 0.0);
    // The first and last 40 ms carry no acceleration estimate.
    let at0 = signed_distance(&poly[0], &Point2::new(moving[0].x, moving[0].y)).max(-1.0);
    assert_eq!(m[0], at0);
}

#[test]
fn demo_like_dances_keep_the_zmp_inside_on_both_robots() {
    // Fast popping-like arms, quick sway and squats, and alternating steps: the kind of
    // clip `dancebot dance --demo` feeds the retargeter.
    let dances = [
        Dance {
            fps: 30.0,
            seconds: 10.0,
            arm_amp: 1.0,
            arm_hz: 2.0,
            squat_m: 0.08,
            squat_hz: 1.0,
            sway_m: 0.08,
            sway_hz: 1.0,
            twist: 0.3,
            step_every_s: 1.0,
            step_s: 0.4,
            step_m: 0.15,
            ..Default::default()
        },
        Dance {
            fps: 30.0,
            seconds: 8.0,
            sway_m: 0.12,
            sway_hz: 2.0,
            squat_m: 0.12,
            squat_hz: 2.0,
            ..Default::default()
        },
    ];
    for robot in ["op3", "sts18"] {
        let r = Robot::load(robot).unwrap();
        for (k, d) in dances.iter().enumerate() {
            let o = RetargetOptions::default();
            let out = retarget(&clip(d), &r, &o).unwrap();
            let rep = &out.report;
            eprintln!(
                "{robot} dance {k}: zmp_min {:.1} mm com_min {:.1} mm steps {}/{} why {:?}",
                rep.figures.zmp_margin_mm_min,
                rep.figures.com_margin_mm_min,
                rep.steps_kept,
                rep.steps_detected,
                rep.lower_body_limits
            );
            assert!(
                rep.figures.zmp_margin_mm_min >= 0.0,
                "{robot} dance {k}: ZMP {:.1} mm outside",
                -rep.figures.zmp_margin_mm_min
            );
            // The report's figure is the independent check of the written trajectory.
            let fig = check(&out.trajectory, &r, &o);
            assert_eq!(fig.zmp_margin_mm_min, rep.figures.zmp_margin_mm_min);
            assert!(fig.zmp_margin_per_frame.iter().all(|&m| m >= 0.0));
            assert_eq!(
                rep.figures.joint_limit_violations
                    + rep.figures.speed_violations
                    + rep.figures.accel_violations,
                0
            );
            assert!(rep.figures.foot_slip_mm_max <= 5.0 && rep.figures.com_margin_mm_min >= 0.0);
        }
    }
}
