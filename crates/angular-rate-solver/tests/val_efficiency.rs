//! Statistical efficiency of the recursive estimator against the
//! Cramér–Rao bound (SPEC §7), on a triad array with white noise.

mod common;

use abins_angular_rate::crb::crb_triads;
use abins_angular_rate::{LeastSquares, RateSolver, Recursive};
use common::*;
use nalgebra::Vector3;
use rand::{SeedableRng, rngs::StdRng};
use rand_distr::{Distribution, Normal};

const SIGMA: f64 = 0.01;
const DT: f64 = 1e-3;
const N: usize = 20_000;

/// Monte Carlo RMSE per component of ω (after a short burn-in), and the
/// RMS of the σ the solver reported.
fn rmse(solver: &mut dyn RateSolver, seed: u64, w: Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let pos = box_corners(0.02, 0.02, 0.02);
    let g = triads(&pos);
    // Free fall: a constant ω with constant body-axis w_O ≠ 0 is not a rigid
    // motion (SPEC §8); the CRB does not depend on w_O anyway.
    let f = Vector3::zeros();
    let clean = readings(&g, &f, &w, &Vector3::zeros());
    let noise = Normal::new(0.0, SIGMA).unwrap();
    let mut rng = StdRng::seed_from_u64(seed);
    solver.set_rate_prior(w);
    let mut se = Vector3::zeros();
    let mut reported = Vector3::zeros();
    let mut a = clean.clone();
    for k in 0..N + 10 {
        for (x, c) in a.iter_mut().zip(&clean) {
            *x = c + noise.sample(&mut rng);
        }
        let sol = solver.step(&a, DT).unwrap();
        if k >= 10 {
            let e = sol.omega_ib_b - w;
            se += e.component_mul(&e);
            reported += sol.quality.omega_cov.diagonal();
        }
    }
    ((se / N as f64).map(f64::sqrt), (reported / N as f64).map(f64::sqrt))
}

#[test]
fn val_recursive_efficiency_vs_crb() {
    // 8 triads on a ±2 cm cube, σ = 0.01 m/s², 300 °/s: √CRB(ω) ≈ 1.2 °/s,
    // 0.4 % of |ω| (below the 5 % asked for a linear regime).
    let pos = box_corners(0.02, 0.02, 0.02);
    let w = Vector3::new(1.0, 2.0, -1.0).normalize() * 300f64.to_radians();
    let crb = crb_triads(&pos, SIGMA, &w, &[]).unwrap();
    let sqrt_crb = Vector3::new(crb[(0, 0)], crb[(1, 1)], crb[(2, 2)]).map(f64::sqrt);
    assert!(sqrt_crb.max() < 0.05 * w.norm());

    // The CRB of SPEC §7 is for one instant, so the filter runs with
    // process noise large enough that each estimate rests on its own
    // sample (an iterated ML per sample). 20 000 samples: the RMSE's
    // Monte Carlo σ is about 0.5 %.
    let g = triads(&pos);
    let mut per_sample = Recursive::builder(&g)
        .reading_sigma(SIGMA)
        .rate_noise(1e4)
        .angular_accel_noise(1e6)
        .iterations(2)
        .build()
        .unwrap();
    let (r, rep) = rmse(&mut per_sample, 7, w);
    let ratio = r.component_div(&sqrt_crb);
    let consistency = rep.component_div(&r);
    println!("per-sample recursive: RMSE/√CRB = {:.4} {:.4} {:.4}", ratio.x, ratio.y, ratio.z);
    println!("per-sample recursive: reported σ/RMSE = {:.4} {:.4} {:.4}", consistency.x, consistency.y, consistency.z);
    for k in 0..3 {
        assert!((ratio[k] - 1.0).abs() <= 0.2, "component {k}: ratio {}", ratio[k]);
        // The covariance it reports is the one it achieves.
        assert!((consistency[k] - 1.0).abs() <= 0.2, "component {k}: consistency {}", consistency[k]);
    }

    // For the record: linear least squares (not efficient: it ignores the
    // rank-1 structure of W) and the filter with a tight process model,
    // which averages over time and so beats the single-instant bound.
    let mut lsq = LeastSquares::builder(&g).reading_sigma(SIGMA).build().unwrap();
    let (rl, repl) = rmse(&mut lsq, 7, w);
    let cl = repl.component_div(&rl);
    let rl = rl.component_div(&sqrt_crb);
    println!("least squares:        RMSE/√CRB = {:.4} {:.4} {:.4}", rl.x, rl.y, rl.z);
    println!("least squares:        reported σ/RMSE = {:.4} {:.4} {:.4}", cl.x, cl.y, cl.z);
    for k in 0..3 {
        assert!((cl[k] - 1.0).abs() <= 0.2, "least squares consistency {k}: {}", cl[k]);
    }
    let mut tight = Recursive::builder(&g).reading_sigma(SIGMA).angular_accel_noise(10.0).build().unwrap();
    let rt = rmse(&mut tight, 7, w).0.component_div(&sqrt_crb);
    println!("recursive, q_eps=10:  RMSE/√CRB = {:.4} {:.4} {:.4}", rt.x, rt.y, rt.z);
}
