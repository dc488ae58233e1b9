//! A streaming replay: array samples from any [`SampleSource`] through the
//! (optional) clock stage, the rate stage and both strapdown chains, each
//! solved sample handed to a [`Sink`] in input order, the statistics
//! gathered into a [`Summary`].

use crate::clock_stage::{Aged, ClockStage};
use crate::config::{ClockTracking, DEFAULT_READING_SIGMA_MPS2, ReplayConfig};
use crate::fusion::{GyroBiasObserved, GyroFusion, clip_gyros};
use crate::tilt::{PoseTilt, TiltScore};
use crate::{
    BandSummary, ChainErrors, Chains, DEFAULT_SMOOTH_LAG_SAMPLES, FIRST_SAMPLE_DT_S, PipelineError, RateBands,
    RecursiveTuning, SolverChoice, Step, build_rate_stage,
};
use abins_calibration::Calibration;
use abins_navigation::{NavState, StateDifference};
use abins_sensor_model::{ArrayGeometry, ArraySample, SampleSource, SampleTiming};
use abins_trajectory::{Trajectory, TruthState};
use nalgebra::Vector3;
use serde::Serialize;
use std::collections::VecDeque;

/// An interval this many times the shortest one counts as a gap.
pub const GAP_FACTOR: f64 = 5.0;

/// What a replay is given besides its [`ReplayConfig`]: the data's context.
#[derive(Debug, Clone)]
pub struct ReplaySetup {
    /// How the log names itself in messages (its path).
    pub name: String,
    /// The array as the log declares it (readings in its element order).
    pub geometry: ArrayGeometry,
    /// A calibration (from `abins calibrate`) applied to every reading and
    /// to the gyro reference; its refined geometry is what the solver sees.
    pub calibration: Option<Calibration>,
    /// The exact motion, for a simulated log: scores both chains, and
    /// gives the initial state and the sign prior where nothing else does.
    pub truth: Option<Trajectory>,
    /// The chips' true sample timing, for a simulated log: scores the
    /// tracked ages.
    pub timing: Option<SampleTiming>,
    /// Initial navigation state (its time is replaced by the first
    /// sample's). `None`: the truth's at the first sample; an error without
    /// truth.
    pub initial: Option<NavState>,
    /// The gyros' range as the log declares it, rad/s (saturation for the
    /// fused solver; `ReplayConfig::gyro_range_rad_s` overrides it).
    pub gyro_range_rad_s: Option<f64>,
}

/// Everything done with one sample once both chains have it.
pub struct Solved<'a> {
    /// The sample, calibrated.
    pub sample: &'a ArraySample,
    /// The chips' sample ages the solver used, s (clock model only).
    pub ages_s: Option<&'a [f64]>,
    /// The rate stage's solution and both chains' states.
    pub step: &'a Step,
    /// The gyro reference rate where it is there and unsaturated, rad/s,
    /// array axes.
    pub gyro_rate_b: Option<Vector3<f64>>,
    /// The truth at the sample, for a simulated log.
    pub truth: Option<&'a TruthState>,
    /// The accelerometric chain less the gyro chain, where there is one
    /// (computed once for the statistics and every sink).
    pub accel_vs_gyro: Option<StateDifference>,
    /// The accelerometric chain less the truth, where there is one.
    pub accel_vs_truth: Option<StateDifference>,
}

