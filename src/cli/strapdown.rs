//! `abins strapdown`: the gyro-based chain on a user's IMU log (CSV, or a
//! ROS 2 MCAP with a sensor_msgs/Imu topic).

use super::args::{EarthArgs, FrameArg, RateArg};
use super::init::InitArgs;
use abins_attitude::IncrementAlgorithm;
use abins_navigation::ImuInput;
use abins_pipeline::strapdown::{StrapdownRun, mean_specific_force, strapdown_log};
use clap::ValueEnum;
use std::path::{Path, PathBuf};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// IMU log: a CSV (`time` and gyro_*/accel_* rates or theta_*/dv_*
    /// increments, body axes, SI) or an MCAP with a sensor_msgs/Imu topic.
    #[arg(value_name = "IMU.csv|IMU.mcap")]
    input: PathBuf,
    /// The MCAP's IMU topic (default: its only sensor_msgs/Imu topic).
    #[arg(long, value_name = "TOPIC")]
    topic: Option<String>,
    /// Navigation output: CSV (time,lat,lon,alt,VN,VE,VD,roll,pitch,heading;
    /// degrees) or, by extension, MCAP (the gyro-chain topics of a replay
    /// output, with odometry and /tf).
    #[arg(short = 'o', long = "out", value_name = "NAV.csv|NAV.mcap")]
    out: PathBuf,
    /// Frames of the MCAP output's odometry and /tf.
    #[arg(long, value_enum, default_value_t = FrameArg::Enu)]
    frame_convention: FrameArg,
    /// MCAP output: at most this many samples per second on /tf, the
    /// odometry and the NavSatFix position (the attitude, velocity and rate
    /// topics have every sample); 0: every sample.
    #[arg(long, value_name = "HZ", default_value_t = abins_pipeline::DEFAULT_DISPLAY_RATE_HZ)]
    display_rate: f64,
    #[command(flatten)]
    init: InitArgs,
    #[command(flatten)]
    chain: ChainArgs,
    /// Level roll and pitch from the mean specific force of the first SECONDS
    /// of the log (the IMU must be at rest then); flags --roll/--pitch win.
    #[arg(long, value_name = "SECONDS")]
    level: Option<f64>,
}

/// Earth model and algorithm choices of `abins strapdown`.
#[derive(Debug, Clone, clap::Args)]
pub struct ChainArgs {
    #[command(flatten)]
    pub earth: EarthArgs,
    /// Coning/sculling algorithm for increment logs.
    #[arg(long, value_enum, default_value_t = IncrementArg::ThreeSample)]
    pub increment_algorithm: IncrementArg,
    /// Interpolation of rate logs within an interval.
    #[arg(long, value_enum, default_value_t = RateArg::Quadratic)]
    pub rate_algorithm: RateArg,
}

// The CLI spells the algorithms as the literature does.
#[allow(clippy::enum_variant_names)]
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum IncrementArg {
    OneSample,
    TwoSample,
    ThreeSample,
}

impl ChainArgs {
    pub fn input(&self, form: abins_replay::ImuForm) -> ImuInput {
        match form {
            abins_replay::ImuForm::Rates => ImuInput::Rates(self.rate_algorithm.algorithm()),
            abins_replay::ImuForm::Increments => ImuInput::Increments(match self.increment_algorithm {
                IncrementArg::OneSample => IncrementAlgorithm::OneSample,
                IncrementArg::TwoSample => IncrementAlgorithm::TwoSample,
                IncrementArg::ThreeSample => IncrementAlgorithm::ThreeSample,
            }),
        }
    }
}

pub fn run(a: Args, quiet: bool) -> anyhow::Result<()> {
    let inputs: Vec<&Path> =
        [Some(&a.input), a.init.init.as_ref()].into_iter().flatten().map(PathBuf::as_path).collect();
    abins_replay::refuse_clobbering(&inputs, &[&a.out], &[])?;
    let mut initial = a.init.resolve()?;
    super::init::level(&mut initial, a.level, &a.input, quiet, |s| {
        mean_specific_force(&a.input, a.topic.as_deref(), s)
    })?;
    let run = StrapdownRun {
        input: a.input.clone(),
        topic: a.topic.clone(),
        out: a.out.clone(),
        earth: a.chain.earth.earth_model(),
        rates: a.chain.input(abins_replay::ImuForm::Rates),
        increments: a.chain.input(abins_replay::ImuForm::Increments),
        initial: initial.state(0.0),
        output: abins_pipeline::OutputOptions {
            frame_convention: a.frame_convention.convention(),
            output_rate_hz: None,
            display_rate_hz: (a.display_rate != 0.0).then_some(a.display_rate),
        },
    };
    let rows = strapdown_log(&run, |_| {})?;
    if !quiet {
        eprintln!("wrote {} ({rows} states)", a.out.display());
    }
    Ok(())
}
