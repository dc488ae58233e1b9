//! Synthetic array logs: an exact truth trajectory seen through an
//! accelerometer array and a reference gyro triad, each with its error model.

use abins_sensor_model::{
    ArrayGeometry, ArrayKinematics, ArrayReadings, ErrorSpec, GyroErrorSpec, GyroReading, GyroTriadSimulator,
    SensorArraySimulator,
};
use abins_trajectory::{Trajectory, TruthState};
use anyhow::Context;

/// One simulated instant: what the sensors read, and the truth.
#[derive(Debug, Clone)]
pub struct SimSample {
    /// Sample time, s.
    pub time_s: f64,
    /// Accelerometer readings, geometry order.
    pub readings: ArrayReadings,
    /// Reference gyro triad (array axes).
    pub gyro: GyroReading,
    /// The exact state.
    pub truth: TruthState,
}

/// A seeded stream of [`SimSample`]s at a fixed rate.
pub struct Simulation {
    trajectory: Trajectory,
    array: SensorArraySimulator,
    gyro: GyroTriadSimulator,
    rate_hz: f64,
    k: usize,
    n: usize,
}

impl Simulation {
    /// Simulate `trajectory` at `rate_hz` through `geometry` with the given
    /// errors; `seed` fixes every random draw (installation errors, biases, noise).
    pub fn try_new(
        trajectory: Trajectory,
        geometry: ArrayGeometry,
        accel_errors: &ErrorSpec,
        gyro_errors: &GyroErrorSpec,
        rate_hz: f64,
        seed: u64,
    ) -> anyhow::Result<Self> {
        if !(rate_hz > 0.0 && rate_hz.is_finite()) {
            anyhow::bail!("sample rate must be positive, got {rate_hz} Hz");
        }
        let n = (trajectory.duration_s() * rate_hz).floor() as usize;
        Ok(Simulation {
            array: SensorArraySimulator::new(geometry, accel_errors, seed).context("accelerometer error model")?,
            gyro: GyroTriadSimulator::new(gyro_errors, seed ^ 0x9e37_79b9_7f4a_7c15).context("gyro error model")?,
            trajectory,
            rate_hz,
            k: 0,
            n,
        })
    }
}

impl Iterator for Simulation {
    type Item = anyhow::Result<SimSample>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.k > self.n {
            return None;
        }
        let time_s = self.k as f64 / self.rate_hz;
        let dt = 1.0 / self.rate_hz;
        self.k += 1;
        let truth = self.trajectory.state_at(time_s);
        let kin = ArrayKinematics { f_o_b: truth.f_b, omega_ib_b: truth.omega_ib_b, epsilon_b: truth.epsilon_b };
        let sample = (|| -> anyhow::Result<SimSample> {
            let readings = self.array.step(&kin, dt).context("accelerometer array")?;
            let gyro = self.gyro.step(&truth.omega_ib_b, dt).context("gyro triad")?;
            Ok(SimSample { time_s, readings, gyro, truth })
        })();
        Some(sample.with_context(|| format!("simulating t = {time_s} s")))
    }
}
