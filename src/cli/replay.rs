//! `abins replay`: an array log (MCAP or CSV) through the accelerometric
//! chain and, where the log has gyros, the gyro-based chain; an output MCAP
//! and a report directory.

use super::args::{EarthArgs, RateArg};
use super::init::InitArgs;
use crate::report::{Comparison, ReportWriter, Row};
use abins_navigation::NavState;
use abins_pipeline::{ChainErrors, Chains, SolverChoice, Step, build_rate_stage};
use abins_replay::names::{SCENARIO_METADATA, TIMING_METADATA};
use abins_replay::ros2::{Header, NavSatFix, QuaternionStamped, TwistStamped, Vector3Stamped};
use abins_replay::{
    ArrayLogReader, ArraySample, ChannelId, CsvArrayReader, GeometryFile, McapOut, McapSummary, ReaderOptions,
    ReplayStats, mcap_info,
};
use abins_trajectory::Trajectory;
use anyhow::{Context, bail};
use nalgebra::Vector3;
use serde::Serialize;
use std::collections::VecDeque;
use std::path::{Path, PathBuf};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The log: an MCAP (ROS 2 conventions) or a CSV (`time`, one column per
    /// accelerometer in geometry order, optional `gyro_x,gyro_y,gyro_z`).
    pub input: PathBuf,
    /// Array geometry (TOML); optional for an MCAP that embeds one.
    #[arg(long, value_name = "FILE")]
    pub geometry: Option<PathBuf>,
    /// Angular-rate solver (default: closed form for the six radial
    /// accelerometers, the recursive estimator smoothed for arrays of IMUs,
    /// least squares otherwise).
    /// One of closed-form, lsq, recursive, ml.
    #[arg(long, value_parser = super::parse_solver)]
    pub solver: Option<SolverChoice>,
    /// Reading noise σ the solver assumes, m/s² (default: the calibration
    /// file's, else 0.01).
    #[arg(long, value_name = "MPS2")]
    pub sigma: Option<f64>,
    #[command(flatten)]
    pub tuning: super::TuningArgs,
    #[command(flatten)]
    pub init: InitArgs,
    #[command(flatten)]
    pub earth: EarthArgs,
    /// Interpolation of the solved rates within an interval (both chains).
    #[arg(long, value_enum, default_value_t = RateArg::Quadratic)]
    pub rate_algorithm: RateArg,
    /// Output MCAP (estimated rate, specific force, attitude, position, the
    /// gyro-based solution and the differences).
    #[arg(short = 'o', long = "out", value_name = "OUT.mcap")]
    pub out: Option<PathBuf>,
    /// Report directory (summary.json, timeseries.csv, PNG plots).
    #[arg(long, value_name = "DIR")]
    pub report: Option<PathBuf>,
    /// Calibration file (from `abins calibrate`) applied to every reading
    /// and to the gyro truth.
    #[arg(long, value_name = "CALIB.toml")]
    pub calibration: Option<PathBuf>,
    /// Longest time gap the chains integrate across, s; a longer one is an
    /// error (a log with an hour-long hole is two recordings: split it).
    #[arg(long, value_name = "SECONDS", default_value_t = 60.0)]
    pub max_gap: f64,
    /// Smooth the recursive estimator (fixed-lag RTS): for replay, where the
    /// whole log is there, each ω also uses the samples after it. The
    /// default with the recursive estimator; needs `--solver recursive`.
    #[arg(long, conflicts_with = "no_smooth")]
    pub smooth: bool,
    /// The recursive estimator's forward filter only, as for streaming data.
    #[arg(long)]
    pub no_smooth: bool,
    /// Smoothing: how many later samples each ω uses (default: the
    /// calibration file's, else 32).
    #[arg(long, value_name = "SAMPLES", conflicts_with = "no_smooth")]
    pub smooth_lag: Option<usize>,
    /// Do not model the chips' sample clocks even where the calibration
    /// file has them (SPEC §9).
    #[arg(long)]
    pub no_clock_model: bool,
    /// How the chips' clock phases are found from the accelerometers:
    /// `batch` (a first pass over the log, phases smoothed over it) or
    /// `online` (causal, as for streaming data).
    #[arg(long, value_enum, default_value_t = ClockTracking::Batch)]
    pub clock_tracking: ClockTracking,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Where the chips' clock phases come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ClockTracking {
    /// A first pass over the log; the phases smoothed over all of it.
    Batch,
    /// Causal tracking alongside the solver.
    Online,
}

/// The estimator a run used and where its settings came from
/// (`summary.json`).
#[derive(Debug, Clone, Serialize)]
pub struct EstimatorUsed {
    solver: SolverChoice,
    reading_sigma_mps2: f64,
    /// Per element (geometry order): the common σ scaled by the calibration
    /// file's per-element noise, where it has one.
    reading_sigmas_mps2: Vec<f64>,
    /// Recursive estimator: its process noise and iterations (the
    /// builder's defaults where `None`).
    angular_accel_noise: Option<f64>,
    rate_noise: Option<f64>,
    iterations: Option<usize>,
    /// The fixed-lag smoother's lag, samples; `None`: no smoothing.
    smoother_lag_samples: Option<usize>,
    /// Whether the chips' clock term is modelled (SPEC §9).
    clock_model: bool,
    /// The calibration file held estimator settings, used where no flag
    /// overrode them.
    from_calibration: bool,
    /// The settings given as flags.
    flags: Vec<&'static str>,
    #[serde(skip)]
    tuning: abins_pipeline::RecursiveTuning,
}