/// Where solved samples go (output MCAP, report, a caller's collector).
pub trait Sink {
    /// One solved sample, in input order.
    fn solved(&mut self, s: &Solved<'_>) -> Result<(), PipelineError>;
}

/// A sink that keeps nothing.
impl Sink for () {
    fn solved(&mut self, _: &Solved<'_>) -> Result<(), PipelineError> {
        Ok(())
    }
}

impl<F: FnMut(&Solved<'_>) -> Result<(), PipelineError>> Sink for F {
    fn solved(&mut self, s: &Solved<'_>) -> Result<(), PipelineError> {
        self(s)
    }
}

/// The estimator a run used and where its settings came from.
#[derive(Debug, Clone, Serialize)]
pub struct EstimatorUsed {
    /// The solver.
    pub solver: SolverChoice,
    /// The common reading σ, m/s².
    pub reading_sigma_mps2: f64,
    /// Per element (geometry order): the common σ scaled by the calibration
    /// file's per-element noise, where it has one.
    pub reading_sigmas_mps2: Vec<f64>,
    /// Recursive estimator: its process noise (the builder's default where
    /// `None`).
    pub angular_accel_noise: Option<f64>,
    /// Recursive estimator: white noise on ω.
    pub rate_noise: Option<f64>,
    /// Gauss–Newton iterations (recursive, ml).
    pub iterations: Option<usize>,
    /// The fixed-lag smoother's lag, samples; `None`: no smoothing.
    pub smoother_lag_samples: Option<usize>,
    /// Whether the chips' clock term is modelled (SPEC §9).
    pub clock_model: bool,
    /// The calibration file held estimator settings, used where the
    /// configuration did not set them.
    pub from_calibration: bool,
    /// The settings the configuration set explicitly (field names of
    /// [`ReplayConfig`]).
    pub explicit: Vec<&'static str>,
    #[serde(skip)]
    tuning: RecursiveTuning,
}

impl EstimatorUsed {
    /// The recursive estimator's tuning (the configuration's, completed
    /// from the calibration file).
    pub fn tuning(&self) -> &RecursiveTuning {
        &self.tuning
    }

    /// The configuration first, then the calibration file's settings, then
    /// the defaults.
    pub fn resolve(
        config: &ReplayConfig,
        geometry: &ArrayGeometry,
        calibration: Option<&Calibration>,
    ) -> Result<Self, PipelineError> {
        config.validate()?;
        let from_file = calibration.and_then(|c| c.estimator);
        let solver = config.solver.unwrap_or_else(|| {
            if abins_angular_rate::ClosedFormSixRadial::builder(geometry).build().is_ok() {
                SolverChoice::ClosedForm
            } else if !geometry.triads().is_empty() {
                SolverChoice::Recursive
            } else {
                SolverChoice::Lsq
            }
        });
        let recursive = solver.is_recursive();
        if (config.smooth == Some(true) || config.smooth_lag_samples.is_some()) && !recursive {
            return Err(PipelineError::Config(format!(
                "--smooth and --smooth-lag (smooth, smooth_lag_samples) smooth the recursive estimator: use them \
                 with --solver recursive (the solver is {})",
                solver.name()
            )));
        }
        let smooth = recursive && config.smooth != Some(false);
        let mut tuning = config.tuning;
        if let Some(e) = &from_file {
            tuning.angular_accel_noise = tuning.angular_accel_noise.or(Some(e.angular_accel_noise));
            tuning.iterations = tuning.iterations.or(Some(e.iterations));
        }
        let clock_model = config.clock_model
            && solver != SolverChoice::ClosedForm
            && calibration.is_some_and(|c| c.clock.is_some())
            && from_file.is_none_or(|e| e.clock_model);
        let reading_sigma_mps2 =
            config.reading_sigma_mps2.or(from_file.map(|e| e.reading_sigma_mps2)).unwrap_or(DEFAULT_READING_SIGMA_MPS2);
        Ok(EstimatorUsed {
            solver,
            reading_sigma_mps2,
            reading_sigmas_mps2: match calibration {
                Some(c) => c.reading_sigmas(geometry, reading_sigma_mps2),
                None => vec![reading_sigma_mps2; geometry.len()],
            },
            angular_accel_noise: tuning.angular_accel_noise.filter(|_| recursive),
            rate_noise: tuning.rate_noise.filter(|_| recursive),
            iterations: tuning.iterations.filter(|_| recursive || solver == SolverChoice::Ml),
            smoother_lag_samples: smooth.then(|| {
                config
                    .smooth_lag_samples
                    .or(from_file.map(|e| e.smooth_lag_samples))
                    .unwrap_or(DEFAULT_SMOOTH_LAG_SAMPLES)
            }),
            clock_model,
            from_calibration: from_file.is_some(),
            explicit: config.explicit(),
            tuning,
        })
    }
}

/// One sign decision of a `--no-gyro` replay.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct SignDecisionAt {
    /// Time of the sample at which it was made, s.
    pub time_s: f64,
    /// Seconds from the test's start (the first sample, or where |ω| came
    /// near zero) to the decision.
    pub after_s: f64,
    /// `−2 log` likelihood ratio of the kept sign over the other.
    pub margin: f64,
    /// The sign the estimator had was flipped.
    pub flipped: bool,
    /// Both hypotheses met (the motion started from rest and ε gave the
    /// sign): nothing to decide.
    pub agreed: bool,
}

