//! What a replay or a calibration is told, as plain serde data with every
//! default in one place ([`Default`]). The `abins` binary maps its flags
//! onto these; a library user fills them directly or reads them from TOML.

use crate::{RecursiveTuning, SolverChoice};
use abins_attitude::RateAlgorithm;
use abins_navigation::EarthModel;
use serde::{Deserialize, Serialize};

/// σ the solvers assume on each reading without a calibration file or an
/// explicit setting, m/s².
pub const DEFAULT_READING_SIGMA_MPS2: f64 = 0.01;

/// Longest interval the chains integrate across by default, s (a log with
/// an hour-long hole is two recordings).
pub const DEFAULT_MAX_GAP_S: f64 = 60.0;

/// Where the chips' clock phases come from (SPEC §9).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ClockTracking {
    /// A first pass over the log; the phases smoothed over all of it.
    #[default]
    Batch,
    /// Causal tracking alongside the solver, as for streaming data.
    Online,
}

/// How a log is replayed. `None` fields are resolved per log: from the
/// calibration file where it has the setting, else by the rule each field
/// documents. Which fields were set is recorded in the summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReplayConfig {
    /// Angular-rate solver. `None`: the closed form for the six radial
    /// accelerometers, the recursive estimator (smoothed) for arrays of
    /// IMUs, least squares otherwise.
    pub solver: Option<SolverChoice>,
    /// Reading noise σ the solver assumes, m/s². `None`: the calibration
    /// file's, else [`DEFAULT_READING_SIGMA_MPS2`].
    pub reading_sigma_mps2: Option<f64>,
    /// The recursive estimator's process noise and iterations. `None`
    /// fields: the calibration file's, else the builder's defaults.
    pub tuning: RecursiveTuning,
    /// Smooth the recursive estimator (fixed-lag RTS: each ω also uses the
    /// samples after it). `None`: smooth whenever the solver is the
    /// recursive estimator; `Some(true)` with another solver is an error.
    pub smooth: Option<bool>,
    /// How many later samples each smoothed ω uses. `None`: the calibration
    /// file's, else [`crate::DEFAULT_SMOOTH_LAG_SAMPLES`].
    pub smooth_lag_samples: Option<usize>,
    /// Model the chips' sample clocks where the calibration file measured
    /// them (SPEC §9); the closed form never does.
    pub clock_model: bool,
    /// How the clock phases are tracked from the accelerometers.
    pub clock_tracking: ClockTracking,
    /// Interpolation of the solved rates within an interval (both chains).
    pub rate_algorithm: RateAlgorithm,
    /// The Earth both chains navigate over.
    pub earth: EarthModel,
    /// Longest time gap the chains integrate across, s; a longer one is an
    /// error.
    pub max_gap_s: f64,
    /// Fused solver: white noise σ of a gyro axis reading, rad/s (default
    /// [`crate::DEFAULT_GYRO_SIGMA_RAD_S`]).
    pub gyro_sigma_rad_s: Option<f64>,
    /// Fused solver: scale-factor σ of a gyro reading, a fraction of it
    /// (default [`crate::DEFAULT_GYRO_SCALE_SIGMA`]).
    pub gyro_scale_sigma: Option<f64>,
    /// Fused solver: random walk of the gyros' bias, rad/s/√s, which the
    /// accelerometers observe at rest (default
    /// [`crate::DEFAULT_GYRO_BIAS_WALK_RAD_S_SQRT_S`]; 0: no bias observer).
    pub gyro_bias_walk_rad_s_sqrt_s: Option<f64>,
    /// The gyros' range, rad/s, instead of the log's; every gyro reading is
    /// clipped at it (a smaller gyro emulated on a recording).
    pub gyro_range_rad_s: Option<f64>,
    /// No gyro enters the estimate: the sign of ω comes from the
    /// accelerometers alone (two sign hypotheses in the recursive
    /// estimator, `abins_angular_rate::sign`; the closed form keeps its
    /// own cue). Gyros and truth in the log still score the result.
    pub no_gyro: bool,
}

impl Default for ReplayConfig {
    fn default() -> Self {
        ReplayConfig {
            solver: None,
            reading_sigma_mps2: None,
            tuning: RecursiveTuning::default(),
            smooth: None,
            smooth_lag_samples: None,
            clock_model: true,
            clock_tracking: ClockTracking::Batch,
            rate_algorithm: RateAlgorithm::Quadratic,
            earth: EarthModel::default(),
            max_gap_s: DEFAULT_MAX_GAP_S,
            gyro_sigma_rad_s: None,
            gyro_scale_sigma: None,
            gyro_bias_walk_rad_s_sqrt_s: None,
            gyro_range_rad_s: None,
            no_gyro: false,
        }
    }
}