impl EstimatorUsed {
    /// Flags first, then the calibration file's settings, then defaults.
    fn resolve(
        a: &Args,
        geometry: &abins_sensor_model::ArrayGeometry,
        calibration: Option<&abins_sensor_model::Calibration>,
    ) -> anyhow::Result<Self> {
        let from_file = calibration.and_then(|c| c.estimator);
        let solver = a.solver.unwrap_or_else(|| {
            if abins_angular_rate::ClosedFormSixRadial::builder(geometry).build().is_ok() {
                SolverChoice::ClosedForm
            } else if !geometry.triads().is_empty() {
                SolverChoice::Recursive
            } else {
                SolverChoice::Lsq
            }
        });
        if (a.smooth || a.smooth_lag.is_some()) && solver != SolverChoice::Recursive {
            bail!("--smooth and --smooth-lag smooth the recursive estimator: use them with --solver recursive");
        }
        let smooth = solver == SolverChoice::Recursive && !a.no_smooth;
        let recursive = solver == SolverChoice::Recursive;
        let mut tuning = a.tuning.tuning();
        if let Some(e) = &from_file {
            tuning.angular_accel_noise = tuning.angular_accel_noise.or(Some(e.angular_accel_noise));
            tuning.iterations = tuning.iterations.or(Some(e.iterations));
        }
        let mut flags = Vec::new();
        for (given, name) in [
            (a.solver.is_some(), "--solver"),
            (a.sigma.is_some(), "--sigma"),
            (a.tuning.angular_accel_noise.is_some(), "--angular-accel-noise"),
            (a.tuning.rate_noise.is_some(), "--rate-noise"),
            (a.tuning.iterations.is_some(), "--iterations"),
            (a.smooth, "--smooth"),
            (a.no_smooth, "--no-smooth"),
            (a.smooth_lag.is_some(), "--smooth-lag"),
            (a.no_clock_model, "--no-clock-model"),
        ] {
            if given {
                flags.push(name);
            }
        }
        let clock_model = !a.no_clock_model
            && solver != SolverChoice::ClosedForm
            && calibration.is_some_and(|c| c.clock.is_some())
            && from_file.is_none_or(|e| e.clock_model);
        let reading_sigma_mps2 = a.sigma.or(from_file.map(|e| e.reading_sigma_mps2)).unwrap_or(DEFAULT_SIGMA_MPS2);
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
                a.smooth_lag
                    .or(from_file.map(|e| e.smooth_lag_samples))
                    .unwrap_or(abins_pipeline::DEFAULT_SMOOTH_LAG_SAMPLES)
            }),
            clock_model,
            from_calibration: from_file.is_some(),
            flags,
            tuning,
        })
    }
}

/// σ the solvers assume without a calibration file or `--sigma`, m/s².
const DEFAULT_SIGMA_MPS2: f64 = 0.01;

/// What the clock model did (`summary.json`).
#[derive(Debug, Serialize)]
pub struct ClockSummary {
    tracking: ClockTracking,
    /// Windows whose phases were fitted and used.
    fits: usize,
    /// Global searches that (re)started the tracking.
    acquisitions: usize,
    /// Windows whose best fit explained too little to be used.
    rejected: usize,
    /// Median fraction of the residual energy about the rigid-body field
    /// that the tracked ages explain (windows used).
    median_explained: Option<f64>,
    /// Samples solved with the clock term (the others before acquisition).
    samples_with_ages: u64,
    /// For a simulated log that embeds its sample timing: RMS error of the
    /// tracked ages (wrapped into ± half a period, each sample's common part
    /// removed), s.
    age_error_rms_s: Option<f64>,
}

/// The chips' sample ages for each sample, from the accelerometers: a
/// stage before the rate stage that holds samples back until the tracker
/// has seen `lag_s` beyond them (offline), or none (online).
struct ClockStage {
    tracker: abins_sensor_model::ClockTracker,
    epoch_s: f64,
    lag_s: f64,
    /// Samples held, with their ages where known at push time (online).
    held: VecDeque<(Sample, Option<Vec<f64>>)>,
    triad_f: Vec<Vector3<f64>>,
    newest_s: f64,
    finished: bool,
}

impl ClockStage {
    fn push(&mut self, geometry: &abins_sensor_model::ArrayGeometry, s: Sample) -> anyhow::Result<()> {
        let t = s.time_s - self.epoch_s;
        let mut causal = None;
        if self.lag_s == 0.0 {
            // Online: ages for this sample from the samples before it only.
            let mut ages = vec![0.0; self.tracker.chips()];
            causal = self.tracker.ages_now(t, &mut ages).then_some(ages);
        }
        geometry.triad_vectors(&s.readings, &mut self.triad_f)?;
        self.tracker
            .push(t, &self.triad_f)
            .with_context(|| format!("tracking the chips' clocks at t = {} s", s.time_s))?;
        self.newest_s = s.time_s;
        self.held.push_back((s, causal));
        Ok(())
    }

    /// The oldest held sample and its ages, once the tracker has seen far
    /// enough beyond it (everything after [`Self::finish`]).
    fn pop(&mut self) -> Option<(Sample, Option<Vec<f64>>)> {
        let (s, _) = self.held.front()?;
        if !self.finished && s.time_s > self.newest_s - self.lag_s {
            return None;
        }
        let (s, causal) = self.held.pop_front()?;
        if self.lag_s == 0.0 {
            return Some((s, causal));
        }
        let mut ages = vec![0.0; self.tracker.chips()];
        let known = self.tracker.smoothed_ages_at(s.time_s - self.epoch_s, &mut ages);
        Some((s, known.then_some(ages)))
    }

