//! The crate's error type.

/// What can go wrong when feeding samples to the attitude stage.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum AttitudeError {
    /// A sample time is not after the previous one (or the interval is not finite).
    #[error("sample time {time_s} s is not after the previous sample time {previous_s} s")]
    TimeNotIncreasing {
        /// The previous sample time, s.
        previous_s: f64,
        /// The offending sample time, s.
        time_s: f64,
    },
    /// A value in a sample is NaN or infinite.
    #[error("non-finite {quantity} in the sample at {time_s} s")]
    NonFinite {
        /// Which quantity (for example `"omega_ib_b"`).
        quantity: &'static str,
        /// Sample time, s.
        time_s: f64,
    },
    /// A sample of the other kind (rate vs increment) than the estimator was built for.
    #[error("wrong sample kind: this estimator takes {expected}")]
    WrongInput {
        /// What the estimator takes.
        expected: &'static str,
    },
}
