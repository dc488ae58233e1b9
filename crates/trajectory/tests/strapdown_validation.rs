//! The ideal IMU of each truth trajectory, integrated back through the
//! strapdown chain of `abins-attitude` + `abins-navigation`, against the
//! trajectory itself.

use abins_attitude::{IncrementAlgorithm, IncrementSample, RateAlgorithm, RateSample};
use abins_navigation::{EarthModel, ImuInput, NavState, Strapdown};
use abins_trajectory::{Scenario, StationaryParams, Trajectory, TruthState};

/// Largest errors over a run.
#[derive(Debug, Default, Clone, Copy)]
struct MaxErrors {
    north_m: f64,
    east_m: f64,
    down_m: f64,
    velocity_mps: f64,
    attitude_deg: f64,
}

impl MaxErrors {
    fn update(&mut self, est: &NavState, truth: &TruthState) {
        let d = est.difference(&truth.nav_state());
        self.north_m = self.north_m.max(d.north_m.abs());
        self.east_m = self.east_m.max(d.east_m.abs());
        self.down_m = self.down_m.max(d.down_m.abs());
        self.velocity_mps = self.velocity_mps.max(d.v_n_mps.norm());
        self.attitude_deg = self.attitude_deg.max(d.attitude_angle_rad().to_degrees());
    }
    fn horizontal_m(&self) -> f64 {
        self.north_m.max(self.east_m)
    }
}

fn initial(truth: &TruthState) -> NavState {
    truth.nav_state()
}

fn earth(traj: &Trajectory) -> EarthModel {
    EarthModel::Wgs84 { gravity: traj.gravity_model() }
}

fn run_increments(traj: &Trajectory, rate_hz: f64, duration_s: f64, alg: IncrementAlgorithm) -> MaxErrors {
    let n = (duration_s * rate_hz).round() as usize;
    let t = |k: usize| k as f64 / rate_hz;
    let mut ins = Strapdown::try_new(initial(&traj.state_at(0.0)), earth(traj), ImuInput::Increments(alg)).unwrap();
    ins.push_increment(&IncrementSample { time_s: 0.0, ..Default::default() }).unwrap();
    let mut err = MaxErrors::default();
    for k in 1..=n {
        let inc = traj.increment(t(k - 1), t(k));
        let s = IncrementSample { time_s: t(k), dtheta_b: inc.dtheta_b, dv_b: inc.dv_b };
        let est = ins.push_increment(&s).unwrap();
        err.update(est, &traj.state_at(t(k)));
    }
    err
}

fn run_rates(traj: &Trajectory, rate_hz: f64, duration_s: f64, alg: RateAlgorithm) -> MaxErrors {
    let n = (duration_s * rate_hz).round() as usize;
    let mut ins = Strapdown::try_new(initial(&traj.state_at(0.0)), earth(traj), ImuInput::Rates(alg)).unwrap();
    let mut err = MaxErrors::default();
    for k in 0..=n {
        let truth = traj.state_at(k as f64 / rate_hz);
        let s = RateSample { time_s: truth.time_s, omega_ib_b: truth.omega_ib_b, f_b: truth.f_b };
        let est = ins.push_rate(&s).unwrap();
        err.update(est, &truth);
    }
    err
}

/// A tilted, turned IMU at rest on the rotating Earth for one hour at 10 Hz.
/// The body turns with the Earth (7.3e-6 rad per step) and the free vertical
/// channel amplifies any inconsistency by cosh(t/τ) ≈ 270 (τ = √(R/2g) ≈ 570 s),
/// so this checks that the mechanization is exactly consistent at rest.
/// Required: position ≤ 1e-3 m, attitude ≤ 1e-8 deg.
#[test]
fn val_stationary_one_hour_at_10_hz_from_exact_increments() {
    let scenario = Scenario::Stationary(StationaryParams {
        roll_deg: 10.0,
        pitch_deg: -5.0,
        heading_deg: 30.0,
        duration_s: 3600.0,
        ..Default::default()
    });
    let traj = Trajectory::try_new(&scenario).unwrap();
    for alg in [IncrementAlgorithm::OneSample, IncrementAlgorithm::TwoSample, IncrementAlgorithm::ThreeSample] {
        let e = run_increments(&traj, 10.0, 3600.0, alg);
        println!("stationary {alg:?}: {e:?}");
        assert!(e.horizontal_m() <= 1e-3 && e.down_m <= 1e-3, "{alg:?}: {e:?}");
        assert!(e.attitude_deg <= 1e-8, "{alg:?}: {e:?}");
    }
}

/// Every scenario's ideal IMU, integrated back at 100 Hz and 200 Hz. All
/// algorithms are at least second order, so if the truth kinematics are
/// consistent with the navigation equations, halving the step must divide
/// the velocity and attitude errors by about 4 (required: 3.5, or both runs
/// already at the rounding floor). An inconsistency in the truth (a wrong
/// Coriolis or gravity term, say) would leave an error that does not shrink.
#[test]
fn val_dynamic_scenarios_integrate_back_with_second_order_convergence() {
    // Rounding floors: ~1e-16 relative per step over 12 000 steps.
    const FLOOR_MPS: f64 = 1e-9;
    const FLOOR_DEG: f64 = 1e-9;
    let converges = |coarse: f64, fine: f64, floor: f64| fine <= coarse / 3.5 || coarse.max(fine) < floor;
    for name in Scenario::names().iter().filter(|n| **n != "stationary") {
        let traj = Trajectory::try_new(&Scenario::named(name).unwrap()).unwrap();
        let duration = traj.duration_s().min(60.0);
        let check = |label: &str, coarse: MaxErrors, fine: MaxErrors| {
            println!("{name} {label}: 100 Hz {coarse:?}\n{name} {label}: 200 Hz {fine:?}");
            assert!(
                converges(coarse.velocity_mps, fine.velocity_mps, FLOOR_MPS),
                "{name} {label}: velocity error {} -> {} m/s",
                coarse.velocity_mps,
                fine.velocity_mps
            );
            assert!(
                converges(coarse.attitude_deg, fine.attitude_deg, FLOOR_DEG),
                "{name} {label}: attitude error {} -> {} deg",
                coarse.attitude_deg,
                fine.attitude_deg
            );
        };
        for alg in [IncrementAlgorithm::TwoSample, IncrementAlgorithm::ThreeSample] {
            let coarse = run_increments(&traj, 100.0, duration, alg);
            let fine = run_increments(&traj, 200.0, duration, alg);
            check(&format!("increments {alg:?}"), coarse, fine);
        }
        for alg in [RateAlgorithm::Linear, RateAlgorithm::Quadratic] {
            let coarse = run_rates(&traj, 100.0, duration, alg);
            let fine = run_rates(&traj, 200.0, duration, alg);
            check(&format!("rates {alg:?}"), coarse, fine);
        }
    }
}
