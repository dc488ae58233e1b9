//! The chips' clock term as a per-sample nuisance (SPEC §9) against
//! independent truth: readings written here from the paper's equation with
//! each chip `τ_c` old to first order, `A_e = e·f(r_e) − τ_c e·v`; the
//! Cramér–Rao bound against a Fisher information built from a numerical
//! Jacobian of that equation; efficiency measured on the same samples.

mod common;

use abins_angular_rate::crb::{crb_single_axis, crb_single_axis_aged};
use abins_angular_rate::{ClockNuisanceSpec, LeastSquares, MaximumLikelihood, RateSolver, Recursive, SolverError};
use abins_sensor_model::ArrayGeometry;
use common::readings;
use nalgebra::{DMatrix, Vector3};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};

const FREE: ClockNuisanceSpec = ClockNuisanceSpec { sigma_v_mps3: None };

/// The paper's readings with every chip's elements `τ_c` old (first order).
fn aged_readings(
    g: &ArrayGeometry,
    f: &Vector3<f64>,
    w: &Vector3<f64>,
    eps: &Vector3<f64>,
    ages: &[f64],
    v: &Vector3<f64>,
) -> Vec<f64> {
    let mut a = readings(g, f, w, eps);
    for (t, &tau) in g.triads().iter().zip(ages) {
        for i in t.element_range() {
            a[i] -= tau * g.elements()[i].axis.dot(v);
        }
    }
    a
}

fn draw_ages(rng: &mut StdRng, n: usize) -> Vec<f64> {
    (0..n).map(|_| 1e-3 * rng.random::<f64>()).collect()
}

#[test]
fn val_least_squares_with_ages_is_exact_under_the_clock_term() {
    for g in [ArrayGeometry::mimu4444().unwrap(), ArrayGeometry::cube_corner_triads(0.02).unwrap()] {
        let mut rng = StdRng::seed_from_u64(3);
        let (f, w, eps) =
            (Vector3::new(0.4, -1.0, -9.8), Vector3::new(12.0, -20.0, 7.0), Vector3::new(300.0, 80.0, -150.0));
        let v = Vector3::new(1500.0, -2500.0, 900.0);
        let ages = draw_ages(&mut rng, 8);
        let a = aged_readings(&g, &f, &w, &eps, &ages, &v);
        let mut lsq =
            LeastSquares::builder(&g).reading_sigma(0.01).clock_nuisance(FREE).with_initial_rate(w).build().unwrap();
        let sol = lsq.step_aged(&a, &ages, 0.016).unwrap();
        assert!((sol.omega_ib_b - w).norm() < 1e-8 * w.norm(), "{}", sol.omega_ib_b);
        assert!((sol.epsilon_b.unwrap() - eps).norm() < 1e-7 * eps.norm());
        assert!((sol.f_o_b - f).norm() < 1e-8 * f.norm());
        // The same readings without the model: a biased rate.
        let mut plain = LeastSquares::builder(&g).reading_sigma(0.01).with_initial_rate(w).build().unwrap();
        let biased = plain.step(&a, 0.016).unwrap();
        assert!((biased.omega_ib_b - w).norm() > 1e-3 * w.norm(), "{}", biased.omega_ib_b);
        // The readings' scatter about the rigid body with the term fitted: none.
        assert!(lsq.residual_scale_aged(&a, &ages).unwrap().unwrap() < 1e-9);
    }
}

#[test]
fn val_recursive_and_maximum_likelihood_with_ages_converge_on_exact_readings() {
    let g = ArrayGeometry::mimu4444().unwrap();
    let mut rng = StdRng::seed_from_u64(4);
    let truth = |t: f64| {
        let w = Vector3::new(15.0 * (2.0 * t).sin() + 5.0, 12.0 * (1.3 * t).cos(), 18.0 * (0.9 * t + 0.4).sin());
        let e = Vector3::new(30.0 * (2.0 * t).cos(), -15.6 * (1.3 * t).sin(), 16.2 * (0.9 * t + 0.4).cos());
        (w, e)
    };
    let f = Vector3::new(0.0, 0.5, -9.81);
    let mut rec = Recursive::builder(&g)
        .reading_sigma(0.01)
        .angular_accel_noise(300.0)
        .iterations(20)
        .clock_nuisance(FREE)
        .with_initial_rate(truth(0.0).0)
        .build()
        .unwrap();
    let mut ml = MaximumLikelihood::builder(&g)
        .reading_sigma(0.01)
        .clock_nuisance(FREE)
        .iterations(20)
        .with_initial_rate(truth(0.0).0)
        .build()
        .unwrap();
    let (mut worst_rec, mut worst_ml) = (0.0f64, 0.0f64);
    for k in 0..600 {
        let t = k as f64 * 0.016;
        let (w, e) = truth(t);
        let v = Vector3::from_fn(|_, _| 2000.0 * (rng.random::<f64>() - 0.5));
        let ages = draw_ages(&mut rng, 8);
        let a = aged_readings(&g, &f, &w, &e, &ages, &v);
        let r = rec.step_aged(&a, &ages, 0.016).unwrap();
        let m = ml.step_aged(&a, &ages, 0.016).unwrap();
        if k > 100 {
            worst_rec = worst_rec.max((r.omega_ib_b - w).norm() / w.norm());
            worst_ml = worst_ml.max((m.omega_ib_b - w).norm() / w.norm());
        }
    }
    // Exact readings: the per-sample optimum is the truth, and the filter's
    // motion model (white jerk) only lags it by a small fraction.
    assert!(worst_ml < 1e-7, "maximum likelihood: worst relative error {worst_ml}");
    assert!(worst_rec < 2e-3, "recursive: worst relative error {worst_rec}");
}

