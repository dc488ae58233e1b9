//! The attitude update `q_nb(k) = q_{n(k) n(k−1)} ⊗ q_nb(k−1) ⊗ q_{b(k−1) b(k)}`.

use crate::compensation::{IncrementAlgorithm, IncrementCompensator, RateAlgorithm, RateCompensator};
use crate::error::AttitudeError;
use crate::imu::{BodyIncrement, IncrementSample, RateSample};
use crate::rotation::{quat_from_rotation_vector, renormalize};
use nalgebra::{UnitQuaternion, Vector3};

/// Propagates `q_nb` by body rotation vectors and navigation-frame rotations.
///
/// Both rotations are applied through the exact exponential map, so a
/// constant-rate rotation is reproduced to rounding whatever its size. The
/// quaternion is renormalised after every update (one Newton step, see
/// [`renormalize`]); without it `|q|` would random-walk away from 1 at about
/// 1e-16 per step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeIntegrator {
    q_nb: UnitQuaternion<f64>,
}

impl AttitudeIntegrator {
    /// Start from the attitude `q_nb`.
    pub fn new(q_nb: UnitQuaternion<f64>) -> Self {
        AttitudeIntegrator { q_nb }
    }

    /// Current attitude (body to navigation frame).
    pub fn q_nb(&self) -> UnitQuaternion<f64> {
        self.q_nb
    }

    /// Overwrite the attitude (for example after an external correction).
    pub fn set_q_nb(&mut self, q_nb: UnitQuaternion<f64>) {
        self.q_nb = q_nb;
    }

    /// Apply one interval: the body turned by `phi_b` (rotation vector of
    /// `b(k)` relative to `b(k−1)`, coning included) while the navigation
    /// frame turned by `zeta_n = ∫ ω_in^n dt` (Earth rate plus transport
    /// rate over the interval; zero for an inertial navigation frame).
    #[inline]
    pub fn update(&mut self, phi_b: &Vector3<f64>, zeta_n: &Vector3<f64>) -> UnitQuaternion<f64> {
        self.update_with(phi_b, &quat_from_rotation_vector(&(-zeta_n)))
    }

    /// [`AttitudeIntegrator::update`] with the navigation-frame rotation
    /// already as the quaternion `q_{n(k) n(k−1)} = exp(−ζ)` (the
    /// navigation stage needs it for the velocity too).
    #[inline]
    pub fn update_with(&mut self, phi_b: &Vector3<f64>, q_nn: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
        let q_bb = quat_from_rotation_vector(phi_b);
        self.q_nb = renormalize((q_nn * self.q_nb * q_bb).into_inner());
        self.q_nb
    }
}

/// What the navigation frame does while the body turns, for attitude-only use.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum NavFrameRate {
    /// The navigation frame is inertial (lab tests over seconds, or
    /// comparing with an inertial truth).
    #[default]
    Inertial,
    /// The navigation frame turns at a constant rate `ω_in^n` (rad/s), for
    /// example the Earth rate at a fixed site: `(Ω cos L, 0, −Ω sin L)` in NED.
    Constant(Vector3<f64>),
}

impl NavFrameRate {
    fn rotation(&self, dt_s: f64) -> Vector3<f64> {
        match self {
            NavFrameRate::Inertial => Vector3::zeros(),
            NavFrameRate::Constant(w) => w * dt_s,
        }
    }
}

/// Attitude from a gyro triad alone: compensation plus integration, for users
/// who have real gyros and need no velocity or position.
///
/// ```
/// use abins_attitude::{GyroAttitude, NavFrameRate, RateSample};
/// use nalgebra::{UnitQuaternion, Vector3};
///
/// let mut att = GyroAttitude::from_rates(UnitQuaternion::identity(), NavFrameRate::Inertial);
/// // 90 deg/s about body z for one second, sampled at 100 Hz.
/// for k in 0..=100 {
///     let s = RateSample { time_s: k as f64 * 0.01, omega_ib_b: Vector3::z() * 90f64.to_radians(), f_b: Vector3::zeros() };
///     att.push_rate(&s).unwrap();
/// }
/// let (_, _, heading) = att.q_nb().euler_angles();
/// assert!((heading.to_degrees() - 90.0).abs() < 1e-9);
/// ```
#[derive(Debug, Clone)]
pub struct GyroAttitude {
    integrator: AttitudeIntegrator,
    nav_rate: NavFrameRate,
    input: Input,
}

