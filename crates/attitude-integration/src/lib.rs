#![doc = include_str!("../README.md")]
#![deny(missing_docs)]

pub mod compensation;
mod error;
pub mod imu;
pub mod integrator;
pub mod rotation;

pub use compensation::{IncrementAlgorithm, IncrementCompensator, RateAlgorithm, RateCompensator};
pub use error::AttitudeError;
pub use imu::{BodyIncrement, IncrementSample, RateSample};
pub use integrator::{AttitudeIntegrator, GyroAttitude, NavFrameRate};

use nalgebra::UnitQuaternion;

/// Roll, pitch and heading (rad) of `q_nb`, with `C_b^n = Rz(ψ) Ry(θ) Rx(φ)`.
pub fn euler_from_quat(q_nb: &UnitQuaternion<f64>) -> (f64, f64, f64) {
    q_nb.euler_angles()
}

/// `q_nb` from roll, pitch and heading (rad), `C_b^n = Rz(ψ) Ry(θ) Rx(φ)`.
pub fn quat_from_euler(roll_rad: f64, pitch_rad: f64, heading_rad: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_euler_angles(roll_rad, pitch_rad, heading_rad)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use nalgebra::{Matrix3, Vector3};

    #[test]
    fn val_euler_convention_is_zyx() {
        let (r, p, h): (f64, f64, f64) = (0.3, -0.4, 2.5);
        let rx = Matrix3::new(1.0, 0.0, 0.0, 0.0, r.cos(), -r.sin(), 0.0, r.sin(), r.cos());
        let ry = Matrix3::new(p.cos(), 0.0, p.sin(), 0.0, 1.0, 0.0, -p.sin(), 0.0, p.cos());
        let rz = Matrix3::new(h.cos(), -h.sin(), 0.0, h.sin(), h.cos(), 0.0, 0.0, 0.0, 1.0);
        let q = quat_from_euler(r, p, h);
        assert_relative_eq!(q.to_rotation_matrix().into_inner(), rz * ry * rx, epsilon = 1e-15);
        let (r2, p2, h2) = euler_from_quat(&q);
        assert_relative_eq!(Vector3::new(r2, p2, h2), Vector3::new(r, p, h), epsilon = 1e-14);
    }
}
