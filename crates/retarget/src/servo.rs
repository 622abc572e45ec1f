//! The servo table: what each supported servo model can do, and the bus it speaks.
//!
//! Figures come from ../shared/docs/anchors-robotics.md §4a–4c where it has them (quoted
//! there from the ROBOTIS e-manual, Feetech datasheets, SO-ARM100 issue #134 and LeRobot's
//! tables). Figures it lacks are marked `datasheet` below and were taken from the makers'
//! published spec sheets. Maximum accelerations are engineering limits for a loaded joint,
//! derived as stated per entry; they are what the retargeter never exceeds.

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Which protocol family a bus speaks; a robot has exactly one bus.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BusKind {
    /// ROBOTIS Dynamixel Protocol 2.0 (X series, XL-320).
    #[serde(rename = "dynamixel2")]
    Dynamixel2,
    /// Feetech STS/SMS, protocol 0 (sync read, broadcast ping).
    FeetechSts,
    /// Feetech SCS, protocol 1 (no sync read).
    FeetechScs,
}

impl BusKind {
    /// The name used in profiles.
    pub fn as_str(self) -> &'static str {
        match self {
            BusKind::Dynamixel2 => "dynamixel2",
            BusKind::FeetechSts => "feetech-sts",
            BusKind::FeetechScs => "feetech-scs",
        }
    }
}

/// One rated operating point of a servo.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Rating {
    /// Supply voltage (V).
    pub voltage_v: f64,
    /// Stall torque (N·m).
    pub stall_torque_nm: f64,
    /// No-load output speed (rad/s).
    pub no_load_speed_rad_s: f64,
}

/// A servo model: encoder, position range, ratings by voltage, acceleration limit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ServoModel {
    /// Name as written in profiles, e.g. `XM430-W350`.
    pub name: &'static str,
    /// The model number the servo answers to a ping (checked before torque-on).
    pub model_number: u16,
    /// Bus family this model speaks.
    pub bus: BusKind,
    /// Encoder ticks per full output turn (the XL-320 and SCS maps 1024 ticks to 300°,
    /// hence a fractional value).
    pub ticks_per_turn: f64,
    /// Tick that corresponds to 0 rad before the joint's zero offset (2048 for 4096-tick
    /// servos, 512 for 1024-tick ones).
    pub center_tick: i32,
    /// Lowest and highest commandable position in ticks.
    pub position_range: (i32, i32),
    /// Allowed supply voltage range (V).
    pub voltage_range_v: (f64, f64),
    /// Rated points, sorted by voltage.
    pub ratings: &'static [Rating],
    /// Largest output acceleration the retargeter will ask for (rad/s²).
    pub max_accel_rad_s2: f64,
}

const fn rpm(r: f64) -> f64 {
    r * 2.0 * PI / 60.0
}

/// s per 60° → rad/s.
const fn per60(s: f64) -> f64 {
    (PI / 3.0) / s
}

/// kg·cm → N·m.
const fn kgcm(k: f64) -> f64 {
    k * 0.0980665
}

