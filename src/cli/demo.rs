//! `abins demo`: a self-contained run on simulated data (no input needed).
//!
//! Today: exact truth trajectories seen through ideal gyro/accelerometer
//! triads, integrated by the strapdown chain from increments and from rates,
//! with the largest errors against the truth in a table.

use abins_attitude::{IncrementAlgorithm, IncrementSample, RateAlgorithm, RateSample};
use abins_navigation::{EarthModel, ImuInput, StateDifference, Strapdown};
use abins_trajectory::{Scenario, Trajectory};
use anyhow::Context;
use std::path::{Path, PathBuf};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Where the simulated logs, replay outputs and reports go.
    #[arg(long, default_value = "abins-demo", value_name = "DIR")]
    out_dir: PathBuf,
}

/// Largest absolute errors over a run.
#[derive(Debug, Default, Clone, Copy)]
struct Worst {
    horizontal_m: f64,
    vertical_m: f64,
    velocity_mps: f64,
    attitude_rad: f64,
}

impl Worst {
    fn add(&mut self, d: &StateDifference) {
        self.horizontal_m = self.horizontal_m.max(d.horizontal_m());
        self.vertical_m = self.vertical_m.max(d.down_m.abs());
        self.velocity_mps = self.velocity_mps.max(d.v_n_mps.norm());
        self.attitude_rad = self.attitude_rad.max(d.attitude_angle_rad());
    }
}

fn run(traj: &Trajectory, rate_hz: f64, input: ImuInput) -> anyhow::Result<Worst> {
    let earth = EarthModel::Wgs84 { gravity: traj.gravity_model() };
    let mut ins = Strapdown::try_new(traj.state_at(0.0).nav_state(), earth, input)?;
    let n = (traj.duration_s() * rate_hz).floor() as usize;
    let mut worst = Worst::default();
    for k in 0..=n {
        let t = k as f64 / rate_hz;
        let truth = traj.state_at(t);
        let est = match input {
            ImuInput::Increments(_) => {
                let (dtheta_b, dv_b) = if k == 0 {
                    Default::default()
                } else {
                    let inc = traj.increment((k - 1) as f64 / rate_hz, t);
                    (inc.dtheta_b, inc.dv_b)
                };
                ins.push_increment(&IncrementSample { time_s: t, dtheta_b, dv_b })?
            }
            ImuInput::Rates(_) => {
                ins.push_rate(&RateSample { time_s: t, omega_ib_b: truth.omega_ib_b, f_b: truth.f_b })?
            }
        };
        worst.add(&est.difference(&truth.nav_state()));
    }
    Ok(worst)
}

/// The paper's block on a spinning projectile: simulate to MCAP, replay
/// through both chains, report.
fn accelerometric(out_dir: &Path) -> anyhow::Result<()> {
    use super::args::RateArg;
    use super::replay::{self, print_summary};
    use super::simulate::{SimulationSpec, simulate_to};
    use abins_replay::GeometryFile;
    use abins_sensor_model::{ArrayGeometry, ErrorSpec, GyroErrorSpec};

    std::fs::create_dir_all(out_dir).with_context(|| format!("{}: cannot create", out_dir.display()))?;
    let scenario = Scenario::named("spinning-projectile").context("built-in scenario")?;
    let geometry = GeometryFile::from_geometry(
        &ArrayGeometry::six_radial(0.1)?,
        Some("/accel_array"),
        &[],
        Some("/abins/truth/imu"),
    )?;
    println!("The paper's six radial accelerometers (rho = 0.1 m) on a projectile spinning at 5 rev/s, 1 kHz, 20 s:");
    for (grade, accel, gyro) in [
        ("mems", ErrorSpec::realistic(), GyroErrorSpec::realistic()),
        ("navigation", ErrorSpec::navigation_grade(), GyroErrorSpec::navigation_grade()),
    ] {
        let log = out_dir.join(format!("spinning_projectile_{grade}.mcap"));
        let spec = SimulationSpec {
            scenario: &scenario,
            geometry: &geometry,
            accel: &accel,
            gyro: &gyro,
            rate_hz: 1000.0,
            seed: 1,
            truth: true,
            timing: None,
        };
        simulate_to(&spec, &log)?;
        let sigma = abins_sensor_model::white_noise_sigma(accel.noise_density_mps2_per_sqrt_hz, 1000.0)?.max(1e-4);
        let args = replay::Args {
            input: log.clone(),
            geometry: None,
            solver: None,
            sigma: Some(sigma),
            tuning: Default::default(),
            init: Default::default(),
            earth: Default::default(),
            rate_algorithm: RateArg::Quadratic,
            out: Some(out_dir.join(format!("replay_{grade}.mcap"))),
            report: Some(out_dir.join(format!("report_{grade}"))),
            calibration: None,
            max_gap: 60.0,
            smooth: false,
            no_smooth: false,
            smooth_lag: None,
            no_clock_model: false,
            clock_tracking: replay::ClockTracking::Batch,
            quiet: true,
        };
        let summary = replay::replay(&args)?;
        println!("\n{grade}-grade accelerometers and gyros:");
        print_summary(&summary);
        println!(
            "  log {}, output {}, report {}",
            log.display(),
            args.out.as_ref().map_or(String::new(), |p| p.display().to_string()),
            args.report.as_ref().map_or(String::new(), |p| p.display().to_string())
        );
    }
    println!();
    Ok(())
}

pub fn run_demo(a: Args) -> anyhow::Result<()> {
    accelerometric(&a.out_dir)?;
    println!("The gyro-based chain alone on exact truth (ideal IMU) -> error against truth:\n");
    println!(
        "{:<22} {:>7} {:>6} {:<24} {:>13} {:>13} {:>13} {:>13}",
        "scenario", "rate Hz", "time s", "input", "horiz. m", "vert. m", "vel. m/s", "att. deg"
    );
    for (name, rate_hz) in
        [("turning-vehicle", 100.0), ("sine-velocity", 100.0), ("coning", 200.0), ("spinning-projectile", 1000.0)]
    {
        let scenario = Scenario::named(name).with_context(|| format!("built-in scenario {name}"))?;
        let traj = Trajectory::try_new(&scenario)?;
        for (label, input) in [
            ("increments, 3-sample", ImuInput::Increments(IncrementAlgorithm::ThreeSample)),
            ("rates, quadratic", ImuInput::Rates(RateAlgorithm::Quadratic)),
        ] {
            let w = run(&traj, rate_hz, input).with_context(|| format!("{name}: {label}"))?;
            println!(
                "{:<22} {:>7} {:>6} {:<24} {:>13.3e} {:>13.3e} {:>13.3e} {:>13.3e}",
                name,
                rate_hz,
                traj.duration_s(),
                label,
                w.horizontal_m,
                w.vertical_m,
                w.velocity_mps,
                w.attitude_rad.to_degrees()
            );
        }
    }
    Ok(())
}
