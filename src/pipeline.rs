//! The two chains on one stream of array samples:
//!
//! * accelerometric: readings → angular-rate solver (or the recursive
//!   estimator's fixed-lag smoother) → (ω, w_O) → strapdown;
//! * gyro-based (where the log has gyros): gyro rates + the solver's w_O →
//!   the same strapdown, so the two differ only in where ω comes from;
//!
//! and the error statistics of each against the other and against truth.

use abins_angular_rate::{
    ClockNuisanceSpec, ClosedFormSixRadial, FixedLagSmoother, LeastSquares, MaximumLikelihood, RateSolution,
    RateSolver, Recursive,
};
use abins_attitude::{RateAlgorithm, RateSample};
use abins_navigation::{EarthModel, ImuInput, NavState, StateDifference, Strapdown};
use abins_sensor_model::ArrayGeometry;
use anyhow::Context;
use nalgebra::Vector3;
use serde::Serialize;
use std::collections::VecDeque;

/// Which angular-rate solver the accelerometric chain uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum SolverChoice {
    /// SPEC §3 closed form (the six radial accelerometers only).
    ClosedForm,
    /// SPEC §2 linear least squares (12 or more independent elements).
    Lsq,
    /// Recursive estimator (EKF with ω_{k+1} = ω_k + ε_k Δt).
    Recursive,
    /// Per-sample maximum likelihood (Gauss–Newton on the exact model).
    Ml,
}

/// Tuning of the recursive estimator (its builder's defaults where `None`).
#[derive(Debug, Clone, Copy, Default, clap::Args, Serialize)]
pub struct RecursiveTuning {
    /// Recursive solver: spectral density of the angular jerk driving ε, rad/s²/√s.
    #[arg(long)]
    pub angular_accel_noise: Option<f64>,
    /// Recursive solver: spectral density of white noise on ω, rad/s/√s.
    #[arg(long)]
    pub rate_noise: Option<f64>,
    /// Recursive solver: Gauss–Newton iterations per sample.
    #[arg(long)]
    pub iterations: Option<usize>,
}

/// Build the chosen solver for a geometry. `sigmas_mps2` is the noise the
/// solver assumes on each reading (geometry order; the closed form takes
/// their mean); `prior` anchors the sign of ω (SPEC §8).
pub fn build_solver(
    choice: SolverChoice,
    geometry: &ArrayGeometry,
    sigmas_mps2: &[f64],
    prior: Option<Vector3<f64>>,
    tuning: &RecursiveTuning,
    clock: Option<ClockNuisanceSpec>,
) -> anyhow::Result<Box<dyn RateSolver>> {
    if clock.is_some() && choice == SolverChoice::ClosedForm {
        anyhow::bail!("the chips' clock model needs an array of IMUs: not the closed form");
    }
    Ok(match choice {
        SolverChoice::ClosedForm => {
            let mean = sigmas_mps2.iter().sum::<f64>() / sigmas_mps2.len().max(1) as f64;
            let mut b = ClosedFormSixRadial::builder(geometry).reading_sigma(mean);
            if let Some(w) = prior {
                b = b.with_initial_rate(w);
            }
            Box::new(b.build().context("closed-form solver (needs the six radial accelerometers of SPEC §3)")?)
        }
        SolverChoice::Lsq => {
            let mut b = LeastSquares::builder(geometry).reading_sigmas(sigmas_mps2);
            if let Some(w) = prior {
                b = b.with_initial_rate(w);
            }
            if let Some(c) = clock {
                b = b.clock_nuisance(c);
            }
            Box::new(b.build().context("least-squares solver (needs 12 or more independent elements)")?)
        }
        SolverChoice::Recursive => Box::new(
            recursive_builder(geometry, sigmas_mps2, prior, tuning, clock).build().context("recursive solver")?,
        ),
        SolverChoice::Ml => {
            let mut b = MaximumLikelihood::builder(geometry).reading_sigmas(sigmas_mps2);
            if let Some(w) = prior {
                b = b.with_initial_rate(w);
            }
            if let Some(c) = clock {
                b = b.clock_nuisance(c);
            }
            if let Some(n) = tuning.iterations {
                b = b.iterations(n);
            }
            Box::new(b.build().context("maximum-likelihood solver (needs 12 or more independent elements)")?)
        }
    })
}

