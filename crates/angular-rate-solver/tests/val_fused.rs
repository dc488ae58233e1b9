//! The fused estimator (gyros and accelerometers in the recursive filter,
//! [`abins_angular_rate::gyro`]): efficient against the Cramér–Rao bound
//! with gyros (SPEC §7), and through gyro saturation no worse than the
//! accelerometers alone.

mod common;

use abins_angular_rate::crb::crb_triads;
use abins_angular_rate::{GyroInformation, RateSolver, Recursive};
use common::*;
use nalgebra::{Matrix3, Vector3};
use rand::{SeedableRng, rngs::StdRng};
use rand_distr::{Distribution, Normal};

const SIGMA: f64 = 0.01;
const DT: f64 = 1e-3;

/// One gyro triad in array axes with `sigma`, clipped at `range`, as the
/// fused filter gets it.
fn gyro(w_true: &Vector3<f64>, sigma: f64, range: Option<f64>, rng: &mut StdRng) -> (GyroInformation, Vector3<f64>) {
    let noise = Normal::new(0.0, sigma).unwrap();
    let mut g = w_true.map(|x| x + noise.sample(rng));
    let mut info = GyroInformation::new();
    info.add_triad(&Matrix3::identity(), &g, &Vector3::zeros(), sigma, range).unwrap();
    if let Some(r) = range {
        g = g.map(|x| x.clamp(-r, r));
    }
    (info, g)
}

/// 8 triads on a ±2 cm cube, σ = 0.01 m/s², one gyro triad of σ_g = 1 °/s,
/// at 300 °/s: the accelerometers alone have √CRB ≈ 1.2 °/s, so each
/// source carries about half the information. The filter runs per sample
/// (process noise large, as in val_efficiency) since the bound is for one
/// instant: its RMSE per component is within 20 % of √CRB with the gyros,
/// clearly below both the accelerometers' and the gyro's own, and the
/// covariance it reports is the one it achieves.
#[test]
fn val_fused_efficiency_vs_crb_with_gyros() {
    let pos = box_corners(0.02, 0.02, 0.02);
    let g = triads(&pos);
    let w = Vector3::new(1.0, 2.0, -1.0).normalize() * 300f64.to_radians();
    let sigma_g = 1f64.to_radians();
    let crb = crb_triads(&pos, SIGMA, &w, &[sigma_g]).unwrap();
    let sqrt_crb = Vector3::new(crb[(0, 0)], crb[(1, 1)], crb[(2, 2)]).map(f64::sqrt);
    let alone = crb_triads(&pos, SIGMA, &w, &[]).unwrap();
    assert!(sqrt_crb.max() < 0.85 * alone[(0, 0)].min(alone[(1, 1)]).min(alone[(2, 2)]).sqrt().min(sigma_g));

    let mut fused = Recursive::builder(&g)
        .reading_sigma(SIGMA)
        .rate_noise(1e4)
        .angular_accel_noise(1e6)
        .iterations(2)
        .build()
        .unwrap();
    let clean = readings(&g, &Vector3::zeros(), &w, &Vector3::zeros());
    let noise = Normal::new(0.0, SIGMA).unwrap();
    let mut rng = StdRng::seed_from_u64(11);
    let (n, burn) = (20_000, 10);
    let (mut se, mut reported) = (Vector3::zeros(), Vector3::zeros());
    let mut a = clean.clone();
    for k in 0..n + burn {
        a.iter_mut().zip(&clean).for_each(|(x, c)| *x = c + noise.sample(&mut rng));
        let (info, _) = gyro(&w, sigma_g, None, &mut rng);
        // No prior: the gyros anchor the sign from the first sample.
        let s = fused.step_fused(&a, None, &info, DT).unwrap();
        assert!(!s.quality.flags.sign_ambiguous);
        if k >= burn {
            let e = s.omega_ib_b - w;
            se += e.component_mul(&e);
            reported += s.quality.omega_cov.diagonal();
        }
    }
    let rmse = (se / n as f64).map(f64::sqrt);
    let ratio = rmse.component_div(&sqrt_crb);
    let consistency = (reported / n as f64).map(f64::sqrt).component_div(&rmse);
    println!("fused: RMSE/√CRB with gyros = {:.3} {:.3} {:.3}", ratio.x, ratio.y, ratio.z);
    println!("fused: reported σ/RMSE = {:.3} {:.3} {:.3}", consistency.x, consistency.y, consistency.z);
    // The issue asks for 20 %; 20 000 samples put the RMSE's Monte Carlo σ
    // near 0.5 %, so 5 % still catches a filter that is off by much less.
    for k in 0..3 {
        assert!((ratio[k] - 1.0).abs() <= 0.05, "component {k}: RMSE/√CRB {}", ratio[k]);
        assert!((consistency[k] - 1.0).abs() <= 0.05, "component {k}: reported/achieved {}", consistency[k]);
    }
}