    fn finish(&mut self) {
        self.finished = true;
    }
}

/// `summary.json`.
#[derive(Debug, Serialize)]
pub struct Summary {
    input: PathBuf,
    solver: SolverChoice,
    /// Accelerometer delay behind the gyros applied to the accelerometric
    /// rate (from the calibration file), s.
    accel_delay_s: Option<f64>,
    /// Lag of the fixed-lag smoother (`--smooth`), samples; absent: filter only.
    smoother_lag_samples: Option<usize>,
    /// The estimator and where its settings came from.
    estimator: EstimatorUsed,
    /// The chips' clock model (SPEC §9), where it was on.
    clock: Option<ClockSummary>,
    elements: usize,
    samples_read: u64,
    samples_used: u64,
    first_time_s: Option<f64>,
    last_time_s: Option<f64>,
    /// What the reader counted (MCAP: per topic, skips by reason).
    reader: Option<ReplayStats>,
    /// Samples whose gyro truth was saturated (kept out of the rate statistics).
    gyro_saturated_samples: u64,
    /// Degraded samples: a saturated accelerometer reading, or what the
    /// solver flagged (SPEC §4, §8): below the limit of effective use, sign
    /// ambiguous, a squared rate clamped at zero.
    degraded: Degraded,
    /// Relative rate error of the accelerometric solution against the gyro
    /// truth, per band of true rate (gyro-saturated samples left out).
    rate_bands: Option<Vec<abins_pipeline::BandSummary>>,
    /// Intervals longer than [`GAP_FACTOR`] times the shortest seen: the
    /// chains integrate across them by interpolation, so results after a gap
    /// are degraded (a warning is printed too).
    gaps: Gaps,
    truth: Option<String>,
    comparison: Comparison,
}

/// A calibration file applied to the readings and to the gyro truth.
struct Calibrator {
    calibration: abins_sensor_model::Calibration,
    geometry: abins_sensor_model::ArrayGeometry,
    /// Mean over the triads of their gyro bias rotated into the array frame
    /// (the gyro truth is the mean of the rotated gyros).
    gyro_bias_b: Vector3<f64>,
}

impl Calibrator {
    fn load(path: &Path, geometry: &GeometryFile) -> anyhow::Result<Self> {
        let g = geometry.geometry();
        let calibration = abins_replay::load_calibration(path, g.triads().len())?;
        let gyro_bias_b = calibration.mean_gyro_bias_b(g);
        Ok(Calibrator { calibration, geometry: g.clone(), gyro_bias_b })
    }

    fn apply(&self, s: &mut Sample) -> anyhow::Result<()> {
        self.calibration.correct_readings(&self.geometry, &mut s.readings)?;
        if let Some(w) = &mut s.gyro_b {
            *w -= self.gyro_bias_b;
        }
        Ok(())
    }
}

/// Counts of the solver's quality flags.
#[derive(Debug, Default, Serialize)]
pub struct Degraded {
    /// Samples in which some accelerometer reading was flagged saturated
    /// (clipped at its range): the solver's input, and so its ω, is wrong.
    accel_saturated: u64,
    below_effective_use: u64,
    sign_ambiguous: u64,
    negative_square_clamped: u64,
}

/// An interval this many times the shortest one counts as a gap.
const GAP_FACTOR: f64 = 5.0;

/// Time gaps in the log.
#[derive(Debug, Default, Serialize)]
pub struct Gaps {
    /// Number of gaps.
    count: u64,
    /// Longest gap, s.
    longest_s: f64,
    /// Start of the first gap, s.
    first_at_s: Option<f64>,
}

/// One array sample from either input format.
#[derive(Default)]
struct Sample {
    /// The stamp, s (absolute; for truth look-ups and messages).
    time_s: f64,
    /// The same stamp, ns, exact: output stamps, intervals and gaps.
    stamp_ns: i64,
    /// The chips' sample ages, where the clock model gave them.
    ages: Option<Vec<f64>>,
    readings: Vec<f64>,
    gyro_b: Option<Vector3<f64>>,
    gyro_saturated: bool,
    /// Some accelerometer reading is flagged saturated.
    accel_saturated: bool,
}

/// Samples between progress-bar updates: an update per sample costs more
/// than a solver step even when the bar is hidden.
const PROGRESS_EVERY: u64 = 1024;

// One per run: the size difference does not matter.
#[allow(clippy::large_enum_variant)]
enum Input {
    Mcap(ArrayLogReader),
    Csv(CsvArrayReader),
}

impl Input {
    fn next(&mut self) -> anyhow::Result<Option<Sample>> {
        let mut s = Sample::default();
        Ok(self.next_into(&mut s, &mut None)?.then_some(s))
    }

