#![doc = include_str!("../README.md")]
#![deny(missing_docs)]

// Conventions (DEVELOPERS.md): SI units throughout (m, s, rad, m/s², rad/s,
// rad/s²); every vector is in body (array) axes `b`. Paper symbols beside
// ours: `f_o_b` = w_O (specific force at the array origin O),
// `omega_ib_b` = ω, `epsilon_b` = ε, reading `A_i`, element position `r_i`,
// axis `e_i`.

pub mod clock_nuisance;
pub mod closed_form;
pub mod crb;
pub mod delay;
pub mod error_model;
pub mod gyro;
pub mod gyro_bias;
pub mod least_squares;
pub mod maximum_likelihood;
pub mod recursive;
pub mod sign;
pub mod smoother;
pub mod stage;

mod common;
pub use common::{DT_RANGE_S, MAX_READING_MPS2};
mod spd;

pub use clock_nuisance::{ClockNuisanceSpec, MAX_AGE_S};
pub use closed_form::{ClosedFormSixRadial, ClosedFormSixRadialBuilder};
pub use gyro::GyroInformation;
pub use gyro_bias::{BiasObserverConfig, BiasObserverStats, GravityBiasObserver};
pub use least_squares::{LeastSquares, LeastSquaresBuilder};
pub use maximum_likelihood::{MaximumLikelihood, MaximumLikelihoodBuilder};
pub use recursive::{Recursive, RecursiveBuilder};
pub use smoother::FixedLagSmoother;
pub use stage::{Direct, RateStage};

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// One angular-rate solver, stepped once per array sample.
///
/// The algorithm is the implementing type; configure it with its builder,
/// then call [`RateSolver::step`] on every sample. Geometry-dependent work
/// is done once, at build time.
pub trait RateSolver {
    /// Number of readings every call to [`RateSolver::step`] expects (the
    /// geometry's element count, in geometry order).
    fn reading_count(&self) -> usize;

    /// Solve one sample.
    ///
    /// `readings` are the array's readings `A_i` (m/s², geometry order);
    /// `dt_s` is the time since the previous sample (for the first sample:
    /// the nominal sample period). Both are validated: a wrong count, a
    /// non-finite reading or `dt_s <= 0` is an `Err`, and the solver state is
    /// left as it was.
    fn step(&mut self, readings: &[f64], dt_s: f64) -> Result<RateSolution, SolverError>;

    /// [`RateSolver::step`] for an array of IMUs whose chips' latest
    /// samples were `ages_s` old at the readout (one age per triad of the
    /// geometry, s; SPEC §9): the solver then treats the clock term as a
    /// per-sample nuisance ([`clock_nuisance`]). Only solvers built with a
    /// clock nuisance take ages; the others return
    /// [`SolverError::NoClockModel`].
    fn step_aged(&mut self, readings: &[f64], ages_s: &[f64], dt_s: f64) -> Result<RateSolution, SolverError> {
        let _ = (readings, ages_s, dt_s);
        Err(SolverError::NoClockModel)
    }

    /// [`RateSolver::step`] (or [`RateSolver::step_aged`], with ages) with
    /// the sample's gyro readings as a further measurement of ω
    /// ([`gyro`]). Only the recursive estimator fuses gyros; the others
    /// return [`SolverError::NoGyroFusion`].
    fn step_fused(
        &mut self,
        readings: &[f64],
        ages_s: Option<&[f64]>,
        gyro: &GyroInformation,
        dt_s: f64,
    ) -> Result<RateSolution, SolverError> {
        let _ = (readings, ages_s, gyro, dt_s);
        Err(SolverError::NoGyroFusion)
    }

    /// Anchor the sign of ω (SPEC §8) with a prior rate, e.g. from
    /// gyro truth or a known spin sense, valid at the next sample. It
    /// replaces the solver's memory of previous samples.
    fn set_rate_prior(&mut self, omega_ib_b: Vector3<f64>);

    /// Forget all previous samples and any prior (back to the just-built
    /// state, without the builder's initial rate).
    fn reset(&mut self);
}

/// The output of one solver step: plain SI data in body axes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RateSolution {
    /// Specific force at the array origin O (the paper's w_O), m/s².
    pub f_o_b: Vector3<f64>,
    /// Inertial angular rate of the body (the paper's ω), rad/s.
    pub omega_ib_b: Vector3<f64>,
    /// Angular acceleration (the paper's ε), rad/s², where the array
    /// observes it (`None` for the six-radial closed form, SPEC §3).
    pub epsilon_b: Option<Vector3<f64>>,
    /// How far to trust `omega_ib_b`.
    pub quality: Quality,
}

/// Uncertainty and degradation flags of one solution.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quality {
    /// First-order covariance of `omega_ib_b`, rad²/s², from the solver's
    /// configured reading noise σ (each solver documents its formula).
    /// Entries may be very large (not infinite) where a component is near
    /// zero: the first-order theory breaks down there (SPEC §4).
    pub omega_cov: Matrix3<f64>,
    /// Degraded cases; all `false` for a nominal solution.
    pub flags: QualityFlags,
}