fn recursive_builder(
    geometry: &ArrayGeometry,
    sigmas_mps2: &[f64],
    prior: Option<Vector3<f64>>,
    tuning: &RecursiveTuning,
    clock: Option<ClockNuisanceSpec>,
) -> abins_angular_rate::RecursiveBuilder {
    let mut b = Recursive::builder(geometry).reading_sigmas(sigmas_mps2);
    if let Some(c) = clock {
        b = b.clock_nuisance(c);
    }
    if let Some(w) = prior {
        b = b.with_initial_rate(w);
    }
    if let Some(q) = tuning.angular_accel_noise {
        b = b.angular_accel_noise(q);
    }
    if let Some(q) = tuning.rate_noise {
        b = b.rate_noise(q);
    }
    if let Some(n) = tuning.iterations {
        b = b.iterations(n);
    }
    b
}

/// Default `--smooth-lag`, and the lag of `abins calibrate`'s dynamic
/// passes, samples.
pub const DEFAULT_SMOOTH_LAG_SAMPLES: usize = 32;

/// The rate stage of [`Chains`]: [`build_solver`]'s solver, or with
/// `smooth_lag` (samples) the recursive estimator's fixed-lag smoother.
pub fn build_rate_stage(
    choice: SolverChoice,
    geometry: &ArrayGeometry,
    sigmas_mps2: &[f64],
    prior: Option<Vector3<f64>>,
    tuning: &RecursiveTuning,
    smooth_lag: Option<usize>,
    clock: Option<ClockNuisanceSpec>,
) -> anyhow::Result<RateStage> {
    match smooth_lag {
        None => Ok(RateStage::direct(build_solver(choice, geometry, sigmas_mps2, prior, tuning, clock)?)),
        Some(lag) => {
            if choice != SolverChoice::Recursive {
                anyhow::bail!("--smooth smooths the recursive estimator: use it with --solver recursive");
            }
            let filter =
                recursive_builder(geometry, sigmas_mps2, prior, tuning, clock).build().context("recursive solver")?;
            Ok(RateStage::Smoothed(Box::new(FixedLagSmoother::new(filter, lag).context("--smooth-lag")?)))
        }
    }
}

/// Root-mean-square and maximum of a non-negative error series.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct ErrorStat {
    /// Samples accumulated.
    pub count: u64,
    /// √(mean of squares).
    pub rmse: f64,
    /// Largest value.
    pub max: f64,
    #[serde(skip)]
    sum_sq: f64,
}

impl ErrorStat {
    /// Add one error value (non-finite values are counted as the maximum
    /// being infinite, never silently dropped).
    pub fn add(&mut self, e: f64) {
        self.count += 1;
        self.sum_sq += e * e;
        self.max = if e.is_nan() { f64::INFINITY } else { self.max.max(e) };
        self.rmse = (self.sum_sq / self.count as f64).sqrt();
    }
}

/// The statistics of one chain against one reference.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct ChainErrors {
    /// |ω − ω_ref|, deg/s.
    pub rate_dps: ErrorStat,
    /// Attitude difference angle, deg.
    pub attitude_deg: ErrorStat,
    /// Horizontal position difference, m.
    pub horizontal_m: ErrorStat,
    /// Vertical position difference, m.
    pub vertical_m: ErrorStat,
    /// Velocity difference magnitude, m/s.
    pub velocity_mps: ErrorStat,
}

impl ChainErrors {
    /// Accumulate one sample's differences.
    pub fn add(&mut self, rate_error_radps: Option<f64>, d: &StateDifference) {
        if let Some(e) = rate_error_radps {
            self.rate_dps.add(e.to_degrees());
        }
        self.attitude_deg.add(d.attitude_angle_rad().to_degrees());
        self.horizontal_m.add(d.horizontal_m());
        self.vertical_m.add(d.down_m.abs());
        self.velocity_mps.add(d.v_n_mps.norm());
    }
}

