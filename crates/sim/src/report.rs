//! `Report`: the one result format both checks write, with its pass/fail thresholds.

use serde::{Deserialize, Serialize};

/// Which check produced a report.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    Builtin,
    Mujoco,
}

/// Pass/fail limits. Every one is written into the report so a reader sees what was asked.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Thresholds {
    /// Fallen when the base drops below this fraction of its standing height.
    pub fall_height_fraction: f64,
    /// Fallen when the base tilts more than this (deg).
    pub fall_tilt_deg: f64,
    /// Most horizontal slip of a stance foot during one stance phase (mm), over at most the
    /// last `foot_slip_window_s` of the stance.
    pub foot_slip_mm_max: f64,
    /// Slip is measured from where the foot was this long ago, or from its touch-down if
    /// that is later (s). A foot that slides does so within seconds; past minutes of one
    /// stance, MuJoCo's soft contacts creep (`foot_creep_mm_per_min`, about 0.5 mm a minute
    /// on its stiffest contact, whatever the friction) and a 10-minute stance would fail on
    /// that alone. A creep faster than `foot_slip_mm_max` per window still fails.
    pub foot_slip_window_s: f64,
    /// Mean and worst gap between commanded and simulated joint angles (deg).
    pub tracking_error_deg_mean: f64,
    pub tracking_error_deg_max: f64,
    /// Largest allowed fraction of control ticks in which any actuator is at its force limit.
    pub torque_saturation_fraction: f64,
    /// Contacts between non-adjacent links, counted once per (pair, stance of contact).
    pub self_collision_contacts: usize,
    /// The centre of mass must stay at least this far inside the support polygon (mm).
    pub com_margin_mm_min: f64,
    /// The zero-moment point must stay at least this far inside the support polygon (mm).
    pub zmp_margin_mm_min: f64,
    /// Deepest a sole corner may sink below the floor (mm).
    pub penetration_mm_max: f64,
    /// Joint positions may pass their limits by this much (deg) before it counts (rounding).
    pub joint_limit_tolerance_deg: f64,
    /// Joint speed may reach this fraction of the servo's no-load speed.
    pub speed_fraction_max: f64,
    /// Peak joint acceleration as a fraction of the servo table's acceleration limit.
    pub accel_fraction_max: f64,
    /// Static gravity torque may reach this fraction of the servo's stall torque.
    pub gravity_torque_fraction_max: f64,
}

impl Default for Thresholds {
    fn default() -> Self {
        Thresholds {
            fall_height_fraction: 0.6,
            fall_tilt_deg: 45.0,
            foot_slip_mm_max: 5.0,
            foot_slip_window_s: 300.0,
            tracking_error_deg_mean: 6.0,
            tracking_error_deg_max: 30.0,
            torque_saturation_fraction: 0.10,
            self_collision_contacts: 0,
            com_margin_mm_min: 0.0,
            zmp_margin_mm_min: 0.0,
            penetration_mm_max: 5.0,
            joint_limit_tolerance_deg: 0.05,
            speed_fraction_max: 1.0,
            accel_fraction_max: 1.0,
            gravity_torque_fraction_max: 0.8,
        }
    }
}

/// What a check found. Fields a backend cannot compute are absent from the JSON.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    pub backend: Backend,
    pub passed: bool,
    /// One line per failed criterion, e.g. "fell at 3.20 s (tilt 61.0°)".
    pub failures: Vec<String>,
    pub robot: String,
    pub frames: usize,
    pub duration_s: f64,

    // Shared with the MuJoCo check.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fell: Option<bool>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fell_at_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_tilt_deg: Option<f64>,
    pub foot_slip_mm_max: f64,
    /// The fastest a stance foot crept over a stance of a minute or longer: its slip since
    /// touch-down per minute of stance (mm/min; absent when no stance lasted a minute).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub foot_creep_mm_per_min: Option<f64>,
    /// Most friction a loaded stance foot used: |tangential force| / (μ · normal force) on a
    /// stance foot carrying at least a quarter of the robot's weight. Near 1 a foot slides (Coulomb);
    /// far below it, what slip there is comes from the contact model's softness.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub friction_use_max: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tracking_error_deg_mean: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tracking_error_deg_max: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub torque_saturation_fraction: Option<f64>,
    pub self_collision_contacts: usize,
    /// The first self-contacts by link pair and time ("l_el / body_link at 12.34 s").
    #[serde(skip_serializing_if = "Vec::is_empty", default)]
    pub self_collision_events: Vec<String>,
    /// Simulated (or checked) seconds per wall-clock second.
    pub realtime_factor: f64,

    // Built-in (kinematic and quasi-static) fields.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub joint_limit_violations: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub joint_limit_excess_deg_max: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub speed_fraction_max: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub accel_fraction_max: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub com_margin_mm_min: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub zmp_margin_mm_min: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub penetration_mm_max: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gravity_torque_fraction_max: Option<f64>,
    /// The joint behind the worst limit, speed or torque figure, where one is to blame.
    #[serde(skip_serializing_if = "Vec::is_empty", default)]
    pub worst_joints: Vec<String>,

    #[serde(skip_serializing_if = "Option::is_none")]
    pub mujoco_version: Option<String>,
    /// MuJoCo: whether the balance stabilizer ran in the loop (the profile has an IMU and
    /// it was not switched off).
    #[serde(skip_serializing_if = "std::ops::Not::not", default)]
    pub stabilizer: bool,
    /// Largest torso correction the stabilizer commanded (deg).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub balance_correction_deg_max: Option<f64>,
    /// Goals the stabilizer held at a joint limit or the servo speed (joint-cycles).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub balance_clamped_goals: Option<usize>,
    /// When the stabilizer saw the tilt pass its fall angle (the player's safe stop).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub balance_fall_detected_at_s: Option<f64>,
    /// How far ahead of the plan the servos were commanded (ms; MuJoCo check).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub command_lead_ms: Option<f64>,
    pub thresholds: Thresholds,
}