    /// The next sample into `s` (its buffer reused); `false` at the end.
    /// `buf` keeps the MCAP reader's sample between calls.
    fn next_into(&mut self, s: &mut Sample, buf: &mut Option<ArraySample>) -> anyhow::Result<bool> {
        match self {
            Input::Mcap(r) => {
                let a = buf.get_or_insert_with(ArraySample::default);
                // Hand the previous readings buffer to the reader and take
                // it back filled (at the end `a` is unchanged: `s` is too).
                std::mem::swap(&mut a.readings_mps2, &mut s.readings);
                let more = r.next_sample_into(a)?;
                std::mem::swap(&mut a.readings_mps2, &mut s.readings);
                if !more {
                    return Ok(false);
                }
                s.time_s = a.time_s;
                s.stamp_ns = a.stamp_ns;
                s.gyro_b = a.gyro_truth_b;
                s.gyro_saturated = a.gyro_saturated;
                s.accel_saturated = a.saturated.contains(&true);
                Ok(true)
            }
            Input::Csv(r) => Ok(match r.next_row()? {
                Some(row) => {
                    *s = Sample {
                        time_s: row.time_s,
                        stamp_ns: row.stamp_ns,
                        ages: None,
                        readings: row.readings_mps2,
                        gyro_b: row.gyro_b,
                        gyro_saturated: false,
                        accel_saturated: false,
                    };
                    true
                }
                None => false,
            }),
        }
    }
    fn stats(&self) -> Option<ReplayStats> {
        match self {
            Input::Mcap(r) => Some(r.stats().clone()),
            Input::Csv(_) => None,
        }
    }
}

struct Outputs {
    mcap: McapOut,
    rate: ChannelId<Vector3Stamped>,
    force: ChannelId<Vector3Stamped>,
    attitude: ChannelId<QuaternionStamped>,
    fix: ChannelId<NavSatFix>,
    velocity: ChannelId<TwistStamped>,
    gyro_attitude: ChannelId<QuaternionStamped>,
    gyro_fix: ChannelId<NavSatFix>,
    gyro_velocity: ChannelId<TwistStamped>,
    err_rate: ChannelId<Vector3Stamped>,
    err_attitude: ChannelId<Vector3Stamped>,
    err_position: ChannelId<Vector3Stamped>,
}

impl Outputs {
    fn create(path: &Path, geometry: &GeometryFile) -> anyhow::Result<Self> {
        let mut mcap = McapOut::create(path)?;
        mcap.geometry(geometry)?;
        Ok(Outputs {
            rate: mcap.channel("/abins/accel/angular_velocity")?,
            force: mcap.channel("/abins/accel/specific_force")?,
            attitude: mcap.channel("/abins/accel/attitude")?,
            fix: mcap.channel("/abins/accel/navsat")?,
            velocity: mcap.channel("/abins/accel/velocity")?,
            gyro_attitude: mcap.channel("/abins/gyro/attitude")?,
            gyro_fix: mcap.channel("/abins/gyro/navsat")?,
            gyro_velocity: mcap.channel("/abins/gyro/velocity")?,
            err_rate: mcap.channel("/abins/error/angular_velocity")?,
            err_attitude: mcap.channel("/abins/error/attitude")?,
            err_position: mcap.channel("/abins/error/position")?,
            mcap,
        })
    }

    /// Write `msg` with log time `stamp_ns` (refused before 1970).
    fn put<M: abins_replay::ros2::RosMessage>(
        mcap: &mut McapOut,
        channel: &ChannelId<M>,
        stamp_ns: i64,
        msg: &M,
    ) -> anyhow::Result<()> {
        let log_time = u64::try_from(stamp_ns)
            .map_err(|_| anyhow::anyhow!("stamp {stamp_ns} ns is before 1970: an MCAP log time cannot hold it"))?;
        Ok(mcap.write_ns(channel, log_time, msg)?)
    }

    fn nav(&mut self, gyro: bool, ns: i64, s: &NavState) -> anyhow::Result<()> {
        let (a, f, v) = if gyro {
            (&self.gyro_attitude, &self.gyro_fix, &self.gyro_velocity)
        } else {
            (&self.attitude, &self.fix, &self.velocity)
        };
        let fix = NavSatFix {
            header: header_ns(ns, "wgs84")?,
            latitude: s.lat_rad.to_degrees(),
            longitude: s.lon_rad.to_degrees(),
            altitude: s.alt_m,
            ..Default::default()
        };
        let q = QuaternionStamped { header: header_ns(ns, "ned")?, quaternion: *s.q_nb.quaternion() };
        Self::put(&mut self.mcap, a, ns, &q)?;
        Self::put(&mut self.mcap, f, ns, &fix)?;
        let twist = TwistStamped { header: header_ns(ns, "ned")?, linear: s.v_n, angular: Vector3::zeros() };
        Self::put(&mut self.mcap, v, ns, &twist)
    }
}

/// A header stamped `ns` exactly.
fn header_ns(ns: i64, frame: &str) -> anyhow::Result<Header> {
    let stamp = abins_replay::ros2::Time::from_nanos(ns)
        .ok_or_else(|| anyhow::anyhow!("stamp {ns} ns does not fit builtin_interfaces/Time (int32 seconds)"))?;
    Ok(Header { stamp, frame_id: frame.to_owned() })
}

fn vec3(ns: i64, frame: &str, v: Vector3<f64>) -> anyhow::Result<Vector3Stamped> {
    Ok(Vector3Stamped { header: header_ns(ns, frame)?, vector: v })
}

/// The `toml` entry of the metadata record `name` an MCAP embeds, if any.
fn embedded_toml<'a>(summary: &'a McapSummary, name: &str) -> anyhow::Result<Option<&'a str>> {
    let Some(meta) = summary.metadata.get(name) else {
        return Ok(None);
    };
    match meta.get("toml") {
        Some(text) => Ok(Some(text)),
        None => bail!("{}: metadata `{name}` has no `toml` entry", summary.path.display()),
    }
}