/// What the clock model did.
#[derive(Debug, Clone, Serialize)]
pub struct ClockSummary {
    /// How the phases were tracked.
    pub tracking: ClockTracking,
    /// Windows whose phases were fitted and used.
    pub fits: usize,
    /// Global searches that (re)started the tracking.
    pub acquisitions: usize,
    /// Windows whose best fit explained too little to be used.
    pub rejected: usize,
    /// Median fraction of the residual energy about the rigid-body field
    /// that the tracked ages explain (windows used).
    pub median_explained: Option<f64>,
    /// Samples solved with the clock term (the others before acquisition).
    pub samples_with_ages: u64,
    /// For a log that embeds its sample timing: RMS error of the tracked
    /// ages (wrapped into ± half a period, each sample's common part
    /// removed), s.
    pub age_error_rms_s: Option<f64>,
}

/// Counts of degraded samples.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Degraded {
    /// Samples in which some accelerometer reading was flagged saturated
    /// (clipped at its range): the solver's input, and so its ω, is wrong.
    pub accel_saturated: u64,
    /// Below the limit of effective use (SPEC §4).
    pub below_effective_use: u64,
    /// Sign not determined by the data (SPEC §8).
    pub sign_ambiguous: u64,
    /// A squared rate came out negative and was clamped at zero.
    pub negative_square_clamped: u64,
}

/// Time gaps in the log: intervals longer than [`GAP_FACTOR`] times the
/// shortest seen. The chains integrate across them by interpolation, so
/// results after a gap are degraded.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Gaps {
    /// Number of gaps.
    pub count: u64,
    /// Longest gap, s.
    pub longest_s: f64,
    /// Start of the first gap, s.
    pub first_at_s: Option<f64>,
}

/// The part of the summary that compares the chains.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Comparison {
    /// Accelerometric chain against the gyro-based chain.
    pub accel_vs_gyro: Option<ChainErrors>,
    /// Accelerometric chain against truth.
    pub accel_vs_truth: Option<ChainErrors>,
    /// Gyro-based chain against truth.
    pub gyro_vs_truth: Option<ChainErrors>,
}

/// What a replay found (`summary.json` of the report).
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// The log.
    pub input: String,
    /// The solver.
    pub solver: SolverChoice,
    /// Accelerometer delay behind the gyros applied to the accelerometric
    /// rate (from the calibration), s.
    pub accel_delay_s: Option<f64>,
    /// Lag of the fixed-lag smoother, samples; absent: filter only.
    pub smoother_lag_samples: Option<usize>,
    /// The estimator and where its settings came from.
    pub estimator: EstimatorUsed,
    /// The chips' clock model (SPEC §9), where it was on.
    pub clock: Option<ClockSummary>,
    /// Sensing elements.
    pub elements: usize,
    /// Samples read from the source.
    pub samples_read: u64,
    /// Samples solved and integrated (all of them).
    pub samples_used: u64,
    /// First sample's stamp, s.
    pub first_time_s: Option<f64>,
    /// Last sample's stamp, s.
    pub last_time_s: Option<f64>,
    /// What the reader counted (MCAP: per topic, skips by reason).
    pub reader: Option<abins_replay::ReplayStats>,
    /// Samples whose gyro reference was saturated (kept out of the rate
    /// statistics).
    pub gyro_saturated_samples: u64,
    /// Degraded samples: a saturated accelerometer reading, or what the
    /// solver flagged (SPEC §4, §8).
    pub degraded: Degraded,
    /// Relative rate error of the accelerometric solution against the gyro
    /// reference, per band of reference rate (gyro-saturated samples left
    /// out).
    pub rate_bands: Option<Vec<BandSummary>>,
    /// Time gaps.
    pub gaps: Gaps,
    /// The truth's scenario name, for a simulated log.
    pub truth: Option<String>,
    /// Both chains against each other and against truth.
    pub comparison: Comparison,
    /// Each chain's tilt error at every static pose the detector found
    /// (arrays of IMUs): the attitude's up direction against the measured
    /// specific force's.
    pub static_poses: Vec<PoseTilt>,
    /// `--solver fused`: the gyros' residual bias the accelerometers
    /// observed at rest (absent with `--gyro-bias-walk 0`).
    pub gyro_bias_observed: Option<GyroBiasObserved>,
    /// `--no-gyro`: each decision between the two signs of ω (the first,
    /// and each after |ω| came near zero), at the sample where it was
    /// made; samples before a decision are counted in
    /// `degraded.sign_ambiguous`.
    pub sign_decisions: Vec<SignDecisionAt>,
    /// What the caller should tell the user once (a gap, skipped messages).
    pub warnings: Vec<String>,
}

