//! The bus against the profile, before anything moves: every profile id answers with the
//! profile's model number, and no other id answers (the profile's IMU board, an OpenCR on
//! the bus, is not "other"). The [`Player`](crate::Player) runs it
//! before torque-on and calibration before it writes EEPROM, so no caller can skip it.

use crate::bus::ServoBus;
use crate::table;
use crate::ServoError;
use dancebot_retarget::Robot;
use serde::Serialize;
use std::time::Duration;

/// How the bus differs from the profile, one entry per servo.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
#[serde(tag = "problem", rename_all = "snake_case")]
pub enum Mismatch {
    /// A profile servo does not answer a ping.
    Missing { motor_id: u8, joint: String },
    /// A profile servo answers with another model number.
    WrongModel {
        motor_id: u8,
        joint: String,
        found: u16,
        found_name: Option<String>,
        expected: u16,
        expected_name: String,
    },
    /// A servo answers that the profile does not have.
    Extra { motor_id: u8, model_number: u16 },
    /// Something at an id the profile does not have answers with garbled packets.
    Garbled { motor_id: u8, detail: String },
}

impl std::fmt::Display for Mismatch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Mismatch::Missing { motor_id, joint } => {
                write!(f, "servo {motor_id} ({joint}) is missing")
            }
            Mismatch::WrongModel {
                motor_id,
                joint,
                found,
                found_name,
                expected,
                expected_name,
            } => write!(
                f,
                "servo {motor_id} ({joint}) is model {found} ({}), the profile says {expected} ({expected_name})",
                found_name.as_deref().unwrap_or("unknown")
            ),
            Mismatch::Extra {
                motor_id,
                model_number,
            } => write!(
                f,
                "servo {motor_id} (model {model_number}) on the bus is not in the profile"
            ),
            Mismatch::Garbled { motor_id, detail } => write!(
                f,
                "id {motor_id}, not in the profile, answers with garbled packets ({detail})"
            ),
        }
    }
}

/// Pings of a profile id before it counts as missing.
const PING_TRIES: usize = 3;

/// Ids a scan for extra servos covers (253 is reserved, 254 is broadcast).
pub const SCAN_IDS: std::ops::RangeInclusive<u8> = 0..=252;

/// Compare the bus with `robot`'s profile. Each profile id gets up to 3 pings at the bus's
/// own timeout. Other ids: one broadcast ping on Dynamixel; on Feetech a ping per id that
/// waits `scan_timeout`, so the scan costs about 253 × `scan_timeout`. Only a dead port is
/// an error; everything else is reported as a [`Mismatch`].
pub fn check_bus(
    bus: &mut dyn ServoBus,
    robot: &Robot,
    scan_timeout: Duration,
) -> Result<Vec<Mismatch>, ServoError> {
    let mut problems = Vec::new();
    for j in &robot.joints {
        let mut answer = None;
        for _ in 0..PING_TRIES {
            match bus.ping(j.motor_id) {
                Ok(Some(m)) => {
                    answer = Some(m);
                    break;
                }
                Err(e) if e.is_port() => return Err(e),
                // Missing or garbled: try again; an instruction error still means "no model".
                Ok(None) | Err(_) => {}
            }
        }
        match answer {
            None => problems.push(Mismatch::Missing {
                motor_id: j.motor_id,
                joint: j.name.clone(),
            }),
            Some(m) if m != j.servo.model_number => problems.push(Mismatch::WrongModel {
                motor_id: j.motor_id,
                joint: j.name.clone(),
                found: m,
                found_name: table::by_model(bus.protocol(), m).map(|t| t.name.to_string()),
                expected: j.servo.model_number,
                expected_name: j.servo.name.to_string(),
            }),
            Some(_) => {}
        }
    }
    // The profile's IMU board on the bus (the OP3's OpenCR) belongs there too; whether it
    // answers is checked by the player when its stabilizer needs it.
    let imu_id = match robot.imu.as_ref().map(|i| i.board) {
        Some(dancebot_retarget::balance::ImuBoard::OpenCr { id }) => Some(id),
        _ => None,
    };
    let in_profile = |id: u8| robot.joints.iter().any(|j| j.motor_id == id) || Some(id) == imu_id;
    if bus.protocol() == table::Protocol::Dynamixel {
        // One broadcast ping: every servo answers in turn.
        for f in bus.scan(SCAN_IDS)? {
            if !in_profile(f.motor_id) {
                problems.push(Mismatch::Extra {
                    motor_id: f.motor_id,
                    model_number: f.model_number,
                });
            }
        }
        return Ok(problems);
    }
    // Feetech has no broadcast ping: ask every other id, briefly. A garbled answer (maybe a
    // late reply to the ping before) is asked again at the bus's normal timeout.
    let timeout = bus.response_timeout();
    for id in SCAN_IDS.filter(|&id| !in_profile(id)) {
        bus.set_response_timeout(scan_timeout);
        let mut answer = bus.ping(id);
        bus.set_response_timeout(timeout);
        for _ in 1..PING_TRIES {
            if !matches!(answer, Err(ServoError::Corrupt { .. })) {
                break;
            }
            answer = bus.ping(id);
        }
        match answer {
            Ok(None) | Err(ServoError::NoResponse { .. }) => {}
            Ok(Some(model_number)) => problems.push(Mismatch::Extra {
                motor_id: id,
                model_number,
            }),
            Err(e) if e.is_port() => return Err(e),
            Err(e) => problems.push(Mismatch::Garbled {
                motor_id: id,
                detail: e.to_string(),
            }),
        }
    }
    Ok(problems)
}

/// The problems as one line, for an error message.
pub fn describe(problems: &[Mismatch]) -> String {
    problems
        .iter()
        .map(|p| p.to_string())
        .collect::<Vec<_>>()
        .join("; ")
}
