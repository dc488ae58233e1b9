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

pub fn run_demo(_a: Args) -> anyhow::Result<()> {
    println!("abins demo: exact truth motion -> ideal IMU -> strapdown chain -> error against truth\n");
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
    println!("\nThe accelerometer-array (gyro-free) chain joins this table as the solver stages land.");
    Ok(())
}