impl ReplayConfig {
    /// `Err` naming the first setting out of range.
    pub fn validate(&self) -> Result<(), crate::PipelineError> {
        let bad = |what: String| Err(crate::PipelineError::Config(what));
        if !(self.max_gap_s > 0.0 && self.max_gap_s.is_finite()) {
            return bad(format!("--max-gap must be a positive number of seconds (max_gap_s), got {}", self.max_gap_s));
        }
        if let Some(s) = self.reading_sigma_mps2
            && !(s > 0.0 && s.is_finite())
        {
            return bad(format!("--sigma must be a positive number of m/s2 (reading_sigma_mps2), got {s}"));
        }
        for (flag, v) in [
            ("--gyro-sigma (gyro_sigma_rad_s)", self.gyro_sigma_rad_s),
            ("--gyro-range (gyro_range_rad_s)", self.gyro_range_rad_s),
        ] {
            if let Some(x) = v
                && !(x > 0.0 && x.is_finite())
            {
                return bad(format!("{flag} must be positive and finite, got {x}"));
            }
        }
        if let Some(k) = self.gyro_scale_sigma
            && !(k >= 0.0 && k.is_finite())
        {
            return bad(format!("--gyro-scale-sigma (gyro_scale_sigma) must be >= 0 and finite, got {k}"));
        }
        if let Some(q) = self.gyro_bias_walk_rad_s_sqrt_s
            && !(q >= 0.0 && q.is_finite())
        {
            return bad(format!("--gyro-bias-walk (gyro_bias_walk_rad_s_sqrt_s) must be >= 0 and finite, got {q}"));
        }
        if self.no_gyro && self.solver == Some(crate::SolverChoice::Fused) {
            return bad("--no-gyro and --solver fused exclude each other (no_gyro, solver)".into());
        }
        if self.smooth_lag_samples == Some(0) {
            return bad("--smooth-lag must be at least 1 sample (smooth_lag_samples)".into());
        }
        if self.smooth == Some(false) && self.smooth_lag_samples.is_some() {
            return bad("--smooth-lag (smooth_lag_samples) is set but smoothing is off".into());
        }
        Ok(())
    }

    /// The settings given explicitly (not `None`, not the default), by
    /// field name: what the summary reports as set by the user.
    pub fn explicit(&self) -> Vec<&'static str> {
        let d = ReplayConfig::default();
        let mut v = Vec::new();
        for (given, name) in [
            (self.solver.is_some(), "solver"),
            (self.reading_sigma_mps2.is_some(), "reading_sigma_mps2"),
            (self.tuning.angular_accel_noise.is_some(), "tuning.angular_accel_noise"),
            (self.tuning.rate_noise.is_some(), "tuning.rate_noise"),
            (self.tuning.iterations.is_some(), "tuning.iterations"),
            (self.smooth.is_some(), "smooth"),
            (self.smooth_lag_samples.is_some(), "smooth_lag_samples"),
            (self.clock_model != d.clock_model, "clock_model"),
            (self.clock_tracking != d.clock_tracking, "clock_tracking"),
            (self.gyro_sigma_rad_s.is_some(), "gyro_sigma_rad_s"),
            (self.gyro_scale_sigma.is_some(), "gyro_scale_sigma"),
            (self.gyro_bias_walk_rad_s_sqrt_s.is_some(), "gyro_bias_walk_rad_s_sqrt_s"),
            (self.gyro_range_rad_s.is_some(), "gyro_range_rad_s"),
            (self.no_gyro, "no_gyro"),
        ] {
            if given {
                v.push(name);
            }
        }
        v
    }
}

/// How `abins calibrate` runs over a log (see [`crate::calibration`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CalibrationConfig {
    /// Local gravity magnitude, m/s² (sets the common scale of the triad
    /// fit, not the biases).
    pub gravity_mps2: f64,
    /// Static-pose detection.
    pub poses: abins_calibration::StaticDetectorConfig,
    /// Only the static calibration: no element positions, delay, clock
    /// model or estimator tuning from the dynamic part of the log.
    pub static_only: bool,
    /// Dynamic part: reading noise σ the recursive estimator assumes, m/s².
    /// `None`: tuned against the gyros on the log's training blocks.
    pub reading_sigma_mps2: Option<f64>,
    /// Dynamic part: the recursive estimator's process noise, rad/s²/√s.
    /// `None`: tuned against the gyros, starting from
    /// [`crate::calibration::START_ANGULAR_ACCEL_NOISE`].
    pub angular_accel_noise: Option<f64>,
}

impl Default for CalibrationConfig {
    fn default() -> Self {
        CalibrationConfig {
            gravity_mps2: 9.81,
            poses: abins_calibration::StaticDetectorConfig::default(),
            static_only: false,
            reading_sigma_mps2: None,
            angular_accel_noise: None,
        }
    }
}
