//! The crate's error type.

use abins_attitude::AttitudeError;

/// What can go wrong in the navigation stage.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum NavError {
    /// The attitude stage rejected a sample.
    #[error(transparent)]
    Attitude(#[from] AttitudeError),
    /// An initial or propagated state value is NaN or infinite.
    #[error("non-finite {quantity} in the navigation state at {time_s} s")]
    NonFinite {
        /// Which quantity.
        quantity: &'static str,
        /// State time, s.
        time_s: f64,
    },
    /// Latitude outside (−90°, 90°) or too close to a pole for NED
    /// mechanization (the transport rate has a `tan L` singularity).
    #[error("latitude {lat_deg} deg is outside the NED mechanization's range (|lat| < {limit_deg} deg)")]
    Latitude {
        /// The offending latitude, degrees.
        lat_deg: f64,
        /// The limit, degrees.
        limit_deg: f64,
    },
    /// A parameter is out of its valid range.
    #[error("invalid {what}: {value}")]
    InvalidParameter {
        /// Which parameter.
        what: &'static str,
        /// Its value.
        value: f64,
    },
    /// An increment does not start where the state is.
    #[error("increment starts at {start_s} s but the state is at {state_s} s")]
    TimeMismatch {
        /// State time, s.
        state_s: f64,
        /// Increment start, s.
        start_s: f64,
    },
}
