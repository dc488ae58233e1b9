//! Numerical robustness (issue 6): near-zero rates, rank-deficient and
//! nearly planar geometries, absurd readings and huge or tiny time steps
//! give an error or a finite solution with its quality flagged, never NaN
//! or infinity handed on to the strapdown chain.

mod common;

use abins_angular_rate::{ClosedFormSixRadial, LeastSquares, RateSolution, RateSolver, Recursive, SolverError};
use common::*;
use nalgebra::Vector3;
use rand::{SeedableRng, rngs::StdRng};
use rand_distr::{Distribution, Normal};

fn solvers() -> Vec<(&'static str, Box<dyn RateSolver>)> {
    let cube = triads(&box_corners(0.02, 0.02, 0.02));
    vec![
        ("closed form", Box::new(ClosedFormSixRadial::builder(&six_radial(0.1)).reading_sigma(0.01).build().unwrap())),
        ("least squares", Box::new(LeastSquares::builder(&cube).reading_sigma(0.01).build().unwrap())),
        ("recursive", Box::new(Recursive::builder(&cube).reading_sigma(0.01).build().unwrap())),
    ]
}

fn finite(s: &RateSolution) -> bool {
    s.omega_ib_b.iter().chain(s.f_o_b.iter()).all(|x| x.is_finite())
        && s.epsilon_b.is_none_or(|e| e.iter().all(|x| x.is_finite()))
        && s.quality.omega_cov.iter().all(|x| !x.is_nan())
}

/// Clean readings of the solver's geometry for (f, ω, ε), plus white noise.
fn noisy(g: &abins_sensor_model::ArrayGeometry, w: Vector3<f64>, sigma: f64, rng: &mut StdRng) -> Vec<f64> {
    let noise = Normal::new(0.0, sigma).unwrap();
    let mut r = readings(g, &Vector3::new(0.0, 0.0, -9.81), &w, &Vector3::zeros());
    r.iter_mut().for_each(|x| *x += noise.sample(rng));
    r
}

/// The input checks' own errors (× f64::MAX overflows to infinity), not a
/// failure somewhere inside.
fn refused_by_input_checks(e: &SolverError) -> bool {
    matches!(
        e,
        SolverError::ReadingOutOfRange { .. }
            | SolverError::TimeStepOutOfRange { .. }
            | SolverError::NonFiniteReading { .. }
    )
}

fn geometry_of(name: &str) -> abins_sensor_model::ArrayGeometry {
    if name == "closed form" { six_radial(0.1) } else { triads(&box_corners(0.02, 0.02, 0.02)) }
}

/// At rest the rate is below the limit of effective use (SPEC §4, where
/// the paper's bound diverges): every solver must say so on most samples
/// and still return finite numbers.
#[test]
fn regress_rest_is_flagged_below_effective_use_and_stays_finite() {
    for (name, mut solver) in solvers() {
        let g = geometry_of(name);
        let mut rng = StdRng::seed_from_u64(7);
        let (mut flagged, n) = (0, 2000);
        for _ in 0..n {
            let s = solver.step(&noisy(&g, Vector3::zeros(), 0.01, &mut rng), 1e-3).unwrap();
            assert!(finite(&s), "{name}: {s:?}");
            flagged += usize::from(s.quality.flags.below_effective_use);
        }
        println!("{name}: {flagged} of {n} rest samples below effective use");
        assert!(flagged >= n * 9 / 10, "{name}: only {flagged} of {n} rest samples flagged");
    }
}

/// Readings up to and far beyond any accelerometer's range (but finite),
/// and huge or tiny time steps: an error, or a finite solution.
#[test]
fn regress_absurd_readings_and_time_steps_never_give_non_finite_rates() {
    let mut rng = StdRng::seed_from_u64(3);
    for (name, mut solver) in solvers() {
        let g = geometry_of(name);
        let w = Vector3::new(3.0, -2.0, 5.0);
        for scale in [1.0, 1e6, 1e8, -1e8, 1e30, f64::MAX] {
            for dt in [1e-3, 1e-300, 1e-9, 1e7, 1e300] {
                // Re-seat on a sane sample, then the absurd one.
                solver.step(&noisy(&g, w, 1e-3, &mut rng), 1e-3).unwrap();
                let r: Vec<f64> = noisy(&g, w, 1e-3, &mut rng).iter().map(|x| x * scale).collect();
                match solver.step(&r, dt) {
                    Ok(s) => assert!(finite(&s), "{name}, scale {scale:e}, dt {dt:e}: {s:?}"),
                    Err(e) => assert!(refused_by_input_checks(&e), "{name}, scale {scale:e}, dt {dt:e}: {e}"),
                }
                // And the solver recovers on the next sane sample.
                let s = solver.step(&noisy(&g, w, 1e-3, &mut rng), 1e-3).unwrap();
                assert!(finite(&s), "{name} after scale {scale:e}, dt {dt:e}: {s:?}");
            }
        }
    }
}