/// The measurement function of SPEC §2 with the clock term, as a function
/// of θ = (ω, ε, w_O, v), for the numerical Jacobian.
fn h(g: &ArrayGeometry, theta: &[f64], ages: &[f64]) -> Vec<f64> {
    let v3 = |i: usize| Vector3::new(theta[i], theta[i + 1], theta[i + 2]);
    aged_readings(g, &v3(6), &v3(0), &v3(3), ages, &v3(9))
}

#[test]
fn val_crb_with_the_clock_term_matches_a_numerical_fisher_information() {
    let g = ArrayGeometry::mimu4444().unwrap();
    let mut rng = StdRng::seed_from_u64(8);
    let sigmas: Vec<f64> = (0..24).map(|i| 0.02 * (1.0 + 0.3 * (i % 3) as f64)).collect();
    for _ in 0..5 {
        let w = Vector3::from_fn(|_, _| 30.0 * (rng.random::<f64>() - 0.5));
        let ages = draw_ages(&mut rng, 8);
        let theta = [w.x, w.y, w.z, 10.0, -20.0, 5.0, 0.1, 0.2, -9.8, 100.0, 200.0, -50.0];
        // Central differences of h (quadratic in ω, linear elsewhere: exact
        // up to rounding).
        let mut jac = DMatrix::zeros(24, 12);
        for j in 0..12 {
            let step = 1e-3;
            let (mut p, mut m) = (theta, theta);
            p[j] += step;
            m[j] -= step;
            let (hp, hm) = (h(&g, &p, &ages), h(&g, &m, &ages));
            for i in 0..24 {
                jac[(i, j)] = (hp[i] - hm[i]) / (2.0 * step) / sigmas[i];
            }
        }
        let fisher = jac.transpose() * &jac;
        // Schur complement on v, then the inverse.
        let (ftt, ftv, fvv) = (fisher.view((0, 0), (9, 9)), fisher.view((0, 9), (9, 3)), fisher.view((9, 9), (3, 3)));
        let schur = ftt - ftv * fvv.into_owned().try_inverse().unwrap() * ftv.transpose();
        let want = schur.try_inverse().unwrap();
        let got = crb_single_axis_aged(&g, &sigmas, &w, &ages, None).unwrap();
        for r in 0..9 {
            for c in 0..9 {
                let scale = (want[(r, r)] * want[(c, c)]).sqrt();
                assert!(
                    (got[(r, c)] - want[(r, c)]).abs() < 1e-6 * scale,
                    "({r}, {c}): {} vs {}",
                    got[(r, c)],
                    want[(r, c)]
                );
            }
        }
        // Projecting v out never adds information; all ages zero: the old CRB.
        let white = crb_single_axis(&g, &sigmas, &w, &[]).unwrap();
        assert!(got.trace() >= white.trace());
        let zero = crb_single_axis_aged(&g, &sigmas, &w, &[0.0; 8], None).unwrap();
        assert!((zero - white).norm() < 1e-12 * white.norm());
    }
}

