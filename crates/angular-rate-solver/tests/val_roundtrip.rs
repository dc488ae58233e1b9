//! Round trips motion → readings (SPEC §2) → solver → motion.

mod common;

use abins_angular_rate::{ClosedFormSixRadial, LeastSquares, RateSolver, Recursive};
use common::*;
use nalgebra::Vector3;
use proptest::prelude::*;

fn vec3(range: f64) -> impl Strategy<Value = Vector3<f64>> {
    (-range..range, -range..range, -range..range).prop_map(|(x, y, z)| Vector3::new(x, y, z))
}

/// Components with |ω_k| >= 0.05 rad/s (a sign exists to recover).
fn rate() -> impl Strategy<Value = Vector3<f64>> {
    let c = prop_oneof![0.05..50.0f64, -50.0..-0.05f64];
    (c.clone(), c.clone(), c).prop_map(|(x, y, z)| Vector3::new(x, y, z))
}

#[test]
fn val_motions_match_their_attitude() {
    let p = Projectile { spin: 31.4, precession: 3.0, theta0: 0.5 };
    let tb = Tumble { a: 8.0, b: 5.0, c: 3.0 };
    let sw = Swing { axis: Vector3::new(1.0, 2.0, 0.5), theta0: 1.0, nu: 12.0 };
    for &t in &[0.0, 0.37, 1.9, 4.2] {
        let w = numeric_rate(|t| sw.attitude(t), t);
        assert!((w - sw.truth(t).w).norm() < 1e-6, "swing rate at {t}");
        let w = numeric_rate(|t| p.attitude(t), t);
        assert!((w - p.truth(t).w).norm() < 1e-6, "projectile rate at {t}");
        let w = numeric_rate(|t| tb.attitude(t), t);
        assert!((w - tb.truth(t).w).norm() < 1e-6, "tumble rate at {t}");
        let h = 1e-5;
        let e = (p.truth(t + h).w - p.truth(t - h).w) / (2.0 * h);
        assert!((e - p.truth(t).eps).norm() < 1e-5, "projectile eps at {t}");
        let e = (tb.truth(t + h).w - tb.truth(t - h).w) / (2.0 * h);
        assert!((e - tb.truth(t).eps).norm() < 1e-5, "tumble eps at {t}");
    }
}

#[test]
fn val_readings_match_sensor_model() {
    // Our paper-form eq. 1 against the sensor-model crate's f_i form.
    let g = triads(&box_corners(0.02, 0.03, 0.01));
    let k = abins_sensor_model::ArrayKinematics {
        f_o_b: Vector3::new(0.3, -9.8, 1.0),
        omega_ib_b: Vector3::new(3.0, -1.0, 7.0),
        epsilon_b: Vector3::new(-20.0, 5.0, 1.0),
    };
    let mut out = vec![0.0; g.len()];
    abins_sensor_model::ideal_readings(&g, &k, &mut out).unwrap();
    let ours = readings(&g, &k.f_o_b, &k.omega_ib_b, &k.epsilon_b);
    for (a, b) in out.iter().zip(&ours) {
        assert!((a - b).abs() < 1e-12);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Exact on ideal data; sign from a prior that is only right in sign.
    #[test]
    fn val_closed_form_round_trip(w in rate(), f in vec3(50.0), eps in vec3(500.0), rho in 0.01..0.5f64) {
        let g = six_radial(rho);
        let a = readings(&g, &f, &w, &eps);
        let prior = w.map(|x| x.signum() * 1.0);
        let mut s = ClosedFormSixRadial::builder(&g).with_initial_rate(prior).build().unwrap();
        let sol = s.step(&a, 1e-3).unwrap();
        // Cancellation in eq. 2 costs about eps·(|f| + ρ|ω|²)/ρ on ω_k²,
        // i.e. that over 2|ω_k| on ω_k: far below 1e-9 relative here.
        for k in 0..3 {
            prop_assert!((sol.omega_ib_b[k] - w[k]).abs() <= 1e-9 * w[k].abs(),
                "k={} est={} true={}", k, sol.omega_ib_b[k], w[k]);
        }
        prop_assert!((sol.f_o_b - f).norm() <= 1e-12 * (1.0 + f.norm() + rho * w.norm_squared()));
        prop_assert!(sol.epsilon_b.is_none());
    }

    /// Least squares on an off-centre, anisotropic box of triads.
    #[test]
    fn val_least_squares_round_trip(w in vec3(50.0), f in vec3(50.0), eps in vec3(500.0),
                                    off in vec3(0.05), hx in 0.01..0.1f64) {
        let pos: Vec<_> = box_corners(hx, 0.03, 0.02).into_iter().map(|p| p + off).collect();
        let g = triads(&pos);
        let a = readings(&g, &f, &w, &eps);
        let mut s = LeastSquares::builder(&g).with_initial_rate(w * 0.5 + Vector3::new(0.0, 0.0, 1e-3)).build().unwrap();
        let sol = s.step(&a, 1e-3).unwrap();
        // Conditioning of the equilibrated 24 × 12 system is O(10²); the
        // readings carry O(|f| + |ε|r + |ω|²r) with rounding 1e-16 of that.
        let scale = 1.0 + w.norm();
        prop_assert!((sol.omega_ib_b - w).norm() <= 1e-9 * scale, "{} vs {}", sol.omega_ib_b, w);
        prop_assert!((sol.epsilon_b.unwrap() - eps).norm() <= 1e-9 * (1.0 + eps.norm() + w.norm_squared()));
        prop_assert!((sol.f_o_b - f).norm() <= 1e-9 * (1.0 + f.norm() + w.norm_squared()));
    }

    /// The recursive estimator converges to the truth on noise-free data
    /// with constant ω (ε = 0), from a prior 10 % off.
    #[test]
    fn val_recursive_converges(w in rate(), f in vec3(20.0)) {
        let g = triads(&box_corners(0.03, 0.03, 0.03));
        let a = readings(&g, &f, &w, &Vector3::zeros());
        let mut s = Recursive::builder(&g).reading_sigma(1e-3).with_initial_rate(w * 1.1).build().unwrap();
        let mut sol = s.step(&a, 1e-3).unwrap();
        for _ in 0..50 {
            sol = s.step(&a, 1e-3).unwrap();
        }
        prop_assert!((sol.omega_ib_b - w).norm() <= 1e-8 * (1.0 + w.norm()), "{} vs {}", sol.omega_ib_b, w);
        prop_assert!(sol.epsilon_b.unwrap().norm() <= 1e-6 * (1.0 + w.norm_squared()));
        prop_assert!((sol.f_o_b - f).norm() <= 1e-8 * (1.0 + f.norm() + w.norm_squared()));
    }
}
