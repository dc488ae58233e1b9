//! `abins demo`: a self-contained run on simulated data (no input needed).
//!
//! Today: exact truth trajectories seen through ideal gyro/accelerometer
//! triads, integrated by the strapdown chain from increments and from rates,
//! with the largest errors against the truth in a table.

use abins_attitude::{IncrementAlgorithm, IncrementSample, RateAlgorithm, RateSample};
use abins_navigation::{EarthModel, ImuInput, StateDifference, Strapdown};
use abins_trajectory::{Scenario, Trajectory};
use anyhow::Context;

#[derive(Debug, clap::Args)]
pub struct Args {}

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

/// The paper's block on a spinning projectile, through both chains.
fn accelerometric(rate_hz: f64, seed: u64) -> anyhow::Result<()> {
    use abins_sensor_model::{ErrorSpec, GyroErrorSpec};
    let duration =
        Trajectory::try_new(&Scenario::named("spinning-projectile").context("built-in scenario")?)?.duration_s();
    println!(
        "The paper's six radial accelerometers (rho = 0.1 m) on a projectile spinning at 5 rev/s, {rate_hz} Hz, {duration} s:\n"
    );
    println!(
        "{:<18} {:<30} {:>16} {:>13} {:>13} {:>13} {:>13}",
        "sensors", "chain", "rate RMSE deg/s", "att. max deg", "horiz. max m", "vert. max m", "vel. max m/s"
    );
    for (grade, accel, gyro) in [
        ("MEMS", ErrorSpec::realistic(), GyroErrorSpec::realistic()),
        ("navigation-grade", ErrorSpec::navigation_grade(), GyroErrorSpec::navigation_grade()),
    ] {
        accelerometric_grade(grade, &accel, &gyro, rate_hz, seed)?;
    }
    println!();
    Ok(())
}

fn accelerometric_grade(
    grade: &str,
    accel_errors: &abins_sensor_model::ErrorSpec,
    gyro_errors: &abins_sensor_model::GyroErrorSpec,
    rate_hz: f64,
    seed: u64,
) -> anyhow::Result<()> {
    use crate::pipeline::{ChainErrors, Chains, SolverChoice, build_solver};
    use crate::simulate::Simulation;
    use abins_sensor_model::ArrayGeometry;

    let traj = Trajectory::try_new(&Scenario::named("spinning-projectile").context("built-in scenario")?)?;
    let geometry = ArrayGeometry::six_radial(0.1)?;
    let sim = Simulation::try_new(traj, geometry.clone(), accel_errors, gyro_errors, rate_hz, seed)?;
    let truth0 = sim.trajectory().state_at(0.0);
    let sigma = abins_sensor_model::white_noise_sigma(accel_errors.noise_density_mps2_per_sqrt_hz, rate_hz)?;
    let solver = build_solver(SolverChoice::ClosedForm, &geometry, sigma, Some(truth0.omega_ib_b))?;
    let earth = EarthModel::Wgs84 { gravity: sim.trajectory().gravity_model() };
    let mut chains = Chains::try_new(solver, truth0.nav_state(), earth, true, 1.0 / rate_hz)?;
    let (mut accel_vs_truth, mut gyro_vs_truth, mut accel_vs_gyro) =
        (ChainErrors::default(), ChainErrors::default(), ChainErrors::default());
    for s in sim {
        let s = s?;
        let step = chains.step(s.time_s, &s.readings.values_mps2, Some(s.gyro.omega_ib_b))?;
        let truth = s.truth.nav_state();
        let w_hat = step.solution.omega_ib_b;
        accel_vs_truth.add(Some((w_hat - s.truth.omega_ib_b).norm()), &step.accel.difference(&truth));
        if let Some(g) = &step.gyro {
            gyro_vs_truth.add(Some((s.gyro.omega_ib_b - s.truth.omega_ib_b).norm()), &g.difference(&truth));
            accel_vs_gyro.add(Some((w_hat - s.gyro.omega_ib_b).norm()), &step.accel.difference(g));
        }
    }
    for (label, e) in [
        ("accelerometric vs truth", &accel_vs_truth),
        ("gyro-based vs truth", &gyro_vs_truth),
        ("accelerometric vs gyro-based", &accel_vs_gyro),
    ] {
        println!(
            "{:<18} {:<30} {:>16.4} {:>13.4} {:>13.3} {:>13.3} {:>13.4}",
            grade, label, e.rate_dps.rmse, e.attitude_deg.max, e.horizontal_m.max, e.vertical_m.max, e.velocity_mps.max
        );
    }
    Ok(())
}

pub fn run_demo(_a: Args) -> anyhow::Result<()> {
    accelerometric(1000.0, 1)?;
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
