//! SPEC §8 on the project's own truth trajectories (`abins-trajectory`):
//! the spinning projectile and the tumbling body, with white reading noise,
//! after initialisation from the gyro truth at t = 0. Required: at least
//! 99.9 % of samples with every component's sign right wherever that
//! component is above the limit of effective use.

use abins_angular_rate::{ClosedFormSixRadial, LeastSquares, RateSolver, Recursive};
use abins_sensor_model::{ArrayGeometry, ArrayKinematics, ideal_readings};
use abins_trajectory::{Scenario, Trajectory};
use rand::{SeedableRng, rngs::StdRng};
use rand_distr::{Distribution, Normal};

const RATE_HZ: f64 = 1000.0;
const SIGMA: f64 = 1e-3;
/// Per-component limit of effective use, SPEC §4 eq. 6 with Δ = 3σ and
/// ρ = 0.1 m: √(3 · 3e-3 / 0.1) = 0.3 rad/s. Below it the magnitude is not
/// resolved, so neither is its sign.
const COMPONENT_LIMIT_RAD_S: f64 = 0.3;

/// Fraction of samples with all scored signs right, and how many scored
/// components had a sign other than at t = 0 (so the test is not passed by
/// holding the prior's signs).
fn fraction_correct(
    solver: &mut dyn RateSolver,
    geometry: &ArrayGeometry,
    scenario: &str,
    seconds: f64,
) -> (f64, usize) {
    let traj = Trajectory::try_new(&Scenario::named(scenario).unwrap()).unwrap();
    let mut rng = StdRng::seed_from_u64(7);
    let noise = Normal::new(0.0, SIGMA).unwrap();
    solver.set_rate_prior(traj.state_at(0.0).omega_ib_b);
    let mut readings = vec![0.0; geometry.len()];
    let n = (seconds * RATE_HZ) as usize;
    let mut correct = 0;
    let mut changed = 0;
    let w0 = traj.state_at(0.0).omega_ib_b;
    for k in 0..n {
        let truth = traj.state_at(k as f64 / RATE_HZ);
        let kin = ArrayKinematics { f_o_b: truth.f_b, omega_ib_b: truth.omega_ib_b, epsilon_b: truth.epsilon_b };
        ideal_readings(geometry, &kin, &mut readings).unwrap();
        for a in &mut readings {
            *a += noise.sample(&mut rng);
        }
        let w = solver.step(&readings, 1.0 / RATE_HZ).unwrap().omega_ib_b;
        let w_true = truth.omega_ib_b;
        correct +=
            (0..3).all(|i| w_true[i].abs() < COMPONENT_LIMIT_RAD_S || w[i].signum() == w_true[i].signum()) as usize;
        changed += (0..3)
            .filter(|&i| w_true[i].abs() >= COMPONENT_LIMIT_RAD_S && w_true[i].signum() != w0[i].signum())
            .count();
    }
    (correct as f64 / n as f64, changed)
}

#[test]
fn val_sign_on_the_spinning_projectile_and_tumbling_scenarios() {
    let six = ArrayGeometry::six_radial(0.1).unwrap();
    let triads = ArrayGeometry::cube_corner_triads(0.03).unwrap();
    for (scenario, seconds) in [("spinning-projectile", 20.0), ("tumbling", 20.0)] {
        let mut solvers: Vec<(&str, &ArrayGeometry, Box<dyn RateSolver>)> = vec![
            (
                "closed form, six radial",
                &six,
                Box::new(ClosedFormSixRadial::builder(&six).reading_sigma(SIGMA).build().unwrap()),
            ),
            (
                "least squares, 8 triads",
                &triads,
                Box::new(LeastSquares::builder(&triads).reading_sigma(SIGMA).build().unwrap()),
            ),
            (
                "recursive, 8 triads",
                &triads,
                Box::new(Recursive::builder(&triads).reading_sigma(SIGMA).build().unwrap()),
            ),
        ];
        for (name, geometry, solver) in &mut solvers {
            let (f, changed) = fraction_correct(solver.as_mut(), geometry, scenario, seconds);
            println!(
                "{scenario}: {name}: {:.3} % of samples with correct signs ({changed} scored components off their initial sign)",
                100.0 * f
            );
            assert!(f >= 0.999, "{scenario}: {name}: only {:.3} % correct", 100.0 * f);
            if scenario == "tumbling" {
                assert!(changed > 1000, "the tumble must exercise sign changes");
            }
        }
    }
}
