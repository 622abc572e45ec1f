//! The stabilizer's gains: the profile's `[balance]` over defaults derived from the robot.

use serde::{Deserialize, Serialize};

/// Gains and bounds of the stabilizer. Angles in rad, rates in rad/s.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BalanceGains {
    /// Torso rotation commanded per rad/s of (low-passed) angular-rate error: damping.
    pub gyro_gain: f64,
    /// Torso rotation commanded per rad of tilt error: stiffness against the servos' sag.
    pub tilt_gain: f64,
    /// Torso rotation commanded per rad of ZMP error expressed as an angle over the COM
    /// height (the accelerometer's cart-table ZMP against the plan's).
    pub zmp_gain: f64,
    /// Share of the servos' sag under the planned pose's gravity load that is fed forward
    /// onto the goals (1 = all of it, at the identified servo stiffness; 0 = none).
    pub compliance_gain: f64,
    /// Low-pass on the gyro, y = α·x + (1 − α)·y (the OP3's open_cr_module uses 0.4).
    pub gyro_lowpass: f64,
    /// Shares of the torso pitch correction taken by the ankle pitch and the knee, and of
    /// the roll correction by the ankle roll and the hip roll (the OP3's 0.9 : 0.3 and
    /// 0.7 : 0.35).
    pub ankle_pitch_share: f64,
    pub knee_share: f64,
    pub ankle_roll_share: f64,
    pub hip_roll_share: f64,
    /// Largest correction (rad) and its largest rate of change (rad/s).
    pub max_correction: f64,
    pub max_rate: f64,
    /// Tilt from vertical (rad) taken as a fall: the caller runs the safe stop.
    pub fall_tilt: f64,
    /// COM height over the soles (m) the ZMP term uses.
    pub com_height_m: f64,
    /// What the defaults were derived from (for the report).
    pub derived_from: Derivation,
}

/// The figures the default gains come from.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Derivation {
    pub mass_kg: f64,
    pub com_height_m: f64,
    /// Position gain of one ankle pitch servo (N·m/rad) and its damping (N·m·s/rad).
    pub servo_kp: f64,
    pub servo_damping: f64,
    /// Natural frequency (rad/s) and damping ratio of the body rocking on its ankle servos
    /// without feedback, and the damping ratio the gyro gain aims at.
    pub open_loop_omega: f64,
    pub open_loop_zeta: f64,
    pub target_zeta: f64,
}

/// `[balance]` as written in a profile: every field optional.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BalanceToml {
    pub gyro_gain: Option<f64>,
    pub tilt_gain: Option<f64>,
    pub zmp_gain: Option<f64>,
    pub compliance_gain: Option<f64>,
    pub gyro_lowpass: Option<f64>,
    pub ankle_pitch_share: Option<f64>,
    pub knee_share: Option<f64>,
    pub ankle_roll_share: Option<f64>,
    pub hip_roll_share: Option<f64>,
    pub max_correction_deg: Option<f64>,
    pub max_rate_deg_s: Option<f64>,
    pub fall_tilt_deg: Option<f64>,
}

/// One `[balance]` entry: its name, where it goes, the profile's value, its range, and
/// whether it is written in degrees (stored in radians).
type Field<'a> = (&'static str, &'a mut f64, Option<f64>, f64, f64, bool);

/// The damping ratio the default gyro gain gives the body on its ankles: a little under
/// critical, so a weight shift settles without overshoot yet the loop keeps phase margin
/// at one or two cycles of sensing latency.
const TARGET_ZETA: f64 = 0.8;

