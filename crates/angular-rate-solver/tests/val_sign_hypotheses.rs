//! The sign of ω from the accelerometers alone (SPEC §8, `sign`): two sign
//! hypotheses over the recursive estimator and its smoother, started from a
//! wrong initial rate, on the tumbling body; no gyro, no truth after t = 0
//! (the wrong guess is all the estimator is given). Required: at least
//! 99.9 % of samples with every component's sign right wherever that
//! component is above the limit of effective use.

use abins_angular_rate::sign::SignTest;
use abins_angular_rate::{Direct, FixedLagSmoother, RateStage, Recursive};
use abins_sensor_model::{ArrayGeometry, ArrayKinematics, ideal_readings};
use abins_trajectory::{Scenario, Trajectory};
use rand::{SeedableRng, rngs::StdRng};
use rand_distr::{Distribution, Normal};

const RATE_HZ: f64 = 1000.0;
const SIGMA: f64 = 1e-3;
/// As in val_sign_scenarios: SPEC §4 eq. 6 with Δ = 3σ, ρ = 0.1 m.
const COMPONENT_LIMIT_RAD_S: f64 = 0.3;

struct Score {
    correct: f64,
    flagged: usize,
}

fn score(stage: &mut dyn RateStage, geometry: &ArrayGeometry, seconds: f64) -> Score {
    let traj = Trajectory::try_new(&Scenario::named("tumbling").unwrap()).unwrap();
    let mut rng = StdRng::seed_from_u64(3);
    let noise = Normal::new(0.0, SIGMA).unwrap();
    let n = (seconds * RATE_HZ) as usize;
    let mut readings = vec![0.0; geometry.len()];
    let (mut correct, mut flagged, mut out) = (0usize, 0usize, 0usize);
    let mut check = |s: abins_angular_rate::RateSolution, k: usize| {
        let w_true = traj.state_at(k as f64 / RATE_HZ).omega_ib_b;
        let w = s.omega_ib_b;
        correct +=
            (0..3).all(|i| w_true[i].abs() < COMPONENT_LIMIT_RAD_S || w[i].signum() == w_true[i].signum()) as usize;
        flagged += s.quality.flags.sign_ambiguous as usize;
    };
    for k in 0..n {
        let truth = traj.state_at(k as f64 / RATE_HZ);
        let kin = ArrayKinematics { f_o_b: truth.f_b, omega_ib_b: truth.omega_ib_b, epsilon_b: truth.epsilon_b };
        ideal_readings(geometry, &kin, &mut readings).unwrap();
        readings.iter_mut().for_each(|a| *a += noise.sample(&mut rng));
        stage.push(&readings, None, 1.0 / RATE_HZ).unwrap();
        while let Some(s) = stage.pop() {
            check(s, out);
            out += 1;
        }
    }
    stage.finish().unwrap();
    while let Some(s) = stage.pop() {
        check(s, out);
        out += 1;
    }
    assert_eq!(out, n);
    Score { correct: correct as f64 / n as f64, flagged }
}

fn wrong_guess() -> nalgebra::Vector3<f64> {
    let traj = Trajectory::try_new(&Scenario::named("tumbling").unwrap()).unwrap();
    -traj.state_at(0.0).omega_ib_b
}

#[test]
fn val_no_gyro_sign_from_a_wrong_guess_on_8_triads() {
    let geometry = ArrayGeometry::cube_corner_triads(0.03).unwrap();
    let filter =
        || Recursive::builder(&geometry).reading_sigma(SIGMA).with_initial_rate(wrong_guess()).build().unwrap();
    // The filter alone, and through the fixed-lag smoother.
    let mut direct = SignTest::new(Direct::new(Box::new(filter())));
    let d = score(&mut direct, &geometry, 20.0);
    let mut smoothed = SignTest::new(FixedLagSmoother::new(filter(), 32).unwrap());
    let s = score(&mut smoothed, &geometry, 20.0);
    for (what, sc, decisions) in [("filter", &d, direct.decisions()), ("smoother", &s, smoothed.decisions())] {
        println!(
            "8 triads, {what}: {:.3} % right, {} flagged, decisions {decisions:?}",
            100.0 * sc.correct,
            sc.flagged
        );
        assert!(sc.correct >= 0.999, "{what}: {:.3} %", 100.0 * sc.correct);
        // The wrong guess is recognised and flipped within a few samples,
        // and the samples up to the decision are the ones flagged.
        let first = decisions.first().expect("a decision");
        assert!(first.flipped && first.sample < 5, "{what}: {first:?}");
        assert_eq!(sc.flagged as u64, first.sample + 1, "{what}: flagged");
    }
}

/// The face-diagonal six observe ε, but with six readings per sample the
/// readings alone do not fix w_O and W: the filter's prediction carries the
/// sign, through `ω⁺ = ω + ε Δt` and through the specific force turning
/// against the body's rotation (`w_O⁺ = w_O − Δt ω × w_O`), which the
/// reflected track gets backwards. With the default process noise on w_O
/// (1e3 m/s²/√s, w_O re-estimated every sample) the evidence builds slowly:
/// the leading hypothesis is right throughout but the margin stays below
/// the decision threshold, and every solution stays flagged. With w_O
/// held to its physical model (1 or 10 m/s²/√s) the test decides early and
/// right from either guess.
#[test]
fn val_no_gyro_sign_on_the_face_diagonal_six() {
    let geometry = ArrayGeometry::six_face_diagonal(0.1).unwrap();
    // (q_f, sign of the initial guess, decided before sample, at most
    // flagged); with q_f = 10 the sign is re-examined where |ω| passes near
    // zero and stays open for a while there.
    let cases = [
        (None, -1.0, None, None),
        (None, 1.0, None, None),
        (Some(10.0), -1.0, Some(300), None),
        (Some(10.0), 1.0, Some(300), None),
        (Some(1.0), -1.0, Some(2), Some(2)),
        (Some(1.0), 1.0, Some(2), Some(2)),
    ];
    for (q_f, guess_sign, decided_by, max_flagged) in cases {
        let mut builder =
            Recursive::builder(&geometry).reading_sigma(SIGMA).with_initial_rate(-guess_sign * wrong_guess());
        if let Some(q) = q_f {
            builder = builder.specific_force_noise(q);
        }
        let mut test = SignTest::new(Direct::new(Box::new(builder.build().unwrap())));
        let sc = score(&mut test, &geometry, 20.0);
        println!(
            "face-diagonal six, q_f {q_f:?}, guess sign {guess_sign}: {:.3} % right, {} flagged, decisions {:?}",
            100.0 * sc.correct,
            sc.flagged,
            test.decisions().iter().map(|d| (d.started_at_sample, d.sample, d.flipped, d.agreed)).collect::<Vec<_>>()
        );
        assert!(sc.correct >= 0.999, "q_f {q_f:?}: {:.3} %", 100.0 * sc.correct);
        if let Some(by) = decided_by {
            let first = test.decisions().first().copied().expect("a decision");
            assert_eq!(first.flipped, guess_sign < 0.0, "{first:?}");
            assert!(first.sample < by, "{first:?}");
        }
        if let Some(m) = max_flagged {
            assert!(sc.flagged <= m, "{} flagged", sc.flagged);
        }
    }
}
