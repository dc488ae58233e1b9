//! Plain data that flows into the attitude and navigation stages.

use nalgebra::Vector3;

/// Gyro and accelerometer triad outputs as rates at an instant (what most
/// MEMS IMUs and ROS `sensor_msgs/Imu` give).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RateSample {
    /// Sample time, s.
    pub time_s: f64,
    /// Inertial angular rate of the body in body axes `ω_ib^b`, rad/s.
    pub omega_ib_b: Vector3<f64>,
    /// Specific force in body axes `f^b`, m/s².
    pub f_b: Vector3<f64>,
}

/// Integrating-sensor outputs over the interval that ends at `time_s` and
/// starts at the previous sample's time: `dtheta_b = ∫ ω_ib^b dt`,
/// `dv_b = ∫ f^b dt`, each in the instantaneous body axes (no coning or
/// sculling applied).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct IncrementSample {
    /// End of the interval, s.
    pub time_s: f64,
    /// Angle increment, rad.
    pub dtheta_b: Vector3<f64>,
    /// Velocity increment, m/s.
    pub dv_b: Vector3<f64>,
}

/// The compensated body-frame motion over one interval `[t_start, t_start + dt]`,
/// ready for the attitude and velocity updates.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BodyIncrement {
    /// Start of the interval, s.
    pub t_start_s: f64,
    /// Interval length, s (> 0).
    pub dt_s: f64,
    /// Rotation vector of `b(t_end)` relative to `b(t_start)`, rad (coning included).
    pub phi_b: Vector3<f64>,
    /// `∫ C_{b(t)}^{b(t_start)} f^b(t) dt`, m/s: the specific-force velocity
    /// increment resolved in the start-of-interval body axes (rotation and
    /// sculling included).
    pub dv_sf_b: Vector3<f64>,
    /// Plain angle increment `∫ ω dt`, rad (diagnostics).
    pub dtheta_b: Vector3<f64>,
    /// Plain velocity increment `∫ f dt`, m/s (diagnostics).
    pub dv_b: Vector3<f64>,
}