/// What one step of both chains produced.
#[derive(Debug, Clone, Copy)]
pub struct Step {
    /// The solver's output for this sample.
    pub solution: RateSolution,
    /// Accelerometric navigation state.
    pub accel: NavState,
    /// Gyro-based navigation state, where the log has gyros.
    pub gyro: Option<NavState>,
}

/// Where the accelerometric ω comes from.
pub enum RateStage {
    /// A solver, sample by sample: each solution is ready at once.
    Direct {
        /// The solver.
        solver: Box<dyn RateSolver>,
        /// The last sample's solution, until the chains take it.
        ready: Option<RateSolution>,
    },
    /// The recursive estimator's fixed-lag smoother: solutions come out
    /// `lag` to `2·lag` samples after their sample went in.
    Smoothed(Box<FixedLagSmoother>),
}

impl RateStage {
    /// A solver used sample by sample.
    pub fn direct(solver: Box<dyn RateSolver>) -> Self {
        RateStage::Direct { solver, ready: None }
    }

    /// One sample in; `ages_s` are the chips' sample ages (SPEC §9) where
    /// the clock model is on.
    pub fn push(
        &mut self,
        readings: &[f64],
        ages_s: Option<&[f64]>,
        dt_s: f64,
    ) -> Result<(), abins_angular_rate::SolverError> {
        match (self, ages_s) {
            (RateStage::Direct { solver, ready }, None) => {
                *ready = Some(solver.step(readings, dt_s)?);
                Ok(())
            }
            (RateStage::Direct { solver, ready }, Some(a)) => {
                *ready = Some(solver.step_aged(readings, a, dt_s)?);
                Ok(())
            }
            (RateStage::Smoothed(s), None) => s.push(readings, dt_s),
            (RateStage::Smoothed(s), Some(a)) => s.push_aged(readings, a, dt_s),
        }
    }

    /// The oldest solution not yet taken, once it is ready.
    pub fn pop(&mut self) -> Option<RateSolution> {
        match self {
            RateStage::Direct { ready, .. } => ready.take(),
            RateStage::Smoothed(s) => s.pop(),
        }
    }

    /// End of the data: release every solution held.
    pub fn finish(&mut self) -> Result<(), abins_angular_rate::SolverError> {
        match self {
            RateStage::Direct { .. } => Ok(()),
            RateStage::Smoothed(s) => s.finish(),
        }
    }
}

/// Both chains on one stream of samples. [`Chains::push`] gives the rate
/// stage a sample; [`Chains::advance`] then runs both strapdowns over the
/// oldest sample whose solution is ready (at once for a solver, later for
/// the smoother), so samples come out in input order.
pub struct Chains {
    rate: RateStage,
    accel_ins: Strapdown,
    gyro_ins: Option<Strapdown>,
    last_stamp_ns: Option<i64>,
    nominal_dt_s: f64,
    /// Times of the samples pushed and not yet advanced, oldest first.
    pending_times_s: VecDeque<f64>,
    /// Accelerometer delay behind the gyros (calibration), s: ω̂ is moved
    /// onto the gyros' time base with the solver's ε̂.
    accel_delay_s: Option<f64>,
    /// The last step, returned by reference: a `Step` is a few hundred
    /// bytes, and copying it out through `Result` showed in profiles.
    last: Option<Step>,
}

impl Chains {
    /// Start both chains from `initial` (at the first sample's time).
    pub fn try_new(
        rate: RateStage,
        initial: NavState,
        earth: EarthModel,
        rate_algorithm: RateAlgorithm,
        with_gyro: bool,
        nominal_dt_s: f64,
    ) -> anyhow::Result<Self> {
        let input = ImuInput::Rates(rate_algorithm);
        let accel_ins = Strapdown::try_new(initial, earth, input)?;
        let gyro_ins = if with_gyro { Some(Strapdown::try_new(initial, earth, input)?) } else { None };
        Ok(Chains {
            rate,
            accel_ins,
            gyro_ins,
            last_stamp_ns: None,
            nominal_dt_s,
            pending_times_s: VecDeque::new(),
            accel_delay_s: None,
            last: None,
        })
    }

