//! The composition abins replays, as a library: the accelerometric and the
//! gyro-based strapdown chains on one stream of array samples, the rate
//! stage in front of them (a solver sample by sample, or the recursive
//! estimator's fixed-lag smoother), and the per-band statistics of the
//! accelerometric rate against a reference.
//!
//! **In:** array samples (readings in geometry order, m/s²; stamps in s and
//! exact integer ns; the chips' sample ages where the clock model is on; the
//! gyro rate where the log has one). **Out:** per sample, in input order, the
//! solver's [`abins_angular_rate::RateSolution`] and both chains'
//! navigation states ([`Step`]); error statistics ([`ChainErrors`],
//! [`RateBands`]).
//!
//! Conventions: SI, body = array axes, NED navigation frame (see the
//! workspace's DEVELOPERS.md).
//!
//! ```
//! use abins_pipeline::{Chains, RateStage};
//! use abins_angular_rate::LeastSquares;
//! use abins_navigation::{EarthModel, NavState};
//! use abins_sensor_model::ArrayGeometry;
//! use nalgebra::{UnitQuaternion, Vector3};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! // A cube of triads at rest, level: every reading sees gravity only.
//! let geometry = ArrayGeometry::cube_corner_triads(0.05)?;
//! let solver = LeastSquares::builder(&geometry).reading_sigma(0.01).build()?;
//! let initial = NavState {
//!     time_s: 0.0,
//!     lat_rad: 0.5,
//!     lon_rad: 0.3,
//!     alt_m: 0.0,
//!     v_n: Vector3::zeros(),
//!     q_nb: UnitQuaternion::identity(),
//! };
//! let earth = EarthModel::FlatLocal { gravity_mps2: 9.81 };
//! let mut chains =
//!     Chains::try_new(RateStage::direct(Box::new(solver)), initial, earth, Default::default(), false, 1e-3)?;
//! let f = Vector3::new(0.0, 0.0, -9.81);
//! let readings: Vec<f64> = geometry.elements().iter().map(|e| e.axis.dot(&f)).collect();
//! for k in 0..10i64 {
//!     chains.push(k as f64 * 1e-3, k * 1_000_000, &readings, None)?;
//!     let step = chains.advance(None)?.expect("a solver's solution is ready at once");
//!     assert!(step.accel.v_n.norm() < 1e-9);
//! }
//! # Ok(())
//! # }
//! ```
#![deny(missing_docs)]

mod bands;
mod chains;

pub use bands::{BandSummary, CRB_STRIDE, RATE_BANDS_DPS, RateBands};
pub use chains::{
    ChainErrors, Chains, DEFAULT_SMOOTH_LAG_SAMPLES, ErrorStat, FIRST_SAMPLE_DT_S, RateStage, RecursiveTuning,
    SolverChoice, Step, build_rate_stage, build_solver,
};

/// What can go wrong composing or running the chains.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PipelineError {
    /// A solver could not be built (the geometry does not suit it, a bad
    /// setting).
    #[error("{what}: {source}")]
    Solver {
        /// Which solver or stage.
        what: &'static str,
        /// The cause.
        source: abins_angular_rate::SolverError,
    },
    /// The rate stage refused a sample.
    #[error("angular-rate solver at t = {time_s} s: {source}")]
    Rate {
        /// The sample's time, s.
        time_s: f64,
        /// The cause.
        source: abins_angular_rate::SolverError,
    },
    /// A strapdown chain refused a step (or its initial state).
    #[error("{chain} strapdown at t = {time_s} s: {source}")]
    Strapdown {
        /// `accelerometric` or `gyro`.
        chain: &'static str,
        /// The step's time, s.
        time_s: f64,
        /// The cause.
        source: abins_navigation::NavError,
    },
    /// The stages do not fit together as configured.
    #[error("{0}")]
    Config(String),
}

impl PipelineError {
    pub(crate) fn solver(what: &'static str, source: abins_angular_rate::SolverError) -> Self {
        PipelineError::Solver { what, source }
    }
}

#[cfg(test)]
mod tests;
