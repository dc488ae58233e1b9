//! The gyros' part of the fused solver (`--solver fused`): each sample's
//! gyro readings as [`GyroInformation`] for the recursive estimator, and
//! `--gyro-range`, which clips a recording's gyros to emulate a smaller
//! one.
//!
//! An array of IMUs gives every IMU's gyro triad separately (its own axes,
//! its calibrated bias, its own saturation); a log with one reference gyro
//! gives that. An axis at [`GYRO_SATURATION_FRACTION`] of the range or
//! beyond drops out of its sample's update. The noise of an axis reading
//! `g` is `σ² = σ_n² + (k g)²`: white noise plus a scale-factor error `k`
//! (MEMS gyros' dominant error at high rates).
//!
//! The gyros' residual bias (what the calibration's bias leaves, and its
//! drift) is observed by the accelerometers at rest
//! ([`GravityBiasObserver`]: a bias turns the specific force the gyros
//! predict, gravity stands still in the accelerometers) and taken off
//! every gyro axis before the sample's update; `--gyro-bias-walk 0` turns
//! the observer off.

use crate::{PipelineError, ReplayConfig};
use abins_angular_rate::{BiasObserverConfig, BiasObserverStats, GravityBiasObserver, GyroInformation};
use abins_calibration::Calibration;
use abins_replay::GYRO_SATURATION_FRACTION;
use abins_sensor_model::{ArrayGeometry, ArraySample};
use nalgebra::{Matrix3, Vector3};
use serde::Serialize;

/// Default [`ReplayConfig::gyro_sigma_rad_s`]: 0.1 °/s per sample.
pub const DEFAULT_GYRO_SIGMA_RAD_S: f64 = 0.1 * std::f64::consts::PI / 180.0;

/// Default [`ReplayConfig::gyro_scale_sigma`]: 0.5 % of the reading.
pub const DEFAULT_GYRO_SCALE_SIGMA: f64 = 0.005;

/// Default [`ReplayConfig::gyro_bias_walk_rad_s_sqrt_s`]: the random walk
/// of the gyros' bias the observer assumes.
pub const DEFAULT_GYRO_BIAS_WALK_RAD_S_SQRT_S: f64 = 5e-5;

/// What the fused solver's gyro-bias observer found (`summary.json`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GyroBiasObserved {
    /// Samples at rest that updated the bias.
    pub updates: u64,
    /// Rests (and restarts after a run of gated samples).
    pub restarts: u64,
    /// Samples at rest left out by the χ² gate.
    pub gated: u64,
    /// The last rest's measurement covariance against the configured
    /// reading σ's (≥ 1: the scatter measured while settling, if larger).
    pub noise_scale: f64,
    /// The residual bias at the end of the log, rad/s, array axes (beyond
    /// the calibration's; taken off the gyros).
    pub bias_b_rad_s: [f64; 3],
    /// Its σ per array axis, rad/s: the direction along the last rests'
    /// gravity, which no rest saw across, keeps most of the prior's
    /// (0.01 rad/s) and shows in every axis it projects on.
    pub sigma_b_rad_s: [f64; 3],
}

/// How one replay turns gyro readings into information on ω.
#[derive(Debug, Clone)]
pub(crate) struct GyroFusion {
    sigma_rad_s: f64,
    scale_sigma: f64,
    /// Readings at or beyond this magnitude are saturated, rad/s.
    saturated_at_rad_s: Option<f64>,
    /// Per triad: its axes in the array frame and its gyro bias.
    triads: Vec<(Matrix3<f64>, Vector3<f64>)>,
    /// The calibration's accelerometer delay behind the gyros, s.
    delay_s: f64,
    /// The residual bias from the accelerometers at rest.
    observer: Option<GravityBiasObserver>,
}