    /// Align the accelerometric rate for an accelerometer delay of `delay_s`
    /// behind the gyros (see `abins_angular_rate::delay`); only solvers that
    /// estimate ε can (the closed form cannot: it is left as it is).
    pub fn with_accel_delay(mut self, delay_s: Option<f64>) -> Self {
        self.accel_delay_s = delay_s;
        self
    }

    /// One array sample into the rate stage: `readings` in geometry order
    /// (m/s²), stamped `time_s` (the navigation's time) and `stamp_ns` (the
    /// same, exact: the rate stage's interval comes from it).
    pub fn push(&mut self, time_s: f64, stamp_ns: i64, readings: &[f64], ages_s: Option<&[f64]>) -> anyhow::Result<()> {
        let dt = self.last_stamp_ns.map_or(self.nominal_dt_s, |t| (stamp_ns - t) as f64 * 1e-9);
        self.rate.push(readings, ages_s, dt).with_context(|| format!("angular-rate solver at t = {time_s} s"))?;
        self.last_stamp_ns = Some(stamp_ns);
        self.pending_times_s.push_back(time_s);
        Ok(())
    }

    /// End of the data: the smoother releases what it holds.
    pub fn finish(&mut self) -> anyhow::Result<()> {
        self.rate.finish().context("smoothing the last samples")
    }

    /// Both strapdowns over the oldest pushed sample, if its solution is
    /// ready; `gyro_b` is that sample's gyro rate (rad/s, array axes).
    pub fn advance(&mut self, gyro_b: Option<Vector3<f64>>) -> anyhow::Result<Option<&Step>> {
        let Some(mut solution) = self.rate.pop() else {
            return Ok(None);
        };
        let time_s = self.pending_times_s.pop_front().context("the rate stage returned more solutions than samples")?;
        if let (Some(d), Some(eps)) = (self.accel_delay_s, solution.epsilon_b) {
            solution.omega_ib_b = abins_angular_rate::delay::align_rate(&solution.omega_ib_b, &eps, d);
        }
        let accel = *self
            .accel_ins
            .push_rate(&RateSample { time_s, omega_ib_b: solution.omega_ib_b, f_b: solution.f_o_b })
            .with_context(|| format!("accelerometric strapdown at t = {time_s} s"))?;
        let gyro = match (&mut self.gyro_ins, gyro_b) {
            (Some(ins), Some(w)) => Some(
                *ins.push_rate(&RateSample { time_s, omega_ib_b: w, f_b: solution.f_o_b })
                    .with_context(|| format!("gyro strapdown at t = {time_s} s"))?,
            ),
            _ => None,
        };
        Ok(Some(self.last.insert(Step { solution, accel, gyro })))
    }
}

/// The bands of true rate (deg/s) the rate statistics are split into.
pub const RATE_BANDS_DPS: [(f64, f64); 3] = [(300.0, 800.0), (800.0, 1500.0), (1500.0, 2000.0)];

/// Quantiles of a positive quantity from a log-spaced histogram (bounded
/// memory whatever the log length; resolution 1 % of the value).
#[derive(Debug, Clone)]
struct LogHistogram {
    counts: Vec<u64>,
    total: u64,
}

impl LogHistogram {
    const LO: f64 = 1e-6;
    const PER_DECADE: f64 = 230.0; // 10^(1/230) ≈ 1.01
    const DECADES: f64 = 9.0;

    fn new() -> Self {
        LogHistogram { counts: vec![0; (Self::PER_DECADE * Self::DECADES) as usize + 2], total: 0 }
    }

    fn add(&mut self, x: f64) {
        let bin = if x <= Self::LO || x.is_nan() {
            0
        } else {
            (((x / Self::LO).log10() * Self::PER_DECADE) as usize + 1).min(self.counts.len() - 1)
        };
        self.counts[bin] += 1;
        self.total += 1;
    }

