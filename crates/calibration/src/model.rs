//! Multi-position calibration of each triad from static poses.
//!
//! Two steps, both on plain data:
//!
//! 1. [`StaticPoseDetector`] finds the intervals where the array rests
//!    (a sliding window in which every triad's gyro stays below a rate
//!    threshold and every accelerometer axis varies less than a noise
//!    threshold), merges overlapping static windows into poses and reports
//!    the mean and spread of each triad's readings over each pose. It is
//!    streaming: it holds one window of samples plus running sums.
//! 2. [`calibrate`] fits, per triad, the accelerometer model
//!    `y = K f_sensor + b` (`f_sensor` the specific force in the triad's *sensor*
//!    frame, `y` its three readings) from the condition that at rest
//!    `|f_sensor| = g` in every pose, and takes the gyro bias as the mean gyro
//!    reading over the poses. The result is a [`Calibration`]: per triad the
//!    correction `f_sensor = T (y − b)` with `T = K⁻¹`, and the gyro bias.
//!
//! ## Which `K` is identifiable
//!
//! Static poses only tell the *norm* of the corrected vector. For any
//! rotation `Q`, `|Q T (y − b)| = |T (y − b)|`, so of a general `T` (9
//! numbers) only 6 are identifiable and a convention must fix the other 3.
//! We take `T` **symmetric positive definite** (the stretch factor `P` of the
//! polar decomposition `K⁻¹ = Q P`): the correction then contains no
//! rotation at all, so the triad's frame stays where the nominal geometry
//! puts it (its `array_from_sensor` rotation) and the unidentifiable part of
//! the misalignment is left exactly as uncorrected as it was. A triangular
//! `T` (the other common convention) would instead tie the calibrated frame
//! to the sensor's x axis and rotate the other two axes by their cross-axis
//! errors (~1 %, i.e. ~10 mrad for MPU-9150-class parts) away from the
//! nominal frame. The rotation `Q` between each triad's true and nominal
//! frame needs motion (gyros, or the array solver) to be observed.
//!
//! ## Gravity and the common scale
//!
//! The fit uses the local gravity magnitude `g` ([`TriadFitConfig::gravity_mps2`],
//! default 9.81 m/s²). A wrong `g` by a factor `α` scales the estimated `T`
//! by `α` and leaves the biases unchanged (`|α T (y − b)| = α g`): the scale
//! factors are only as good as `g`, biases do not depend on it. Use the
//! local value (WGS-84 normal gravity at the site) when scale matters.

use abins_sensor_model::error::SensorError;
use abins_sensor_model::{ArrayGeometry, ArraySample, SampleClock};
use nalgebra::{DMatrix, Matrix3, SMatrix, SVector, Vector3};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// Fewest poses for which the 9 parameters (6 of `T`, 3 of `b`) are
/// determined: with exactly 9 the fit interpolates and there is no residual
/// to check it with.
pub const MIN_POSES: usize = 9;
/// Poses recommended for a calibration: a few more than [`MIN_POSES`] so that
/// the residual (and the parameter standard errors) mean something.
pub const RECOMMENDED_POSES: usize = 12;

// ---------------------------------------------------------------------------
// Static-pose detection
// ---------------------------------------------------------------------------

/// Thresholds of the static-pose detector.
///
/// Defaults are chosen for MPU-9150-class triads at ~62.5 Hz:
///
/// - `window_s = 1 s`: long enough for the per-axis std to estimate the
///   noise within ~±10 % (about 60 samples), short enough to find the edges
///   of a 20–30 s pose to within a second.
/// - `gyro_threshold_rad_s = 0.05 rad/s` (~3 °/s): far above the gyro noise
///   (~0.005 (°/s)/√Hz, i.e. ~0.04 °/s per sample) and above a typical
///   uncompensated bias (~1 °/s; the mean of the eight MIMU4444 gyros reads
///   0.02 rad/s at rest), far below a deliberate rotation (tens of °/s).
///   Pass rough biases with [`StaticPoseDetector::with_gyro_bias`] if the
///   gyros are worse.
/// - `accel_std_threshold_mps2 = 0.2 m/s²`: it applies to every axis of
///   every triad, so it must clear the noisiest channel. Measured at rest on
///   the MIMU4444 recordings, the per-sample std is 0.03–0.05 m/s² on most
///   axes (the datasheet's 400 µg/√Hz gives 0.031 at 62.5 Hz; the z axes
///   sit at ~0.048) but 0.12 m/s² on imu4's x axis, so 0.05 would reject
///   every window. 0.2 m/s² makes the accelerometer criterion about as
///   sensitive as the gyro one: tilting at a steady rate ω moves a gravity
///   component as a ramp of std `g ω W / √12` over the window `W`, which
///   reaches 0.14–0.2 m/s² at ω = 0.05–0.07 rad/s. Without gyros it is
///   the only criterion; with them it mostly catches shocks.
/// - `min_duration_s = 5 s`: a pose mean over ≥ 300 samples has a noise of
///   ≲ 2·10⁻³ m/s² on a 0.03 m/s² channel; shorter rests (pauses in a
///   hand-held motion) are dropped.
/// - `max_gap_s = 0.25 s`: a longer hole in the time stamps (lost packets)
///   ends the current pose and restarts the window, since the board may have
///   moved unseen.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StaticDetectorConfig {
    /// Length of the sliding window, s.
    pub window_s: f64,
    /// Largest gyro magnitude (after removing the rough bias) allowed in a
    /// static window, rad/s.
    pub gyro_threshold_rad_s: f64,
    /// Largest per-axis sample standard deviation of the specific force in a
    /// static window, m/s².
    pub accel_std_threshold_mps2: f64,
    /// Shortest pose reported, s (first to last sample).
    pub min_duration_s: f64,
    /// Largest time step treated as continuous data, s.
    pub max_gap_s: f64,
}

impl Default for StaticDetectorConfig {
    fn default() -> Self {
        StaticDetectorConfig {
            window_s: 1.0,
            gyro_threshold_rad_s: 0.05,
            accel_std_threshold_mps2: 0.2,
            min_duration_s: 5.0,
            max_gap_s: 0.25,
        }
    }
}

impl StaticDetectorConfig {
    /// `Err` naming the first field that is not finite and positive.
    pub fn validate(&self) -> Result<(), SensorError> {
        use abins_sensor_model::error::check_positive;
        check_positive("window_s", self.window_s)?;
        check_positive("gyro_threshold_rad_s", self.gyro_threshold_rad_s)?;
        check_positive("accel_std_threshold_mps2", self.accel_std_threshold_mps2)?;
        check_positive("min_duration_s", self.min_duration_s)?;
        check_positive("max_gap_s", self.max_gap_s)?;
        Ok(())
    }
}

/// Statistics of one triad over one pose.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TriadPoseStats {
    /// Mean accelerometer readings (sensor frame), m/s².
    pub mean_f_sensor_mps2: Vector3<f64>,
    /// Per-axis sample standard deviation of the readings, m/s².
    pub std_f_sensor_mps2: Vector3<f64>,
    /// Mean gyro readings (sensor frame), rad/s, over the samples that had
    /// gyro data (`None` if none had).
    pub mean_omega_sensor_rad_s: Option<Vector3<f64>>,
    /// Per-axis sample standard deviation of the gyro readings, rad/s.
    pub std_omega_sensor_rad_s: Option<Vector3<f64>>,
}

/// One static pose: a maximal union of overlapping static windows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StaticPose {
    /// Time of the first sample, s.
    pub start_s: f64,
    /// Time of the last sample, s.
    pub end_s: f64,
    /// Number of samples averaged.
    pub samples: usize,
    /// Per triad, in geometry order.
    pub triads: Vec<TriadPoseStats>,
}

impl StaticPose {
    /// `end_s − start_s`.
    pub fn duration_s(&self) -> f64 {
        self.end_s - self.start_s
    }
}

/// A buffered sample of the window.
#[derive(Debug, Clone)]
struct Buffered {
    index: u64,
    time_s: f64,
    f: Vec<Vector3<f64>>,
    omega: Option<Vec<Vector3<f64>>>,
    /// Some triad's gyro (less its bias) is above the rate threshold.
    moving: bool,
}

/// Running sums over the detector's window, so that judging a window costs
/// the same whatever its length (at 1 kHz a window holds 1000 samples and
/// is judged at every sample: summing it afresh made the detector the
/// whole cost of a replay of an array of IMUs). Per triad the specific
/// force is shifted by a reference (the window's first sample after a
/// reset) to keep the variance free of cancellation.
#[derive(Debug, Clone, Default)]
struct WindowSums {
    reference: Vec<Vector3<f64>>,
    sum: Vec<Vector3<f64>>,
    sum_sq: Vec<Vector3<f64>>,
    /// Samples in the window with `moving` set.
    moving: usize,
}

impl WindowSums {
    fn clear(&mut self) {
        self.reference.clear();
        self.sum.clear();
        self.sum_sq.clear();
        self.moving = 0;
    }