impl BalanceGains {
    /// Defaults from the robot: the body is an inverted pendulum of mass `m` at COM height
    /// `h` on two ankle servos of stiffness `kp` and damping `c` (position servos: a goal
    /// offset δ is a torque kp·δ). Its rocking mode has stiffness `k = 2kp − mgh` and
    /// inertia `I = mh²`; the gyro gain adds damping `2kp·gyro_gain`, chosen for the
    /// damping ratio [`TARGET_ZETA`] (on the OP3 this gives 0.05 rad per rad/s at the
    /// ankle, the OP3 walking module's 0.045). The tilt gain cancels the gravity term,
    /// `mgh / 2kp`, so the servos hold a tilt as stiffly as they hold a joint.
    pub fn derive(mass_kg: f64, com_height_m: f64, servo_kp: f64, servo_damping: f64) -> Self {
        let g = 9.81;
        let (m, h) = (mass_kg.max(1e-3), com_height_m.max(1e-3));
        let inertia = m * h * h;
        let k_grav = m * g * h;
        let k_net = (2.0 * servo_kp - k_grav).max(0.1 * servo_kp);
        let omega = (k_net / inertia).sqrt();
        let zeta0 = 2.0 * servo_damping / (2.0 * (k_net * inertia).sqrt());
        let gyro_gain = ((2.0 * TARGET_ZETA * (k_net * inertia).sqrt() - 2.0 * servo_damping)
            / (2.0 * servo_kp))
            .clamp(0.0, 0.1);
        BalanceGains {
            gyro_gain,
            tilt_gain: (k_grav / (2.0 * servo_kp)).clamp(0.0, 1.0),
            // The accelerometer term is off by default: in a dynamic step the body's real
            // sideways acceleration is large and the tilt estimate's error leaks gravity
            // into it (10° is 1.7 m/s²), so it pushed sts18 into a rocking that tipped it
            // (Tristan.bvh fell at 6.4 s with 0.3; with 0 all shared clips stand on both
            // robots). A profile may still set it.
            zmp_gain: 0.0,
            compliance_gain: 1.0,
            gyro_lowpass: 0.4,
            ankle_pitch_share: 0.75,
            knee_share: 0.25,
            ankle_roll_share: 0.67,
            hip_roll_share: 0.33,
            max_correction: 10f64.to_radians(),
            max_rate: 90f64.to_radians(),
            fall_tilt: 45f64.to_radians(),
            com_height_m: h,
            derived_from: Derivation {
                mass_kg: m,
                com_height_m: h,
                servo_kp,
                servo_damping,
                open_loop_omega: omega,
                open_loop_zeta: zeta0,
                target_zeta: TARGET_ZETA,
            },
        }
    }

    /// The profile's values over these; errors name the field.
    pub(crate) fn with_profile(mut self, t: &BalanceToml) -> Result<Self, (String, String)> {
        let check = |field: &str, v: Option<f64>, lo: f64, hi: f64| -> Result<Option<f64>, _> {
            match v {
                None => Ok(None),
                Some(x) if x.is_finite() && (lo..=hi).contains(&x) => Ok(Some(x)),
                Some(x) => Err((
                    format!("balance.{field}"),
                    format!("{x} is outside {lo}..={hi}"),
                )),
            }
        };
        let fields: [Field; 12] = [
            (
                "gyro_gain",
                &mut self.gyro_gain,
                t.gyro_gain,
                0.0,
                0.5,
                false,
            ),
            (
                "tilt_gain",
                &mut self.tilt_gain,
                t.tilt_gain,
                0.0,
                2.0,
                false,
            ),
            ("zmp_gain", &mut self.zmp_gain, t.zmp_gain, 0.0, 2.0, false),
            (
                "compliance_gain",
                &mut self.compliance_gain,
                t.compliance_gain,
                0.0,
                1.5,
                false,
            ),
            (
                "gyro_lowpass",
                &mut self.gyro_lowpass,
                t.gyro_lowpass,
                0.01,
                1.0,
                false,
            ),
            (
                "ankle_pitch_share",
                &mut self.ankle_pitch_share,
                t.ankle_pitch_share,
                0.0,
                1.0,
                false,
            ),
            (
                "knee_share",
                &mut self.knee_share,
                t.knee_share,
                0.0,
                1.0,
                false,
            ),
            (
                "ankle_roll_share",
                &mut self.ankle_roll_share,
                t.ankle_roll_share,
                0.0,
                1.0,
                false,
            ),
            (
                "hip_roll_share",
                &mut self.hip_roll_share,
                t.hip_roll_share,
                0.0,
                1.0,
                false,
            ),
            (
                "max_correction_deg",
                &mut self.max_correction,
                t.max_correction_deg,
                0.0,
                30.0,
                true,
            ),
            (
                "max_rate_deg_s",
                &mut self.max_rate,
                t.max_rate_deg_s,
                1.0,
                1000.0,
                true,
            ),
            (
                "fall_tilt_deg",
                &mut self.fall_tilt,
                t.fall_tilt_deg,
                10.0,
                80.0,
                true,
            ),
        ];
        for (field, dst, value, lo, hi, degrees) in fields {
            if let Some(x) = check(field, value, lo, hi)? {
                *dst = if degrees { x.to_radians() } else { x };
            }
        }
        Ok(self)
    }
}

#[cfg(test)]
mod tests {
    use super::BalanceGains;

    #[test]
    fn op3_like_numbers_give_the_op3_walking_modules_ankle_gain() {
        // 3.5 kg at 0.25 m on XM430s (kp 21.1, damping 1.084).
        let g = BalanceGains::derive(3.5, 0.25, 21.1, 1.084);
        assert!(
            (0.03..0.07).contains(&g.gyro_gain),
            "gyro gain {}",
            g.gyro_gain
        );
        assert!(g.derived_from.open_loop_zeta < 0.6);
        // A stiffer servo needs less of a boost against gravity.
        let stiff = BalanceGains::derive(3.5, 0.25, 42.2, 1.084);
        assert!(stiff.tilt_gain < g.tilt_gain);
    }
}
