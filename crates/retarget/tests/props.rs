//! Property tests: random and hostile synthetic motions always give a trajectory inside
//! the joint limits, speeds and accelerations (checked from the trajectory itself).

use crate::synth::{clip, Dance};
use dancebot_retarget::external::nalgebra::Vector3;
use dancebot_retarget::{check, retarget, RetargetOptions, Robot};
use proptest::prelude::*;
use std::sync::OnceLock;

fn robots() -> &'static [Robot; 2] {
    static R: OnceLock<[Robot; 2]> = OnceLock::new();
    R.get_or_init(|| [Robot::load("op3").unwrap(), Robot::load("sts18").unwrap()])
}

fn dance() -> impl Strategy<Value = Dance> {
    (
        (
            0.0f64..3.0,
            0.1f64..6.0,
            0.0f64..0.4,
            0.1f64..3.0,
            0.0f64..0.3,
        ),
        (
            0.0f64..1.5,
            0.0f64..2.0,
            0.0f64..0.5,
            any::<bool>(),
            0.0f64..0.05,
        ),
        (-2.0f64..2.0, -2.0f64..2.0, 0u64..1000, 0usize..2),
    )
        .prop_map(
            |(
                (arm_amp, arm_hz, squat_m, squat_hz, sway_m),
                (twist, step_every_s, step_m, flip, jitter),
                (tx, ty, seed, odd),
            )| Dance {
                fps: [24.0, 30.0, 60.0][seed as usize % 3],
                seconds: 1.2,
                arm_amp,
                arm_hz,
                squat_m,
                squat_hz,
                sway_m,
                sway_hz: 0.7,
                twist,
                step_every_s: if step_every_s < 0.5 {
                    0.0
                } else {
                    step_every_s
                },
                step_s: 0.35,
                step_m,
                teleport: Vector3::new(tx, ty, 0.0),
                flip_quaternions: flip,
                jitter_m: jitter,
                seed: seed * 2 + odd as u64,
                nan_at: None,
            },
        )
}

fn run(d: &Dance, robot: usize) -> Result<(), TestCaseError> {
    let r = &robots()[robot];
    let o = RetargetOptions {
        fps: 25.0,
        ..Default::default()
    };
    let out = retarget(&clip(d), r, &o).map_err(|e| TestCaseError::fail(e.to_string()))?;
    let f = check(&out.trajectory, r, &o);
    prop_assert_eq!(f.joint_limit_violations, 0);
    prop_assert_eq!(f.speed_violations, 0);
    prop_assert_eq!(f.accel_violations, 0);
    prop_assert!(out
        .trajectory
        .angles
        .iter()
        .flatten()
        .all(|v| v.is_finite()));
    Ok(())
}

// 10^4 whole-pipeline cases in CI (about 6 ms each), split across the two robots so the
// test harness runs them on both cores; 10^5 more under `--ignored`.
proptest! {
    #![proptest_config(ProptestConfig { cases: 5000, ..ProptestConfig::default() })]
    #[test]
    fn hostile_motions_stay_inside_limits_speeds_and_accelerations_op3(d in dance()) {
        run(&d, 0)?;
    }

    #[test]
    fn hostile_motions_stay_inside_limits_speeds_and_accelerations_sts18(d in dance()) {
        run(&d, 1)?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]
    #[test]
    fn nan_anywhere_is_an_error(d in dance(), at in 0usize..20) {
        let d = Dance { nan_at: Some(at), ..d };
        let r = &robots()[0];
        prop_assert!(retarget(&clip(&d), r, &RetargetOptions::default()).is_err());
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]
    /// Ticks ↔ radians: one place, exact inverse on the servo grid, for every joint.
    #[test]
    fn ticks_round_trip(tick in 0i32..4096, robot in 0usize..2, j in 0usize..18) {
        let r = &robots()[robot];
        let spec = &r.joints[j % r.joints.len()];
        prop_assert_eq!(spec.rad_to_ticks(spec.ticks_to_rad(tick)), tick);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 100_000, ..ProptestConfig::default() })]
    #[test]
    #[ignore]
    fn hostile_motions_many(d in dance(), robot in 0usize..2) {
        run(&d, robot)?;
    }
}