#[derive(Debug, Clone)]
enum Input {
    Rates(RateCompensator),
    Increments(IncrementCompensator),
}

impl GyroAttitude {
    /// For rate samples (quadratic interpolation, see [`RateAlgorithm`]).
    pub fn from_rates(q_nb: UnitQuaternion<f64>, nav_rate: NavFrameRate) -> Self {
        Self::with_rate_algorithm(q_nb, nav_rate, RateAlgorithm::default())
    }

    /// For rate samples with a chosen interpolation.
    pub fn with_rate_algorithm(q_nb: UnitQuaternion<f64>, nav_rate: NavFrameRate, alg: RateAlgorithm) -> Self {
        GyroAttitude {
            integrator: AttitudeIntegrator::new(q_nb),
            nav_rate,
            input: Input::Rates(RateCompensator::new(alg)),
        }
    }

    /// For increment samples with a chosen coning algorithm.
    pub fn from_increments(q_nb: UnitQuaternion<f64>, nav_rate: NavFrameRate, alg: IncrementAlgorithm) -> Self {
        GyroAttitude {
            integrator: AttitudeIntegrator::new(q_nb),
            nav_rate,
            input: Input::Increments(IncrementCompensator::new(alg)),
        }
    }

    /// Feed a rate sample (its accelerometer field is ignored). Feeding a
    /// rate sample to an estimator built for increments is
    /// [`AttitudeError::WrongInput`].
    pub fn push_rate(&mut self, sample: &RateSample) -> Result<UnitQuaternion<f64>, AttitudeError> {
        let Input::Rates(c) = &mut self.input else {
            return Err(AttitudeError::WrongInput { expected: "increment samples" });
        };
        let inc = c.push(sample)?;
        Ok(self.apply(inc))
    }

    /// Feed an increment sample.
    pub fn push_increment(&mut self, sample: &IncrementSample) -> Result<UnitQuaternion<f64>, AttitudeError> {
        let Input::Increments(c) = &mut self.input else {
            return Err(AttitudeError::WrongInput { expected: "rate samples" });
        };
        let inc = c.push(sample)?;
        Ok(self.apply(inc))
    }

    fn apply(&mut self, inc: Option<BodyIncrement>) -> UnitQuaternion<f64> {
        match inc {
            Some(inc) => self.integrator.update(&inc.phi_b, &self.nav_rate.rotation(inc.dt_s)),
            None => self.integrator.q_nb(),
        }
    }

    /// Current attitude.
    pub fn q_nb(&self) -> UnitQuaternion<f64> {
        self.integrator.q_nb()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn val_constant_rate_is_exact_in_one_step_and_many() {
        // A constant rate about a fixed axis: the exact attitude is exp(ω t).
        let w = Vector3::new(0.4, -1.1, 2.3);
        let mut a = AttitudeIntegrator::new(UnitQuaternion::identity());
        for _ in 0..1000 {
            a.update(&(w * 0.01), &Vector3::zeros());
        }
        let exact = quat_from_rotation_vector(&(w * 10.0));
        assert!(a.q_nb().angle_to(&exact) < 1e-12);
    }

    #[test]
    fn val_body_and_frame_rotation_cancel_for_a_body_fixed_in_the_rotating_frame() {
        // The body turns with the navigation frame (a stationary IMU on the
        // Earth): q_nb must not change.
        let q0 = UnitQuaternion::from_euler_angles(0.1, -0.2, 2.0);
        let w_n = Vector3::new(5e-5, 0.0, -5e-5);
        let w_b = q0.inverse_transform_vector(&w_n);
        let mut a = AttitudeIntegrator::new(q0);
        for _ in 0..36_000 {
            a.update(&(w_b * 0.1), &(w_n * 0.1));
        }
        // Bound: rounding of ~4 ulp per step accumulating linearly, 36 000 x 4 x 1.1e-16.
        let err = a.q_nb().angle_to(&q0);
        assert!(err < 1.6e-11, "{err}");
        assert_relative_eq!(a.q_nb().norm(), 1.0, epsilon = 1e-15);
    }

    #[test]
    fn regress_wrong_input_kind_is_an_error() {
        let mut att = GyroAttitude::from_rates(UnitQuaternion::identity(), NavFrameRate::Inertial);
        let r = att.push_increment(&IncrementSample::default());
        assert!(matches!(r, Err(AttitudeError::WrongInput { .. })));
    }
}