/// The per-sample maximum-likelihood estimator with the clock term modelled
/// reaches the CRB under it (SPEC §7, §9); without, it does not come near.
#[test]
fn val_efficiency_under_the_clock_term() {
    let g = ArrayGeometry::cube_corner_triads(0.02).unwrap();
    let sigma = 0.03;
    let w = Vector3::new(15.0, -10.0, 20.0);
    let eps = Vector3::new(50.0, 20.0, -30.0);
    let f = Vector3::new(0.0, 0.0, -9.81);
    let noise = Normal::new(0.0, sigma).unwrap();
    let mut rng = StdRng::seed_from_u64(12);
    let build_ml = |clock: bool| {
        let b = MaximumLikelihood::builder(&g).reading_sigma(sigma).iterations(20).with_initial_rate(w);
        if clock { b.clock_nuisance(FREE) } else { b }.build().unwrap()
    };
    let (mut ml, mut ml_plain) = (build_ml(true), build_ml(false));
    let mut lsq =
        LeastSquares::builder(&g).reading_sigma(sigma).clock_nuisance(FREE).with_initial_rate(w).build().unwrap();
    let n = 4000;
    let (mut e_ml, mut e_lsq, mut e_plain, mut crb_trace) = (0.0, 0.0, 0.0, 0.0);
    for _ in 0..n {
        let ages = draw_ages(&mut rng, 8);
        let v = Vector3::from_fn(|_, _| 2000.0 * (rng.random::<f64>() - 0.5));
        let mut a = aged_readings(&g, &f, &w, &eps, &ages, &v);
        a.iter_mut().for_each(|x| *x += noise.sample(&mut rng));
        // Each sample alone: re-anchor the sign, so no memory is carried.
        for s in [&mut ml as &mut dyn RateSolver, &mut ml_plain, &mut lsq] {
            s.set_rate_prior(w);
        }
        e_ml += (ml.step_aged(&a, &ages, 0.016).unwrap().omega_ib_b - w).norm_squared();
        e_lsq += (lsq.step_aged(&a, &ages, 0.016).unwrap().omega_ib_b - w).norm_squared();
        e_plain += (ml_plain.step(&a, 0.016).unwrap().omega_ib_b - w).norm_squared();
        let crb = crb_single_axis_aged(&g, &vec![sigma; g.len()], &w, &ages, None).unwrap();
        crb_trace += crb[(0, 0)] + crb[(1, 1)] + crb[(2, 2)];
    }
    let ratio = |e: f64| e / crb_trace;
    eprintln!(
        "mean squared rate error / mean trace CRB: maximum likelihood {:.3}, least squares {:.3}, \
         maximum likelihood without the clock model {:.1}",
        ratio(e_ml),
        ratio(e_lsq),
        ratio(e_plain)
    );
    // Sampling error of the ratio over 4000 samples: about 2 %.
    assert!((ratio(e_ml) - 1.0).abs() < 0.2, "{}", ratio(e_ml));
    // Least squares estimates W (six unknowns) where the bound knows W = ωωᵀ
    // (three): it cannot be efficient, only consistent (measured 1.31).
    assert!(ratio(e_lsq) < 2.0, "{}", ratio(e_lsq));
    assert!(ratio(e_plain) > 10.0, "{}", ratio(e_plain));
}

#[test]
fn regress_bad_clock_input_is_refused_and_leaves_the_state() {
    let g = ArrayGeometry::mimu4444().unwrap();
    let w = Vector3::new(10.0, -5.0, 8.0);
    let a = readings(&g, &Vector3::new(0.0, 0.0, -9.8), &w, &Vector3::zeros());
    let mut plain = LeastSquares::builder(&g).with_initial_rate(w).build().unwrap();
    assert_eq!(plain.step_aged(&a, &[0.0; 8], 0.016), Err(SolverError::NoClockModel));
    let mut rec = Recursive::builder(&g).clock_nuisance(FREE).with_initial_rate(w).build().unwrap();
    assert!(matches!(rec.step_aged(&a, &[0.0; 7], 0.016), Err(SolverError::ElementCount { expected: 8, got: 7 })));
    let mut bad = [5e-4; 8];
    bad[3] = f64::NAN;
    assert!(matches!(rec.step_aged(&a, &bad, 0.016), Err(SolverError::AgeOutOfRange { index: 3, .. })));
    bad[3] = 2.0;
    assert!(matches!(rec.step_aged(&a, &bad, 0.016), Err(SolverError::AgeOutOfRange { index: 3, .. })));
    // Nothing was taken: the first good sample still starts from the prior.
    assert!(rec.state().is_none());
    let sol = rec.step_aged(&a, &[5e-4; 8], 0.016).unwrap();
    assert!((sol.omega_ib_b - w).norm() < 1e-6 * w.norm());
    // No triads, no clock model.
    let single = common::six_radial(0.1);
    assert!(matches!(
        Recursive::builder(&single).clock_nuisance(FREE).with_initial_rate(w).build(),
        Err(SolverError::GeometryMismatch { .. })
    ));
}