    /// The `q` quantile (0..1), to the histogram's 1 % resolution (bin centre).
    fn quantile(&self, q: f64) -> Option<f64> {
        if self.total == 0 {
            return None;
        }
        let target = (q * self.total as f64).ceil().max(1.0) as u64;
        let mut seen = 0;
        for (bin, &c) in self.counts.iter().enumerate() {
            seen += c;
            if seen >= target {
                return Some(if bin == 0 {
                    Self::LO
                } else {
                    Self::LO * 10f64.powf((bin as f64 - 0.5) / Self::PER_DECADE)
                });
            }
        }
        None
    }
}

/// Relative rate error in one band of true rate.
#[derive(Debug, Clone, Serialize)]
pub struct BandSummary {
    /// Band of |ω_ref|, deg/s.
    pub band_dps: (f64, f64),
    /// Samples in the band.
    pub samples: u64,
    /// Median of |ω̂ − ω_ref| / |ω_ref|.
    pub median_rel_error: Option<f64>,
    /// 90th percentile of the same.
    pub p90_rel_error: Option<f64>,
    /// Median of √trace(CRB_ω) / |ω_ref| (SPEC §7, at the reference rate,
    /// with the solver's σ, white noise) over every [`CRB_STRIDE`]-th sample
    /// of the band; `None` where the geometry does not observe (ω, ε, s),
    /// e.g. the six radial accelerometers.
    pub median_rel_sqrt_crb: Option<f64>,
    /// The same under the clock model's noise (SPEC §9: the nuisance `v` at
    /// each sample's ages projected out), where the clock model is on.
    pub median_rel_sqrt_crb_clock: Option<f64>,
    /// Median scatter of the readings about the best rigid-body field (the
    /// 12-parameter fit of SPEC §2, `LeastSquares::residual_scale` × σ),
    /// m/s², over the same samples: the noise the data actually show.
    /// `None` without redundancy (12 or fewer independent elements).
    pub median_residual_sigma_mps2: Option<f64>,
    /// The same scatter with the clock term fitted too (15 parameters),
    /// where the clock model is on.
    pub median_residual_sigma_clock_mps2: Option<f64>,
    /// Median of √trace(CRB_ω) / |ω_ref| with σ replaced by each sample's
    /// scatter about the rigid-body field: what an efficient per-sample
    /// estimator could do on these readings.
    pub median_rel_sqrt_crb_at_residual: Option<f64>,
    /// The clock model's √CRB at the scatter left by the clock model.
    pub median_rel_sqrt_crb_clock_at_residual: Option<f64>,
}

/// The CRB (a 9 × 9 inversion) is evaluated on every this-many samples of
/// a band: its median changes slowly with ω, and replay must stay fast.
pub const CRB_STRIDE: u64 = 8;

/// Quantile histograms of one band.
#[derive(Debug, Clone)]
struct BandStats {
    errors: LogHistogram,
    crbs: LogHistogram,
    crbs_clock: LogHistogram,
    residual_sigmas: LogHistogram,
    residual_sigmas_clock: LogHistogram,
    crbs_at_residual: LogHistogram,
    crbs_clock_at_residual: LogHistogram,
}

/// Per-band relative rate error against a reference rate (issue: real-array evaluation).
pub struct RateBands {
    geometry: ArrayGeometry,
    /// RMS of the per-element σ: the scatter's unit.
    sigma_rms_mps2: f64,
    sigmas: Vec<f64>,
    /// The rigid-body fit, for the readings' scatter (where the geometry has
    /// rank 12), with the clock nuisance where the array has chips.
    rigid_fit: Option<LeastSquares>,
    bands: Vec<BandStats>,
    /// Whether the geometry observes (ω, ε, s) at all (checked once).
    crb_regular: bool,
}

