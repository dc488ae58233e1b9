//! Synthetic array logs: an exact truth trajectory seen through an
//! accelerometer array and a reference gyro triad, each with its error model.

use abins_sensor_model::{
    ArrayGeometry, ArrayKinematics, ArrayReadings, ErrorSpec, GyroErrorSpec, GyroReading, GyroTriadSimulator,
    SampleClock, SensorArraySimulator, TranslationalVibration,
};
use abins_trajectory::{Trajectory, TruthState};
use anyhow::Context;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// When the chips of a simulated IMU array sample the motion (SPEC §9):
/// each IMU on its own clock, the accelerometers behind the gyros, and a
/// broadband vibration that the readout aliases into the clock term.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SampleTiming {
    /// One clock per IMU (geometry order); phases refer to the log's first
    /// sample.
    pub clocks: Vec<SampleClock>,
    /// The accelerometers sample this long before the gyros, s.
    #[serde(default)]
    pub accel_delay_s: f64,
    /// RMS rate of change of a translational vibration of the array, m/s³.
    #[serde(default)]
    pub vibration_jerk_mps3: f64,
    /// Its band, Hz.
    #[serde(default = "default_vibration_band")]
    pub vibration_band_hz: (f64, f64),
}

/// Above the MIMU4444's 31 Hz Nyquist rate, below where the clock term's
/// first-order model (SPEC §9) fails: at 100 Hz a 1 ms old sample is 0.6
/// rad of the vibration's phase behind.
fn default_vibration_band() -> (f64, f64) {
    (40.0, 100.0)
}

impl SampleTiming {
    /// Like the MIMU4444 recordings: 1 kHz clocks within ±0.3 % (drawn from
    /// `seed`), the accelerometers 1.45 ms behind the gyros, 1500 m/s³ of
    /// jerk from a 40–100 Hz vibration that the 62.5 Hz readout aliases.
    pub fn mimu4444_like(imus: usize, seed: u64) -> anyhow::Result<Self> {
        Ok(SampleTiming {
            clocks: abins_sensor_model::draw_clocks(imus, 1000.0, seed)?,
            accel_delay_s: 1.45e-3,
            vibration_jerk_mps3: 1500.0,
            vibration_band_hz: default_vibration_band(),
        })
    }

    /// `Err` naming what is out of range (for a file).
    pub fn validate(&self, imus: usize) -> anyhow::Result<()> {
        if self.clocks.len() != imus {
            anyhow::bail!("{} clocks for {imus} IMUs", self.clocks.len());
        }
        for (i, c) in self.clocks.iter().enumerate() {
            c.validate().with_context(|| format!("clock {}", i + 1))?;
        }
        if !(self.accel_delay_s.abs() <= 0.1) {
            anyhow::bail!("accel_delay_s = {} is not within ±0.1 s", self.accel_delay_s);
        }
        Ok(())
    }
}

/// One simulated instant: what the sensors read, and the truth.
#[derive(Debug, Clone)]
pub struct SimSample {
    /// Sample time, s.
    pub time_s: f64,
    /// Accelerometer readings, geometry order.
    pub readings: ArrayReadings,
    /// Reference gyro triad (array axes).
    pub gyro: GyroReading,
    /// With a [`SampleTiming`]: each IMU's gyro (array axes), read at its
    /// chip's own sample instant.
    pub imu_gyros_b: Option<Vec<Vector3<f64>>>,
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
    timing: Option<(SampleTiming, TranslationalVibration)>,
    /// Per element: its triad (chip), if any.
    chip_of: Vec<Option<usize>>,
    kinematics: Vec<ArrayKinematics>,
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
        let chip_of = (0..geometry.len()).map(|i| geometry.triad_of_element(i)).collect();
        Ok(Simulation {
            timing: None,
            chip_of,
            kinematics: Vec::new(),
            array: SensorArraySimulator::new(geometry, accel_errors, seed).context("accelerometer error model")?,
            gyro: GyroTriadSimulator::new(gyro_errors, seed ^ 0x9e37_79b9_7f4a_7c15).context("gyro error model")?,
            trajectory,
            rate_hz,
            k: 0,
            n,
        })
    }
}

impl Simulation {
    /// Sample as `timing` says (SPEC §9); the vibration is drawn from `seed`.
    pub fn with_timing(mut self, timing: SampleTiming, seed: u64) -> anyhow::Result<Self> {
        let vibration = TranslationalVibration::try_new(
            timing.vibration_jerk_mps3,
            timing.vibration_band_hz,
            16,
            seed ^ 0x5bd1_e995,
        )
        .context("vibration")?;
        self.timing = Some((timing, vibration));
        Ok(self)
    }

    /// Kinematics of the rigid body at `t`, plus the vibration.
    fn kinematics_at(&self, t: f64, vibration: Option<&TranslationalVibration>) -> ArrayKinematics {
        let s = self.trajectory.state_at(t);
        let f = vibration.map_or(Vector3::zeros(), |v| v.specific_force(t));
        ArrayKinematics { f_o_b: s.f_b + f, omega_ib_b: s.omega_ib_b, epsilon_b: s.epsilon_b }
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
            let gyro = self.gyro.step(&truth.omega_ib_b, dt).context("gyro triad")?;
            let Some((timing, vibration)) = &self.timing else {
                let readings = self.array.step(&kin, dt).context("accelerometer array")?;
                return Ok(SimSample { time_s, readings, gyro, imu_gyros_b: None, truth });
            };
            // Each chip samples its latest instant; its accelerometers
            // `accel_delay_s` before its gyros.
            let ages: Vec<f64> = timing.clocks.iter().map(|c| c.age_s(time_s)).collect();
            let d = timing.accel_delay_s;
            let per_chip: Vec<ArrayKinematics> =
                ages.iter().map(|a| self.kinematics_at(time_s - d - a, Some(vibration))).collect();
            let unclocked = self.kinematics_at(time_s - d, Some(vibration));
            self.kinematics = self.chip_of.iter().map(|c| c.map_or(unclocked, |c| per_chip[c])).collect();
            let mut readings = ArrayReadings::new(self.chip_of.len());
            let kinematics = &self.kinematics;
            self.array.step_into_each(|i| &kinematics[i], dt, &mut readings).context("accelerometer array")?;
            // The gyro triad's errors at the stamp, on each chip's own rate.
            let gyro_error = gyro.omega_ib_b - truth.omega_ib_b;
            let imu_gyros_b =
                ages.iter().map(|a| self.trajectory.state_at(time_s - a).omega_ib_b + gyro_error).collect();
            Ok(SimSample { time_s, readings, gyro, imu_gyros_b: Some(imu_gyros_b), truth })
        })();
        Some(sample.with_context(|| format!("simulating t = {time_s} s")))
    }
}
