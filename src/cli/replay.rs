//! `abins replay`: an array log (MCAP or CSV) through the accelerometric
//! chain and, where the log has gyros, the gyro-based chain; an output MCAP
//! and a report directory.

use super::args::{EarthArgs, FrameArg, RateArg};
use super::init::InitArgs;
use super::print::print_summary;
use abins_pipeline::{ClockTracking, ReplayConfig, ReplayFiles, SolverChoice, Summary};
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
    /// One of closed-form, lsq, recursive, ml, fused (the recursive
    /// estimator with the log's gyros as a further measurement; a
    /// saturated gyro axis drops out of its sample).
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
    #[arg(long, value_name = "SECONDS", default_value_t = abins_pipeline::DEFAULT_MAX_GAP_S)]
    pub max_gap: f64,
    /// Fused solver: white noise σ of a gyro axis reading, deg/s (default 0.1).
    #[arg(long, value_name = "DEG_S")]
    pub gyro_sigma: Option<f64>,
    /// Fused solver: scale-factor σ of a gyro reading, fraction of it (default 0.005).
    #[arg(long, value_name = "FRACTION")]
    pub gyro_scale_sigma: Option<f64>,
    /// Fused solver: random walk of the gyros' bias, deg/s/√s, which the
    /// accelerometers observe at rest (default 0.0029, i.e. 5e-5 rad/s/√s;
    /// 0: no bias observer).
    #[arg(long, value_name = "DEG_S_SQRT_S")]
    pub gyro_bias_walk: Option<f64>,
    /// The gyros' range instead of the log's, deg/s; every gyro reading is
    /// clipped at it (emulates a smaller gyro on a recording).
    #[arg(long, value_name = "DEG_S")]
    pub gyro_range: Option<f64>,
    /// No gyro enters the estimate: the sign of ω from the accelerometers
    /// alone (two sign hypotheses in the recursive estimator and its
    /// smoother; the closed form keeps its own cue). Gyros and truth in the
    /// log still score the result; summary.json lists the decisions.
    #[arg(long)]
    pub no_gyro: bool,
    /// Level roll and pitch from the mean specific force of the first
    /// SECONDS of the log (the array must be at rest then; arrays of IMUs);
    /// flags --roll/--pitch win. Needed for the tilt scores at the static
    /// poses to mean what they say when the start attitude is not known.
    #[arg(long, value_name = "SECONDS")]
    pub level: Option<f64>,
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
    #[arg(long, value_enum, default_value_t = ClockTrackingArg::Batch)]
    pub clock_tracking: ClockTrackingArg,
    /// Frames of the output's odometry and /tf: REP 103/105 east-north-up
    /// (`odom`, `base_link`) or north-east-down (`odom_ned`, `base_link_frd`).
    #[arg(long, value_enum, default_value_t = FrameArg::Enu)]
    pub frame_convention: FrameArg,
    /// Write at most this many samples per second of log time to -o and the
    /// report's timeseries.csv (the statistics use every sample).
    #[arg(long, value_name = "HZ")]
    pub output_rate: Option<f64>,
    /// At most this many samples per second on /tf, the odometry and the
    /// NavSatFix position (a 3D view and a map; the attitude, velocity,
    /// rate, specific force and error topics keep every sample); 0: every
    /// sample written.
    #[arg(long, value_name = "HZ", default_value_t = abins_pipeline::DEFAULT_DISPLAY_RATE_HZ)]
    pub display_rate: f64,
}

/// Where the chips' clock phases come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ClockTrackingArg {
    /// A first pass over the log; the phases smoothed over all of it.
    Batch,
    /// Causal tracking alongside the solver.
    Online,
}