/// RMS difference between tracked and true sample ages, each wrapped into
/// half an internal period either way (a phase error of a few thousandths
/// of a cycle also puts that fraction of samples a whole period off, at
/// the sawtooth's jump), the common part of each sample removed (it moves
/// only the specific force at O).
#[derive(Debug, Default)]
struct AgeErrors {
    sum_sq: f64,
    count: u64,
}

impl AgeErrors {
    fn add(&mut self, tracked: &[f64], truth: &[f64], periods_s: &[f64]) {
        let d: Vec<f64> = tracked
            .iter()
            .zip(truth)
            .zip(periods_s)
            .map(|((a, b), p)| (a - b + 0.5 * p).rem_euclid(*p) - 0.5 * p)
            .collect();
        let mean = d.iter().sum::<f64>() / d.len().max(1) as f64;
        for x in d {
            self.sum_sq += (x - mean).powi(2);
            self.count += 1;
        }
    }

    fn rms(&self) -> Option<f64> {
        (self.count > 0).then(|| (self.sum_sq / self.count as f64).sqrt())
    }
}

/// The statistics of solved samples.
struct Stats {
    accel_vs_gyro: ChainErrors,
    accel_vs_truth: ChainErrors,
    gyro_vs_truth: ChainErrors,
    gyro_saturated_samples: u64,
    samples_with_ages: u64,
    degraded: Degraded,
    bands: RateBands,
    ages: AgeErrors,
    /// Tilt at the static poses (arrays of IMUs).
    tilt: Option<TiltScore>,
}

/// Everything built at the first sample.
struct Running {
    chains: Chains,
    clock: Option<ClockStage>,
    /// Samples pushed into the chains and not yet solved.
    pending: VecDeque<Aged>,
    first_time_s: f64,
    last_time_s: f64,
    last_stamp_ns: i64,
    shortest_dt_s: f64,
}

/// A replay in progress: [`Replay::push`] samples, then [`Replay::finish`]
/// (or [`Replay::run`] a whole source).
pub struct Replay {
    setup: ReplaySetup,
    config: ReplayConfig,
    estimator: EstimatorUsed,
    /// The geometry the solver sees (the calibration's refined one).
    solver_geometry: ArrayGeometry,
    gyro_bias_b: Vector3<f64>,
    accel_delay_s: Option<f64>,
    max_gap_ns: i64,
    running: Option<Running>,
    stats: Stats,
    samples_read: u64,
    gaps: Gaps,
    warnings: Vec<String>,
    /// Solved samples whose buffers the next reads reuse.
    spare: Vec<ArraySample>,
    /// The fused solver's gyro model.
    fusion: Option<GyroFusion>,
    /// `--no-gyro`: the decisions so far, and when the open test started.
    sign: SignLog,
}

/// The sign decisions of a `--no-gyro` replay, dated.
#[derive(Debug, Default)]
struct SignLog {
    decisions: Vec<SignDecisionAt>,
    /// Samples pushed into the chains.
    pushed: u64,
    /// Time of the sample at which the open test started.
    open_since_s: Option<f64>,
}

impl SignLog {
    /// After a push into `chains` of the sample at `time_s`.
    fn note(&mut self, chains: &Chains, time_s: f64) {
        let k = self.pushed;
        self.pushed += 1;
        if chains.sign_test_open_since() == Some(k) {
            self.open_since_s = Some(time_s);
        }
        for d in &chains.sign_decisions()[self.decisions.len()..] {
            let start = self.open_since_s.take().unwrap_or(time_s);
            self.decisions.push(SignDecisionAt {
                time_s,
                after_s: time_s - start,
                margin: d.margin,
                flipped: d.flipped,
                agreed: d.agreed,
            });
        }
    }
}

