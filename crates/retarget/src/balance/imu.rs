//! The IMU a profile declares (`[imu]`) and one reading of it.

use serde::Deserialize;

/// Where the robot's IMU is read from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(tag = "board", rename_all = "snake_case")]
pub enum ImuBoard {
    /// ROBOTIS OpenCR: a Protocol 2.0 device on the servo bus (the OP3 reads it as id 200:
    /// gyro at 32/34/36, accelerometer at 38/40/42, roll/pitch/yaw at 44/46/48).
    OpenCr { id: u8 },
    /// An IMU the host reads itself (the controller board of a Feetech robot, a USB or I²C
    /// sensor): the player takes it through `dancebot_servo::imu::ImuSource`.
    Host,
}

/// The profile's `[imu]`: which board, on which link, and how old its readings are.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ImuSpec {
    pub board: ImuBoard,
    /// The link the IMU is fixed to, axes aligned with it (x forward, y left, z up).
    pub link: String,
    /// Age of a reading when the controller gets it (s): the board's filter and transfer.
    pub latency_s: f64,
}

/// `[imu]` as written in a profile.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImuToml {
    /// "opencr" or "host".
    pub board: String,
    /// Bus id (OpenCR only; the OP3 uses 200).
    pub id: Option<u8>,
    /// Defaults to the URDF root link (the base the stabilizer compares the tilt with).
    pub link: Option<String>,
    /// Defaults to 8 ms (one OP3 control cycle).
    pub latency_ms: Option<f64>,
}

impl ImuToml {
    /// Checks the table; `root` (the URDF root link) is the default link. Errors name the
    /// field.
    pub(crate) fn spec(&self, root: &str) -> Result<ImuSpec, (String, String)> {
        let board = match self.board.as_str() {
            "opencr" => ImuBoard::OpenCr {
                id: self.id.ok_or_else(|| {
                    (
                        "imu.id".to_string(),
                        "an OpenCR IMU needs its bus id (the OP3's is 200)".to_string(),
                    )
                })?,
            },
            "host" => {
                if self.id.is_some() {
                    return Err((
                        "imu.id".into(),
                        "a host-read IMU has no bus id; remove it".into(),
                    ));
                }
                ImuBoard::Host
            }
            other => {
                return Err((
                    "imu.board".into(),
                    format!("unknown IMU board {other:?} (known: \"opencr\", \"host\")"),
                ))
            }
        };
        let latency_ms = self.latency_ms.unwrap_or(8.0);
        if !(latency_ms.is_finite() && (0.0..=200.0).contains(&latency_ms)) {
            return Err((
                "imu.latency_ms".into(),
                format!("{latency_ms} is not a latency in 0..=200 ms"),
            ));
        }
        Ok(ImuSpec {
            board,
            link: self.link.clone().unwrap_or_else(|| root.to_string()),
            latency_s: latency_ms / 1000.0,
        })
    }
}

/// One IMU reading in the IMU's frame (x forward, y left, z up).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ImuSample {
    /// Angular rate (rad/s).
    pub gyro: [f64; 3],
    /// Specific force (m/s²): +9.81 along z when level and at rest.
    pub accel: [f64; 3],
    /// World-from-IMU orientation `[w, x, y, z]` where the board fuses one (the OpenCR
    /// does); without it the stabilizer estimates tilt from gyro and accelerometer.
    pub orientation: Option<[f64; 4]>,
}

impl ImuSample {
    /// True when every value is finite (a garbled reading is ignored, not acted on).
    pub fn is_finite(&self) -> bool {
        self.gyro.iter().chain(&self.accel).all(|v| v.is_finite())
            && self
                .orientation
                .is_none_or(|q| q.iter().all(|v| v.is_finite()) && q.iter().any(|v| *v != 0.0))
    }
}