impl Report {
    /// An empty report for `backend`; checks fill it and then call [`Report::judge`].
    pub fn new(
        backend: Backend,
        robot: &str,
        frames: usize,
        duration_s: f64,
        thresholds: &Thresholds,
    ) -> Report {
        Report {
            backend,
            passed: false,
            failures: Vec::new(),
            robot: robot.to_string(),
            frames,
            duration_s,
            fell: None,
            fell_at_s: None,
            max_tilt_deg: None,
            foot_slip_mm_max: 0.0,
            foot_creep_mm_per_min: None,
            friction_use_max: None,
            tracking_error_deg_mean: None,
            tracking_error_deg_max: None,
            torque_saturation_fraction: None,
            self_collision_contacts: 0,
            self_collision_events: Vec::new(),
            realtime_factor: 0.0,
            joint_limit_violations: None,
            joint_limit_excess_deg_max: None,
            speed_fraction_max: None,
            accel_fraction_max: None,
            com_margin_mm_min: None,
            zmp_margin_mm_min: None,
            penetration_mm_max: None,
            gravity_torque_fraction_max: None,
            worst_joints: Vec::new(),
            mujoco_version: None,
            stabilizer: false,
            balance_correction_deg_max: None,
            balance_clamped_goals: None,
            balance_fall_detected_at_s: None,
            command_lead_ms: None,
            thresholds: thresholds.clone(),
        }
    }

