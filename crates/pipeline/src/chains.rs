//! The two chains on one stream of array samples:
//!
//! * accelerometric: readings → angular-rate solver (or the recursive
//!   estimator's fixed-lag smoother) → (ω, w_O) → strapdown;
//! * gyro-based (where the log has gyros): gyro rates + the solver's w_O →
//!   the same strapdown, so the two differ only in where ω comes from;
//!
//! and the error statistics of each against the other and against truth.

use crate::PipelineError;
use abins_angular_rate::sign::{SignDecision, SignTest};
use abins_angular_rate::{
    ClockNuisanceSpec, ClosedFormSixRadial, Direct, FixedLagSmoother, GyroInformation, LeastSquares, MaximumLikelihood,
    RateSolution, RateSolver, RateStage, Recursive,
};
use abins_attitude::{RateAlgorithm, RateSample};
use abins_navigation::{EarthModel, ImuInput, NavState, StateDifference, Strapdown};
use abins_sensor_model::ArrayGeometry;
use nalgebra::Vector3;
use serde::Serialize;
use std::collections::VecDeque;

/// Which angular-rate solver the accelerometric chain uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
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
    /// The recursive estimator with the log's gyros as a further
    /// measurement of ω (`abins_angular_rate::gyro`): a saturated gyro
    /// axis drops out of its sample's update.
    Fused,
}

impl SolverChoice {
    /// Every choice, with its name on the command line and in files.
    pub const ALL: [(SolverChoice, &'static str); 5] = [
        (SolverChoice::ClosedForm, "closed-form"),
        (SolverChoice::Lsq, "lsq"),
        (SolverChoice::Recursive, "recursive"),
        (SolverChoice::Ml, "ml"),
        (SolverChoice::Fused, "fused"),
    ];

    /// The recursive estimator, with or without gyros (smoothable).
    pub fn is_recursive(self) -> bool {
        matches!(self, SolverChoice::Recursive | SolverChoice::Fused)
    }

    /// The choice's name (`closed-form`, `lsq`, `recursive`, `ml`, `fused`).
    pub fn name(self) -> &'static str {
        Self::ALL.iter().find(|(c, _)| *c == self).map_or("?", |(_, n)| n)
    }
}

impl std::str::FromStr for SolverChoice {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL.iter().find(|(_, n)| *n == s).map(|(c, _)| *c).ok_or_else(|| {
            let names: Vec<&str> = Self::ALL.iter().map(|(_, n)| *n).collect();
            format!("unknown solver {s:?}: one of {}", names.join(", "))
        })
    }
}