/// Tumbling with 8 triads and a gyro triad clipped at half the peak rate:
/// in the samples where some gyro axis is at its rail, the fused rate
/// (saturated axes dropped) stays within the accelerometer-only error,
/// while feeding the clipped readings in as they are would pull it to the
/// rail; elsewhere the fused rate beats the accelerometers alone.
#[test]
fn val_fused_rate_through_gyro_clipping_stays_within_the_accelerometer_error() {
    let pos = box_corners(0.02, 0.02, 0.02);
    let g = triads(&pos);
    let motion = Tumble { a: 6.0, b: -4.0, c: 9.0 };
    let (duration_s, sigma_g) = (4.0, 0.5f64.to_radians());
    let steps = (duration_s / DT) as usize;
    let peak = (0..steps).map(|k| motion.truth(k as f64 * DT).w.amax()).fold(0.0, f64::max);
    let range = 0.5 * peak;
    let build = || Recursive::builder(&g).reading_sigma(SIGMA).build().unwrap();
    let (mut fused, mut alone, mut naive) = (build(), build(), build());
    let w0 = motion.truth(0.0).w;
    alone.set_rate_prior(w0);
    let noise = Normal::new(0.0, SIGMA).unwrap();
    let mut rng = StdRng::seed_from_u64(5);
    // Squared errors in the clipped samples (fused, alone, naive) and in the
    // others (fused, alone).
    let (mut clipped, mut free) = ([0.0; 3], [0.0; 2]);
    let (mut n_clipped, mut n_free) = (0usize, 0usize);
    for k in 0..steps {
        let x = motion.truth(k as f64 * DT);
        let a: Vec<f64> = readings(&g, &x.f, &x.w, &x.eps).into_iter().map(|v| v + noise.sample(&mut rng)).collect();
        let (info, g_clipped) = gyro(&x.w, sigma_g, Some(range), &mut rng);
        let mut as_is = GyroInformation::new();
        as_is.add_triad(&Matrix3::identity(), &g_clipped, &Vector3::zeros(), sigma_g, None).unwrap();
        let ef = (fused.step_fused(&a, None, &info, DT).unwrap().omega_ib_b - x.w).norm_squared();
        let ea = (alone.step(&a, DT).unwrap().omega_ib_b - x.w).norm_squared();
        let en = (naive.step_fused(&a, None, &as_is, DT).unwrap().omega_ib_b - x.w).norm_squared();
        if k < 50 {
            continue; // the accelerometers-only filter's start
        }
        if info.dropped > 0 {
            clipped[0] += ef;
            clipped[1] += ea;
            clipped[2] += en;
            n_clipped += 1;
        } else {
            free[0] += ef;
            free[1] += ea;
            n_free += 1;
        }
    }
    let rms = |s: f64, n: usize| (s / n as f64).sqrt().to_degrees();
    let (cf, ca, cn) = (rms(clipped[0], n_clipped), rms(clipped[1], n_clipped), rms(clipped[2], n_clipped));
    let (ff, fa) = (rms(free[0], n_free), rms(free[1], n_free));
    println!(
        "peak {:.0} °/s, range {:.0} °/s; {n_clipped} clipped samples, {n_free} free",
        peak.to_degrees(),
        range.to_degrees()
    );
    println!("clipped: fused {cf:.3}, accelerometers alone {ca:.3}, clipped gyros as they are {cn:.1} °/s RMS");
    println!("free:    fused {ff:.3}, accelerometers alone {fa:.3} °/s RMS");
    assert!(n_clipped > steps / 10 && n_free > steps / 10, "{n_clipped} clipped, {n_free} free");
    assert!(cf <= ca, "fused {cf} °/s against the accelerometers' {ca} °/s in the clipped samples");
    assert!(cn > 10.0 * ca, "the clipped readings as they are: {cn} °/s");
    assert!(ff < fa, "fused {ff} °/s against the accelerometers' {fa} °/s where the gyros are in range");
}

#[test]
fn regress_gyro_information_refuses_bad_sigma_and_drops_saturated_axes() {
    let mut info = GyroInformation::new();
    assert!(info.add_axis(&Vector3::x(), 1.0, 0.0, 0.0, None).is_err());
    assert!(info.add_axis(&Vector3::x(), 1.0, 0.0, f64::NAN, None).is_err());
    info.add_triad(&Matrix3::identity(), &Vector3::new(1.0, 5.0, f64::NAN), &Vector3::zeros(), 0.5, Some(2.0)).unwrap();
    assert_eq!((info.axes, info.dropped), (1, 2));
    assert_eq!(info.information, Matrix3::from_diagonal(&Vector3::new(4.0, 0.0, 0.0)));
    assert_eq!(info.weighted_rate, Vector3::new(4.0, 0.0, 0.0));
    // Saturation is judged on the gyro's output, the bias taken off after.
    let mut biased = GyroInformation::new();
    biased.add_axis(&Vector3::x(), 1.9, -0.5, 1.0, Some(2.0)).unwrap();
    biased.add_axis(&Vector3::y(), 2.1, 0.5, 1.0, Some(2.0)).unwrap();
    assert_eq!((biased.axes, biased.dropped), (1, 1));
    assert_eq!(biased.weighted_rate, Vector3::new(1.9 + 0.5, 0.0, 0.0));
    // The other solvers refuse gyros rather than ignore them.
    let mut lsq = abins_angular_rate::LeastSquares::builder(&triads(&box_corners(0.02, 0.02, 0.02))).build().unwrap();
    let err = lsq.step_fused(&[0.0; 24], None, &info, DT).unwrap_err();
    assert_eq!(err, abins_angular_rate::SolverError::NoGyroFusion);
}