impl Replay {
    /// Resolve the estimator for this log and check that the stages fit.
    pub fn new(config: &ReplayConfig, setup: ReplaySetup) -> Result<Self, PipelineError> {
        let estimator = EstimatorUsed::resolve(config, &setup.geometry, setup.calibration.as_ref())?;
        if let Some(c) = &setup.calibration {
            c.validate().map_err(PipelineError::sensor(|| format!("{}: the calibration", setup.name)))?;
            if c.triads.len() != setup.geometry.triads().len() {
                return Err(PipelineError::Config(format!(
                    "the calibration has {} triads, the geometry of {} has {}",
                    c.triads.len(),
                    setup.name,
                    setup.geometry.triads().len()
                )));
            }
        }
        // The solver (and the CRB) see each accelerometer where the
        // calibration puts it; the readings keep the log's element order.
        let solver_geometry = match &setup.calibration {
            Some(c) => c
                .refined_geometry(&setup.geometry)
                .map_err(PipelineError::sensor(|| "the calibration's element positions"))?,
            None => setup.geometry.clone(),
        };
        // Mean over the triads of their gyro bias rotated into the array
        // frame (the gyro reference is the mean of the rotated gyros).
        let gyro_bias_b = setup.calibration.as_ref().map_or(Vector3::zeros(), |c| c.mean_gyro_bias_b(&setup.geometry));
        // The calibration's accelerometer delay, applied where the solver gives ε.
        let accel_delay_s = setup
            .calibration
            .as_ref()
            .and_then(|c| c.accel_delay_s)
            .filter(|_| estimator.solver != SolverChoice::ClosedForm);
        let estimator_is_fused = estimator.solver == SolverChoice::Fused;
        let stats = Stats {
            accel_vs_gyro: ChainErrors::default(),
            accel_vs_truth: ChainErrors::default(),
            gyro_vs_truth: ChainErrors::default(),
            gyro_saturated_samples: 0,
            samples_with_ages: 0,
            degraded: Degraded::default(),
            bands: RateBands::new(&solver_geometry, &estimator.reading_sigmas_mps2),
            ages: AgeErrors::default(),
            tilt: TiltScore::new(&setup.geometry, setup.calibration.as_ref())?,
        };
        Ok(Replay {
            // Compared in integer nanoseconds: a 60.000000000 s gap is not
            // longer than a 60 s limit.
            max_gap_ns: (config.max_gap_s * 1e9).round() as i64,
            config: config.clone(),
            solver_geometry,
            gyro_bias_b,
            accel_delay_s,
            running: None,
            stats,
            samples_read: 0,
            gaps: Gaps::default(),
            warnings: Vec::new(),
            spare: Vec::new(),
            sign: SignLog::default(),
            fusion: estimator_is_fused
                .then(|| {
                    GyroFusion::new(
                        config,
                        &setup.geometry,
                        setup.calibration.as_ref(),
                        setup.gyro_range_rad_s,
                        &estimator.reading_sigmas_mps2,
                    )
                })
                .transpose()?,
            estimator,
            setup,
        })
    }

    /// The estimator this replay resolved.
    pub fn estimator(&self) -> &EstimatorUsed {
        &self.estimator
    }

    /// Samples pushed so far.
    pub fn samples_read(&self) -> u64 {
        self.samples_read
    }

    /// A buffer for the next sample (one a solved sample left behind, if
    /// any), so a long replay allocates nothing per sample.
    pub fn spare_sample(&mut self) -> ArraySample {
        self.spare.pop().unwrap_or_default()
    }

