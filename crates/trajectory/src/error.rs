//! The crate's error type.

/// Why a scenario could not be turned into a [`crate::Trajectory`], or a
/// request on one was refused.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TrajectoryError {
    /// A parameter is NaN or infinite.
    #[error("scenario parameter `{field}` must be finite, got {value}")]
    NonFinite {
        /// Parameter name as written in the scenario TOML.
        field: &'static str,
        /// The offending value.
        value: f64,
    },
    /// A parameter is finite but outside its allowed range.
    #[error("scenario parameter `{field}` = {value} is out of range: must be {allowed}")]
    OutOfRange {
        /// Parameter name as written in the scenario TOML.
        field: &'static str,
        /// The offending value.
        value: f64,
        /// The allowed range, in words.
        allowed: &'static str,
    },
    /// The horizontal velocity passes (near) zero, where the heading taken
    /// from the velocity direction is undefined and its rate unbounded.
    #[error(
        "horizontal speed drops to {min_speed_mps} m/s at t = {time_s} s; the velocity-aligned \
         heading needs at least {required_mps} m/s"
    )]
    HorizontalSpeedTooLow {
        /// Smallest horizontal speed found over the scenario, m/s.
        min_speed_mps: f64,
        /// When it occurs, s.
        time_s: f64,
        /// The required minimum, m/s.
        required_mps: f64,
    },
    /// `Scenario::named` does not know the name.
    #[error("unknown scenario `{name}`; known: {known}")]
    UnknownScenario {
        /// The name asked for.
        name: String,
        /// Comma-separated built-in names.
        known: String,
    },
    /// The scenario text is not valid TOML or does not describe a scenario.
    #[error("invalid scenario TOML: {0}")]
    Toml(#[from] toml::de::Error),
    /// The scenario could not be written as TOML.
    #[error("cannot write scenario as TOML: {0}")]
    TomlWrite(#[from] toml::ser::Error),
}