    /// Add (`sign` = 1) or take out (−1) one sample.
    fn update(&mut self, s: &Buffered, sign: f64) {
        if self.reference.is_empty() {
            self.reference = s.f.clone();
            self.sum = vec![Vector3::zeros(); s.f.len()];
            self.sum_sq = vec![Vector3::zeros(); s.f.len()];
        }
        for (t, f) in s.f.iter().enumerate() {
            let d = f - self.reference[t];
            self.sum[t] += sign * d;
            self.sum_sq[t] += sign * d.component_mul(&d);
        }
        if s.moving {
            if sign > 0.0 {
                self.moving += 1;
            } else {
                self.moving -= 1;
            }
        }
    }

    /// Per triad and axis, `Σ (f − mean)²` over the `n` samples.
    fn squared_deviations(&self, t: usize, n: f64) -> Vector3<f64> {
        self.sum_sq[t] - self.sum[t].component_mul(&self.sum[t]) / n
    }
}

/// Running sums of one candidate pose, shifted by its first sample to keep
/// the variance free of cancellation.
#[derive(Debug, Clone)]
struct PoseAccumulator {
    first_index: u64,
    last_index: u64,
    start_s: f64,
    end_s: f64,
    samples: usize,
    f_shift: Vec<Vector3<f64>>,
    f_sum: Vec<Vector3<f64>>,
    f_sum_sq: Vec<Vector3<f64>>,
    omega_shift: Option<Vec<Vector3<f64>>>,
    omega_samples: usize,
    omega_sum: Vec<Vector3<f64>>,
    omega_sum_sq: Vec<Vector3<f64>>,
}

impl PoseAccumulator {
    fn new(first: &Buffered) -> Self {
        let n = first.f.len();
        PoseAccumulator {
            first_index: first.index,
            last_index: first.index,
            start_s: first.time_s,
            end_s: first.time_s,
            samples: 0,
            f_shift: first.f.clone(),
            f_sum: vec![Vector3::zeros(); n],
            f_sum_sq: vec![Vector3::zeros(); n],
            omega_shift: None,
            omega_samples: 0,
            omega_sum: vec![Vector3::zeros(); n],
            omega_sum_sq: vec![Vector3::zeros(); n],
        }
    }

    fn add(&mut self, s: &Buffered) {
        self.last_index = s.index;
        self.end_s = s.time_s;
        self.samples += 1;
        for t in 0..s.f.len() {
            let d = s.f[t] - self.f_shift[t];
            self.f_sum[t] += d;
            self.f_sum_sq[t] += d.component_mul(&d);
        }
        if let Some(omega) = &s.omega {
            let shift = self.omega_shift.get_or_insert_with(|| omega.clone());
            self.omega_samples += 1;
            for t in 0..omega.len() {
                let d = omega[t] - shift[t];
                self.omega_sum[t] += d;
                self.omega_sum_sq[t] += d.component_mul(&d);
            }
        }
    }

    fn finish(&self) -> StaticPose {
        let mean_std = |shift: &Vector3<f64>, sum: &Vector3<f64>, sum_sq: &Vector3<f64>, n: usize| {
            let nf = n as f64;
            let m = sum / nf;
            let var = if n > 1 { (sum_sq - m.component_mul(&m) * nf) / (nf - 1.0) } else { Vector3::zeros() };
            (shift + m, var.map(|v| v.max(0.0).sqrt()))
        };
        let triads = (0..self.f_shift.len())
            .map(|t| {
                let (mean_f, std_f) = mean_std(&self.f_shift[t], &self.f_sum[t], &self.f_sum_sq[t], self.samples);
                let omega = self
                    .omega_shift
                    .as_ref()
                    .map(|shift| mean_std(&shift[t], &self.omega_sum[t], &self.omega_sum_sq[t], self.omega_samples));
                TriadPoseStats {
                    mean_f_sensor_mps2: mean_f,
                    std_f_sensor_mps2: std_f,
                    mean_omega_sensor_rad_s: omega.map(|o| o.0),
                    std_omega_sensor_rad_s: omega.map(|o| o.1),
                }
            })
            .collect();
        StaticPose { start_s: self.start_s, end_s: self.end_s, samples: self.samples, triads }
    }
}

/// Streaming static-pose detector (see [`StaticDetectorConfig`] for the
/// criteria). Memory is one window of samples plus one candidate pose's
/// running sums, whatever the length of the recording.
///
/// A window is the shortest run of recent samples that spans `window_s`
/// (first to last sample); it is judged once the stream has covered a full
/// window since the start (or the last gap).
/// A static window that overlaps the current candidate pose extends it (so a
/// single window flickering over a threshold does not split a pose); one
/// that does not overlap starts a new candidate. A candidate that no later
/// window can overlap is closed and reported if it lasts at least
/// `min_duration_s`.
#[derive(Debug, Clone)]
pub struct StaticPoseDetector {
    config: StaticDetectorConfig,
    triads: usize,
    gyro_bias_rad_s: Vec<Vector3<f64>>,
    window: VecDeque<Buffered>,
    /// Running sums over `window`.
    sums: WindowSums,
    next_index: u64,
    last_time_s: Option<f64>,
    candidate: Option<PoseAccumulator>,
    /// [`Self::push_sample`]'s per-triad vectors, reused.
    scratch_f_sensor_mps2: Vec<Vector3<f64>>,
}

impl StaticPoseDetector {
    /// Detector for an array of `triads` triads.
    pub fn try_new(config: StaticDetectorConfig, triads: usize) -> Result<Self, SensorError> {
        config.validate()?;
        if triads == 0 {
            return Err(SensorError::ReadingCount { what: "triads of the detector", expected: 1, got: 0 });
        }
        Ok(StaticPoseDetector {
            config,
            triads,
            gyro_bias_rad_s: vec![Vector3::zeros(); triads],
            window: VecDeque::new(),
            sums: WindowSums::default(),
            next_index: 0,
            last_time_s: None,
            candidate: None,
            scratch_f_sensor_mps2: Vec::new(),
        })
    }

    /// Rough per-triad gyro biases (sensor frame, rad/s) subtracted before
    /// the rate threshold; default zero. For gyros whose bias approaches the
    /// threshold, e.g. the per-axis median of a first pass over the file.
    pub fn with_gyro_bias(mut self, gyro_bias_rad_s: Vec<Vector3<f64>>) -> Result<Self, SensorError> {
        if gyro_bias_rad_s.len() != self.triads {
            return Err(SensorError::ReadingCount {
                what: "gyro biases",
                expected: self.triads,
                got: gyro_bias_rad_s.len(),
            });
        }
        check_vectors("gyro bias (rad/s)", &gyro_bias_rad_s)?;
        self.gyro_bias_rad_s = gyro_bias_rad_s;
        Ok(self)
    }

    /// The thresholds in use.
    pub fn config(&self) -> &StaticDetectorConfig {
        &self.config
    }

    /// Feed one sample; returns the pose that this sample closed, if any.
    ///
    /// Errors: wrong number of triads, non-finite values, time not strictly
    /// increasing. The detector is unchanged by a rejected sample.
    pub fn push(
        &mut self,
        time_s: f64,
        f_sensor_mps2: &[Vector3<f64>],
        omega_sensor_rad_s: Option<&[Vector3<f64>]>,
    ) -> Result<Option<StaticPose>, SensorError> {
        abins_sensor_model::error::check_finite("time_s", time_s)?;
        if f_sensor_mps2.len() != self.triads {
            return Err(SensorError::ReadingCount {
                what: "accelerometer triads in sample",
                expected: self.triads,
                got: f_sensor_mps2.len(),
            });
        }
        check_vectors("specific force (m/s²)", f_sensor_mps2)?;
        if let Some(omega) = omega_sensor_rad_s {
            if omega.len() != self.triads {
                return Err(SensorError::ReadingCount {
                    what: "gyro triads in sample",
                    expected: self.triads,
                    got: omega.len(),
                });
            }
            check_vectors("angular rate (rad/s)", omega)?;
        }
        let mut closed = None;
        if let Some(last) = self.last_time_s {
            if time_s <= last {
                return Err(SensorError::InvalidParameter {
                    name: "time_s",
                    value: time_s,
                    reason: "sample times must increase strictly",
                });
            }
            if time_s - last > self.config.max_gap_s {
                closed = self.close_candidate();
                self.window.clear();
                self.sums.clear();
            }
        }
        self.last_time_s = Some(time_s);
        let threshold_sq = self.config.gyro_threshold_rad_s * self.config.gyro_threshold_rad_s;
        let moving = omega_sensor_rad_s.is_some_and(|omega| {
            omega.iter().zip(&self.gyro_bias_rad_s).any(|(o, b)| (o - b).norm_squared() > threshold_sq)
        });
        let sample = Buffered {
            index: self.next_index,
            time_s,
            f: f_sensor_mps2.to_vec(),
            omega: omega_sensor_rad_s.map(|o| o.to_vec()),
            moving,
        };
        self.sums.update(&sample, 1.0);
        self.window.push_back(sample);
        self.next_index += 1;
        // Keep the shortest run of recent samples that spans `window_s`.
        while self.window.len() >= 2 && time_s - self.window[1].time_s >= self.config.window_s {
            if let Some(old) = self.window.pop_front() {
                self.sums.update(&old, -1.0);
            }
        }
        let window_full = self.window.front().is_some_and(|s| time_s - s.time_s >= self.config.window_s);
        let window_start = self.window.front().map_or(0, |s| s.index);
        // No later window reaches back to the candidate: report it.
        if self.candidate.as_ref().is_some_and(|c| c.last_index < window_start) {
            closed = closed.or(self.close_candidate());
        }
        if window_full && self.window.len() >= 3 && self.window_is_static() {
            match &mut self.candidate {
                Some(c) => {
                    // The window holds consecutive indices: the new ones
                    // are its tail, from `last + 1` on.
                    let from = (c.last_index + 1).saturating_sub(window_start) as usize;
                    for s in self.window.range(from.min(self.window.len())..) {
                        c.add(s);
                    }
                }
                None => {
                    let mut c = PoseAccumulator::new(&self.window[0]);
                    for s in &self.window {
                        c.add(s);
                    }
                    self.candidate = Some(c);
                }
            }
        }
        Ok(closed)
    }