/// Every servo model the project knows. Look up with [`ServoModel::find`].
pub static SERVO_TABLE: &[ServoModel] = &[
    ServoModel {
        // anchors §4a: 3.8/4.1/4.8 N·m and 43/46/57 rpm at 11.1/12.0/14.8 V; 4096 counts.
        name: "XM430-W350",
        model_number: 1020,
        bus: BusKind::Dynamixel2,
        ticks_per_turn: 4096.0,
        center_tick: 2048,
        position_range: (0, 4095),
        voltage_range_v: (10.0, 14.8),
        ratings: &[
            Rating {
                voltage_v: 11.1,
                stall_torque_nm: 3.8,
                no_load_speed_rad_s: rpm(43.0),
            },
            Rating {
                voltage_v: 12.0,
                stall_torque_nm: 4.1,
                no_load_speed_rad_s: rpm(46.0),
            },
            Rating {
                voltage_v: 14.8,
                stall_torque_nm: 4.8,
                no_load_speed_rad_s: rpm(57.0),
            },
        ],
        // Stall torque 3.8 N·m over the Menagerie OP3 armature 0.045 kg·m² is 84 rad/s²
        // with no load; half of that leaves torque for gravity and the link's inertia.
        max_accel_rad_s2: 40.0,
    },
    ServoModel {
        // datasheet (ROBOTIS e-manual XL430-W250): 1.0/1.4/1.5 N·m, 47/57/61 rpm at
        // 9/11.1/12 V; model number 1060 (as in rust-stack.md's emulator).
        name: "XL430-W250",
        model_number: 1060,
        bus: BusKind::Dynamixel2,
        ticks_per_turn: 4096.0,
        center_tick: 2048,
        position_range: (0, 4095),
        voltage_range_v: (6.5, 12.0),
        ratings: &[
            Rating {
                voltage_v: 9.0,
                stall_torque_nm: 1.0,
                no_load_speed_rad_s: rpm(47.0),
            },
            Rating {
                voltage_v: 11.1,
                stall_torque_nm: 1.4,
                no_load_speed_rad_s: rpm(57.0),
            },
            Rating {
                voltage_v: 12.0,
                stall_torque_nm: 1.5,
                no_load_speed_rad_s: rpm(61.0),
            },
        ],
        // Lighter rotor than the XM430 but a third of its torque: same loaded budget.
        max_accel_rad_s2: 40.0,
    },
    ServoModel {
        // datasheet (ROBOTIS e-manual XL-320): 0.39 N·m and 114 rpm at 7.4 V; 0..1023
        // over 300°, model number 350.
        name: "XL-320",
        model_number: 350,
        bus: BusKind::Dynamixel2,
        ticks_per_turn: 1024.0 * 360.0 / 300.0,
        center_tick: 512,
        position_range: (0, 1023),
        voltage_range_v: (6.0, 8.4),
        ratings: &[Rating {
            voltage_v: 7.4,
            stall_torque_nm: 0.39,
            no_load_speed_rad_s: rpm(114.0),
        }],
        max_accel_rad_s2: 40.0,
    },
    ServoModel {
        // anchors §4b: STS3215 C001, 19.5 kg·cm and 0.192 s/60° at 7.4 V; model number
        // 777 (§4c), 4096 counts.
        name: "STS3215",
        model_number: 777,
        bus: BusKind::FeetechSts,
        ticks_per_turn: 4096.0,
        center_tick: 2048,
        position_range: (0, 4095),
        voltage_range_v: (6.0, 8.4),
        ratings: &[Rating {
            voltage_v: 7.4,
            stall_torque_nm: kgcm(19.5),
            no_load_speed_rad_s: per60(0.192),
        }],
        // The Acceleration register's maximum 254 × 100 steps/s² = 38.96 rad/s²; the
        // servo cannot be told to accelerate harder.
        max_accel_rad_s2: 38.0,
    },
    ServoModel {
        // anchors §4b: STS3215 12 V (C018/C047), rated 30 kg·cm and 45 rpm at 12 V
        // (K-Scale sysid: 4.856 rad/s at 12.1 V). Same model number as the 7.4 V part:
        // the voltage variant is checked through the voltage registers, not the ping.
        name: "STS3215-12V",
        model_number: 777,
        bus: BusKind::FeetechSts,
        ticks_per_turn: 4096.0,
        center_tick: 2048,
        position_range: (0, 4095),
        voltage_range_v: (9.0, 12.6),
        ratings: &[Rating {
            voltage_v: 12.0,
            stall_torque_nm: kgcm(30.0),
            no_load_speed_rad_s: rpm(45.0),
        }],
        max_accel_rad_s2: 38.0,
    },
    ServoModel {
        // SCS series micro servo (anchors §4c: model number 1284, 1024 resolution,
        // protocol 1). datasheet: 2.3 kg·cm and 0.1 s/60° at 6 V, 300° range.
        name: "SCS0009",
        model_number: 1284,
        bus: BusKind::FeetechScs,
        ticks_per_turn: 1024.0 * 360.0 / 300.0,
        center_tick: 512,
        position_range: (0, 1023),
        voltage_range_v: (4.8, 6.0),
        ratings: &[Rating {
            voltage_v: 6.0,
            stall_torque_nm: kgcm(2.3),
            no_load_speed_rad_s: per60(0.1),
        }],
        max_accel_rad_s2: 40.0,
    },
];