    /// One sample, in time order; every sample whose solution is ready goes
    /// to `sink`.
    pub fn push(&mut self, mut s: ArraySample, sink: &mut dyn Sink) -> Result<(), PipelineError> {
        if let Some(r) = self.config.gyro_range_rad_s {
            clip_gyros(&mut s, &self.setup.geometry, r);
        }
        if let Some(c) = &self.setup.calibration {
            c.correct_readings(&self.setup.geometry, &mut s.readings_mps2)
                .map_err(PipelineError::sensor(|| format!("applying the calibration at t = {} s", s.time_s)))?;
            if let Some(w) = &mut s.gyro_b_rad_s {
                *w -= self.gyro_bias_b;
            }
        }
        if self.running.is_none() {
            self.running = Some(self.start(&s)?);
        } else {
            self.check_interval(&s)?;
        }
        self.samples_read += 1;
        let r = self.running.as_mut().expect("started above");
        r.last_time_s = s.time_s;
        r.last_stamp_ns = s.stamp_ns;
        match &mut r.clock {
            None => {
                let gyro = self.fusion.as_mut().map(|f| f.information(&s, || r.chains.earth_rate_b())).transpose()?;
                r.chains.push(s.time_s, s.stamp_ns, &s.readings_mps2, None, gyro.as_ref())?;
                self.sign.note(&r.chains, s.time_s);
                r.pending.push_back((s, None));
            }
            Some(c) => c.push(&self.solver_geometry, s)?,
        }
        self.drain(sink)
    }

    /// End of the data: every sample held is solved and goes to `sink`.
    pub fn finish(mut self, sink: &mut dyn Sink) -> Result<Summary, PipelineError> {
        let Some(r) = self.running.as_mut() else {
            return Err(PipelineError::Data(format!("{}: no array samples", self.setup.name)));
        };
        if let Some(c) = &mut r.clock {
            c.finish();
        }
        self.drain(sink)?;
        let r = self.running.as_mut().expect("checked above");
        r.chains.finish()?;
        self.drain(sink)?;
        let r = self.running.take().expect("checked above");
        if !r.pending.is_empty() {
            return Err(PipelineError::Data(format!("{} samples were never solved (internal error)", r.pending.len())));
        }
        let mut st = self.stats;
        let has_gyro = st.accel_vs_gyro.attitude_deg.count > 0;
        let has_truth = self.setup.truth.is_some();
        Ok(Summary {
            input: self.setup.name,
            solver: self.estimator.solver,
            accel_delay_s: self.accel_delay_s,
            smoother_lag_samples: self.estimator.smoother_lag_samples,
            clock: r.clock.as_ref().map(|c| {
                let t = c.tracker.stats();
                ClockSummary {
                    tracking: self.config.clock_tracking,
                    fits: t.fits,
                    acquisitions: t.acquisitions,
                    rejected: t.rejected,
                    median_explained: t.median_explained,
                    samples_with_ages: st.samples_with_ages,
                    age_error_rms_s: st.ages.rms(),
                }
            }),
            estimator: self.estimator,
            elements: self.setup.geometry.len(),
            samples_read: self.samples_read,
            samples_used: self.samples_read,
            first_time_s: Some(r.first_time_s),
            last_time_s: Some(r.last_time_s),
            reader: None,
            gyro_saturated_samples: st.gyro_saturated_samples,
            degraded: st.degraded,
            rate_bands: has_gyro.then(|| st.bands.summary()),
            gaps: self.gaps,
            truth: self.setup.truth.as_ref().map(|t| t.scenario().name().to_owned()),
            comparison: Comparison {
                accel_vs_gyro: has_gyro.then_some(st.accel_vs_gyro),
                accel_vs_truth: has_truth.then_some(st.accel_vs_truth),
                gyro_vs_truth: (has_truth && has_gyro).then_some(st.gyro_vs_truth),
            },
            static_poses: st.tilt.take().map(TiltScore::finish).unwrap_or_default(),
            gyro_bias_observed: self.fusion.as_ref().and_then(GyroFusion::bias_observed),
            sign_decisions: self.sign.decisions,
            warnings: self.warnings,
        })
    }

    /// Every sample of `source` through [`Self::push`], then
    /// [`Self::finish`]; `progress(samples_read)` every 1024 samples.
    pub fn run<S: SampleSource>(
        mut self,
        source: &mut S,
        sink: &mut dyn Sink,
        mut progress: impl FnMut(u64),
    ) -> Result<Summary, PipelineError> {
        /// Samples between progress calls: one per sample costs more than
        /// a solver step even when nothing is shown.
        const PROGRESS_EVERY: u64 = 1024;
        loop {
            let mut s = self.spare_sample();
            if !source.next_into(&mut s).map_err(|e| PipelineError::Source(Box::new(e)))? {
                break;
            }
            self.push(s, sink)?;
            if self.samples_read.is_multiple_of(PROGRESS_EVERY) {
                progress(self.samples_read);
            }
        }
        progress(self.samples_read);
        self.finish(sink)
    }

