//! Gyro readings as a measurement of ω for the recursive estimator (the
//! fused solver: gyros and accelerometers in one estimator).
//!
//! Each gyro axis `u` (unit, array axes) reading `g = u·ω + v`, `v` white
//! with σ, adds `u uᵀ / σ²` to the information on ω and `u g / σ²` to its
//! right-hand side: [`GyroInformation`] sums them over the axes of one
//! sample. An axis at or beyond its range (saturated) or missing is simply
//! not added, so it drops out of that sample's update instead of pulling
//! the estimate to the rail; with every axis out the sample is the
//! accelerometers' alone. Gyros sampled `d` later than the accelerometers
//! measure `ω + d ε` ([`GyroInformation::delay_s`]), still linear in the
//! state. The Cramér–Rao bound with gyros
//! ([`crate::crb`]) adds the same `I₃ / σ_g²` per triad.

use crate::SolverError;
use nalgebra::{Matrix3, Vector3};

/// The gyro part of one sample's measurement: `Σ u uᵀ/σ²` and `Σ u g/σ²`
/// over the axes that are in.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GyroInformation {
    /// `Σ u uᵀ / σ²`, (rad/s)⁻².
    pub information: Matrix3<f64>,
    /// `Σ u g / σ²`, (rad/s)⁻¹.
    pub weighted_rate: Vector3<f64>,
    /// Axes added.
    pub axes: usize,
    /// Axes left out (saturated or not finite).
    pub dropped: usize,
    /// How much later than the accelerometers the gyros sampled, s: they
    /// then measure `ω + delay·ε` of the accelerometers' instant (the
    /// calibration's `accel_delay_s`, positive when the accelerometers lag).
    pub delay_s: f64,
}

impl GyroInformation {
    /// Nothing yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// The axes in span all three directions: ω (with its sign) is
    /// determined by the gyros alone.
    pub fn sees_every_axis(&self) -> bool {
        self.axes >= 3 && self.information.determinant() > 0.0
    }

    /// One axis: the gyro's output `reading_rad_s` along the unit `axis_b`
    /// (array axes), which measures `u·ω + bias_rad_s` with noise σ
    /// `sigma_rad_s`; left out when the output is at or beyond its range
    /// (`|reading| ≥ range_rad_s`: saturation is judged on what the gyro
    /// put out, before the bias comes off) or not finite. Refused: a σ that
    /// is not positive and finite.
    pub fn add_axis(
        &mut self,
        axis_b: &Vector3<f64>,
        reading_rad_s: f64,
        bias_rad_s: f64,
        sigma_rad_s: f64,
        range_rad_s: Option<f64>,
    ) -> Result<(), SolverError> {
        if !(sigma_rad_s > 0.0 && sigma_rad_s.is_finite()) {
            return Err(SolverError::InvalidParameter {
                name: "gyro sigma (rad/s)",
                value: sigma_rad_s,
                expected: "finite and > 0",
            });
        }
        let rate_rad_s = reading_rad_s - bias_rad_s;
        if !rate_rad_s.is_finite() || range_rad_s.is_some_and(|r| reading_rad_s.abs() >= r) {
            self.dropped += 1;
            return Ok(());
        }
        let w = 1.0 / (sigma_rad_s * sigma_rad_s);
        self.information += w * axis_b * axis_b.transpose();
        self.weighted_rate += w * rate_rad_s * axis_b;
        self.axes += 1;
        Ok(())
    }

    /// A gyro triad with output `reading_sensor` and bias `bias_sensor` in
    /// its sensor frame, whose axes are the columns of `array_from_sensor`;
    /// each axis as [`Self::add_axis`].
    pub fn add_triad(
        &mut self,
        array_from_sensor: &Matrix3<f64>,
        reading_sensor: &Vector3<f64>,
        bias_sensor: &Vector3<f64>,
        sigma_rad_s: f64,
        range_rad_s: Option<f64>,
    ) -> Result<(), SolverError> {
        for j in 0..3 {
            let axis = array_from_sensor.column(j).into_owned();
            self.add_axis(&axis, reading_sensor[j], bias_sensor[j], sigma_rad_s, range_rad_s)?;
        }
        Ok(())
    }
}