    /// [`Self::push`] for an [`ArraySample`] of an array of IMUs: each
    /// triad's three readings are its sensor-frame specific force, its
    /// gyro `imu_gyros_sensor_rad_s` (none where the sample has none).
    pub fn push_sample(
        &mut self,
        geometry: &ArrayGeometry,
        sample: &ArraySample,
    ) -> Result<Option<StaticPose>, SensorError> {
        let mut f = std::mem::take(&mut self.scratch_f_sensor_mps2);
        f.resize(geometry.triads().len(), Vector3::zeros());
        let res = geometry.triad_readings_sensor(&sample.readings_mps2, &mut f).and_then(|()| {
            let gyros = &sample.imu_gyros_sensor_rad_s;
            self.push(sample.time_s, &f, (!gyros.is_empty()).then_some(gyros.as_slice()))
        });
        self.scratch_f_sensor_mps2 = f;
        res
    }

    /// End of the stream: the pending pose, if long enough. The detector is
    /// reset and can take a new stream.
    pub fn finish(&mut self) -> Option<StaticPose> {
        let pose = self.close_candidate();
        self.window.clear();
        self.sums.clear();
        self.last_time_s = None;
        pose
    }

    fn close_candidate(&mut self) -> Option<StaticPose> {
        let c = self.candidate.take()?;
        debug_assert!(c.first_index <= c.last_index);
        (c.end_s - c.start_s >= self.config.min_duration_s).then(|| c.finish())
    }

    fn window_is_static(&self) -> bool {
        let n = self.window.len() as f64;
        let var_limit = self.config.accel_std_threshold_mps2 * self.config.accel_std_threshold_mps2 * (n - 1.0);
        self.sums.moving == 0 && (0..self.triads).all(|t| self.sums.squared_deviations(t, n).max() <= var_limit)
    }
}

/// Run a [`StaticPoseDetector`] over a whole stream and collect the poses.
pub fn detect_static_poses<'a>(
    config: StaticDetectorConfig,
    geometry: &ArrayGeometry,
    samples: impl IntoIterator<Item = &'a ArraySample>,
) -> Result<Vec<StaticPose>, SensorError> {
    let mut detector = StaticPoseDetector::try_new(config, geometry.triads().len())?;
    let mut poses = Vec::new();
    for s in samples {
        if let Some(p) = detector.push_sample(geometry, s)? {
            poses.push(p);
        }
    }
    poses.extend(detector.finish());
    Ok(poses)
}

fn check_vectors(name: &'static str, v: &[Vector3<f64>]) -> Result<(), SensorError> {
    match v.iter().flat_map(|x| x.iter()).find(|x| !x.is_finite()) {
        Some(bad) => Err(SensorError::InvalidParameter { name, value: *bad, reason: "must be finite" }),
        None => Ok(()),
    }
}

// ---------------------------------------------------------------------------
// Accelerometer fit
// ---------------------------------------------------------------------------

/// Settings of the per-triad fit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TriadFitConfig {
    /// Local gravity magnitude `g`, m/s² (see the module docs: it sets the
    /// common scale of `T`, not the biases).
    pub gravity_mps2: f64,
    /// Largest accepted condition number of the fit's Jacobian with unit
    /// columns (the noise of the estimates grows roughly in proportion).
    /// 1.6 for the 20 orientations of each MIMU4444 recording, ~6 for 20
    /// spread over the sphere, 31 when gravity stays within a hemisphere
    /// (tilts ≤ 90° from one axis), 230 within a 60° cap, 900 within 45°,
    /// unbounded for rotations about one axis only. The default, 100,
    /// accepts a hemisphere and rejects caps of 60° and narrower.
    pub max_condition: f64,
    /// Iteration limit of Levenberg–Marquardt (it needs ~3–5 from the
    /// ellipsoid start).
    pub max_iterations: usize,
}

impl Default for TriadFitConfig {
    fn default() -> Self {
        TriadFitConfig { gravity_mps2: 9.81, max_condition: 100.0, max_iterations: 100 }
    }
}

/// Result of fitting one triad: `f_sensor = T (y − b)` with `T` symmetric.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AccelFit {
    /// `T = K⁻¹`, symmetric positive definite (sensor frame).
    pub correction: Matrix3<f64>,
    /// `b`, m/s² (sensor frame).
    pub bias_mps2: Vector3<f64>,
    /// RMS of `|y_p| − g` over the poses (no correction), m/s².
    pub residual_rms_before_mps2: f64,
    /// RMS of `|T (y_p − b)| − g` at the solution, m/s².
    pub residual_rms_after_mps2: f64,
    /// Standard errors of `b` from the residual and the Jacobian
    /// (`s² (JᵀJ)⁻¹`, `s² = RSS / (P − 9)`); `None` with exactly 9 poses.
    pub bias_std_mps2: Option<Vector3<f64>>,
    /// Condition number of the Jacobian with unit columns at the solution.
    pub condition_number: f64,
    /// Levenberg–Marquardt iterations taken.
    pub iterations: usize,
}

type Params = SVector<f64, 9>;

fn unpack(p: &Params) -> (Matrix3<f64>, Vector3<f64>) {
    let t = Matrix3::new(p[0], p[3], p[4], p[3], p[1], p[5], p[4], p[5], p[2]);
    (t, Vector3::new(p[6], p[7], p[8]))
}

fn pack(t: &Matrix3<f64>, b: &Vector3<f64>) -> Params {
    Params::from_column_slice(&[t[(0, 0)], t[(1, 1)], t[(2, 2)], t[(0, 1)], t[(0, 2)], t[(1, 2)], b.x, b.y, b.z])
}

/// Residuals `|T (y_p − b)| − g` and their Jacobian in the order of [`pack`].
fn residuals_jacobian(p: &Params, y: &[Vector3<f64>], g: f64) -> (DMatrix<f64>, Vec<f64>) {
    let (t, b) = unpack(p);
    let mut jac = DMatrix::zeros(y.len(), 9);
    let mut r = Vec::with_capacity(y.len());
    for (row, yp) in y.iter().enumerate() {
        let u = yp - b;
        let v = t * u;
        let norm = v.norm();
        r.push(norm - g);
        let n = if norm > 0.0 { v / norm } else { Vector3::zeros() };
        let d = [n.x * u.x, n.y * u.y, n.z * u.z, n.x * u.y + n.y * u.x, n.x * u.z + n.z * u.x, n.y * u.z + n.z * u.y];
        let db = -(t * n);
        for (c, value) in d.iter().chain(db.iter()).enumerate() {
            jac[(row, c)] = *value;
        }
    }
    (jac, r)
}

fn rms(r: &[f64]) -> f64 {
    (r.iter().map(|x| x * x).sum::<f64>() / r.len() as f64).sqrt()
}

/// Iteration cap of every eigen-decomposition here: nalgebra's uncapped
/// one never returns on a non-finite matrix.
const EIGEN_MAX_ITERATIONS: usize = 1000;

/// Square root of a symmetric positive definite matrix, `None` otherwise.
fn sym_sqrt(a: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    let e = a.try_symmetric_eigen(f64::EPSILON, EIGEN_MAX_ITERATIONS)?;
    if !e.eigenvalues.iter().all(|l| l.is_finite() && *l > 0.0) {
        return None;
    }
    let d = Matrix3::from_diagonal(&e.eigenvalues.map(f64::sqrt));
    Some(e.eigenvectors * d * e.eigenvectors.transpose())
}