impl RateBands {
    /// For `geometry`, with the per-reading σ (m/s², geometry order) the CRB assumes.
    pub fn new(geometry: &ArrayGeometry, sigmas_mps2: &[f64]) -> Self {
        let n = RATE_BANDS_DPS.len();
        // A generic rate: singular here means the geometry cannot observe ε or s.
        let generic = Vector3::new(3.0, -5.0, 7.0);
        let crb_regular = abins_angular_rate::crb::crb_single_axis(geometry, sigmas_mps2, &generic, &[]).is_ok();
        let mut fit = LeastSquares::builder(geometry).reading_sigmas(sigmas_mps2);
        if !geometry.triads().is_empty() {
            fit = fit.clock_nuisance(ClockNuisanceSpec { sigma_v_mps3: None });
        }
        let h = LogHistogram::new();
        let stats = BandStats {
            errors: h.clone(),
            crbs: h.clone(),
            crbs_clock: h.clone(),
            residual_sigmas: h.clone(),
            residual_sigmas_clock: h.clone(),
            crbs_at_residual: h.clone(),
            crbs_clock_at_residual: h,
        };
        RateBands {
            geometry: geometry.clone(),
            sigma_rms_mps2: (sigmas_mps2.iter().map(|s| s * s).sum::<f64>() / sigmas_mps2.len().max(1) as f64).sqrt(),
            sigmas: sigmas_mps2.to_vec(),
            rigid_fit: fit.build().ok(),
            bands: vec![stats; n],
            crb_regular,
        }
    }

    /// Add one sample: the estimate and the reference rate, rad/s, the
    /// readings the estimate came from (m/s², geometry order) and the
    /// chips' sample ages where the clock model is on.
    pub fn add(&mut self, estimate: &Vector3<f64>, reference: &Vector3<f64>, readings: &[f64], ages: Option<&[f64]>) {
        let w = reference.norm();
        let dps = w.to_degrees();
        let Some(band) = RATE_BANDS_DPS.iter().position(|(lo, hi)| dps >= *lo && dps < *hi) else {
            return;
        };
        let b = &mut self.bands[band];
        b.errors.add((estimate - reference).norm() / w);
        if !self.crb_regular || !(b.errors.total - 1).is_multiple_of(CRB_STRIDE) {
            return;
        }
        let rel_sqrt_trace =
            |crb: &abins_angular_rate::crb::Matrix9| (crb[(0, 0)] + crb[(1, 1)] + crb[(2, 2)]).max(0.0).sqrt() / w;
        if let Ok(crb) = abins_angular_rate::crb::crb_single_axis(&self.geometry, &self.sigmas, reference, &[]) {
            let rel = rel_sqrt_trace(&crb);
            b.crbs.add(rel);
            // The CRB scales with σ: at the readings' own scatter it is
            // `scale` times the one at the configured σ.
            if let Some(Ok(Some(scale))) = self.rigid_fit.as_ref().map(|f| f.residual_scale(readings)) {
                b.residual_sigmas.add(scale * self.sigma_rms_mps2);
                b.crbs_at_residual.add(scale * rel);
            }
        }
        if let Some(ages) = ages
            && let Ok(crb) =
                abins_angular_rate::crb::crb_single_axis_aged(&self.geometry, &self.sigmas, reference, ages, None)
        {
            let rel = rel_sqrt_trace(&crb);
            b.crbs_clock.add(rel);
            if let Some(Ok(Some(scale))) = self.rigid_fit.as_ref().map(|f| f.residual_scale_aged(readings, ages)) {
                b.residual_sigmas_clock.add(scale * self.sigma_rms_mps2);
                b.crbs_clock_at_residual.add(scale * rel);
            }
        }
    }

    /// The table.
    pub fn summary(&self) -> Vec<BandSummary> {
        RATE_BANDS_DPS
            .iter()
            .enumerate()
            .map(|(k, band)| {
                let b = &self.bands[k];
                BandSummary {
                    band_dps: *band,
                    samples: b.errors.total,
                    median_rel_error: b.errors.quantile(0.5),
                    p90_rel_error: b.errors.quantile(0.9),
                    median_rel_sqrt_crb: b.crbs.quantile(0.5),
                    median_rel_sqrt_crb_clock: b.crbs_clock.quantile(0.5),
                    median_residual_sigma_mps2: b.residual_sigmas.quantile(0.5),
                    median_residual_sigma_clock_mps2: b.residual_sigmas_clock.quantile(0.5),
                    median_rel_sqrt_crb_at_residual: b.crbs_at_residual.quantile(0.5),
                    median_rel_sqrt_crb_clock_at_residual: b.crbs_clock_at_residual.quantile(0.5),
                }
            })
            .collect()
    }
}
