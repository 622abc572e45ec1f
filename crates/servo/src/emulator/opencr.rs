//! A virtual ROBOTIS OpenCR on the bus: the OP3 firmware's control table (dxl_node_op3.h),
//! with the IMU block computed from a settable body attitude and angular rate.

use crate::imu::{
    OpenCrRaw, OPENCR_IMU_ADDR, OPENCR_IMU_LEN, OPENCR_MODEL_NUMBER, OPENCR_TABLE_LEN,
};
use std::time::Duration;

/// Protocol 2.0 status errors the firmware answers with.
const ERR_DATA_LENGTH: u8 = 0x05;
/// Firmware version byte (address 2) the OP3 firmware reports.
const FIRMWARE_VERSION: u8 = 0x05;

/// Addresses a write may change (the rest are read-only and ignored, as the firmware does).
fn writable(addr: usize) -> bool {
    matches!(addr, 3..=5 | 16 | 18..=29 | 50)
}

#[derive(Debug, Clone)]
pub struct VirtualOpenCr {
    pub id: u8,
    /// The body's attitude in the robot's axes (x forward, y left, z up): roll, pitch, yaw
    /// (rad, Z-Y-X). Positive pitch leans forward.
    pub attitude_rad: [f64; 3],
    /// Angular rate in the robot's axes (rad/s).
    pub gyro_rad_s: [f64; 3],
    /// Reads that covered any of the IMU block (addresses 32..50), answered or not.
    pub imu_reads: u64,
    /// Clock time of each of those reads.
    pub imu_read_times: Vec<Duration>,
    /// Leave this many of the next IMU reads unanswered (a transient timeout).
    pub drop_reads: u32,
    mem: [u8; OPENCR_TABLE_LEN as usize],
}

impl VirtualOpenCr {
    /// A level, still board at `id` (the OP3's is 200).
    pub fn new(id: u8) -> Self {
        let mut mem = [0u8; OPENCR_TABLE_LEN as usize];
        mem[0..2].copy_from_slice(&OPENCR_MODEL_NUMBER.to_le_bytes());
        mem[2] = FIRMWARE_VERSION;
        mem[3] = id;
        mem[4] = 4; // 2 Mbaud in the firmware's baud index
        mem[16] = 2; // status return level: answer everything
        mem[24] = 1; // Dynamixel power on
        mem[31] = 120; // 12.0 V
        let mut s = VirtualOpenCr {
            id,
            attitude_rad: [0.0; 3],
            gyro_rad_s: [0.0; 3],
            imu_reads: 0,
            imu_read_times: Vec::new(),
            drop_reads: 0,
            mem,
        };
        s.refresh();
        s
    }

    /// Lean the body: forward pitch and roll (rad), still.
    pub fn set_tilt(&mut self, roll_rad: f64, pitch_rad: f64) {
        self.attitude_rad[0] = roll_rad;
        self.attitude_rad[1] = pitch_rad;
        self.gyro_rad_s = [0.0; 3];
    }

    fn refresh(&mut self) {
        let raw = OpenCrRaw::from_attitude(self.attitude_rad, self.gyro_rad_s).to_bytes();
        let a = usize::from(OPENCR_IMU_ADDR);
        self.mem[a..a + raw.len()].copy_from_slice(&raw);
    }

    /// Ping parameters: model number and firmware version.
    pub fn ping_params(&self) -> [u8; 3] {
        [self.mem[0], self.mem[1], self.mem[2]]
    }

    /// The status byte's error of a read or write out of the table.
    fn check_range(addr: u16, len: usize) -> Result<(usize, usize), u8> {
        let a = usize::from(addr);
        let e = a + len;
        if e > usize::from(OPENCR_TABLE_LEN) {
            Err(ERR_DATA_LENGTH)
        } else {
            Ok((a, e))
        }
    }

    /// Serve a read at clock time `now`: `Ok(None)` when it is to go unanswered
    /// ([`VirtualOpenCr::drop_reads`]), `Err(code)` for an instruction error.
    pub fn read(&mut self, addr: u16, len: u16, now: Duration) -> Result<Option<Vec<u8>>, u8> {
        let (a, e) = Self::check_range(addr, usize::from(len))?;
        let imu = usize::from(OPENCR_IMU_ADDR)..usize::from(OPENCR_IMU_ADDR + OPENCR_IMU_LEN);
        if a < imu.end && e > imu.start {
            self.imu_reads += 1;
            self.imu_read_times.push(now);
            if self.drop_reads > 0 {
                self.drop_reads -= 1;
                return Ok(None);
            }
        }
        self.refresh();
        Ok(Some(self.mem[a..e].to_vec()))
    }

    /// Serve a write; read-only bytes are skipped as the firmware skips them.
    pub fn write(&mut self, addr: u16, data: &[u8]) -> Result<(), u8> {
        let (a, _) = Self::check_range(addr, data.len())?;
        for (k, &b) in data.iter().enumerate() {
            if writable(a + k) {
                self.mem[a + k] = b;
            }
        }
        self.id = self.mem[3];
        Ok(())
    }

    /// The return delay (address 5, 2 µs units).
    pub fn return_delay(&self) -> Duration {
        Duration::from_micros(2 * u64::from(self.mem[5]))
    }
}