/// Linear least-squares ellipsoid `(y − b)ᵀ A (y − b) = g²` through the
/// points (the smallest eigenvector of the 10 × 10 normal matrix of the
/// general quadric), giving `T₀ = √A`, `b₀`. `None` if the quadric is not an
/// ellipsoid (too few or badly spread points).
fn ellipsoid_start(y: &[Vector3<f64>], g: f64) -> Option<Params> {
    // Work in units of g so that the quadratic, linear and constant columns
    // have similar sizes.
    let mut m = SMatrix::<f64, 10, 10>::zeros();
    for yp in y {
        let q = yp / g;
        let row = SVector::<f64, 10>::from_column_slice(&[
            q.x * q.x,
            q.y * q.y,
            q.z * q.z,
            2.0 * q.x * q.y,
            2.0 * q.x * q.z,
            2.0 * q.y * q.z,
            q.x,
            q.y,
            q.z,
            1.0,
        ]);
        m += row * row.transpose();
    }
    let e = m.try_symmetric_eigen(f64::EPSILON, EIGEN_MAX_ITERATIONS)?;
    let k = e.eigenvalues.imin();
    let v = e.eigenvectors.column(k);
    let a = Matrix3::new(v[0], v[3], v[4], v[3], v[1], v[5], v[4], v[5], v[2]);
    let c = Vector3::new(v[6], v[7], v[8]);
    // qᵀAq + cᵀq + d = 0  ⇔  (q − b)ᵀA(q − b) = bᵀAb − d with b = −A⁻¹c/2.
    let b = -a.try_inverse()? * c / 2.0;
    let level = (b.transpose() * a * b)[0] - v[9];
    let a_unit = a / level;
    let t = sym_sqrt(&a_unit)?;
    Some(pack(&t, &(b * g)))
}

/// Fit one triad from its mean readings over the static poses
/// (`|T (y_p − b)| = g`, 9 parameters), by Levenberg–Marquardt from the
/// linear ellipsoid fit (or from `T = I, b = 0` when that is not an
/// ellipsoid).
///
/// Errors: fewer than [`MIN_POSES`] poses (`ReadingCount`), non-finite input
/// or a bad config (`InvalidParameter`), poses that do not span enough
/// directions (`InvalidParameter` named "condition number of the pose
/// set"; add orientations, in particular about the axis that is missing),
/// or a solution that is not positive definite (`Numerical`).
pub fn fit_accel_triad(y_means_mps2: &[Vector3<f64>], config: &TriadFitConfig) -> Result<AccelFit, SensorError> {
    let g = config.gravity_mps2;
    abins_sensor_model::error::check_positive("gravity_mps2", g)?;
    abins_sensor_model::error::check_positive("max_condition", config.max_condition)?;
    if y_means_mps2.len() < MIN_POSES {
        return Err(SensorError::ReadingCount {
            what: "static poses (9 parameters per triad)",
            expected: MIN_POSES,
            got: y_means_mps2.len(),
        });
    }
    check_vectors("pose mean specific force (m/s²)", y_means_mps2)?;
    let before: Vec<f64> = y_means_mps2.iter().map(|y| y.norm() - g).collect();
    let identity = pack(&Matrix3::identity(), &Vector3::zeros());
    let mut p = ellipsoid_start(y_means_mps2, g).unwrap_or(identity);
    let (mut jac, mut r) = residuals_jacobian(&p, y_means_mps2, g);
    let mut cost: f64 = r.iter().map(|x| x * x).sum();
    let mut lambda = 1e-3;
    let mut iterations = 0;
    while iterations < config.max_iterations {
        iterations += 1;
        let jt = jac.transpose();
        let jtj = &jt * &jac;
        let jtr = &jt * DMatrix::from_column_slice(r.len(), 1, &r);
        let mut improved = false;
        let mut step_small = false;
        for _ in 0..20 {
            let mut a = jtj.clone();
            for i in 0..9 {
                a[(i, i)] += lambda * jtj[(i, i)].max(1e-12);
            }
            let Some(step) = a.cholesky().map(|c| c.solve(&(-&jtr))) else {
                lambda *= 10.0;
                continue;
            };
            let candidate = p + Params::from_iterator(step.iter().copied());
            let (j2, r2) = residuals_jacobian(&candidate, y_means_mps2, g);
            let c2: f64 = r2.iter().map(|x| x * x).sum();
            if c2.is_finite() && c2 <= cost {
                step_small = step.norm() <= 1e-12 * (1.0 + p.norm()) || cost - c2 <= 1e-15 * cost.max(1e-300);
                p = candidate;
                jac = j2;
                r = r2;
                cost = c2;
                lambda = (lambda / 10.0).max(1e-12);
                improved = true;
                break;
            }
            lambda *= 10.0;
        }
        if !improved || step_small {
            break;
        }
    }
    let (t, b) = unpack(&p);
    // Conditioning with unit columns: the T columns are in m/s², the b ones
    // dimensionless; normalising removes that arbitrary scale.
    let mut scaled = jac.clone();
    for mut col in scaled.column_iter_mut() {
        let n = col.norm();
        if n > 0.0 {
            col /= n;
        }
    }
    let sv = scaled.singular_values();
    let condition = sv.max() / sv.min();
    if !(condition <= config.max_condition) {
        return Err(SensorError::InvalidParameter {
            name: "condition number of the pose set",
            value: condition,
            reason: "poses do not span enough directions to determine scale, cross-axis and bias; add orientations",
        });
    }
    if !t.try_symmetric_eigen(f64::EPSILON, EIGEN_MAX_ITERATIONS).is_some_and(|e| e.eigenvalues.min() > 0.0) {
        return Err(SensorError::Numerical { what: "accelerometer fit: correction matrix not positive definite" });
    }
    let bias_std_mps2 = (y_means_mps2.len() > 9)
        .then(|| {
            let s2 = cost / (y_means_mps2.len() - 9) as f64;
            (jac.transpose() * &jac)
                .try_inverse()
                .map(|cov| Vector3::new(cov[(6, 6)], cov[(7, 7)], cov[(8, 8)]).map(|v| (s2 * v).max(0.0).sqrt()))
        })
        .flatten();
    Ok(AccelFit {
        correction: t,
        bias_mps2: b,
        residual_rms_before_mps2: rms(&before),
        residual_rms_after_mps2: rms(&r),
        bias_std_mps2,
        condition_number: condition,
        iterations,
    })
}

// ---------------------------------------------------------------------------
// The calibration
// ---------------------------------------------------------------------------

/// Calibration of one triad (plain data; row-major arrays so that a TOML
/// file reads like the matrices).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TriadCalibration {
    /// `T = K⁻¹`, row-major, sensor frame: `f_sensor = T (y − b)`.
    pub accel_correction: [[f64; 3]; 3],
    /// `b`, m/s², sensor frame.
    pub accel_bias_mps2: [f64; 3],
    /// Gyro bias, rad/s, sensor frame (mean over the poses; includes the
    /// Earth rate, see [`calibrate`]). `None` without gyro data.
    pub gyro_bias_rad_s: Option<[f64; 3]>,
    /// RMS of `|y_p| − g` over the poses before correction, m/s².
    pub residual_rms_before_mps2: f64,
    /// RMS of `|f_p| − g` after correction, m/s².
    pub residual_rms_after_mps2: f64,
    /// Offsets of the x, y and z accelerometers (rows) from the IMU's
    /// nominal position, sensor frame, m: where the three proof masses
    /// really are (see [`crate::refinement`]). `None`: at the nominal position.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub element_offsets_m: Option<[[f64; 3]; 3]>,
    /// How much noisier each of the x, y, z accelerometers is than the
    /// estimator's σ in motion (from the dynamic part: the readings'
    /// scatter about the rigid-body field per element, relative to all
    /// elements'); `None`: all alike.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reading_sigma_scale: Option<[f64; 3]>,
}

impl TriadCalibration {
    /// No correction.
    pub fn identity() -> Self {
        TriadCalibration {
            accel_correction: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            accel_bias_mps2: [0.0; 3],
            gyro_bias_rad_s: None,
            residual_rms_before_mps2: 0.0,
            residual_rms_after_mps2: 0.0,
            element_offsets_m: None,
            reading_sigma_scale: None,
        }
    }

    /// `T` as a matrix.
    pub fn correction_matrix(&self) -> Matrix3<f64> {
        let r = &self.accel_correction;
        Matrix3::new(r[0][0], r[0][1], r[0][2], r[1][0], r[1][1], r[1][2], r[2][0], r[2][1], r[2][2])
    }

    /// `f_sensor = T (y − b)`.
    pub fn correct_accel(&self, y_sensor_mps2: &Vector3<f64>) -> Vector3<f64> {
        self.correction_matrix() * (y_sensor_mps2 - Vector3::from(self.accel_bias_mps2))
    }

    /// The gyro bias `b_g`, sensor axes, rad/s (zero where not calibrated).
    pub fn gyro_bias(&self) -> Vector3<f64> {
        self.gyro_bias_rad_s.map_or(Vector3::zeros(), Vector3::from)
    }

    /// `ω − b_g` (unchanged without a gyro bias).
    pub fn correct_gyro(&self, omega_sensor_rad_s: &Vector3<f64>) -> Vector3<f64> {
        omega_sensor_rad_s - self.gyro_bias()
    }
}

/// Largest accelerometer-to-gyro delay a calibration may hold, s.
const MAX_ACCEL_DELAY_S: f64 = 0.1;