impl GyroFusion {
    /// For a replay of `geometry` whose gyros have `range_rad_s` (the
    /// configuration's `--gyro-range` first) and whose readings have noise
    /// `reading_sigmas_mps2` (element order).
    pub(crate) fn new(
        config: &ReplayConfig,
        geometry: &ArrayGeometry,
        calibration: Option<&Calibration>,
        range_rad_s: Option<f64>,
        reading_sigmas_mps2: &[f64],
    ) -> Result<Self, PipelineError> {
        let triads = geometry
            .triads()
            .iter()
            .enumerate()
            .map(|(i, t)| {
                let bias = calibration.and_then(|c| c.triads.get(i)).map_or(Vector3::zeros(), |c| c.gyro_bias());
                (t.imu.array_from_sensor, bias)
            })
            .collect();
        let sigma_rad_s = config.gyro_sigma_rad_s.unwrap_or(DEFAULT_GYRO_SIGMA_RAD_S);
        let walk = config.gyro_bias_walk_rad_s_sqrt_s.unwrap_or(DEFAULT_GYRO_BIAS_WALK_RAD_S_SQRT_S);
        let observer = if walk > 0.0 {
            let axes: Vec<Vector3<f64>> = geometry.elements().iter().map(|e| e.axis).collect();
            // The observer turns the specific force with the gyros that
            // enter the update: the triads' mean (σ/√n), or the log's own
            // gyro where the array has no triads.
            let gyros = geometry.triads().len().max(1) as f64;
            let observer_config = BiasObserverConfig {
                bias_walk_rad_s_sqrt_s: walk,
                gyro_sigma_rad_s: sigma_rad_s / gyros.sqrt(),
                ..BiasObserverConfig::default()
            };
            let o = GravityBiasObserver::try_new(observer_config, &axes, reading_sigmas_mps2)
                .map_err(|e| PipelineError::solver("the gyro-bias observer", e))?;
            Some(o)
        } else {
            None
        };
        Ok(GyroFusion {
            sigma_rad_s,
            scale_sigma: config.gyro_scale_sigma.unwrap_or(DEFAULT_GYRO_SCALE_SIGMA),
            saturated_at_rad_s: config.gyro_range_rad_s.or(range_rad_s).map(|r| GYRO_SATURATION_FRACTION * r),
            triads,
            delay_s: calibration.and_then(|c| c.accel_delay_s).unwrap_or(0.0),
            observer,
        })
    }

    /// What the bias observer found, where it ran.
    pub(crate) fn bias_observed(&self) -> Option<GyroBiasObserved> {
        self.observer.as_ref().map(|o| {
            let BiasObserverStats { updates, restarts, gated, noise_scale } = o.stats();
            GyroBiasObserved {
                updates,
                restarts,
                gated,
                noise_scale,
                bias_b_rad_s: o.bias_b().into(),
                sigma_b_rad_s: o.bias_covariance().diagonal().map(f64::sqrt).into(),
            }
        })
    }

    /// The gyro information of sample `s` (calibrated readings; samples in
    /// time order): the IMUs' own gyros (raw: each triad's bias is taken
    /// off here, saturation judged on what the gyro output), else the
    /// reference gyro (which the replay has already corrected by the
    /// calibration's mean bias); the observed residual bias off both,
    /// after the observer has seen `s` (with the Earth's rate in body axes
    /// from `earth_rate_b`, asked only when the observer runs). A sample
    /// with a saturated or non-finite gyro is not shown to the observer.
    pub(crate) fn information(
        &mut self,
        s: &ArraySample,
        earth_rate_b: impl FnOnce() -> Vector3<f64>,
    ) -> Result<GyroInformation, PipelineError> {
        let residual = match &mut self.observer {
            None => Vector3::zeros(),
            Some(o) => {
                let gyro = match s.imu_gyros_sensor_rad_s.as_slice() {
                    [] => s.gyro_b_rad_s,
                    imus => {
                        let sum: Vector3<f64> = self.triads.iter().zip(imus).map(|((r, b), w)| r * (w - b)).sum();
                        Some(sum / imus.len() as f64)
                    }
                };
                if let Some(g) = gyro.filter(|g| !s.gyro_saturated && g.iter().all(|x| x.is_finite())) {
                    o.step(s.time_s, &s.readings_mps2, &g, &earth_rate_b()).map_err(|e| {
                        PipelineError::solver(format!("the gyro-bias observer at t = {} s", s.time_s), e)
                    })?;
                }
                o.bias_b()
            }
        };
        let mut info = GyroInformation { delay_s: self.delay_s, ..GyroInformation::new() };
        let mut add = |axis: Vector3<f64>, raw: f64, bias: f64| {
            let sigma = self.sigma_rad_s.hypot(self.scale_sigma * raw);
            info.add_axis(&axis, raw, bias, sigma, self.saturated_at_rad_s)
        };
        let e = |e| PipelineError::solver("the gyro readings", e);
        if !s.imu_gyros_sensor_rad_s.is_empty() {
            for ((r, b), w) in self.triads.iter().zip(&s.imu_gyros_sensor_rad_s) {
                for j in 0..3 {
                    let axis = r.column(j).into_owned();
                    add(axis, w[j], b[j] + axis.dot(&residual)).map_err(e)?;
                }
            }
        } else if let Some(w) = s.gyro_b_rad_s {
            for (j, axis) in [Vector3::x(), Vector3::y(), Vector3::z()].into_iter().enumerate() {
                add(axis, w[j], residual[j]).map_err(e)?;
            }
        }
        Ok(info)
    }
}

