//! The composition abins replays, as a library.
//!
//! - [`Replay`]: a streaming replay of any [`abins_sensor_model::SampleSource`]
//!   (the MCAP and CSV readers, the simulator, your own) through the
//!   calibration, the chips' clock stage, the rate stage (a solver, or the
//!   recursive estimator's fixed-lag smoother) and both strapdown chains;
//!   each solved sample to a [`Sink`] in input order, the statistics into a
//!   [`Summary`]. Configured by [`ReplayConfig`] (serde; every default in
//!   [`config`]); [`replay_log`] is the whole of `abins replay` on a file,
//!   with the output MCAP ([`McapSink`]) and report ([`ReportWriter`])
//!   committed together.
//! - [`calibrate_log`]: the calibration driver (`abins calibrate`), configured
//!   by [`CalibrationConfig`].
//! - [`Chains`] and [`build_rate_stage`]: the two chains on one stream,
//!   for callers that drive the stages themselves; [`RateBands`] and
//!   [`ChainErrors`]: the statistics.
//! - [`simulate_to`] (simulated logs), [`demo`], [`bounds`],
//!   [`strapdown`]: what the other commands compute; [`Initial`]: the
//!   initial state in the units users give it.
//!
//! **In:** array samples (readings in geometry order, m/s²; stamps in s and
//! exact integer ns; the gyro reference where the log has one). **Out:** per
//! sample, in input order, the solver's [`abins_angular_rate::RateSolution`]
//! and both chains' navigation states ([`Step`]); error statistics.
//! The stages, in order, are listed in docs/architecture.md.
//!
//! Conventions: SI, body = array axes, NED navigation frame
//! (docs/conventions.md). Driving the chains directly:
//!
//! ```
//! use abins_pipeline::{Chains, Direct};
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
//!     Chains::try_new(Box::new(Direct::new(Box::new(solver))), initial, earth, Default::default(), false, 1e-3)?;
//! let f = Vector3::new(0.0, 0.0, -9.81);
//! let readings: Vec<f64> = geometry.elements().iter().map(|e| e.axis.dot(&f)).collect();
//! for k in 0..10i64 {
//!     chains.push(k as f64 * 1e-3, k * 1_000_000, &readings, None, None)?;
//!     let step = chains.advance(None)?.expect("a solver's solution is ready at once");
//!     assert!(step.accel.v_n.norm() < 1e-9);
//! }
//! # Ok(())
//! # }
//! ```
#![deny(missing_docs)]

mod bands;
pub mod bounds;
pub mod calibration;
mod chains;
mod clock_stage;
pub mod config;
pub mod demo;
mod error;
mod fusion;
mod initial;
mod log;
mod outputs;
mod read_ahead;
pub mod replay;
mod report;
pub mod simulate;
pub mod strapdown;
mod tilt;
mod write_behind;

pub use abins_angular_rate::{Direct, RateStage};
pub use bands::{BandSummary, CRB_STRIDE, RATE_BANDS_DPS, RateBands};
pub use calibration::{CalibrationLog, calibrate_log};
pub use chains::{
    ChainErrors, Chains, DEFAULT_SMOOTH_LAG_SAMPLES, ErrorStat, FIRST_SAMPLE_DT_S, RecursiveTuning, SolverChoice, Step,
    build_rate_stage, build_solver, run_stage,
};
pub use config::{CalibrationConfig, ClockTracking, DEFAULT_MAX_GAP_S, DEFAULT_READING_SIGMA_MPS2, ReplayConfig};
pub use error::PipelineError;
pub use fusion::{
    DEFAULT_GYRO_BIAS_WALK_RAD_S_SQRT_S, DEFAULT_GYRO_SCALE_SIGMA, DEFAULT_GYRO_SIGMA_RAD_S, GyroBiasObserved,
};
pub use initial::{Initial, InitialValues, LAB_FRAME_NOTE, ReplayStart, levelled_note, replay_start};
pub use log::{Log, LogReader};
pub use outputs::{
    DEFAULT_DISPLAY_RATE_HZ, FrameConvention, McapSink, NavMcapWriter, OutputOptions, Outputs, ReplayFiles,
    mean_array_specific_force, replay_log, replay_log_into,
};
pub use replay::{Replay, ReplaySetup, Sink, Solved, Summary};
pub use report::{ReportWriter, TIMESERIES_COLUMNS, timeseries_values};
pub use simulate::{SimulationSpec, simulate_to};
pub use tilt::PoseTilt;
pub use write_behind::WriteBehind;

#[cfg(test)]
mod tests;

/// The workspace README's Rust examples, compiled and run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../../../README.md")]
pub struct ReadmeDoctests;