/// Tuning of the recursive estimator (its builder's defaults where `None`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct RecursiveTuning {
    /// Spectral density of the angular jerk driving ε, rad/s²/√s.
    pub angular_accel_noise: Option<f64>,
    /// Spectral density of white noise on ω, rad/s/√s.
    pub rate_noise: Option<f64>,
    /// Gauss–Newton iterations per sample.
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
) -> Result<Box<dyn RateSolver>, PipelineError> {
    if clock.is_some() && choice == SolverChoice::ClosedForm {
        return Err(PipelineError::Config("the chips' clock model needs an array of IMUs: not the closed form".into()));
    }
    Ok(match choice {
        SolverChoice::ClosedForm => {
            let mean = sigmas_mps2.iter().sum::<f64>() / sigmas_mps2.len().max(1) as f64;
            let mut b = ClosedFormSixRadial::builder(geometry).reading_sigma(mean);
            if let Some(w) = prior {
                b = b.with_initial_rate(w);
            }
            Box::new(b.build().map_err(|e| {
                PipelineError::solver("closed-form solver (needs the six radial accelerometers of SPEC §3)", e)
            })?)
        }
        SolverChoice::Lsq => {
            let mut b = LeastSquares::builder(geometry).reading_sigmas(sigmas_mps2);
            if let Some(w) = prior {
                b = b.with_initial_rate(w);
            }
            if let Some(c) = clock {
                b = b.clock_nuisance(c);
            }
            Box::new(b.build().map_err(|e| {
                PipelineError::solver("least-squares solver (needs 12 or more independent elements)", e)
            })?)
        }
        SolverChoice::Recursive | SolverChoice::Fused => Box::new(
            recursive_builder(geometry, sigmas_mps2, prior, tuning, clock)
                .build()
                .map_err(|e| PipelineError::solver("recursive solver", e))?,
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
            Box::new(b.build().map_err(|e| {
                PipelineError::solver("maximum-likelihood solver (needs 12 or more independent elements)", e)
            })?)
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

/// Interval assumed before the first sample of a log, s (it has no
/// predecessor; only the recursive estimator's first prediction uses it).
pub const FIRST_SAMPLE_DT_S: f64 = 1e-3;

/// The rate stage of [`Chains`]: [`build_solver`]'s solver, or with
/// `smooth_lag` (samples) the recursive estimator's fixed-lag smoother;
/// with `sign_test` (no prior: the sign from the accelerometers alone) the
/// recursive estimator or its smoother as two sign hypotheses
/// (`abins_angular_rate::sign`).
#[allow(clippy::too_many_arguments)]
pub fn build_rate_stage(
    choice: SolverChoice,
    geometry: &ArrayGeometry,
    sigmas_mps2: &[f64],
    prior: Option<Vector3<f64>>,
    tuning: &RecursiveTuning,
    smooth_lag: Option<usize>,
    clock: Option<ClockNuisanceSpec>,
    sign_test: bool,
) -> Result<Box<dyn RateStage>, PipelineError> {
    if sign_test {
        if choice != SolverChoice::Recursive {
            return Err(PipelineError::Config(format!(
                "--no-gyro tests the sign with the recursive estimator (and the closed form keeps its own cue): \
                 not with --solver {}",
                choice.name()
            )));
        }
        let filter = recursive_builder(geometry, sigmas_mps2, None, tuning, clock).build().map_err(|e| {
            PipelineError::solver(
                "recursive solver without a sign prior (--no-gyro needs 12 or more independent elements)",
                e,
            )
        })?;
        return Ok(match smooth_lag {
            None => Box::new(SignTest::new(Direct::new(Box::new(filter)))),
            Some(lag) => Box::new(SignTest::new(
                FixedLagSmoother::new(filter, lag).map_err(|e| PipelineError::solver("smoother lag", e))?,
            )),
        });
    }
    match smooth_lag {
        None => Ok(Box::new(Direct::new(build_solver(choice, geometry, sigmas_mps2, prior, tuning, clock)?))),
        Some(lag) => {
            if !choice.is_recursive() {
                return Err(PipelineError::Config(
                    "the smoother smooths the recursive estimator: use it with the recursive solver".into(),
                ));
            }
            let filter = recursive_builder(geometry, sigmas_mps2, prior, tuning, clock)
                .build()
                .map_err(|e| PipelineError::solver("recursive solver", e))?;
            Ok(Box::new(FixedLagSmoother::new(filter, lag).map_err(|e| PipelineError::solver("smoother lag", e))?))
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
    pub fn add(&mut self, rate_error_rad_s: Option<f64>, d: &StateDifference) {
        if let Some(e) = rate_error_rad_s {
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

/// Run a whole log through a rate stage: each sample is (its time, s, for
/// messages; its stamp, ns, for the interval; readings; the chips' ages),
/// and `take(index, solution)` gets every solution in sample order as it
/// is released (all of them by the end: a stage that releases fewer is an
/// error, never a tail left unwritten). The first sample's interval is
/// `first_dt_s`.
pub fn run_stage<'a>(
    stage: &mut dyn RateStage,
    samples: impl IntoIterator<Item = (f64, i64, &'a [f64], Option<&'a [f64]>)>,
    first_dt_s: f64,
    mut take: impl FnMut(usize, RateSolution),
) -> Result<(), PipelineError> {
    let mut last_ns = None;
    let (mut pushed, mut released) = (0, 0);
    for (time_s, stamp_ns, readings, ages) in samples {
        pushed += 1;
        let dt = last_ns.map_or(first_dt_s, |t| (stamp_ns - t) as f64 * 1e-9);
        last_ns = Some(stamp_ns);
        stage.push(readings, ages, dt).map_err(|source| PipelineError::Rate { time_s, source })?;
        while let Some(sol) = stage.pop() {
            take(released, sol);
            released += 1;
        }
    }
    stage.finish().map_err(|e| PipelineError::solver("smoothing the last samples", e))?;
    while let Some(sol) = stage.pop() {
        take(released, sol);
        released += 1;
    }
    if released != pushed {
        return Err(PipelineError::Data(format!("the rate stage solved {released} of {pushed} samples")));
    }
    Ok(())
}

/// Both chains on one stream of samples. [`Chains::push`] gives the rate
/// stage a sample; [`Chains::advance`] then runs both strapdowns over the
/// oldest sample whose solution is ready (at once for a solver, later for
/// the smoother), so samples come out in input order.
pub struct Chains {
    rate: Box<dyn RateStage>,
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
        rate: Box<dyn RateStage>,
        initial: NavState,
        earth: EarthModel,
        rate_algorithm: RateAlgorithm,
        with_gyro: bool,
        nominal_dt_s: f64,
    ) -> Result<Self, PipelineError> {
        let input = ImuInput::Rates(rate_algorithm);
        let start = |chain| move |source| PipelineError::Strapdown { chain, time_s: initial.time_s, source };
        let accel_ins = Strapdown::try_new(initial, earth, input).map_err(start("accelerometric"))?;
        let gyro_ins = match with_gyro {
            true => Some(Strapdown::try_new(initial, earth, input).map_err(start("gyro"))?),
            false => None,
        };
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
    pub fn push(
        &mut self,
        time_s: f64,
        stamp_ns: i64,
        readings: &[f64],
        ages_s: Option<&[f64]>,
        gyro: Option<&GyroInformation>,
    ) -> Result<(), PipelineError> {
        let dt = self.last_stamp_ns.map_or(self.nominal_dt_s, |t| (stamp_ns - t) as f64 * 1e-9);
        match gyro {
            None => self.rate.push(readings, ages_s, dt),
            Some(g) => self.rate.push_fused(readings, ages_s, g, dt),
        }
        .map_err(|source| PipelineError::Rate { time_s, source })?;
        self.last_stamp_ns = Some(stamp_ns);
        self.pending_times_s.push_back(time_s);
        Ok(())
    }

    /// The Earth's rate in body axes at the accelerometric chain's latest
    /// state, rad/s (what gyros read at rest there).
    pub fn earth_rate_b(&self) -> Vector3<f64> {
        self.accel_ins.mechanization().earth_rate_b()
    }

    /// The rate stage's sign decisions so far (`--no-gyro`).
    pub fn sign_decisions(&self) -> &[SignDecision] {
        self.rate.sign_decisions()
    }

    /// The sample (push index) at which the open sign test started.
    pub fn sign_test_open_since(&self) -> Option<u64> {
        self.rate.sign_test_open_since()
    }

    /// End of the data: the smoother releases what it holds.
    pub fn finish(&mut self) -> Result<(), PipelineError> {
        self.rate.finish().map_err(|e| PipelineError::solver("smoothing the last samples", e))
    }

    /// Both strapdowns over the oldest pushed sample, if its solution is
    /// ready; `gyro_b` is that sample's gyro rate (rad/s, array axes).
    pub fn advance(&mut self, gyro_b: Option<Vector3<f64>>) -> Result<Option<&Step>, PipelineError> {
        let Some(mut solution) = self.rate.pop() else {
            return Ok(None);
        };
        let time_s = self
            .pending_times_s
            .pop_front()
            .ok_or(PipelineError::Config("the rate stage returned more solutions than samples".into()))?;
        if let (Some(d), Some(eps)) = (self.accel_delay_s, solution.epsilon_b) {
            solution.omega_ib_b = abins_angular_rate::delay::align_rate(&solution.omega_ib_b, &eps, d);
        }
        let accel = *self
            .accel_ins
            .push_rate(&RateSample { time_s, omega_ib_b: solution.omega_ib_b, f_b: solution.f_o_b })
            .map_err(|source| PipelineError::Strapdown { chain: "accelerometric", time_s, source })?;
        let gyro = match (&mut self.gyro_ins, gyro_b) {
            (Some(ins), Some(w)) => Some(
                *ins.push_rate(&RateSample { time_s, omega_ib_b: w, f_b: solution.f_o_b })
                    .map_err(|source| PipelineError::Strapdown { chain: "gyro", time_s, source })?,
            ),
            _ => None,
        };
        Ok(Some(self.last.insert(Step { solution, accel, gyro })))
    }
}