/// Per-triad calibration of an array, in geometry order, with the data it
/// came from. Serialisable; reading and writing files is the caller's job.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// `g` used in the fit, m/s².
    pub gravity_mps2: f64,
    /// Number of static poses used.
    pub poses: usize,
    /// Delay of the accelerometer channels behind the gyros, s (positive:
    /// the accelerometers lag), estimated from dynamic data by `abins
    /// calibrate` (see `abins_angular_rate::delay`); `None` when not
    /// estimated. Replay moves the accelerometric rate onto the gyros' time
    /// base with it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub accel_delay_s: Option<f64>,
    /// The chips' sample clocks (SPEC §9), measured on the calibration
    /// log's gyros; `None` when not estimated.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clock: Option<ClockCalibration>,
    /// The estimator settings `abins calibrate` measured and tuned on the
    /// log; replay uses them unless told otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estimator: Option<EstimatorSettings>,
    /// One entry per triad of the geometry.
    pub triads: Vec<TriadCalibration>,
}

/// The chips' sample clocks as calibrated (one per triad, geometry order).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClockCalibration {
    /// Absolute time the clocks' phases refer to (the calibration log's
    /// first sample), s. The phases hold for that log only: a chip's clock
    /// restarts at power-up, so replay finds the phases of each log from
    /// its accelerometers ([`abins_sensor_model::clock_tracking`]); the rates carry over.
    pub reference_epoch_s: f64,
    /// The array's readout period found in the log, s.
    pub readout_period_s: f64,
    /// Fraction of the chips' gyro disagreement the fitted ages explain.
    pub disagreement_explained: f64,
    /// One clock per triad.
    pub chips: Vec<SampleClock>,
}

/// Settings of the angular-rate estimator, as `abins calibrate` chose them
/// (plain data; the replay side maps them onto a solver).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EstimatorSettings {
    /// Per-reading white noise at rest (the poses' scatter), m/s².
    pub rest_sigma_mps2: f64,
    /// Per-reading noise of the moving array about the rigid-body field
    /// (with the clock term where modelled), median over the fast samples,
    /// m/s².
    pub dynamic_sigma_mps2: f64,
    /// The σ the estimator assumes, m/s² (the rest σ, or what calibrate's
    /// tuning against the gyros chose where that did better on held-out
    /// blocks of the log).
    pub reading_sigma_mps2: f64,
    /// Spectral density of the angular jerk driving ε, rad/s²/√s (chosen
    /// by the same tuning).
    pub angular_accel_noise: f64,
    /// Gauss–Newton iterations per sample.
    pub iterations: usize,
    /// Lag of the smoother for offline replay, samples.
    pub smooth_lag_samples: usize,
    /// Whether the chips' clock term is modelled.
    pub clock_model: bool,
}

impl EstimatorSettings {
    /// `Err` naming the first value out of its domain.
    pub fn validate(&self) -> Result<(), SensorError> {
        for (name, v) in [
            ("estimator.rest_sigma_mps2", self.rest_sigma_mps2),
            ("estimator.dynamic_sigma_mps2", self.dynamic_sigma_mps2),
            ("estimator.reading_sigma_mps2", self.reading_sigma_mps2),
            ("estimator.angular_accel_noise", self.angular_accel_noise),
        ] {
            abins_sensor_model::error::check_positive(name, v)?;
            if v > 1e9 {
                return Err(SensorError::InvalidParameter { name, value: v, reason: "must be at most 1e9" });
            }
        }
        if !(1..=100_000).contains(&self.smooth_lag_samples) {
            return Err(SensorError::InvalidParameter {
                name: "estimator.smooth_lag_samples",
                value: self.smooth_lag_samples as f64,
                reason: "must be 1 to 100000",
            });
        }
        if !(1..=100).contains(&self.iterations) {
            return Err(SensorError::InvalidParameter {
                name: "estimator.iterations",
                value: self.iterations as f64,
                reason: "must be 1 to 100",
            });
        }
        Ok(())
    }
}

impl Calibration {
    /// No correction for `triads` triads.
    pub fn identity(triads: usize) -> Self {
        Calibration {
            gravity_mps2: 9.81,
            poses: 0,
            accel_delay_s: None,
            clock: None,
            estimator: None,
            triads: vec![TriadCalibration::identity(); triads],
        }
    }

    /// `Err` if a value is not finite or a correction matrix is singular
    /// (for a calibration read from a file).
    pub fn validate(&self) -> Result<(), SensorError> {
        abins_sensor_model::error::check_positive("gravity_mps2", self.gravity_mps2)?;
        if let Some(d) = self.accel_delay_s
            && !(d.abs() <= MAX_ACCEL_DELAY_S)
        {
            return Err(SensorError::InvalidParameter {
                name: "accel_delay_s",
                value: d,
                reason: "must be finite and within ±0.1 s",
            });
        }
        if let Some(c) = &self.clock {
            abins_sensor_model::error::check_finite("clock.reference_epoch_s", c.reference_epoch_s)?;
            abins_sensor_model::error::check_positive("clock.readout_period_s", c.readout_period_s)?;
            abins_sensor_model::error::check_finite("clock.disagreement_explained", c.disagreement_explained)?;
            if c.chips.len() != self.triads.len() {
                return Err(SensorError::ReadingCount {
                    what: "clock.chips",
                    expected: self.triads.len(),
                    got: c.chips.len(),
                });
            }
            for chip in &c.chips {
                chip.validate()?;
            }
        }
        if let Some(e) = &self.estimator {
            e.validate()?;
        }
        for t in &self.triads {
            let values =
                t.accel_correction.iter().flatten().chain(&t.accel_bias_mps2).chain(t.gyro_bias_rad_s.iter().flatten());
            if let Some(bad) = values.copied().find(|x| !x.is_finite()) {
                return Err(SensorError::InvalidParameter {
                    name: "calibration entry",
                    value: bad,
                    reason: "must be finite",
                });
            }
            if let Some(bad) = t.reading_sigma_scale.iter().flatten().copied().find(|x| !(*x > 0.0 && *x <= 1e3)) {
                return Err(SensorError::InvalidParameter {
                    name: "reading_sigma_scale",
                    value: bad,
                    reason: "must be positive and at most 1000",
                });
            }
            if let Some(bad) = t.element_offsets_m.iter().flatten().flatten().copied().find(|x| !(x.abs() <= 0.05)) {
                return Err(SensorError::InvalidParameter {
                    name: "element_offsets_m",
                    value: bad,
                    reason: "must be finite and within ±0.05 m",
                });
            }
            let det = t.correction_matrix().determinant();
            if !(det > 0.0) {
                return Err(SensorError::InvalidParameter {
                    name: "det(accel_correction)",
                    value: det,
                    reason: "must be positive",
                });
            }
        }
        Ok(())
    }

    fn triad(&self, triad: usize) -> Result<&TriadCalibration, SensorError> {
        self.triads.get(triad).ok_or(SensorError::NoSuchTriad { triad, count: self.triads.len() })
    }

    /// Corrected specific force of triad `triad` in its sensor frame,
    /// `f_sensor = T (y − b)` (rotate by the geometry's `array_from_sensor` for
    /// the array frame).
    pub fn apply_to_triad(&self, triad: usize, y_sensor_mps2: &Vector3<f64>) -> Result<Vector3<f64>, SensorError> {
        Ok(self.triad(triad)?.correct_accel(y_sensor_mps2))
    }

    /// Gyro reading of triad `triad` minus its bias (sensor frame).
    pub fn apply_gyro_to_triad(
        &self,
        triad: usize,
        omega_sensor_rad_s: &Vector3<f64>,
    ) -> Result<Vector3<f64>, SensorError> {
        Ok(self.triad(triad)?.correct_gyro(omega_sensor_rad_s))
    }

    /// `geometry` with each triad's elements moved by their
    /// `element_offsets_m` (unchanged where a triad has none).
    pub fn refined_geometry(&self, geometry: &ArrayGeometry) -> Result<ArrayGeometry, SensorError> {
        if self.triads.len() != geometry.triads().len() {
            return Err(SensorError::ReadingCount {
                what: "calibrated triads",
                expected: geometry.triads().len(),
                got: self.triads.len(),
            });
        }
        let mut elements = geometry.elements().to_vec();
        for (cal, triad) in self.triads.iter().zip(geometry.triads()) {
            if let Some(offsets) = &cal.element_offsets_m {
                for (j, i) in triad.element_range().enumerate() {
                    elements[i].position_m += triad.imu.array_from_sensor * Vector3::from(offsets[j]);
                }
            }
        }
        geometry.with_elements(elements)
    }

    /// Per-element σ for an estimator whose common σ is `sigma_mps2`: each
    /// triad's elements scaled by its `reading_sigma_scale` (geometry order;
    /// elements outside triads keep `sigma_mps2`).
    pub fn reading_sigmas(&self, geometry: &ArrayGeometry, sigma_mps2: f64) -> Vec<f64> {
        let mut out = vec![sigma_mps2; geometry.len()];
        for (cal, triad) in self.triads.iter().zip(geometry.triads()) {
            if let Some(scale) = cal.reading_sigma_scale {
                for (j, i) in triad.element_range().enumerate() {
                    out[i] = sigma_mps2 * scale[j];
                }
            }
        }
        out
    }