    /// The chains, the clock stage and the sign prior, at the first sample.
    fn start(&self, first: &ArraySample) -> Result<Running, PipelineError> {
        let truth_at_first = self.setup.truth.as_ref().map(|t| t.state_at(first.time_s));
        let initial = match (self.setup.initial, truth_at_first) {
            (Some(s), _) => NavState { time_s: first.time_s, ..s },
            (None, Some(t)) => NavState { time_s: first.time_s, ..t.nav_state() },
            (None, None) => {
                return Err(PipelineError::Config(format!(
                    "{}: no initial state (position) given and no truth embedded",
                    self.setup.name
                )));
            }
        };
        // The sign of ω (SPEC §8) is anchored once, by the gyro at the
        // first sample where there is one, else by the truth; never again.
        // `--no-gyro`: nothing anchors it; the accelerometers decide.
        let prior = first.gyro_b_rad_s.or(truth_at_first.map(|t| t.omega_ib_b)).filter(|_| !self.config.no_gyro);
        let clocks =
            self.setup.calibration.as_ref().and_then(|c| c.clock.as_ref()).filter(|_| self.estimator.clock_model);
        let clock_spec = clocks.map(|_| abins_angular_rate::ClockNuisanceSpec { sigma_v_mps3: None });
        let clock = match clocks {
            None => None,
            Some(c) => {
                let positions: Vec<Vector3<f64>> =
                    self.solver_geometry.triads().iter().map(|t| t.imu.position_m).collect();
                let rates: Vec<f64> = c.chips.iter().map(|k| k.rate_hz()).collect();
                let mut config = abins_sensor_model::ClockTrackerConfig::default();
                if let Some(e) = self.setup.calibration.as_ref().and_then(|c| c.estimator) {
                    config.noise_sigma_mps2 = e.rest_sigma_mps2;
                }
                let lag_s = match self.config.clock_tracking {
                    ClockTracking::Online => 0.0,
                    ClockTracking::Batch => config.smoothing_lag_s,
                };
                let tracker = abins_sensor_model::ClockTracker::try_new(&positions, &rates, config)
                    .map_err(PipelineError::sensor(|| "the chips' clock tracker"))?;
                Some(ClockStage::new(tracker, first.time_s, lag_s))
            }
        };
        let e = &self.estimator;
        let rate_stage = build_rate_stage(
            e.solver,
            &self.solver_geometry,
            &e.reading_sigmas_mps2,
            prior,
            &e.tuning,
            e.smoother_lag_samples,
            clock_spec,
            self.config.no_gyro && e.solver != SolverChoice::ClosedForm,
        )?;
        let chains = Chains::try_new(
            rate_stage,
            initial,
            self.config.earth,
            self.config.rate_algorithm,
            first.gyro_b_rad_s.is_some(),
            FIRST_SAMPLE_DT_S,
        )?
        .with_accel_delay(self.accel_delay_s);
        Ok(Running {
            chains,
            clock,
            pending: VecDeque::new(),
            first_time_s: first.time_s,
            last_time_s: first.time_s,
            last_stamp_ns: first.stamp_ns,
            shortest_dt_s: f64::INFINITY,
        })
    }

    /// The interval before `s`: refused beyond the largest gap, counted as
    /// a gap beyond [`GAP_FACTOR`] times the shortest.
    fn check_interval(&mut self, s: &ArraySample) -> Result<(), PipelineError> {
        let r = self.running.as_mut().expect("called after start");
        let dt_ns = s.stamp_ns - r.last_stamp_ns;
        let dt = dt_ns as f64 * 1e-9;
        r.shortest_dt_s = r.shortest_dt_s.min(dt);
        if dt_ns > self.max_gap_ns {
            return Err(PipelineError::Data(format!(
                "{}: {dt} s gap before t = {} s is longer than --max-gap {} s (max_gap_s): the chains cannot \
                 integrate across it; split the log there or raise --max-gap",
                self.setup.name, s.time_s, self.config.max_gap_s
            )));
        }
        if dt > GAP_FACTOR * r.shortest_dt_s {
            if self.gaps.count == 0 {
                self.warnings.push(format!(
                    "{}: {dt:.6} s gap before t = {} s ({}x the sample interval); integrating across it",
                    self.setup.name,
                    s.time_s,
                    (dt / r.shortest_dt_s).round()
                ));
                self.gaps.first_at_s = Some(r.last_time_s);
            }
            self.gaps.count += 1;
            self.gaps.longest_s = self.gaps.longest_s.max(dt);
        }
        Ok(())
    }