impl ServoModel {
    /// Looks a model up by name (case-insensitive, `_` and `-` equivalent).
    pub fn find(name: &str) -> Option<&'static ServoModel> {
        let norm = |s: &str| s.to_ascii_uppercase().replace('_', "-");
        let want = norm(name);
        SERVO_TABLE.iter().find(|m| norm(m.name) == want)
    }

    /// Names of all known models, for error messages.
    pub fn known_names() -> String {
        SERVO_TABLE
            .iter()
            .map(|m| m.name)
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// No-load speed (rad/s) at `voltage_v`: linear between rated points; with a single
    /// rating, or outside the rated span, proportional to voltage (a DC motor's no-load
    /// speed scales with its supply), never above the fastest rating times the ratio.
    pub fn speed_at(&self, voltage_v: f64) -> f64 {
        self.interp(voltage_v, |r| r.no_load_speed_rad_s)
    }

    /// Stall torque (N·m) at `voltage_v`, interpolated like [`ServoModel::speed_at`].
    pub fn torque_at(&self, voltage_v: f64) -> f64 {
        self.interp(voltage_v, |r| r.stall_torque_nm)
    }

    fn interp(&self, v: f64, f: impl Fn(&Rating) -> f64) -> f64 {
        let r = self.ratings;
        let first = &r[0];
        let last = &r[r.len() - 1];
        if v <= first.voltage_v {
            return f(first) * v / first.voltage_v;
        }
        if v >= last.voltage_v {
            return f(last) * v / last.voltage_v;
        }
        for w in r.windows(2) {
            if v <= w[1].voltage_v {
                let t = (v - w[0].voltage_v) / (w[1].voltage_v - w[0].voltage_v);
                return f(&w[0]) + t * (f(&w[1]) - f(&w[0]));
            }
        }
        f(last)
    }

    /// Radians per encoder tick.
    pub fn rad_per_tick(&self) -> f64 {
        2.0 * PI / self.ticks_per_turn
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn xm430_speed_matches_the_e_manual_at_rated_voltages() {
        let m = ServoModel::find("xm430_w350").unwrap();
        assert!((m.speed_at(11.1) - 4.503).abs() < 1e-3);
        assert!((m.speed_at(12.0) - 4.817).abs() < 1e-3);
        assert!((m.speed_at(14.8) - 5.969).abs() < 1e-3);
        // Between ratings it interpolates, so it is monotonic.
        assert!(m.speed_at(11.5) > m.speed_at(11.1) && m.speed_at(11.5) < m.speed_at(12.0));
        assert!((m.torque_at(12.0) - 4.1).abs() < 1e-9);
    }

    #[test]
    fn sts3215_variants_differ_by_voltage() {
        let lo = ServoModel::find("STS3215").unwrap();
        let hi = ServoModel::find("sts3215-12v").unwrap();
        assert!((lo.speed_at(7.4) - 5.454).abs() < 1e-3);
        assert!((hi.speed_at(12.0) - 4.712).abs() < 1e-3);
        // One rating: proportional to voltage.
        assert!((hi.speed_at(11.1) - 4.712 * 11.1 / 12.0).abs() < 1e-3);
        assert_eq!(lo.model_number, hi.model_number);
        assert!(ServoModel::find("MX-28").is_none());
    }

    #[test]
    fn ticks_per_turn_covers_300_degrees_on_1024_tick_servos() {
        let m = ServoModel::find("XL-320").unwrap();
        assert!((m.rad_per_tick() * 1023.0 - 300f64.to_radians() * 1023.0 / 1024.0).abs() < 1e-9);
    }
}