    /// The triads' gyro biases rotated into array axes and averaged: the
    /// bias of the mean of the rotated gyros (an array's gyro reference).
    pub fn mean_gyro_bias_b(&self, geometry: &ArrayGeometry) -> Vector3<f64> {
        let mut sum = Vector3::zeros();
        for (t, c) in geometry.triads().iter().zip(&self.triads) {
            sum += t.imu.array_from_sensor * c.gyro_bias();
        }
        sum / geometry.triads().len().max(1) as f64
    }

    /// Correct a whole array reading vector in place (geometry order: triad
    /// `t`'s x, y, z readings are `values[geometry.triads()[t].element_range()]`,
    /// which are its sensor-frame readings). Elements outside triads are left
    /// as they are.
    ///
    /// Errors: the calibration and the geometry disagree on the number of
    /// triads, or `values` is not one reading per element.
    pub fn correct_readings(&self, geometry: &ArrayGeometry, values_mps2: &mut [f64]) -> Result<(), SensorError> {
        if self.triads.len() != geometry.triads().len() {
            return Err(SensorError::ReadingCount {
                what: "calibrated triads",
                expected: geometry.triads().len(),
                got: self.triads.len(),
            });
        }
        if values_mps2.len() != geometry.len() {
            return Err(SensorError::ReadingCount {
                what: "readings",
                expected: geometry.len(),
                got: values_mps2.len(),
            });
        }
        for (cal, triad) in self.triads.iter().zip(geometry.triads()) {
            let range = triad.element_range();
            let y = Vector3::from_column_slice(&values_mps2[range.clone()]);
            values_mps2[range].copy_from_slice(cal.correct_accel(&y).as_slice());
        }
        Ok(())
    }
}