    /// Feed what the clock stage releases into the chains and hand every
    /// solved sample to `sink`, in order.
    fn drain(&mut self, sink: &mut dyn Sink) -> Result<(), PipelineError> {
        let Some(r) = self.running.as_mut() else { return Ok(()) };
        loop {
            // A direct solver holds one solution: consume after each push.
            while let Some(gyro_b) = r.pending.front().map(|(s, _)| s.gyro_b_rad_s) {
                let Some(step) = r.chains.advance(gyro_b)? else { break };
                let Some((s, ages)) = r.pending.pop_front() else { break };
                self.stats.add(&self.setup, &s, ages.as_deref(), step, sink)?;
                self.spare.push(s);
            }
            let Some((s, ages)) = r.clock.as_mut().and_then(ClockStage::pop) else { return Ok(()) };
            self.stats.samples_with_ages += u64::from(ages.is_some());
            let gyro = self.fusion.as_mut().map(|f| f.information(&s, || r.chains.earth_rate_b())).transpose()?;
            r.chains.push(s.time_s, s.stamp_ns, &s.readings_mps2, ages.as_deref(), gyro.as_ref())?;
            self.sign.note(&r.chains, s.time_s);
            r.pending.push_back((s, ages));
        }
    }
}

impl Stats {
    fn add(
        &mut self,
        setup: &ReplaySetup,
        s: &ArraySample,
        ages: Option<&[f64]>,
        step: &Step,
        sink: &mut dyn Sink,
    ) -> Result<(), PipelineError> {
        let t = s.time_s;
        let w = step.solution.omega_ib_b;
        let flags = step.solution.quality.flags;
        let d = &mut self.degraded;
        d.accel_saturated += u64::from(s.any_saturated());
        d.below_effective_use += u64::from(flags.below_effective_use);
        d.sign_ambiguous += u64::from(flags.sign_ambiguous);
        d.negative_square_clamped += u64::from(flags.negative_square_clamped);
        let truth = setup.truth.as_ref().map(|tr| tr.state_at(t));
        self.gyro_saturated_samples += u64::from(s.gyro_saturated);
        let gyro_rate_b = s.gyro_b_rad_s.filter(|_| !s.gyro_saturated);
        if let Some(wg) = &gyro_rate_b {
            self.bands.add(&w, wg, &s.readings_mps2, ages);
        }
        if let (Some(tracked), Some(timing)) = (ages, &setup.timing) {
            let true_ages: Vec<f64> = timing.clocks.iter().map(|c| c.age_s(t)).collect();
            let periods: Vec<f64> = timing.clocks.iter().map(|c| 1.0 / c.rate_hz()).collect();
            self.ages.add(tracked, &true_ages, &periods);
        }
        if let Some(tilt) = &mut self.tilt {
            tilt.add(&setup.geometry, s, &step.solution.f_o_b, &step.accel, step.gyro.as_ref())?;
        }
        let accel_vs_gyro = step.gyro.map(|g| step.accel.difference(&g));
        if let Some(d) = &accel_vs_gyro {
            self.accel_vs_gyro.add(gyro_rate_b.map(|wg| (w - wg).norm()), d);
        }
        let accel_vs_truth = truth.as_ref().map(|x| step.accel.difference(&x.nav_state()));
        if let (Some(x), Some(d)) = (&truth, &accel_vs_truth) {
            self.accel_vs_truth.add(Some((w - x.omega_ib_b).norm()), d);
            if let (Some(g), Some(wg)) = (&step.gyro, s.gyro_b_rad_s) {
                self.gyro_vs_truth.add(Some((wg - x.omega_ib_b).norm()), &g.difference(&x.nav_state()));
            }
        }
        let truth = truth.as_ref();
        sink.solved(&Solved { sample: s, ages_s: ages, step, gyro_rate_b, truth, accel_vs_gyro, accel_vs_truth })
    }
}