/// The scenario a simulated log embeds, for comparing against truth.
fn embedded_truth(summary: &McapSummary) -> anyhow::Result<Option<Trajectory>> {
    let Some(toml) = embedded_toml(summary, SCENARIO_METADATA)? else {
        return Ok(None);
    };
    let scenario = abins_trajectory::Scenario::from_toml_str(toml)
        .with_context(|| format!("{}: embedded scenario", summary.path.display()))?;
    Ok(Some(Trajectory::try_new(&scenario)?))
}

/// The chips' sample timing a simulated log embeds (`simulate --timing`),
/// for scoring the tracked ages against it.
fn embedded_timing(summary: &McapSummary) -> anyhow::Result<Option<crate::simulate::SampleTiming>> {
    let Some(text) = embedded_toml(summary, TIMING_METADATA)? else {
        return Ok(None);
    };
    let timing = toml::from_str(text).with_context(|| format!("{}: embedded sample timing", summary.path.display()))?;
    Ok(Some(timing))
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

/// Run the replay; returns the summary (also written to the report).
pub fn replay(a: &Args) -> anyhow::Result<Summary> {
    if !(a.max_gap > 0.0 && a.max_gap.is_finite()) {
        bail!("--max-gap must be a positive number of seconds, got {}", a.max_gap);
    }
    // Before anything is opened for writing: no output may be an input.
    let inputs: Vec<&Path> = [Some(&a.input), a.geometry.as_ref(), a.calibration.as_ref(), a.init.init.as_ref()]
        .into_iter()
        .flatten()
        .map(PathBuf::as_path)
        .collect();
    abins_replay::refuse_clobbering(&inputs, a.out.as_deref().as_slice(), a.report.as_deref().as_slice())?;
    let is_mcap = a.input.extension().is_some_and(|e| e.eq_ignore_ascii_case("mcap"));
    // The summary section, read once: embedded geometry, scenario, timing.
    let summary = if is_mcap { Some(mcap_info(&a.input)?) } else { None };
    let geometry = match (&a.geometry, &summary) {
        (Some(g), _) => GeometryFile::load(g)?,
        (None, Some(m)) => m
            .geometry
            .clone()
            .with_context(|| format!("{}: no embedded geometry; give --geometry FILE", a.input.display()))?,
        (None, None) => bail!("{}: a CSV log needs --geometry FILE", a.input.display()),
    };
    let truth = summary.as_ref().map(embedded_truth).transpose()?.flatten();
    let timing_truth = summary.as_ref().map(embedded_timing).transpose()?.flatten();
    let mut age_errors = AgeErrors::default();
    let open_input = || -> anyhow::Result<Input> {
        Ok(if is_mcap {
            Input::Mcap(ArrayLogReader::open(&a.input, &geometry, ReaderOptions::for_geometry(&geometry))?)
        } else {
            Input::Csv(CsvArrayReader::open(&a.input, geometry.geometry().len())?)
        })
    };
    let mut input = open_input()?;
    let calibration = match &a.calibration {
        Some(p) => Some(Calibrator::load(p, &geometry)?),
        None => None,
    };
    let estimator = EstimatorUsed::resolve(a, geometry.geometry(), calibration.as_ref().map(|c| &c.calibration))?;
    let solver_choice = estimator.solver;
    let correct = |s: &mut Sample| -> anyhow::Result<()> {
        if let Some(c) = &calibration {
            c.apply(s).with_context(|| format!("applying the calibration at t = {} s", s.time_s))?;
        }
        Ok(())
    };
    let Some(mut first) = input.next()? else {
        bail!("{}: no array samples", a.input.display());
    };
    correct(&mut first)?;
    let init = a.init.resolve_or(truth.as_ref().map(|t| t.state_at(first.time_s).nav_state()), first.time_s)?;
    // The sign of ω (SPEC §8) is anchored once, by the gyro at the first
    // sample where there is one, else by the truth; never again after.
    let prior = first.gyro_b.or_else(|| truth.as_ref().map(|t| t.state_at(first.time_s).omega_ib_b));
    // The solver (and the CRB) see each accelerometer where the calibration
    // puts it; the readings keep the file's geometry order.
    let solver_geometry = match &calibration {
        Some(c) => c.calibration.refined_geometry(geometry.geometry())?,
        None => geometry.geometry().clone(),
    };
    // The chips' clock model, where the calibration measured the clocks.
    let clocks = calibration.as_ref().and_then(|c| c.calibration.clock.as_ref()).filter(|_| estimator.clock_model);
    let clock_spec = clocks.map(|_| abins_angular_rate::ClockNuisanceSpec { sigma_v_mps3: None });
    let mut clock_stage = match clocks {
        None => None,
        Some(c) => {
            let positions: Vec<Vector3<f64>> = solver_geometry.triads().iter().map(|t| t.imu.position_m).collect();
            let rates: Vec<f64> = c.chips.iter().map(|k| k.rate_hz()).collect();
            let mut config = abins_sensor_model::ClockTrackerConfig::default();
            if let Some(e) = calibration.as_ref().and_then(|c| c.calibration.estimator) {
                config.noise_sigma_mps2 = e.rest_sigma_mps2;
            }
            let lag_s = match a.clock_tracking {
                ClockTracking::Online => 0.0,
                ClockTracking::Batch => config.smoothing_lag_s,
            };
            let tracker = abins_sensor_model::ClockTracker::try_new(&positions, &rates, config)
                .context("the chips' clock tracker")?;
            Some(ClockStage {
                tracker,
                epoch_s: first.time_s,
                lag_s,
                held: VecDeque::new(),
                triad_f: vec![Vector3::zeros(); positions.len()],
                newest_s: first.time_s,
                finished: false,
            })
        }
    };
    let rate_stage = build_rate_stage(
        solver_choice,
        &solver_geometry,
        &estimator.reading_sigmas_mps2,
        prior,
        &estimator.tuning,
        estimator.smoother_lag_samples,
        clock_spec,
    )?;
    // The calibration's accelerometer delay, applied where the solver gives ε.
    let accel_delay_s = calibration
        .as_ref()
        .and_then(|c| c.calibration.accel_delay_s)
        .filter(|_| solver_choice != SolverChoice::ClosedForm);
    let mut chains = Chains::try_new(
        rate_stage,
        init,
        a.earth.earth_model(),
        a.rate_algorithm.algorithm(),
        first.gyro_b.is_some(),
        abins_pipeline::FIRST_SAMPLE_DT_S,
    )?
    .with_accel_delay(accel_delay_s);

    let mut out = match &a.out {
        Some(p) => Some(Outputs::create(p, &geometry)?),
        None => None,
    };
    let mut report = match &a.report {
        Some(d) => Some(ReportWriter::create(d)?),
        None => None,
    };
    let progress = if a.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        let p = indicatif::ProgressBar::with_draw_target(None, indicatif::ProgressDrawTarget::stderr());
        p.set_style(
            indicatif::ProgressStyle::with_template("{spinner} {pos} samples, {per_sec} [{elapsed}]")
                .context("progress style")?,
        );
        p
    };

    let (mut accel_vs_gyro, mut accel_vs_truth, mut gyro_vs_truth) =
        (ChainErrors::default(), ChainErrors::default(), ChainErrors::default());
    let (mut samples_read, mut gyro_saturated_samples, mut samples_with_ages) = (0u64, 0u64, 0u64);
    let mut gaps = Gaps::default();
    let mut degraded = Degraded::default();
    let mut bands = abins_pipeline::RateBands::new(&solver_geometry, &estimator.reading_sigmas_mps2);
    let mut shortest_dt = f64::INFINITY;
    let first_time_s = first.time_s;
    let mut last_time_s = first.time_s;
    let mut last_stamp_ns = first.stamp_ns;
    // Compared in integer nanoseconds: a 60.000000000 s gap is not longer
    // than --max-gap 60.
    let max_gap_ns = (a.max_gap * 1e9).round() as i64;
    // Everything done with a sample once its solution is out of the rate
    // stage (at once for a solver, `--smooth` samples later for the smoother).
    let mut consume = |s: &Sample, step: &Step| -> anyhow::Result<()> {
        let t = s.time_s;
        let w = step.solution.omega_ib_b;
        let flags = step.solution.quality.flags;
        degraded.accel_saturated += u64::from(s.accel_saturated);
        degraded.below_effective_use += u64::from(flags.below_effective_use);
        degraded.sign_ambiguous += u64::from(flags.sign_ambiguous);
        degraded.negative_square_clamped += u64::from(flags.negative_square_clamped);
        let tr = truth.as_ref().map(|tr| tr.state_at(t));
        let truth_nav = tr.map(|x| x.nav_state());
        if s.gyro_saturated {
            gyro_saturated_samples += 1;
        }
        let gyro_rate = s.gyro_b.filter(|_| !s.gyro_saturated);
        if let Some(wg) = &gyro_rate {
            bands.add(&w, wg, &s.readings, s.ages.as_deref());
        }
        if let (Some(tracked), Some(timing)) = (&s.ages, &timing_truth) {
            let true_ages: Vec<f64> = timing.clocks.iter().map(|c| c.age_s(t)).collect();
            let periods: Vec<f64> = timing.clocks.iter().map(|c| 1.0 / c.rate_hz()).collect();
            age_errors.add(tracked, &true_ages, &periods);
        }
        if let Some(g) = &step.gyro {
            accel_vs_gyro.add(gyro_rate.map(|wg| (w - wg).norm()), &step.accel.difference(g));
        }
        if let Some(x) = &tr {
            accel_vs_truth.add(Some((w - x.omega_ib_b).norm()), &step.accel.difference(&x.nav_state()));
            if let (Some(g), Some(wg)) = (&step.gyro, s.gyro_b) {
                gyro_vs_truth.add(Some((wg - x.omega_ib_b).norm()), &g.difference(&x.nav_state()));
            }
        }
        if let Some(o) = &mut out {
            // Stamped exactly as the input sample (integer nanoseconds).
            let ns = s.stamp_ns;
            Outputs::put(&mut o.mcap, &o.rate, ns, &vec3(ns, "array", w)?)?;
            Outputs::put(&mut o.mcap, &o.force, ns, &vec3(ns, "array", step.solution.f_o_b)?)?;
            o.nav(false, ns, &step.accel)?;
            if let Some(g) = &step.gyro {
                o.nav(true, ns, g)?;
                let d = step.accel.difference(g);
                if let Some(wg) = s.gyro_b {
                    Outputs::put(&mut o.mcap, &o.err_rate, ns, &vec3(ns, "array", w - wg)?)?;
                }
                Outputs::put(&mut o.mcap, &o.err_attitude, ns, &vec3(ns, "ned", d.attitude_n_rad)?)?;
                let dp = Vector3::new(d.north_m, d.east_m, d.down_m);
                Outputs::put(&mut o.mcap, &o.err_position, ns, &vec3(ns, "ned", dp)?)?;
            }
        }
        if let Some(r) = &mut report {
            r.add(&Row {
                time_s: t,
                omega_accel: w,
                omega_gyro: gyro_rate,
                omega_truth: tr.map(|x| x.omega_ib_b),
                accel: step.accel,
                gyro: step.gyro,
                truth: truth_nav,
            })?;
        }
        Ok(())
    };
    // Samples pushed into the chains and not yet consumed, and consumed ones
    // whose buffers the reader reuses.
    let mut pending: VecDeque<Sample> = VecDeque::new();
    let mut spare: Vec<Sample> = Vec::new();
    let mut s = first;
    let mut reader_buf = None;
    loop {
        if samples_read > 0 {
            let dt_ns = s.stamp_ns - last_stamp_ns;
            let dt = dt_ns as f64 * 1e-9;
            shortest_dt = shortest_dt.min(dt);
            if dt_ns > max_gap_ns {
                bail!(
                    "{}: {dt} s gap before t = {} s is longer than --max-gap {} s: the chains cannot \
                     integrate across it; split the log there or raise --max-gap",
                    a.input.display(),
                    s.time_s,
                    a.max_gap
                );
            }
            if dt > GAP_FACTOR * shortest_dt {
                if gaps.count == 0 {
                    eprintln!(
                        "warning: {}: {dt:.6} s gap before t = {} s ({}x the sample interval); integrating across it",
                        a.input.display(),
                        s.time_s,
                        (dt / shortest_dt).round()
                    );
                    gaps.first_at_s = Some(last_time_s);
                }
                gaps.count += 1;
                gaps.longest_s = gaps.longest_s.max(dt);
            }
        }
        samples_read += 1;
        if samples_read > 1 {
            correct(&mut s)?;
        }
        last_time_s = s.time_s;
        last_stamp_ns = s.stamp_ns;
        match &mut clock_stage {
            None => {
                chains.push(s.time_s, s.stamp_ns, &s.readings, None)?;
                pending.push_back(s);
                consume_ready(&mut chains, &mut pending, &mut spare, &mut consume)?;
            }
            Some(c) => {
                c.push(&solver_geometry, s)?;
                samples_with_ages += feed_released(c, &mut chains, &mut pending, &mut spare, &mut consume)?;
            }
        }
        if samples_read % PROGRESS_EVERY == 0 {
            progress.set_position(samples_read);
        }
        s = spare.pop().unwrap_or_default();
        if !input.next_into(&mut s, &mut reader_buf)? {
            break;
        }
    }
    if let Some(c) = &mut clock_stage {
        c.finish();
        samples_with_ages += feed_released(c, &mut chains, &mut pending, &mut spare, &mut consume)?;
    }
    chains.finish()?;
    consume_ready(&mut chains, &mut pending, &mut spare, &mut consume)?;
    if !pending.is_empty() {
        bail!("{} samples were never solved (internal error)", pending.len());
    }
    progress.set_position(samples_read);
    progress.finish_and_clear();
    if samples_read < 2 {
        let why = input.stats().map(|st| format!(" (skipped: {:?})", st.skipped)).unwrap_or_default();
        bail!("{}: only {samples_read} usable array sample: nothing to integrate{why}", a.input.display());
    }
    if let Some(st) = input.stats() {
        let skipped: u64 = st.skipped.values().sum();
        if skipped as f64 > 1e-3 * st.messages_read.max(1) as f64 {
            eprintln!(
                "warning: {}: {skipped} of {} messages or samples skipped ({:.2} %): {:?}",
                a.input.display(),
                st.messages_read,
                100.0 * skipped as f64 / st.messages_read.max(1) as f64,
                st.skipped
            );
        }
    }
    let has_gyro = accel_vs_gyro.attitude_deg.count > 0;
    let summary = Summary {
        input: a.input.clone(),
        solver: solver_choice,
        accel_delay_s,
        smoother_lag_samples: estimator.smoother_lag_samples,
        estimator: estimator.clone(),
        clock: clock_stage.as_ref().map(|c| {
            let st = c.tracker.stats();
            ClockSummary {
                tracking: a.clock_tracking,
                fits: st.fits,
                acquisitions: st.acquisitions,
                rejected: st.rejected,
                median_explained: st.median_explained,
                samples_with_ages,
                age_error_rms_s: age_errors.rms(),
            }
        }),
        elements: geometry.geometry().len(),
        samples_read,
        samples_used: samples_read,
        first_time_s: Some(first_time_s),
        last_time_s: Some(last_time_s),
        reader: input.stats(),
        gyro_saturated_samples,
        degraded,
        rate_bands: has_gyro.then(|| bands.summary()),
        gaps,
        truth: truth.as_ref().map(|t| t.scenario().name().to_owned()),
        comparison: Comparison {
            accel_vs_gyro: has_gyro.then_some(accel_vs_gyro),
            accel_vs_truth: truth.is_some().then_some(accel_vs_truth),
            gyro_vs_truth: (truth.is_some() && has_gyro).then_some(gyro_vs_truth),
        },
    };
    // Every output complete: they appear together, or (on an error before
    // this) none of them does.
    let mut staged = Vec::new();
    if let Some(o) = out {
        staged.push(o.mcap.stage()?);
    }
    if let Some(r) = report {
        staged.push(r.finish(&summary)?);
    }
    abins_replay::commit_all(staged)?;
    Ok(summary)
}