impl Args {
    /// The flags as the library's configuration.
    pub fn config(&self) -> ReplayConfig {
        ReplayConfig {
            solver: self.solver,
            reading_sigma_mps2: self.sigma,
            tuning: self.tuning.tuning(),
            smooth: match (self.smooth, self.no_smooth) {
                (true, _) => Some(true),
                (_, true) => Some(false),
                _ => None,
            },
            smooth_lag_samples: self.smooth_lag,
            clock_model: !self.no_clock_model,
            clock_tracking: match self.clock_tracking {
                ClockTrackingArg::Batch => ClockTracking::Batch,
                ClockTrackingArg::Online => ClockTracking::Online,
            },
            rate_algorithm: self.rate_algorithm.algorithm(),
            earth: self.earth.earth_model(),
            max_gap_s: self.max_gap,
            gyro_sigma_rad_s: self.gyro_sigma.map(f64::to_radians),
            gyro_scale_sigma: self.gyro_scale_sigma,
            gyro_bias_walk_rad_s_sqrt_s: self.gyro_bias_walk.map(f64::to_radians),
            gyro_range_rad_s: self.gyro_range.map(f64::to_radians),
            no_gyro: self.no_gyro,
        }
    }

    /// The files the replay reads and writes.
    pub fn files(&self) -> ReplayFiles {
        ReplayFiles {
            input: self.input.clone(),
            geometry: self.geometry.clone(),
            calibration: self.calibration.clone(),
            out: self.out.clone(),
            report: self.report.clone(),
            output: abins_pipeline::OutputOptions {
                frame_convention: self.frame_convention.convention(),
                output_rate_hz: self.output_rate,
                display_rate_hz: (self.display_rate != 0.0).then_some(self.display_rate),
            },
        }
    }
}

/// Run the replay the flags describe; returns the summary (also in the report).
pub fn replay(a: &Args, quiet: bool) -> anyhow::Result<Summary> {
    let files = a.files();
    let log = files.open_log()?;
    let mut config = a.config();
    // The initial state: the flags (or --init FILE) where any is given or
    // the log embeds no truth, else the truth at the first sample. Without
    // a position (or with --earth flat and none), a flat-Earth lab frame at
    // the start: the rate and the attitude do not depend on it.
    let use_truth = log.truth.is_some() && a.init.init.is_none();
    let start = abins_pipeline::replay_start(&a.init.values()?, a.level, &files, use_truth)?;
    for note in start.notes(a.level).iter().filter(|_| !quiet) {
        eprintln!("{note}");
    }
    config.earth = start.earth(config.earth, a.earth.gravity_mps2);
    let initial = start.initial;
    let extra: Vec<&Path> = a.init.init.as_deref().into_iter().collect();
    let progress = progress_bar(quiet, log.expected_samples)?;
    let summary = abins_pipeline::replay_log(&config, &files, log, initial, &extra, |n| progress.set_position(n));
    progress.finish_and_clear();
    Ok(summary?)
}

/// A progress bar on stderr with the total and an ETA where the log says
/// how many samples it holds, else a spinner (hidden with `quiet`).
fn progress_bar(quiet: bool, total: Option<u64>) -> anyhow::Result<indicatif::ProgressBar> {
    if quiet {
        return Ok(indicatif::ProgressBar::hidden());
    }
    let target = indicatif::ProgressDrawTarget::stderr();
    Ok(match total {
        Some(n) => {
            let p = indicatif::ProgressBar::with_draw_target(Some(n), target);
            p.set_style(indicatif::ProgressStyle::with_template(
                "{bar:30} {pos}/{len} samples, {per_sec}, ETA {eta} [{elapsed}]",
            )?);
            p
        }
        None => {
            let p = indicatif::ProgressBar::with_draw_target(None, target);
            p.set_style(indicatif::ProgressStyle::with_template("{spinner} {pos} samples, {per_sec} [{elapsed}]")?);
            p
        }
    })
}

pub fn run(a: Args, quiet: bool) -> anyhow::Result<()> {
    // Errors name their file; say which replay only where they do not.
    let input = a.input.display().to_string();
    let s = replay(&a, quiet)
        .map_err(|e| if format!("{e:#}").contains(&input) { e } else { e.context(format!("replaying {input}")) })?;
    for w in &s.warnings {
        eprintln!("warning: {w}");
    }
    print_summary(&s);
    if let Some(o) = a.out.as_ref().filter(|_| !quiet) {
        eprintln!("wrote {}", o.display());
    }
    if let Some(r) = a.report.as_ref().filter(|_| !quiet) {
        eprintln!("report in {}", r.display());
    }
    Ok(())
}