/// Degraded cases a solver can detect per sample. Each flag documents how
/// the caller should react.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct QualityFlags {
    /// A squared rate (ω_k² in SPEC §3, or the dominant eigenvalue of W in
    /// SPEC §2) came out negative from noise and was clamped to zero. The
    /// affected component is then 0; the rate is below the noise floor, so
    /// treat ω as unknown rather than as zero.
    pub negative_square_clamped: bool,
    /// The sign of at least one component (or the global sign of ω) is not
    /// determined by the data at this sample: no prior yet (for
    /// [`Recursive`]: never given one), the two best sign hypotheses are
    /// within about one σ, or (closed form) the accumulated cue evidence
    /// leans towards flipping the sign track. The magnitude is still usable;
    /// bridge the sign with another source if it matters.
    pub sign_ambiguous: bool,
    /// The rate lies below the limit of effective use (SPEC §4, eqs. 5–6):
    /// the rate error can exceed half the rate. Do not integrate this ω
    /// into attitude without another source.
    pub below_effective_use: bool,
}

impl QualityFlags {
    /// True when no flag is raised.
    pub fn is_nominal(&self) -> bool {
        !(self.negative_square_clamped || self.sign_ambiguous || self.below_effective_use)
    }
}

/// Everything that can go wrong building or stepping a solver, or
/// evaluating the error model or the Cramér–Rao bound.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SolverError {
    /// Gyro readings were given to a solver that does not fuse them.
    #[error("this solver does not fuse gyro readings (the recursive estimator does)")]
    NoGyroFusion,
    /// `step` got a readings slice of the wrong length.
    #[error("expected {expected} readings, got {got}")]
    ReadingCount {
        /// The geometry's element count.
        expected: usize,
        /// The slice length that was passed.
        got: usize,
    },
    /// A reading is NaN or infinite.
    #[error("reading {index} is not finite ({value})")]
    NonFiniteReading {
        /// Zero-based index of the first bad reading.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// The time step is zero, negative or not finite.
    #[error("time step must be finite and > 0 s, got {dt_s}")]
    NonPositiveDt {
        /// The time step that was passed, s.
        dt_s: f64,
    },
    /// The time step is positive but outside [`DT_RANGE_S`].
    #[error("time step {dt_s} s is outside the solvers' range [{}, {}] s", range_s.0, range_s.1)]
    TimeStepOutOfRange {
        /// The time step that was passed, s.
        dt_s: f64,
        /// The accepted range, s.
        range_s: (f64, f64),
    },
    /// A finite reading beyond [`MAX_READING_MPS2`]: corrupt data.
    #[error("reading {index} = {value} m/s² is beyond any accelerometer's range (|a| <= {limit} m/s²)")]
    ReadingOutOfRange {
        /// Zero-based index of the first bad reading.
        index: usize,
        /// Its value, m/s².
        value: f64,
        /// The limit, m/s².
        limit: f64,
    },
    /// The geometry is not the configuration the solver requires.
    #[error("element {index}: geometry mismatch: {reason}")]
    GeometryMismatch {
        /// Zero-based element index where the mismatch was found (or the
        /// element count, when the count is wrong).
        index: usize,
        /// What the solver expected.
        reason: &'static str,
    },
    /// The linear system of SPEC §2 is rank deficient for this geometry.
    #[error("geometry gives rank {rank} in the linear model, {required} needed")]
    RankDeficient {
        /// Numerical rank found.
        rank: usize,
        /// Rank required (12 for SPEC §2).
        required: usize,
    },
    /// A matrix that must be inverted is singular (Fisher information of
    /// the CRB, or the filter's information matrix).
    #[error("singular matrix: {what}")]
    Singular {
        /// Which matrix.
        what: &'static str,
    },
    /// A configuration or function parameter is out of its domain.
    #[error("parameter {name} = {value} is out of range ({expected})")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// Value given.
        value: f64,
        /// The domain it must lie in.
        expected: &'static str,
    },
    /// A sample age is not finite or beyond [`MAX_AGE_S`].
    #[error("sample age {index} = {value} s is invalid (|age| <= {limit} s)")]
    AgeOutOfRange {
        /// Zero-based chip index.
        index: usize,
        /// The age given, s.
        value: f64,
        /// The limit, s.
        limit: f64,
    },
    /// Sample ages were given to a solver built without a clock model.
    #[error("this solver was built without the chips' clock model (SPEC §9): no sample ages expected")]
    NoClockModel,
    /// A per-element list (σ per element) has the wrong length.
    #[error("expected {expected} per-element values, got {got}")]
    ElementCount {
        /// The geometry's element count.
        expected: usize,
        /// The list length given.
        got: usize,
    },
}