/// Push every sample the clock stage releases (with its ages) into the
/// chains, consuming after each push (a direct solver holds one solution);
/// returns how many had ages.
fn feed_released(
    clocks: &mut ClockStage,
    chains: &mut Chains,
    pending: &mut VecDeque<Sample>,
    spare: &mut Vec<Sample>,
    consume: &mut impl FnMut(&Sample, &Step) -> anyhow::Result<()>,
) -> anyhow::Result<u64> {
    let mut with_ages = 0;
    while let Some((mut s, ages)) = clocks.pop() {
        with_ages += u64::from(ages.is_some());
        chains.push(s.time_s, s.stamp_ns, &s.readings, ages.as_deref())?;
        s.ages = ages;
        pending.push_back(s);
        consume_ready(chains, pending, spare, consume)?;
    }
    Ok(with_ages)
}

/// Consume, in order, every pending sample whose solution is ready.
fn consume_ready(
    chains: &mut Chains,
    pending: &mut VecDeque<Sample>,
    spare: &mut Vec<Sample>,
    consume: &mut impl FnMut(&Sample, &Step) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    while let Some(gyro_b) = pending.front().map(|s| s.gyro_b) {
        let Some(step) = chains.advance(gyro_b)? else {
            break;
        };
        let Some(done) = pending.pop_front() else {
            break;
        };
        consume(&done, step)?;
        spare.push(done);
    }
    Ok(())
}