    /// Compare every computed field with its threshold; sets `passed` and `failures`.
    pub fn judge(&mut self) {
        let t = self.thresholds.clone();
        let mut f = Vec::new();
        if self.fell == Some(true) {
            match self.fell_at_s {
                Some(s) => f.push(format!("fell at {s:.2} s")),
                None => f.push("fell".to_string()),
            }
        }
        if self.foot_slip_mm_max > t.foot_slip_mm_max {
            f.push(format!(
                "foot slip {:.1} mm > {:.1} mm",
                self.foot_slip_mm_max, t.foot_slip_mm_max
            ));
        }
        let over = |v: Option<f64>, lim: f64| v.filter(|v| *v > lim || v.is_nan());
        if let Some(v) = over(self.tracking_error_deg_mean, t.tracking_error_deg_mean) {
            f.push(format!(
                "mean tracking error {v:.1}° > {:.1}°",
                t.tracking_error_deg_mean
            ));
        }
        if let Some(v) = over(self.tracking_error_deg_max, t.tracking_error_deg_max) {
            f.push(format!(
                "worst tracking error {v:.1}° > {:.1}°",
                t.tracking_error_deg_max
            ));
        }
        if let Some(v) = over(
            self.torque_saturation_fraction,
            t.torque_saturation_fraction,
        ) {
            let which: Vec<&str> = (self.worst_joints.iter())
                .filter_map(|w| w.strip_prefix("torque saturated: "))
                .collect();
            f.push(format!(
                "torque saturated {:.1} % of the time > {:.1} %{}",
                100.0 * v,
                100.0 * t.torque_saturation_fraction,
                if which.is_empty() {
                    String::new()
                } else {
                    format!(" ({})", which.join(", "))
                }
            ));
        }
        if self.self_collision_contacts > t.self_collision_contacts {
            let first = match self.self_collision_events.first() {
                Some(e) => format!(" (first: {e})"),
                None => String::new(),
            };
            f.push(format!(
                "{} self-collision contacts > {}{first}",
                self.self_collision_contacts, t.self_collision_contacts
            ));
        }
        if let Some(n) = self.joint_limit_violations.filter(|n| *n > 0) {
            f.push(format!(
                "{n} joint samples past their limits (worst {:.2}° beyond)",
                self.joint_limit_excess_deg_max.unwrap_or(0.0)
            ));
        }
        if let Some(v) = over(self.speed_fraction_max, t.speed_fraction_max + 1e-6) {
            f.push(format!(
                "joint speed reaches {:.0} % of the servo's limit",
                100.0 * v
            ));
        }
        if let Some(v) = over(self.accel_fraction_max, t.accel_fraction_max + 1e-6) {
            f.push(format!(
                "joint acceleration reaches {:.0} % of the servo's limit",
                100.0 * v
            ));
        }
        if let Some(v) = self
            .com_margin_mm_min
            .filter(|v| *v < t.com_margin_mm_min || v.is_nan())
        {
            f.push(format!(
                "centre of mass {:.1} mm {} the support polygon (need ≥ {:.1} mm inside)",
                v.abs(),
                if v < 0.0 { "outside" } else { "inside" },
                t.com_margin_mm_min
            ));
        }
        if let Some(v) = self
            .zmp_margin_mm_min
            .filter(|v| *v < t.zmp_margin_mm_min || v.is_nan())
        {
            f.push(format!(
                "zero-moment point {:.1} mm {} the support polygon (need ≥ {:.1} mm inside): the robot would tip",
                v.abs(),
                if v < 0.0 { "outside" } else { "inside" },
                t.zmp_margin_mm_min
            ));
        }
        if let Some(v) = over(self.penetration_mm_max, t.penetration_mm_max) {
            f.push(format!(
                "a foot sinks {v:.1} mm into the floor > {:.1} mm",
                t.penetration_mm_max
            ));
        }
        if let Some(v) = over(
            self.gravity_torque_fraction_max,
            t.gravity_torque_fraction_max,
        ) {
            f.push(format!(
                "gravity torque {:.0} % of stall > {:.0} %",
                100.0 * v,
                100.0 * t.gravity_torque_fraction_max
            ));
        }
        self.passed = f.is_empty();
        self.failures = f;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn judge_fails_each_criterion_and_passes_a_clean_report() {
        let t = Thresholds::default();
        let mut r = Report::new(Backend::Mujoco, "op3", 10, 1.0, &t);
        r.fell = Some(false);
        r.tracking_error_deg_mean = Some(1.0);
        r.judge();
        assert!(r.passed, "{:?}", r.failures);
        r.foot_slip_mm_max = 7.0;
        r.fell = Some(true);
        r.fell_at_s = Some(1.5);
        r.judge();
        assert!(!r.passed);
        assert_eq!(r.failures.len(), 2, "{:?}", r.failures);
        assert!(r.failures[0].contains("fell at 1.50 s"));
    }

    #[test]
    fn a_saturation_failure_names_the_servos_that_ran_out_of_torque() {
        let t = Thresholds::default();
        let mut r = Report::new(Backend::Mujoco, "op3", 10, 1.0, &t);
        r.fell = Some(false);
        r.torque_saturation_fraction = Some(0.2);
        r.worst_joints = vec![
            "torque saturated: l_sho_pitch (12.0 % of the time)".into(),
            "limit: r_el".into(),
        ];
        r.judge();
        assert_eq!(r.failures.len(), 1, "{:?}", r.failures);
        assert!(
            r.failures[0].ends_with("(l_sho_pitch (12.0 % of the time))"),
            "{:?}",
            r.failures
        );
    }

    #[test]
    fn json_names_the_backend_and_omits_what_it_cannot_compute() {
        let mut r = Report::new(Backend::Builtin, "op3", 3, 0.1, &Thresholds::default());
        r.com_margin_mm_min = Some(12.0);
        r.judge();
        let v: serde_json::Value = serde_json::to_value(&r).unwrap();
        assert_eq!(v["backend"], "builtin");
        assert_eq!(v["passed"], true);
        assert!(v.get("tracking_error_deg_mean").is_none());
        assert_eq!(v["thresholds"]["fall_tilt_deg"], 45.0);
        let back: Report = serde_json::from_value(v).unwrap();
        assert_eq!(back, r);
    }

    #[test]
    fn thresholds_deserialise_partially_over_defaults() {
        let t: Thresholds = serde_json::from_str(r#"{"foot_slip_mm_max": 2.5}"#).unwrap();
        assert_eq!(t.foot_slip_mm_max, 2.5);
        assert_eq!(t.fall_tilt_deg, 45.0);
    }
}
