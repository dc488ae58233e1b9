//! The whole gyro-based chain: IMU samples → compensation → mechanization.

use crate::error::NavError;
use crate::mechanization::{EarthModel, Mechanization};
use crate::state::NavState;
use abins_attitude::{
    IncrementAlgorithm, IncrementCompensator, IncrementSample, RateAlgorithm, RateCompensator, RateSample,
};

/// Which kind of IMU samples the chain takes, and the algorithm for them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImuInput {
    /// Rates at sample instants.
    Rates(RateAlgorithm),
    /// Increments over the interval ending at each sample.
    Increments(IncrementAlgorithm),
}

impl Default for ImuInput {
    fn default() -> Self {
        ImuInput::Increments(IncrementAlgorithm::default())
    }
}

#[derive(Debug, Clone)]
enum Compensator {
    Rates(RateCompensator),
    Increments(IncrementCompensator),
}

/// Strapdown INS: feed samples, read the navigation state.
///
/// The first sample fixes the start of the first interval and must be at
/// the initial state's time; every later sample advances the state to its
/// own time.
///
/// ```
/// use abins_navigation::{EarthModel, ImuInput, NavState, Strapdown, earth};
/// use abins_attitude::{IncrementAlgorithm, IncrementSample};
/// use nalgebra::{UnitQuaternion, Vector3};
///
/// // An IMU at rest, level, heading north, at 55 deg N: it senses the
/// // Earth rate and the reaction to gravity.
/// let lat = 55f64.to_radians();
/// let initial = NavState { time_s: 0.0, lat_rad: lat, lon_rad: 0.6, alt_m: 100.0,
///     v_n: Vector3::zeros(), q_nb: UnitQuaternion::identity() };
/// let mut ins = Strapdown::try_new(initial, EarthModel::default(), ImuInput::Increments(IncrementAlgorithm::ThreeSample))?;
/// let g = earth::GravityModel::Wgs84.gravity_mps2(lat, 100.0);
/// let dt = 0.01;
/// for k in 0..=1000 {
///     let s = IncrementSample { time_s: k as f64 * dt,
///         dtheta_b: earth::earth_rate_n(lat) * dt, dv_b: Vector3::new(0.0, 0.0, -g * dt) };
///     ins.push_increment(&s)?;
/// }
/// assert!(ins.state().v_n.norm() < 1e-9);
/// # Ok::<(), abins_navigation::NavError>(())
/// ```
#[derive(Debug, Clone)]
pub struct Strapdown {
    mech: Mechanization,
    compensator: Compensator,
    started: bool,
}

impl Strapdown {
    /// Build the chain from an initial state.
    pub fn try_new(initial: NavState, earth: EarthModel, input: ImuInput) -> Result<Self, NavError> {
        let compensator = match input {
            ImuInput::Rates(a) => Compensator::Rates(RateCompensator::new(a)),
            ImuInput::Increments(a) => Compensator::Increments(IncrementCompensator::new(a)),
        };
        Ok(Strapdown { mech: Mechanization::try_new(initial, earth)?, compensator, started: false })
    }

    /// The current navigation state.
    pub fn state(&self) -> &NavState {
        self.mech.state()
    }

    /// The mechanization (its Earth model, the Earth's rate in body axes).
    pub fn mechanization(&self) -> &Mechanization {
        &self.mech
    }

    /// The mechanization (for its Earth model or to reset the state).
    pub fn mechanization_mut(&mut self) -> &mut Mechanization {
        &mut self.mech
    }

    fn check_first(&mut self, time_s: f64) -> Result<(), NavError> {
        if !self.started {
            let state_s = self.mech.state().time_s;
            if (time_s - state_s).abs() > 1e-9 * state_s.abs().max(1.0) {
                return Err(NavError::TimeMismatch { state_s, start_s: time_s });
            }
            self.started = true;
        }
        Ok(())
    }

    /// Feed a rate sample (chain built with [`ImuInput::Rates`]).
    ///
    /// After an error from the mechanization (a state that would not be
    /// finite) the chain keeps its last good state, but its compensator has
    /// taken the sample, so every later sample fails too: start a new chain
    /// from [`Strapdown::state`] to go on.
    pub fn push_rate(&mut self, sample: &RateSample) -> Result<&NavState, NavError> {
        self.check_first(sample.time_s)?;
        let Compensator::Rates(c) = &mut self.compensator else {
            return Err(abins_attitude::AttitudeError::WrongInput { expected: "increment samples" }.into());
        };
        match c.push(sample)? {
            Some(inc) => self.mech.step(&inc),
            None => Ok(self.mech.state()),
        }
    }

    /// Feed an increment sample (chain built with [`ImuInput::Increments`]);
    /// errors as for [`Strapdown::push_rate`].
    pub fn push_increment(&mut self, sample: &IncrementSample) -> Result<&NavState, NavError> {
        self.check_first(sample.time_s)?;
        let Compensator::Increments(c) = &mut self.compensator else {
            return Err(abins_attitude::AttitudeError::WrongInput { expected: "rate samples" }.into());
        };
        match c.push(sample)? {
            Some(inc) => self.mech.step(&inc),
            None => Ok(self.mech.state()),
        }
    }
}
