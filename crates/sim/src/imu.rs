//! The simulated IMU: what the board on the torso would report, from MuJoCo's state, with
//! white noise, a constant bias drawn per run and the profile's sensing latency.
//!
//! The root body carries the IMU (the profile's IMU link must be the torso, the URDF root):
//! MuJoCo's free joint gives its orientation (`qpos[3..7]`, world from body) and its
//! angular velocity in the body frame (`qvel[3..6]`), which is what a gyro measures; the
//! accelerometer's specific force is the change of the world velocity over one control
//! tick plus gravity, turned into the body frame (a board averaging over its sample period
//! measures the same). An OpenCR also reports its fused orientation; a host-read 6-axis
//! IMU does not, and the stabilizer estimates tilt itself.

use std::collections::VecDeque;

use dancebot_retarget::balance::{ImuBoard, ImuSample, ImuSpec};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// Noise and bias of the simulated IMU (1σ).
#[derive(Debug, Clone, PartialEq)]
pub struct ImuNoise {
    /// White noise per sample on each gyro axis (rad/s).
    pub gyro_rad_s: f64,
    /// Constant bias per gyro axis, drawn once per run (rad/s).
    pub gyro_bias_rad_s: f64,
    /// White noise per sample on each accelerometer axis (m/s²).
    pub accel_m_s2: f64,
    /// Constant bias per accelerometer axis (m/s²).
    pub accel_bias_m_s2: f64,
    /// Noise of the fused orientation about each axis (rad).
    pub orientation_rad: f64,
    /// Seed of the noise (same seed, same run).
    pub seed: u64,
}

impl Default for ImuNoise {
    /// Figures of a consumer MEMS IMU read at ~100 Hz (MPU-6050 class: gyro noise density
    /// 0.005 °/s/√Hz, zero-rate offset after calibration under 0.5 °/s; accelerometer
    /// 400 µg/√Hz), rounded up.
    fn default() -> Self {
        ImuNoise {
            gyro_rad_s: 0.01,
            gyro_bias_rad_s: 0.005,
            accel_m_s2: 0.05,
            accel_bias_m_s2: 0.1,
            orientation_rad: 0.003,
            seed: 1,
        }
    }
}

/// SplitMix64: a small, fixed generator so a run is reproducible bit for bit.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    /// Standard normal (Box–Muller).
    fn normal(&mut self) -> f64 {
        let (a, b) = (self.uniform(), self.uniform());
        (-2.0 * a.ln()).sqrt() * (2.0 * std::f64::consts::PI * b).cos()
    }

    fn vec3(&mut self, sigma: f64) -> Vector3<f64> {
        Vector3::new(self.normal(), self.normal(), self.normal()) * sigma
    }
}

/// The IMU of one run.
pub(crate) struct SimImu {
    noise: ImuNoise,
    rng: Rng,
    gyro_bias: Vector3<f64>,
    accel_bias: Vector3<f64>,
    fused: bool,
    delay: VecDeque<ImuSample>,
    delay_ticks: usize,
    prev_velocity: Option<Vector3<f64>>,
    tick_s: f64,
}

impl SimImu {
    /// `extra_latency_s` adds to the profile's latency (robustness runs).
    pub fn new(spec: &ImuSpec, noise: &ImuNoise, tick_s: f64, extra_latency_s: f64) -> SimImu {
        let mut rng = Rng(noise.seed);
        let gyro_bias = rng.vec3(noise.gyro_bias_rad_s);
        let accel_bias = rng.vec3(noise.accel_bias_m_s2);
        SimImu {
            noise: noise.clone(),
            rng,
            gyro_bias,
            accel_bias,
            fused: matches!(spec.board, ImuBoard::OpenCr { .. }),
            delay: VecDeque::new(),
            delay_ticks: ((spec.latency_s + extra_latency_s) / tick_s).round() as usize,
            prev_velocity: None,
            tick_s,
        }
    }

    /// Reads the state after a tick and returns the reading the controller has now: the
    /// one `latency` old (the oldest there is during the first ticks).
    pub fn sense(&mut self, qpos: &[f64], qvel: &[f64]) -> ImuSample {
        let rot =
            UnitQuaternion::from_quaternion(Quaternion::new(qpos[3], qpos[4], qpos[5], qpos[6]));
        let velocity = Vector3::new(qvel[0], qvel[1], qvel[2]);
        let accel_world = match self.prev_velocity {
            Some(v0) => (velocity - v0) / self.tick_s,
            None => Vector3::zeros(),
        };
        self.prev_velocity = Some(velocity);
        let specific = rot.inverse() * (accel_world + Vector3::new(0.0, 0.0, 9.81));
        let gyro = Vector3::new(qvel[3], qvel[4], qvel[5])
            + self.gyro_bias
            + self.rng.vec3(self.noise.gyro_rad_s);
        let accel = specific + self.accel_bias + self.rng.vec3(self.noise.accel_m_s2);
        let orientation = if self.fused {
            let wobble =
                UnitQuaternion::from_scaled_axis(self.rng.vec3(self.noise.orientation_rad));
            let q = wobble * rot;
            Some([q.w, q.i, q.j, q.k])
        } else {
            None
        };
        self.delay.push_back(ImuSample {
            gyro: gyro.into(),
            accel: accel.into(),
            orientation,
        });
        while self.delay.len() > self.delay_ticks + 1 {
            self.delay.pop_front();
        }
        *self.delay.front().expect("just pushed")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(latency_s: f64, board: ImuBoard) -> ImuSpec {
        ImuSpec {
            board,
            link: "torso".into(),
            latency_s,
        }
    }

    #[test]
    fn at_rest_it_reads_gravity_and_the_bias_and_reports_late_by_the_latency() {
        let tick = 0.008;
        let noise = ImuNoise::default();
        let mut imu = SimImu::new(
            &spec(0.016, ImuBoard::OpenCr { id: 200 }),
            &noise,
            tick,
            0.0,
        );
        let level = [0.0, 0.0, 0.3, 1.0, 0.0, 0.0, 0.0];
        let mut mean = Vector3::zeros();
        for _ in 0..400 {
            mean += Vector3::from(imu.sense(&level, &[0.0; 6]).accel) / 400.0;
        }
        // Gravity (+z), off by the drawn bias within a few noise σ / √400.
        assert!((mean - Vector3::new(0.0, 0.0, 9.81) - imu.accel_bias).norm() < 0.05);
        assert!(imu.accel_bias.norm() > 0.0 && imu.gyro_bias.norm() > 0.0);
        // A sudden spin shows up two ticks (16 ms) later.
        let spin = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0];
        let seen: Vec<f64> = (0..4).map(|_| imu.sense(&level, &spin).gyro[0]).collect();
        assert!(seen[0].abs() < 0.1 && seen[1].abs() < 0.1, "{seen:?}");
        assert!(
            (seen[2] - 1.0).abs() < 0.1 && (seen[3] - 1.0).abs() < 0.1,
            "{seen:?}"
        );
        // A host-read 6-axis IMU fuses no orientation; an OpenCR does.
        let mut host = SimImu::new(&spec(0.0, ImuBoard::Host), &noise, tick, 0.0);
        assert!(host.sense(&level, &[0.0; 6]).orientation.is_none());
        assert!(imu.sense(&level, &[0.0; 6]).orientation.is_some());
    }
}
