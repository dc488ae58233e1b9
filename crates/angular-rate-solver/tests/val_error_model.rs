//! SPEC §4: bounded reading errors on the six-radial closed form, and
//! Table 1 of the paper.

mod common;

use abins_angular_rate::error_model::*;
use abins_angular_rate::{ClosedFormSixRadial, RateSolver};
use common::*;
use nalgebra::Vector3;
use rand::{Rng, SeedableRng, rngs::StdRng};

/// |ω_x| estimated from readings perturbed by `da`.
fn est_abs_wx(s: &mut ClosedFormSixRadial, a: &[f64], da: &[f64; 6]) -> f64 {
    let b: Vec<f64> = a.iter().zip(da).map(|(x, d)| x + d).collect();
    s.reset();
    s.step(&b, 1e-3).unwrap().omega_ib_b.x.abs()
}

#[test]
fn val_bounded_error_six_radial() {
    let rho = 0.1;
    let delta = 1e-3;
    let mut rng = StdRng::seed_from_u64(0x5eed_0004);
    let g = six_radial(rho);
    let mut s = ClosedFormSixRadial::builder(&g).build().unwrap();
    // |ω_x| from well above to near ω_min,min = sqrt(3Δ/ρ) ≈ 0.17 rad/s.
    for &wx in &[20.0, 5.0, 1.0, 0.5, 0.3] {
        let w = Vector3::new(wx, 3.0, -4.0);
        let f = Vector3::new(0.2, -0.5, -9.81);
        let a = readings(&g, &f, &w, &Vector3::new(10.0, -3.0, 2.0));
        let tight = tight_rate_error_bound(delta, rho, wx).unwrap();
        let paper = paper_rate_error_bound(delta, rho, wx).unwrap();
        let exact = exact_rate_error_bound(delta, rho, wx).unwrap();
        // Second-order remainder of the downward branch (error_model docs).
        let q = 3.0 * delta / (2.0 * rho);
        let remainder = exact - tight;
        let series = q * q / (8.0 * wx.powi(3));
        assert!(remainder >= 0.0 && remainder <= 1.5 * series + 1e-15, "remainder {remainder} vs {series}");

        let mut worst_random = 0.0f64;
        for _ in 0..100_000 {
            let da: [f64; 6] = std::array::from_fn(|_| rng.random_range(-delta..=delta));
            worst_random = worst_random.max((est_abs_wx(&mut s, &a, &da) - wx).abs());
        }
        // Rounding of eq. 2 is ~1e-15·(ρ|ω|²+|f|)/ρ/|ω_x|; allow 1e-12.
        assert!(worst_random <= exact + 1e-12, "wx={wx}: random {worst_random} > exact {exact}");
        assert!(worst_random <= paper, "wx={wx}: paper bound violated");

        let mut worst_pattern = 0.0f64;
        for bits in 0..64u32 {
            let da: [f64; 6] = std::array::from_fn(|i| if bits >> i & 1 == 1 { delta } else { -delta });
            worst_pattern = worst_pattern.max((est_abs_wx(&mut s, &a, &da) - wx).abs());
        }
        // The worst corner is the exact worst case, which is the tight bound
        // plus the second-order remainder.
        assert!((worst_pattern - exact).abs() <= 1e-12 + 1e-9 * exact, "wx={wx}: {worst_pattern} vs {exact}");
        assert!((worst_pattern - tight).abs() <= remainder + 1e-12);
        assert!(worst_pattern <= paper);
        println!(
            "wx={wx:5.2}: tight {tight:.4e}  exact {exact:.4e} (remainder {remainder:.2e})  \
             worst corner {worst_pattern:.4e}  worst random {worst_random:.4e}  paper {paper:.4e}"
        );
    }
}

#[test]
fn val_table1_reproduced() {
    let table = PAPER_TABLE1;
    let deltas: Vec<f64> = table.iter().map(|r| r.0).collect();
    let rows = table1(0.1, &deltas).unwrap();
    for (row, &(d, deg)) in rows.iter().zip(&table) {
        assert_eq!(row.delta_mps2, d);
        let ours = row.omega_min_min_rad_s.to_degrees();
        assert!((ours - deg).abs() <= 1e-3 * deg, "Δ={d}: {ours} vs {deg}");
    }
    assert!(table1(0.1, &[0.001, -1.0]).is_err());
}

#[test]
fn val_required_accuracy_eq7() {
    // Eq. 7 is the accuracy at which eq. 4 holds with equality at ω*.
    let (rho, w_star, dw) = (0.1, 2.0, 0.2);
    let d = required_accuracy(rho, w_star, dw).unwrap();
    assert!((d - 2.0 / 3.0 * 0.1 * 2.0 * 0.2).abs() < 1e-15);
    assert!((paper_rate_error_bound(d, rho, w_star).unwrap() - dw).abs() < 1e-12);
}

#[test]
fn val_closed_form_covariance_matches_monte_carlo() {
    // First-order Cov(ω) of the closed form (SPEC §3) against the Monte
    // Carlo scatter under white reading noise; the first-order theory holds
    // here since σ(ω_k²)/ω_k² ≲ 1e-3.
    use rand_distr::{Distribution, Normal};
    let (rho, sigma) = (0.1, 1e-3);
    let g = six_radial(rho);
    let w = Vector3::new(5.0, 3.0, -4.0);
    // Free fall (w_O = 0): a constant ω with a constant non-zero w_O in body
    // axes would not be a rigid motion (SPEC §8: d w_O/dt = −ω × w_O), and
    // the specific-force cue would rightly object.
    let clean = readings(&g, &Vector3::zeros(), &w, &Vector3::zeros());
    let mut s = ClosedFormSixRadial::builder(&g).reading_sigma(sigma).with_initial_rate(w).build().unwrap();
    let noise = Normal::new(0.0, sigma).unwrap();
    let mut rng = StdRng::seed_from_u64(11);
    let n = 20_000;
    let (mut se, mut rep) = (Vector3::zeros(), Vector3::zeros());
    for _ in 0..n {
        let a: Vec<f64> = clean.iter().map(|c| c + noise.sample(&mut rng)).collect();
        let sol = s.step(&a, 1e-3).unwrap();
        let e = sol.omega_ib_b - w;
        se += e.component_mul(&e);
        rep += sol.quality.omega_cov.diagonal();
    }
    let ratio = (rep / n as f64).map(f64::sqrt).component_div(&(se / n as f64).map(f64::sqrt));
    println!("closed form: reported σ/RMSE = {:.4} {:.4} {:.4}", ratio.x, ratio.y, ratio.z);
    for k in 0..3 {
        // Monte Carlo σ of an RMSE from 20 000 samples: 0.5 %.
        assert!((ratio[k] - 1.0).abs() < 0.05, "{k}: {}", ratio[k]);
    }
}
