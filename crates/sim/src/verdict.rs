//! The dance gate: the check's own criteria plus the retargeter's hard constraints. A
//! violation of the latter means the retargeter's safety net failed, which no check may
//! wave through, whichever backend ran.

use crate::Report;
use dancebot_retarget::RetargetReport;
use serde::Serialize;

/// Whether a retargeted, checked dance may be played, and why not.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Verdict {
    pub passed: bool,
    /// Why the gate failed, one line per criterion (the check's failures first); empty
    /// when it passed.
    pub failures: Vec<String>,
}

/// Folds the retarget report's hard constraints (joint limits, servo speed and
/// acceleration, self-collision margin) into the check `report`'s verdict.
pub fn verdict(retarget: &RetargetReport, report: &Report) -> Verdict {
    let mut failures = report.failures.clone();
    let r = retarget;
    for (count, what) in [
        (r.figures.joint_limit_violations, "joint-limit violations"),
        (r.figures.speed_violations, "servo-speed violations"),
        (r.figures.accel_violations, "servo-acceleration violations"),
        (
            r.figures.self_collision_frames,
            "frames with links closer than the self-collision margin",
        ),
    ] {
        if count > 0 {
            failures.push(format!("{count} {what} in the trajectory"));
        }
    }
    Verdict {
        passed: report.passed && failures.is_empty(),
        failures,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Backend, Thresholds};
    use dancebot_motion::{Motion, MotionFormat};
    use dancebot_retarget::{retarget, RetargetOptions, Robot};

    /// A real retarget report: the SMPL-X rest pose standing still for one second on op3.
    fn clean_retarget() -> RetargetReport {
        let m = Motion {
            fps: 30.0,
            poses: vec![[[0.0; 3]; 52]; 30],
            trans: vec![[0.0; 3]; 30],
            contacts: Vec::new(),
            format: MotionFormat::Generated {
                generator: "verdict test".into(),
            },
        };
        let robot = Robot::load("op3").unwrap();
        retarget(&m.segment_view(), &robot, &RetargetOptions::default())
            .unwrap()
            .report
    }

    fn check_report(passed: bool, failures: &[&str]) -> Report {
        let mut r = Report::new(Backend::Builtin, "op3", 30, 1.0, &Thresholds::default());
        r.passed = passed;
        r.failures = failures.iter().map(|s| s.to_string()).collect();
        r
    }

    #[test]
    fn a_clean_dance_that_passed_its_check_passes() {
        let rt = clean_retarget();
        assert_eq!(
            (
                rt.figures.joint_limit_violations,
                rt.figures.speed_violations,
                rt.figures.accel_violations
            ),
            (0, 0, 0)
        );
        assert_eq!(rt.figures.self_collision_frames, 0);
        let v = verdict(&rt, &check_report(true, &[]));
        assert_eq!(
            v,
            Verdict {
                passed: true,
                failures: vec![]
            }
        );
    }

    #[test]
    fn the_check_failures_come_first_and_fail_the_dance() {
        let v = verdict(
            &clean_retarget(),
            &check_report(false, &["fell at 3.20 s (tilt 61.0°)"]),
        );
        assert!(!v.passed);
        assert_eq!(v.failures, ["fell at 3.20 s (tilt 61.0°)"]);
    }

    #[test]
    fn retarget_violations_fail_a_passed_check_one_line_each() {
        let mut rt = clean_retarget();
        rt.figures.joint_limit_violations = 3;
        rt.figures.accel_violations = 1;
        rt.figures.self_collision_frames = 7;
        let v = verdict(&rt, &check_report(true, &[]));
        assert!(!v.passed);
        assert_eq!(
            v.failures,
            [
                "3 joint-limit violations in the trajectory",
                "1 servo-acceleration violations in the trajectory",
                "7 frames with links closer than the self-collision margin in the trajectory",
            ]
        );
        rt.figures.joint_limit_violations = 0;
        rt.figures.accel_violations = 0;
        rt.figures.self_collision_frames = 0;
        rt.figures.speed_violations = 2;
        let v = verdict(&rt, &check_report(false, &["x"]));
        assert_eq!(
            v.failures,
            ["x", "2 servo-speed violations in the trajectory"]
        );
    }
}