/// Calibrate every triad of `geometry` from the static poses.
///
/// Accelerometers: [`fit_accel_triad`] on each triad's pose means. Gyros:
/// the bias is the mean reading over all poses, weighted by their sample
/// counts. At rest a gyro also senses the Earth rate (7.29·10⁻⁵ rad/s,
/// ≤ 0.004 °/s, projected differently in every pose); that is 1/14 of the
/// MPU-9150's resolution (1/16.4 °/s = 1.06·10⁻³ rad/s) and far below its
/// bias instability, so it is not modelled: it averages into the bias at a
/// level below what these gyros resolve. For better gyros remove it first.
///
/// Errors: no triads in the geometry, a pose with the wrong number of
/// triads, and those of [`fit_accel_triad`].
pub fn calibrate(
    geometry: &ArrayGeometry,
    poses: &[StaticPose],
    config: &TriadFitConfig,
) -> Result<Calibration, SensorError> {
    let n = geometry.triads().len();
    if n == 0 {
        return Err(SensorError::ReadingCount { what: "triads in the geometry", expected: 1, got: 0 });
    }
    if let Some(p) = poses.iter().find(|p| p.triads.len() != n) {
        return Err(SensorError::ReadingCount { what: "triads in a static pose", expected: n, got: p.triads.len() });
    }
    let mut triads = Vec::with_capacity(n);
    for t in 0..n {
        let y: Vec<_> = poses.iter().map(|p| p.triads[t].mean_f_sensor_mps2).collect();
        let fit = fit_accel_triad(&y, config)?;
        let mut gyro_sum = Vector3::zeros();
        let mut weight = 0usize;
        for p in poses {
            if let Some(w) = p.triads[t].mean_omega_sensor_rad_s {
                gyro_sum += w * p.samples as f64;
                weight += p.samples;
            }
        }
        let c = &fit.correction;
        triads.push(TriadCalibration {
            accel_correction: std::array::from_fn(|i| std::array::from_fn(|j| c[(i, j)])),
            accel_bias_mps2: fit.bias_mps2.into(),
            gyro_bias_rad_s: (weight > 0).then(|| (gyro_sum / weight as f64).into()),
            residual_rms_before_mps2: fit.residual_rms_before_mps2,
            residual_rms_after_mps2: fit.residual_rms_after_mps2,
            element_offsets_m: None,
            reading_sigma_scale: None,
        });
    }
    Ok(Calibration {
        gravity_mps2: config.gravity_mps2,
        poses: poses.len(),
        accel_delay_s: None,
        clock: None,
        estimator: None,
        triads,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use abins_sensor_model::ArrayKinematics;
    use abins_simulation::{ErrorSpec, GyroErrorSpec, GyroTriadSimulator, SensorArraySimulator};
    use nalgebra::{Quaternion, UnitQuaternion};
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};
    use rand_distr::{Distribution, StandardNormal};
    use std::f64::consts::PI;

    const G: f64 = 9.81;
    const DT_S: f64 = 0.016; // 62.5 Hz, as the MIMU4444 recordings
    /// MPU-9150 datasheet accelerometer noise, 400 µg/√Hz.
    const ACCEL_DENSITY: f64 = 400e-6 * 9.80665;
    /// Element 9 = triad 3 (imu4), x axis.
    const NOISY_ELEMENT: usize = 9;

    fn random_rotation(rng: &mut StdRng) -> UnitQuaternion<f64> {
        let mut n = || -> f64 { StandardNormal.sample(rng) };
        UnitQuaternion::from_quaternion(Quaternion::new(n(), n(), n(), n()))
    }

    /// A recording: static poses at random orientations joined by smooth
    /// rotations about a body-fixed axis, one of them with a 2 s rest half way.
    struct Recording {
        samples: Vec<ArraySample>,
        /// First and last sample time of each long (≥ 5 s) rest.
        truth_intervals: Vec<(f64, f64)>,
        sim: SensorArraySimulator,
        gyro_bias_rad_s: Vec<Vector3<f64>>,
    }

    enum Segment {
        Rest(UnitQuaternion<f64>, f64),
        Turn(UnitQuaternion<f64>, UnitQuaternion<f64>, f64),
    }

    fn record(poses: usize, seed: u64) -> Recording {
        let geometry = ArrayGeometry::mimu4444().unwrap();
        let spec = ErrorSpec {
            bias_mps2: 0.3,
            scale_ppm: 20_000.0,
            cross_axis: 0.01,
            noise_density_mps2_per_sqrt_hz: ACCEL_DENSITY,
            quantization_mps2: 16.0 * 9.80665 / 32768.0,
            range_mps2: Some(16.0 * 9.80665),
            position_error_m: 1e-4,
            axis_error_rad: 1e-3,
            ..ErrorSpec::ideal()
        };
        let drawn = SensorArraySimulator::new(geometry.clone(), &spec, seed).unwrap();
        // As on the real board, one channel (imu4's x) is four times noisier.
        let mut errors = drawn.element_errors().to_vec();
        errors[NOISY_ELEMENT].noise_density_mps2_per_sqrt_hz *= 4.0;
        let mut sim = SensorArraySimulator::from_parts(geometry.clone(), drawn.actual().clone(), errors, seed).unwrap();
        let gyro_spec = GyroErrorSpec { bias_random_walk_rad_s_per_sqrt_s: 0.0, ..GyroErrorSpec::realistic() };
        let mut gyros: Vec<_> =
            (0..8).map(|t| GyroTriadSimulator::new(&gyro_spec, seed * 100 + t as u64).unwrap()).collect();
        let gyro_bias_rad_s =
            gyros.iter().map(|g| Vector3::from_fn(|j, _| g.axis_errors()[j].bias_rad_s)).collect::<Vec<_>>();

        let mut rng = StdRng::seed_from_u64(seed);
        let q: Vec<_> = (0..poses).map(|_| random_rotation(&mut rng)).collect();
        let mut segments = Vec::new();
        for k in 0..poses {
            segments.push(Segment::Rest(q[k], 12.0 + 12.0 * rng.random::<f64>()));
            if k + 1 < poses {
                if k == 5 {
                    let mid = q[k].nlerp(&q[k + 1], 0.5);
                    segments.push(Segment::Turn(q[k], mid, 1.0));
                    segments.push(Segment::Rest(mid, 2.0));
                    segments.push(Segment::Turn(mid, q[k + 1], 1.0));
                } else {
                    segments.push(Segment::Turn(q[k], q[k + 1], 2.0));
                }
            }
        }

        let mut samples = Vec::new();
        let mut truth_intervals = Vec::new();
        let mut t_s = 0.0;
        let mut step = 0usize;
        let rotations: Vec<_> = geometry.triads().iter().map(|t| t.imu.array_from_sensor).collect();
        for seg in &segments {
            let (duration, first_time) = match seg {
                Segment::Rest(_, d) | Segment::Turn(_, _, d) => (*d, t_s),
            };
            let n = (duration / DT_S).round() as usize;
            for i in 0..n {
                let tau = i as f64 * DT_S;
                let (q_nb, omega_b, epsilon_b) = match seg {
                    Segment::Rest(q, _) => (*q, Vector3::zeros(), Vector3::zeros()),
                    Segment::Turn(from, to, d) => {
                        // Angle Θ(τ/T − sin(2πτ/T)/2π): rate and acceleration start and end at zero.
                        let (axis, angle) = (from.inverse() * to).axis_angle().unwrap();
                        let x = 2.0 * PI * tau / d;
                        let s = angle * (tau / d - x.sin() / (2.0 * PI));
                        let q = from * UnitQuaternion::from_axis_angle(&axis, s);
                        let rate = angle / d * (1.0 - x.cos());
                        let accel = angle / d * (2.0 * PI / d) * x.sin();
                        (q, axis.into_inner() * rate, axis.into_inner() * accel)
                    }
                };
                let k = ArrayKinematics {
                    f_o_b: q_nb.inverse() * Vector3::new(0.0, 0.0, -G),
                    omega_ib_b: omega_b,
                    epsilon_b,
                };
                let mut r = sim.step(&k, DT_S).unwrap();
                r.time_s = t_s;
                r.imu_gyros_sensor_rad_s = gyros
                    .iter_mut()
                    .zip(&rotations)
                    .map(|(g, rot)| g.step(&(rot.transpose() * omega_b), DT_S).unwrap().omega_ib_b)
                    .collect();
                samples.push(r);
                step += 1;
                t_s = step as f64 * DT_S;
            }
            if let Segment::Rest(_, d) = seg
                && *d >= 5.0
            {
                truth_intervals.push((first_time, t_s - DT_S));
            }
        }
        Recording { samples, truth_intervals, sim, gyro_bias_rad_s }
    }

    fn without_gyros(samples: &[ArraySample]) -> Vec<ArraySample> {
        samples.iter().map(|s| ArraySample { imu_gyros_sensor_rad_s: Vec::new(), ..s.clone() }).collect()
    }

    /// Every detected pose lies on a true rest, edges within `margin_s`.
    fn assert_poses_match(poses: &[StaticPose], truth: &[(f64, f64)], margin_s: f64) {
        assert_eq!(
            poses.len(),
            truth.len(),
            "detected {:?}",
            poses.iter().map(|p| (p.start_s, p.end_s)).collect::<Vec<_>>()
        );
        for (p, (a, b)) in poses.iter().zip(truth) {
            assert!(
                (p.start_s - a).abs() <= margin_s && (p.end_s - b).abs() <= margin_s,
                "pose {:?} vs truth {:?}",
                (p.start_s, p.end_s),
                (a, b)
            );
            assert_eq!(p.triads.len(), 8);
        }
    }

    /// Polar stretch `P` of `K⁻¹ = Q P`.
    fn polar_stretch(k: &Matrix3<f64>) -> Matrix3<f64> {
        let t = k.try_inverse().unwrap();
        sym_sqrt(&(t.transpose() * t)).unwrap()
    }

    #[test]
    fn val_detector_finds_every_rest_and_nothing_else() {
        let rec = record(20, 7);
        let cfg = StaticDetectorConfig::default();
        let poses = detect_static_poses(cfg, rec.sim.nominal(), &rec.samples).unwrap();
        // With gyros the edges are sharp: the smooth rotation profile stays
        // below 0.05 rad/s for at most ~0.3 s (small turn angles) and moves
        // the board by < 1 mrad in that time.
        assert_poses_match(&poses, &rec.truth_intervals, 0.5);
        // The 2 s rest half way through one turn is static but too short;
        // with a 1 s minimum it appears as a pose of its own.
        let short = StaticDetectorConfig { min_duration_s: 1.0, ..cfg };
        assert_eq!(
            detect_static_poses(short, rec.sim.nominal(), &rec.samples).unwrap().len(),
            rec.truth_intervals.len() + 1
        );
        // A threshold below the noisiest channel's σ (0.124 m/s²) finds nothing.
        let strict = StaticDetectorConfig { accel_std_threshold_mps2: 0.05, ..cfg };
        assert!(detect_static_poses(strict, rec.sim.nominal(), &rec.samples).unwrap().is_empty());
        // Accelerometers alone: the start of a turn shows in the std later,
        // once gravity has moved a few times the noise.
        let accel_only = without_gyros(&rec.samples);
        let poses = detect_static_poses(cfg, rec.sim.nominal(), &accel_only).unwrap();
        assert_poses_match(&poses, &rec.truth_intervals, 1.0);
        assert!(poses.iter().all(|p| p.triads[0].mean_omega_sensor_rad_s.is_none()));
    }

    #[test]
    fn val_calibration_recovers_simulated_errors() {
        let rec = record(20, 7);
        let poses = detect_static_poses(StaticDetectorConfig::default(), rec.sim.nominal(), &rec.samples).unwrap();
        assert_eq!(poses.len(), 20);
        let config = TriadFitConfig { gravity_mps2: G, ..TriadFitConfig::default() };
        let geometry = ArrayGeometry::mimu4444().unwrap();
        let cal = calibrate(&geometry, &poses, &config).unwrap();
        assert_eq!(cal.poses, 20);
        cal.validate().unwrap();
        // Noise of a pose mean: σ = N √f_sample / √samples per axis (the LSB,
        // 4.8e-3 m/s², is dithered by σ = 0.031 m/s² per sample and adds no
        // bias). The shortest pose bounds it for all.
        let fewest = poses.iter().map(|p| p.samples).min().unwrap() as f64;
        for (t, tc) in cal.triads.iter().enumerate() {
            let density = geometry.triads()[t]
                .element_range()
                .map(|i| rec.sim.element_errors()[i].noise_density_mps2_per_sqrt_hz)
                .fold(0.0, f64::max);
            let sigma_mean = density / DT_S.sqrt() / fewest.sqrt();
            let truth = rec.sim.triad_error_model(t).unwrap();
            let b_true = truth.bias_mps2;
            let b_fit = Vector3::from(tc.accel_bias_mps2);
            // Predicted bias σ: σ_mean² (JᵀJ)⁻¹ with J at the true parameters.
            let y: Vec<_> = poses.iter().map(|p| p.triads[t].mean_f_sensor_mps2).collect();
            let (jac, _) = residuals_jacobian(&pack(&polar_stretch(&truth.sensitivity_sensor), &b_true), &y, G);
            let cov = (jac.transpose() * &jac).try_inverse().unwrap();
            for j in 0..3 {
                let sigma_b = sigma_mean * cov[(6 + j, 6 + j)].sqrt();
                let err = b_fit[j] - b_true[j];
                println!(
                    "triad {t} axis {j}: bias true {:+.4} fit {:+.4} err {err:+.2e} (σ {sigma_b:.1e})",
                    b_true[j], b_fit[j]
                );
                assert!(err.abs() <= 4.5 * sigma_b, "triad {t} axis {j}: bias error {err} > 4.5 σ = {}", 4.5 * sigma_b);
            }
            // T K_true must be a rotation (the unidentifiable part), and T
            // the rotation-free stretch of K_true⁻¹. Errors in T are of order
            // σ_mean / g ≈ 1e-4; 1e-3 is several σ.
            let m = tc_matrix(tc) * truth.sensitivity_sensor;
            let ortho = (m.transpose() * m - Matrix3::identity()).abs().max();
            let stretch = (tc_matrix(tc) - polar_stretch(&truth.sensitivity_sensor)).abs().max();
            let raw = (truth.sensitivity_sensor - Matrix3::identity()).abs().max();
            println!(
                "triad {t}: |K−I|max {raw:.3e}  |(TK)ᵀ(TK)−I|max {ortho:.1e}  |T−P_true|max {stretch:.1e}  rms before {:.3} after {:.1e}",
                tc.residual_rms_before_mps2, tc.residual_rms_after_mps2
            );
            assert!(raw > 1e-2, "the test needs errors to correct");
            assert!(ortho < 1e-3 && stretch < 1e-3);
            assert!(tc.residual_rms_after_mps2 < tc.residual_rms_before_mps2 / 50.0);
            // The residual after is the pose-mean noise, ~σ_mean √((P−9)/P).
            assert!(tc.residual_rms_after_mps2 < 3.0 * sigma_mean);
            // Gyro bias: 25 000 samples of σ ≈ 7e-4 rad/s, σ_mean ≈ 5e-6.
            let bg = Vector3::from(tc.gyro_bias_rad_s.unwrap());
            assert!((bg - rec.gyro_bias_rad_s[t]).abs().max() < 5e-5, "gyro bias {bg} vs {}", rec.gyro_bias_rad_s[t]);
        }
        // Corrected pose means have the norm g.
        for p in &poses {
            let mut values = vec![0.0; geometry.len()];
            for (t, tr) in geometry.triads().iter().enumerate() {
                values[tr.element_range()].copy_from_slice(p.triads[t].mean_f_sensor_mps2.as_slice());
            }
            cal.correct_readings(&geometry, &mut values).unwrap();
            for (t, tr) in geometry.triads().iter().enumerate() {
                let f = Vector3::from_column_slice(&values[tr.element_range()]);
                assert_eq!(f, cal.apply_to_triad(t, &p.triads[t].mean_f_sensor_mps2).unwrap());
                assert!((f.norm() - G).abs() < 5.0 * 4.0 * ACCEL_DENSITY / (DT_S * fewest).sqrt());
            }
        }
    }

    fn tc_matrix(tc: &TriadCalibration) -> Matrix3<f64> {
        tc.correction_matrix()
    }

    /// Exact means `y = K f + b` for `f = g · u` on random unit vectors.
    fn exact_means(k: &Matrix3<f64>, b: &Vector3<f64>, directions: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
        directions.iter().map(|u| k * (G * u.normalize()) + b).collect()
    }

    fn random_k(rng: &mut StdRng) -> Matrix3<f64> {
        let mut n = || -> f64 { StandardNormal.sample(rng) };
        Matrix3::from_fn(|i, j| if i == j { 1.0 + 0.02 * n() } else { 0.01 * n() })
    }

    #[test]
    fn val_fit_exact_on_noise_free_means() {
        let mut rng = StdRng::seed_from_u64(3);
        for poses in [9, 12, 30] {
            let k = random_k(&mut rng);
            let b = Vector3::new(0.3, -0.4, 0.25);
            let dirs: Vec<_> = (0..poses).map(|_| random_rotation(&mut rng) * Vector3::z()).collect();
            let fit = fit_accel_triad(&exact_means(&k, &b, &dirs), &TriadFitConfig::default()).unwrap();
            let m = fit.correction * k;
            assert!((m.transpose() * m - Matrix3::identity()).abs().max() < 1e-9, "{poses} poses");
            assert!((fit.correction - polar_stretch(&k)).abs().max() < 1e-9);
            assert!((fit.bias_mps2 - b).abs().max() < 1e-9);
            assert!(fit.residual_rms_after_mps2 < 1e-9 && fit.residual_rms_before_mps2 > 0.1);
            assert_eq!(fit.bias_std_mps2.is_some(), poses > 9);
            assert!(fit.condition_number < 100.0, "condition {}", fit.condition_number);
        }
    }

    #[test]
    fn val_gravity_sets_only_the_common_scale() {
        let mut rng = StdRng::seed_from_u64(4);
        let k = random_k(&mut rng);
        let b = Vector3::new(-0.2, 0.1, 0.35);
        let dirs: Vec<_> = (0..15).map(|_| random_rotation(&mut rng) * Vector3::x()).collect();
        let y = exact_means(&k, &b, &dirs);
        let a = fit_accel_triad(&y, &TriadFitConfig::default()).unwrap();
        let c = fit_accel_triad(&y, &TriadFitConfig { gravity_mps2: 1.01 * G, ..Default::default() }).unwrap();
        assert!((c.correction - 1.01 * a.correction).abs().max() < 1e-9);
        assert!((c.bias_mps2 - a.bias_mps2).abs().max() < 1e-9);
    }

    #[test]
    fn fit_rejects_too_few_or_degenerate_poses() {
        let mut rng = StdRng::seed_from_u64(5);
        let k = random_k(&mut rng);
        let b = Vector3::new(0.3, 0.2, -0.1);
        let dirs: Vec<_> = (0..8).map(|_| random_rotation(&mut rng) * Vector3::z()).collect();
        let err = fit_accel_triad(&exact_means(&k, &b, &dirs), &TriadFitConfig::default()).unwrap_err();
        assert!(matches!(err, SensorError::ReadingCount { expected: 9, got: 8, .. }), "{err}");
        // Rotations about one axis only: gravity stays on a cone, so the
        // scale along that axis and the bias are not separated.
        let cone: Vec<_> = (0..16).map(|i| Vector3::new((i as f64 * 0.4).cos(), (i as f64 * 0.4).sin(), 0.3)).collect();
        let err = fit_accel_triad(&exact_means(&k, &b, &cone), &TriadFitConfig::default()).unwrap_err();
        assert!(matches!(err, SensorError::InvalidParameter { name: "condition number of the pose set", .. }), "{err}");
        // Gravity within a cap of `max_tilt` around the sensor z axis: a
        // hemisphere is accepted, a 45° cap is not (condition ~900).
        let cap = |max_tilt_rad: f64| -> Vec<Vector3<f64>> {
            (0..20)
                .map(|i| {
                    let tilt = max_tilt_rad * ((i % 4) as f64 + 1.0) / 4.0;
                    let azimuth = i as f64 * 2.4;
                    Vector3::new(tilt.sin() * azimuth.cos(), tilt.sin() * azimuth.sin(), tilt.cos())
                })
                .collect()
        };
        assert!(fit_accel_triad(&exact_means(&k, &b, &cap(PI / 2.0)), &TriadFitConfig::default()).is_ok());
        let err = fit_accel_triad(&exact_means(&k, &b, &cap(PI / 4.0)), &TriadFitConfig::default()).unwrap_err();
        assert!(matches!(err, SensorError::InvalidParameter { name: "condition number of the pose set", .. }), "{err}");
        let bad = vec![Vector3::new(f64::NAN, 0.0, 0.0); 12];
        assert!(fit_accel_triad(&bad, &TriadFitConfig::default()).is_err());
        // Too few detected poses reach the caller through `calibrate`.
        let rec = record(6, 9);
        let poses = detect_static_poses(StaticDetectorConfig::default(), rec.sim.nominal(), &rec.samples).unwrap();
        assert_eq!(poses.len(), 6);
        let geometry = ArrayGeometry::mimu4444().unwrap();
        assert!(matches!(
            calibrate(&geometry, &poses, &TriadFitConfig::default()),
            Err(SensorError::ReadingCount { got: 6, .. })
        ));
    }

    #[test]
    fn detector_input_errors_and_gaps() {
        let f = vec![Vector3::new(0.0, 0.0, -G); 2];
        let mut d = StaticPoseDetector::try_new(StaticDetectorConfig::default(), 2).unwrap();
        assert!(d.push(0.0, &f, None).unwrap().is_none());
        assert!(matches!(d.push(0.0, &f, None), Err(SensorError::InvalidParameter { name: "time_s", .. })));
        assert!(matches!(d.push(0.1, &f[..1], None), Err(SensorError::ReadingCount { .. })));
        assert!(d.push(0.1, &[Vector3::new(f64::NAN, 0.0, 0.0); 2], None).is_err());
        assert!(d.push(0.1, &f, Some(&f[..1])).is_err());
        assert!(StaticPoseDetector::try_new(StaticDetectorConfig { window_s: 0.0, ..Default::default() }, 2).is_err());
        assert!(StaticPoseDetector::try_new(StaticDetectorConfig::default(), 0).is_err());
        assert!(d.clone().with_gyro_bias(vec![Vector3::zeros()]).is_err());

        // Constant input with a 1 s hole at 10 s: two poses, split at the hole.
        let mut d = StaticPoseDetector::try_new(StaticDetectorConfig::default(), 2).unwrap();
        let mut poses = Vec::new();
        for i in 0..1500 {
            let t = i as f64 * DT_S;
            if (10.0..11.0).contains(&t) {
                continue;
            }
            poses.extend(d.push(t, &f, Some(&[Vector3::zeros(); 2])).unwrap());
        }
        poses.extend(d.finish());
        assert_eq!(poses.len(), 2);
        assert!(poses[0].start_s == 0.0 && poses[0].end_s < 10.0 && poses[1].start_s >= 11.0);
        assert_eq!(poses[0].triads[1].mean_f_sensor_mps2, f[1]);
        assert_eq!(poses[0].triads[1].std_f_sensor_mps2, Vector3::zeros());
        assert_eq!(poses[1].triads[0].mean_omega_sensor_rad_s, Some(Vector3::zeros()));
        // A constant gyro bias above the threshold hides the rest unless it is given.
        let w = vec![Vector3::new(0.1, 0.0, 0.0); 2];
        let run = |mut d: StaticPoseDetector| {
            let mut n = 0;
            for i in 0..700 {
                n += d.push(i as f64 * DT_S, &f, Some(&w)).unwrap().is_some() as usize;
            }
            n + d.finish().is_some() as usize
        };
        let d = StaticPoseDetector::try_new(StaticDetectorConfig::default(), 2).unwrap();
        assert_eq!(run(d.clone()), 0);
        assert_eq!(run(d.with_gyro_bias(w.clone()).unwrap()), 1);
    }

    #[test]
    fn regress_calibration_toml_round_trip() {
        let mut cal = Calibration::identity(2);
        cal.poses = 20;
        cal.triads[0].accel_correction[0][1] = 0.01;
        cal.triads[0].accel_bias_mps2 = [0.3, -0.2, 0.1];
        cal.triads[1].gyro_bias_rad_s = Some([1e-3, 2e-3, -3e-3]);
        let text = toml::to_string(&cal).unwrap();
        let back: Calibration = toml::from_str(&text).unwrap();
        assert_eq!(back, cal);
        back.validate().unwrap();
        let y = Vector3::new(1.3, 0.0, -9.7);
        let expect = cal.triads[0].correction_matrix() * (y - Vector3::new(0.3, -0.2, 0.1));
        assert_eq!(cal.apply_to_triad(0, &y).unwrap(), expect);
        assert!(matches!(cal.apply_to_triad(2, &y), Err(SensorError::NoSuchTriad { triad: 2, count: 2 })));
        let mut bad = cal.clone();
        bad.triads[1].accel_correction[2][2] = -1.0;
        assert!(bad.validate().is_err());
    }
}
