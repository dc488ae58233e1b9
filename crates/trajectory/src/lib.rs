#![doc = include_str!("../README.md")]
#![deny(missing_docs)]

mod earth_jet;
mod error;
mod jet;
mod scenario;
mod trajectory;

pub use error::TrajectoryError;
pub use scenario::{
    ConingParams, Scenario, SineVelocityParams, SpinningProjectileParams, StationaryParams, TumblingParams,
    TurningVehicleParams,
};
pub use trajectory::{Increment, Trajectory, TruthState};

/// The gravity model a scenario is consistent with (re-exported from
/// `abins_navigation::earth`).
pub use abins_navigation::earth::GravityModel;
