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

use crate::{PipelineError, ReplayConfig};
use abins_angular_rate::GyroInformation;
use abins_calibration::Calibration;
use abins_replay::GYRO_SATURATION_FRACTION;
use abins_sensor_model::{ArrayGeometry, ArraySample};
use nalgebra::{Matrix3, Vector3};

/// Default [`ReplayConfig::gyro_sigma_rad_s`]: 0.1 °/s per sample.
pub const DEFAULT_GYRO_SIGMA_RAD_S: f64 = 0.1 * std::f64::consts::PI / 180.0;

/// Default [`ReplayConfig::gyro_scale_sigma`]: 0.5 % of the reading.
pub const DEFAULT_GYRO_SCALE_SIGMA: f64 = 0.005;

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
}

impl GyroFusion {
    /// For a replay of `geometry` whose gyros have `range_rad_s` (the
    /// configuration's `--gyro-range` first).
    pub(crate) fn new(
        config: &ReplayConfig,
        geometry: &ArrayGeometry,
        calibration: Option<&Calibration>,
        range_rad_s: Option<f64>,
    ) -> Self {
        let triads = geometry
            .triads()
            .iter()
            .enumerate()
            .map(|(i, t)| {
                let bias = calibration.and_then(|c| c.triads.get(i)).map_or(Vector3::zeros(), |c| c.gyro_bias());
                (t.imu.array_from_sensor, bias)
            })
            .collect();
        GyroFusion {
            sigma_rad_s: config.gyro_sigma_rad_s.unwrap_or(DEFAULT_GYRO_SIGMA_RAD_S),
            scale_sigma: config.gyro_scale_sigma.unwrap_or(DEFAULT_GYRO_SCALE_SIGMA),
            saturated_at_rad_s: config.gyro_range_rad_s.or(range_rad_s).map(|r| GYRO_SATURATION_FRACTION * r),
            triads,
            delay_s: calibration.and_then(|c| c.accel_delay_s).unwrap_or(0.0),
        }
    }

    /// The gyro information of sample `s`: the IMUs' own gyros (raw: each
    /// triad's bias is taken off here, saturation judged on what the gyro
    /// output), else the reference gyro (which the replay has already
    /// corrected by the calibration's mean bias).
    pub(crate) fn information(&self, s: &ArraySample) -> Result<GyroInformation, PipelineError> {
        let mut info = GyroInformation { delay_s: self.delay_s, ..GyroInformation::new() };
        let mut add = |axis: Vector3<f64>, raw: f64, bias: f64| {
            let sigma = self.sigma_rad_s.hypot(self.scale_sigma * raw);
            info.add_axis(&axis, raw, bias, sigma, self.saturated_at_rad_s)
        };
        let e = |e| PipelineError::solver("the gyro readings", e);
        if !s.imu_gyros_sensor_rad_s.is_empty() {
            for ((r, b), w) in self.triads.iter().zip(&s.imu_gyros_sensor_rad_s) {
                for j in 0..3 {
                    add(r.column(j).into_owned(), w[j], b[j]).map_err(e)?;
                }
            }
        } else if let Some(w) = s.gyro_b_rad_s {
            for (j, axis) in [Vector3::x(), Vector3::y(), Vector3::z()].into_iter().enumerate() {
                add(axis, w[j], 0.0).map_err(e)?;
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