pub fn run(a: Args) -> anyhow::Result<()> {
    // Errors name their file; say which replay only where they do not.
    let input = a.input.display().to_string();
    let s = replay(&a)
        .map_err(|e| if format!("{e:#}").contains(&input) { e } else { e.context(format!("replaying {input}")) })?;
    print_summary(&s);
    if let Some(o) = &a.out {
        eprintln!("wrote {}", o.display());
    }
    if let Some(r) = &a.report {
        eprintln!("report in {}", r.display());
    }
    Ok(())
}

/// The comparison table on standard output.
/// The accelerometric rate against the gyros, per band of gyro rate.
fn print_bands(bands: &[abins_pipeline::BandSummary]) {
    let pct = |x: Option<f64>| x.map_or("-".to_owned(), |v| format!("{:.1} %", 100.0 * v));
    let mps2 = |x: Option<f64>| x.map_or("-".to_owned(), |v| format!("{v:.3}"));
    let clock = bands.iter().any(|b| b.median_rel_sqrt_crb_clock.is_some());
    println!(
        "|w_accel - w_gyro| / |w_gyro| by band; sqrt(CRB)/|w| at the configured sigma and at the readings' own \
         scatter about the best rigid-body field{}:",
        if clock { " (white noise | with the chips' clock term, SPEC §9)" } else { "" }
    );
    println!(
        "{:>14} {:>8} {:>9} {:>9} {:>16} {:>16} {:>20}",
        "band deg/s", "samples", "median", "p90", "sqrt(CRB)", "scatter m/s2", "sqrt(CRB) there"
    );
    let pair = |a: String, b: String| if clock { format!("{a} | {b}") } else { a };
    for b in bands {
        println!(
            "{:>14} {:>8} {:>9} {:>9} {:>16} {:>16} {:>20}",
            format!("{:.0}-{:.0}", b.band_dps.0, b.band_dps.1),
            b.samples,
            pct(b.median_rel_error),
            pct(b.p90_rel_error),
            pair(pct(b.median_rel_sqrt_crb), pct(b.median_rel_sqrt_crb_clock)),
            pair(mps2(b.median_residual_sigma_mps2), mps2(b.median_residual_sigma_clock_mps2)),
            pair(pct(b.median_rel_sqrt_crb_at_residual), pct(b.median_rel_sqrt_crb_clock_at_residual))
        );
    }
}