/// `--gyro-range`: clip every gyro reading of `s` at ±`range_rad_s`, as a
/// gyro of that range would have output, and judge saturation against it:
/// each IMU's gyro, and the reference gyro, which for a log without one
/// of its own is again the mean of the (clipped) IMU gyros in the array
/// frame.
pub(crate) fn clip_gyros(s: &mut ArraySample, geometry: &ArrayGeometry, range_rad_s: f64) {
    let clip = |w: &mut Vector3<f64>| {
        w.apply(|x| *x = x.clamp(-range_rad_s, range_rad_s));
        w.iter().any(|x| x.abs() >= GYRO_SATURATION_FRACTION * range_rad_s)
    };
    let mut sum = Vector3::zeros();
    for (w, t) in s.imu_gyros_sensor_rad_s.iter_mut().zip(geometry.triads()) {
        s.gyro_saturated |= clip(w);
        sum += t.imu.array_from_sensor * *w;
    }
    if s.gyro_b_is_imu_mean && !s.imu_gyros_sensor_rad_s.is_empty() {
        s.gyro_b_rad_s = Some(sum / s.imu_gyros_sensor_rad_s.len() as f64);
    } else if let Some(w) = &mut s.gyro_b_rad_s {
        s.gyro_saturated |= clip(w);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clipping_keeps_a_reference_gyro_and_remeans_the_imus() {
        let geometry = ArrayGeometry::cube_corner_triads(0.03).unwrap();
        let range = 10.0;
        let imus = vec![Vector3::new(12.0, -3.0, 0.5); 8];
        let mut s = ArraySample {
            gyro_b_rad_s: Some(Vector3::new(-15.0, 4.0, 0.0)),
            imu_gyros_sensor_rad_s: imus.clone(),
            ..Default::default()
        };
        // A reference gyro of its own: clipped on its own axes.
        clip_gyros(&mut s, &geometry, range);
        assert_eq!(s.gyro_b_rad_s, Some(Vector3::new(-10.0, 4.0, 0.0)));
        assert!(s.gyro_saturated);
        assert!(s.imu_gyros_sensor_rad_s.iter().all(|w| *w == Vector3::new(10.0, -3.0, 0.5)));
        // The IMUs' mean (aligned triads): the mean of the clipped gyros.
        let mut s = ArraySample {
            gyro_b_rad_s: Some(Vector3::new(12.0, -3.0, 0.5)),
            imu_gyros_sensor_rad_s: imus,
            gyro_b_is_imu_mean: true,
            ..Default::default()
        };
        clip_gyros(&mut s, &geometry, range);
        assert_eq!(s.gyro_b_rad_s, Some(Vector3::new(10.0, -3.0, 0.5)));
    }
}