/// Arrays whose elements all lie in one plane cannot observe the
/// out-of-plane terms of the linear model (SPEC §2): the least-squares and
/// recursive builders refuse them; a nearly planar array (1 nm thick) is
/// refused too, not solved with a pseudo-inverse of gain 1e8 (found: it
/// was accepted, with σ_ω ≈ 3e5 rad/s). A 0.1 mm thick one is a usable
/// array and is accepted.
#[test]
fn regress_planar_and_nearly_planar_geometries_are_refused() {
    let grid = |thickness: f64| {
        // A 3 x 3 grid of triads in z = 0, every other one lifted by `thickness`.
        let pos: Vec<Vector3<f64>> = (0..9)
            .map(|k| {
                Vector3::new(0.02 * (k % 3) as f64 - 0.02, 0.02 * (k / 3) as f64 - 0.02, (k % 2) as f64 * thickness)
            })
            .collect();
        triads(&pos)
    };
    assert!(LeastSquares::builder(&grid(1e-4)).build().is_ok());
    assert!(Recursive::builder(&grid(1e-4)).build().is_ok());
    for thickness in [0.0, 1e-9] {
        let g = grid(thickness);
        let lsq = LeastSquares::builder(&g).build();
        assert!(matches!(lsq, Err(SolverError::RankDeficient { .. })), "thickness {thickness}: {lsq:?}");
        let rec = Recursive::builder(&g).build();
        assert!(matches!(rec, Err(SolverError::RankDeficient { .. })), "thickness {thickness}: {:?}", rec.err());
    }
}

/// The same absurd readings and steps through the fixed-lag smoother: each
/// push is taken or refused by the input checks; what it releases is
/// finite; at the end every sample taken has come out, or the smoother
/// says its backward pass broke down and refuses everything after.
#[test]
fn regress_the_smoother_never_releases_non_finite_rates_or_loses_samples() {
    use abins_angular_rate::FixedLagSmoother;
    let mut rng = StdRng::seed_from_u64(4);
    let g = triads(&box_corners(0.02, 0.02, 0.02));
    let w = Vector3::new(3.0, -2.0, 5.0);
    let filter = Recursive::builder(&g).reading_sigma(0.01).with_initial_rate(w).build().unwrap();
    let mut s = FixedLagSmoother::new(filter, 3).unwrap();
    let (mut taken, mut released, mut broke) = (0usize, 0usize, false);
    let drain = |s: &mut FixedLagSmoother, released: &mut usize| {
        while let Some(x) = s.pop() {
            assert!(finite(&x), "{x:?}");
            *released += 1;
        }
    };
    for scale in [1.0, 1e6, 1e8, -1e8, 1e30, f64::MAX] {
        for dt in [1e-3, 1e-300, 1e-9, 1e7, 1e300] {
            let sane = noisy(&g, w, 1e-3, &mut rng);
            let absurd: Vec<f64> = noisy(&g, w, 1e-3, &mut rng).iter().map(|x| x * scale).collect();
            for (r, dt) in [(&sane, 1e-3), (&absurd, dt), (&sane, 1e-3)] {
                match s.push(r, dt) {
                    Ok(()) => taken += 1,
                    Err(SolverError::Singular { what }) if what.starts_with("smoother") => broke = true,
                    Err(e) => assert!(refused_by_input_checks(&e), "scale {scale:e}, dt {dt:e}: {e}"),
                }
                drain(&mut s, &mut released);
            }
        }
    }
    match s.finish() {
        Ok(()) => {
            drain(&mut s, &mut released);
            assert!(!broke);
            assert_eq!(released, taken, "samples lost");
        }
        Err(e) => {
            assert!(broke, "finish failed without a broken backward pass: {e}");
            assert!(s.push(&noisy(&g, w, 1e-3, &mut rng), 1e-3).is_err(), "a broken smoother took a sample");
        }
    }
    println!("smoother: {taken} samples taken, {released} released, backward pass broke down: {broke}");
}