pub fn print_summary(s: &Summary) {
    println!(
        "{} samples from {} ({} accelerometers, solver {:?}{})",
        s.samples_read,
        s.input.display(),
        s.elements,
        s.solver,
        s.smoother_lag_samples.map_or(String::new(), |n| format!(", smoothed over {n} later samples"))
    );
    if s.degraded.accel_saturated > 0 {
        println!(
            "{} of {} samples have a saturated accelerometer reading: their rates are wrong",
            s.degraded.accel_saturated, s.samples_read
        );
    }
    if s.degraded.below_effective_use > 0 {
        println!(
            "{} of {} samples below the limit of effective use (SPEC §4): their rates are not resolved",
            s.degraded.below_effective_use, s.samples_read
        );
    }
    if let Some(bands) = &s.rate_bands {
        print_bands(bands);
    }
    println!(
        "{:<30} {:>16} {:>16} {:>14} {:>14} {:>14}",
        "comparison", "rate RMSE deg/s", "rate max deg/s", "att. max deg", "horiz. max m", "vert. max m"
    );
    for (label, e) in [
        ("accelerometric vs gyro-based", &s.comparison.accel_vs_gyro),
        ("accelerometric vs truth", &s.comparison.accel_vs_truth),
        ("gyro-based vs truth", &s.comparison.gyro_vs_truth),
    ] {
        if let Some(e) = e {
            println!(
                "{:<30} {:>16.4} {:>16.4} {:>14.4} {:>14.3} {:>14.3}",
                label, e.rate_dps.rmse, e.rate_dps.max, e.attitude_deg.max, e.horizontal_m.max, e.vertical_m.max
            );
        }
    }
}
