//! Classical coning: each attitude algorithm's measured drift against the
//! drift derived for it analytically.
//!
//! # The motion
//!
//! `q(t) = R_x(Ωt) R_y(β) R_x(−Ωt)`: the body x axis describes a cone of
//! half-angle β about the inertial x axis at Ω rad/s while the attitude stays
//! periodic. Its body rate is
//!
//! ```text
//! ω_b(t) = Ω (cos β − 1,  −sin β sin Ωt,  sin β cos Ωt)
//! ```
//!
//! (from `ω_b = 2 q⁻¹ q̇`, checked numerically below): an axial rate plus a
//! transverse rate of magnitude `b = Ω sin β` turning at Ω. Increments are
//! closed-form: `Δθ = (Ω (cos β − 1) h, sin β (cos Ωt_k − cos Ωt_{k−1}),
//! sin β (sin Ωt_k − sin Ωt_{k−1}))`.
//!
//! # The analytic drift (to order β², with `λ = Ωh`)
//!
//! Write transverse vectors as complex numbers `y + i z`, so that
//! `(u × v)_x = Im(ū v)`. Per step the true rotation vector's x component is
//! `Δθ_x + c` with the coning term `c = ½∫ α × ω = (b²/2Ω²)(λ − sin λ)`.
//! An algorithm whose rotation vector errs by `δ` per step accumulates the
//! navigation-frame error `ε_k = ε_{k−1} + C_nb(t_k) J_r(φ_k) δ_k`, where
//! `J_r(φ) ≈ I − ½[φ×]` and `C_nb(t_k) ≈ I + β[n_k×]` with
//! `n_k = e^{iΩt_k}` (the cone's tilt axis). Its x component grows at
//!
//! ```text
//! drift = ( δ_x − ½ Im(φ̄_⊥ δ_⊥) + β Im(n̄_k δ_⊥) ) / h      (the same every step)
//! ```
//!
//! * increment algorithms (`Δθ` exact, so `δ_⊥ = O(β³)`): `δ_x = ĉ − c` with
//!   `L = |Δθ_⊥|² = (4b²/Ω²) sin²(λ/2)` and successive increments `λ` apart:
//!   one-sample `ĉ = 0`; two-sample `ĉ = L sin λ / 12`; three-sample
//!   `ĉ = L (7/60 sin λ − 1/60 sin 2λ)`.
//!   (The three-sample coefficients: requiring `Σ c_j sin jλ =
//!   (λ − sin λ)/(4(1 − cos λ)) = λ/12 + λ³/360 + O(λ⁵)` gives
//!   `c₁ + 2c₂ = 1/12`, `c₁ + 8c₂ = −1/60`, so `c₁ = 7/60`, `c₂ = −1/60`.)
//! * rate algorithms: `δ_⊥` is the quadrature error of `Δθ̂_⊥` from the
//!   interpolated samples and `ĉ` the coning term of the interpolating
//!   polynomial; both follow in closed form from the samples below.

use abins_attitude::rotation::rotation_vector_from_quat;
use abins_attitude::{GyroAttitude, IncrementAlgorithm, IncrementSample, NavFrameRate, RateAlgorithm, RateSample};
use nalgebra::{UnitQuaternion, Vector3};

#[derive(Clone, Copy)]
struct Coning {
    omega: f64,
    beta: f64,
}

/// Complex numbers as (re, im) for the transverse-plane algebra.
#[derive(Clone, Copy, Debug)]
struct C(f64, f64);
impl C {
    fn expi(phase: f64) -> C {
        C(phase.cos(), phase.sin())
    }
    fn scale(self, k: f64) -> C {
        C(self.0 * k, self.1 * k)
    }
    fn add(self, o: C) -> C {
        C(self.0 + o.0, self.1 + o.1)
    }
    fn sub(self, o: C) -> C {
        C(self.0 - o.0, self.1 - o.1)
    }
    /// Im(conj(self) * o) = (self × o)_x.
    fn cross(self, o: C) -> f64 {
        self.0 * o.1 - self.1 * o.0
    }
}

impl Coning {
    fn q_nb(&self, t: f64) -> UnitQuaternion<f64> {
        let a = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), self.omega * t);
        let b = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), self.beta);
        a * b * a.inverse()
    }
    fn rate(&self, t: f64) -> Vector3<f64> {
        let (w, (sb, cb)) = (self.omega, self.beta.sin_cos());
        Vector3::new(w * (cb - 1.0), -w * sb * (w * t).sin(), w * sb * (w * t).cos())
    }
    fn increment(&self, t0: f64, t1: f64) -> Vector3<f64> {
        let (w, (sb, cb)) = (self.omega, self.beta.sin_cos());
        Vector3::new(
            w * (cb - 1.0) * (t1 - t0),
            sb * ((w * t1).cos() - (w * t0).cos()),
            sb * ((w * t1).sin() - (w * t0).sin()),
        )
    }
    /// Transverse rate at time t as a complex number (y + i z).
    fn rate_perp(&self, t: f64) -> C {
        // (−sin Ωt, cos Ωt) = e^{i(Ωt + π/2)}
        C::expi(self.omega * t + std::f64::consts::FRAC_PI_2).scale(self.omega * self.beta.sin())
    }
    fn b(&self) -> f64 {
        self.omega * self.beta.sin()
    }
    /// True coning term per step, (b²/2Ω²)(λ − sin λ).
    fn true_coning(&self, h: f64) -> f64 {
        let lam = self.omega * h;
        self.b().powi(2) / (2.0 * self.omega.powi(2)) * (lam - lam.sin())
    }
}

/// Measured x drift (rad/s): least-squares slope of the nav-frame error's x component.
fn measured_drift(times: &[f64], errors_x: &[f64]) -> f64 {
    let n = times.len() as f64;
    let (mt, me) = (times.iter().sum::<f64>() / n, errors_x.iter().sum::<f64>() / n);
    let sxy: f64 = times.iter().zip(errors_x).map(|(t, e)| (t - mt) * (e - me)).sum();
    let sxx: f64 = times.iter().map(|t| (t - mt).powi(2)).sum();
    sxy / sxx
}

fn nav_error_x(truth: &UnitQuaternion<f64>, est: &UnitQuaternion<f64>) -> f64 {
    rotation_vector_from_quat(&(est * truth.inverse())).x
}

fn run_increments(c: Coning, h: f64, steps: usize, alg: IncrementAlgorithm) -> f64 {
    let mut att = GyroAttitude::from_increments(c.q_nb(0.0), NavFrameRate::Inertial, alg);
    let (mut ts, mut es) = (Vec::new(), Vec::new());
    att.push_increment(&IncrementSample { time_s: 0.0, ..Default::default() }).unwrap();
    for k in 1..=steps {
        let (t0, t1) = ((k - 1) as f64 * h, k as f64 * h);
        let s = IncrementSample { time_s: t1, dtheta_b: c.increment(t0, t1), dv_b: Vector3::zeros() };
        let q = att.push_increment(&s).unwrap();
        ts.push(t1);
        es.push(nav_error_x(&c.q_nb(t1), &q));
    }
    measured_drift(&ts, &es)
}

fn run_rates(c: Coning, h: f64, steps: usize, alg: RateAlgorithm) -> f64 {
    let mut att = GyroAttitude::with_rate_algorithm(c.q_nb(0.0), NavFrameRate::Inertial, alg);
    let (mut ts, mut es) = (Vec::new(), Vec::new());
    for k in 0..=steps {
        let t = k as f64 * h;
        let q = att.push_rate(&RateSample { time_s: t, omega_ib_b: c.rate(t), f_b: Vector3::zeros() }).unwrap();
        ts.push(t);
        es.push(nav_error_x(&c.q_nb(t), &q));
    }
    measured_drift(&ts, &es)
}

/// Analytic drift of the increment algorithms: (ĉ − c)/h.
fn analytic_increment_drift(c: Coning, h: f64, alg: IncrementAlgorithm) -> f64 {
    let lam = c.omega * h;
    let l = 4.0 * c.b().powi(2) / c.omega.powi(2) * (lam / 2.0).sin().powi(2);
    let c_hat = match alg {
        IncrementAlgorithm::OneSample => 0.0,
        IncrementAlgorithm::TwoSample => l * lam.sin() / 12.0,
        IncrementAlgorithm::ThreeSample => l * (7.0 / 60.0 * lam.sin() - 1.0 / 60.0 * (2.0 * lam).sin()),
    };
    (c_hat - c.true_coning(h)) / h
}

/// Analytic drift of the rate algorithms at a representative step k.
fn analytic_rate_drift(c: Coning, h: f64, alg: RateAlgorithm) -> f64 {
    let tk = 10.0 * h; // any step: the result does not depend on it
    let (w0, w1, w2) = (c.rate_perp(tk), c.rate_perp(tk - h), c.rate_perp(tk - 2.0 * h));
    // Interpolating polynomial about t_{k-1} in u = (t - t_{k-1})/h, values scaled by h:
    // linear: A0 = w1 h, A1 = (w0 - w1) h; quadratic adds A1 = (w0 - w2) h/2, A2 = (w0 - 2 w1 + w2) h/2.
    let (a0, a1, a2) = match alg {
        RateAlgorithm::Linear => (w1.scale(h), w0.sub(w1).scale(h), C(0.0, 0.0)),
        RateAlgorithm::Quadratic => {
            (w1.scale(h), w0.sub(w2).scale(h / 2.0), w0.sub(w1.scale(2.0)).add(w2).scale(h / 2.0))
        }
    };
    // Estimated transverse increment and coning term of the polynomial (x component).
    let dtheta_hat = a0.add(a1.scale(0.5)).add(a2.scale(1.0 / 3.0));
    let c_hat = 0.5 * (a0.cross(a1) / 6.0 + a0.cross(a2) / 6.0 + a1.cross(a2) / 30.0);
    // Exact transverse increment: ∫ b e^{i(Ωt+π/2)} dt = (b/(iΩ)) (e^{iψ_k} − e^{iψ_{k−1}}).
    let psi = |t: f64| c.omega * t + std::f64::consts::FRAC_PI_2;
    let diff = C::expi(psi(tk)).sub(C::expi(psi(tk - h)));
    let dtheta = C(diff.1, -diff.0).scale(c.b() / c.omega); // divide by i
    let delta_perp = dtheta_hat.sub(dtheta);
    let n_k = C::expi(c.omega * tk);
    let delta_x = c_hat - c.true_coning(h);
    (delta_x - 0.5 * dtheta.cross(delta_perp) + c.beta * n_k.cross(delta_perp)) / h
}

#[test]
fn val_coning_body_rate_formula_matches_the_attitude() {
    // 2 q⁻¹ dq/dt by a central difference (error ~ h² |q'''| ~ 1e-10 here).
    let c = Coning { omega: 30.0, beta: 0.3 };
    for t in [0.0, 0.123, 1.7] {
        let h = 1e-6;
        let dq = (c.q_nb(t + h).into_inner() - c.q_nb(t - h).into_inner()) / (2.0 * h);
        let w = (c.q_nb(t).into_inner().conjugate() * dq * 2.0).imag();
        assert!((w - c.rate(t)).norm() < 1e-6 * c.omega, "t = {t}: {w} vs {}", c.rate(t));
        // Increments are the integral of the rate (Simpson on a fine grid, error ~1e-13).
        let n = 2000;
        let hh = 0.01 / n as f64;
        let mut s = c.rate(t) + c.rate(t + 0.01);
        for i in 1..n {
            s += c.rate(t + i as f64 * hh) * if i % 2 == 1 { 4.0 } else { 2.0 };
        }
        assert!((s * hh / 3.0 - c.increment(t, t + 0.01)).norm() < 1e-12);
    }
}

/// Each algorithm's drift agrees with its analytic drift within 10 %.
/// β = 1° keeps the neglected O(β²) relative terms near 3e-4; λ = 0.3 and 0.5
/// keep every drift far above the rounding floor (~1e-15 rad/step).
#[test]
fn val_coning_drift_matches_the_analytic_drift_for_every_algorithm() {
    let h = 0.01;
    let steps = 4000;
    for lam in [0.3, 0.5] {
        let c = Coning { omega: lam / h, beta: 1f64.to_radians() };
        for alg in [IncrementAlgorithm::OneSample, IncrementAlgorithm::TwoSample, IncrementAlgorithm::ThreeSample] {
            let measured = run_increments(c, h, steps, alg);
            let analytic = analytic_increment_drift(c, h, alg);
            let rel = (measured - analytic).abs() / analytic.abs();
            println!("λ = {lam}: {alg:?}: measured {measured:.4e} rad/s, analytic {analytic:.4e} rad/s, rel {rel:.2e}");
            assert!(rel < 0.10, "{alg:?} at λ = {lam}: measured {measured:e}, analytic {analytic:e}");
        }
        for alg in [RateAlgorithm::Linear, RateAlgorithm::Quadratic] {
            let measured = run_rates(c, h, steps, alg);
            let analytic = analytic_rate_drift(c, h, alg);
            let rel = (measured - analytic).abs() / analytic.abs();
            println!(
                "λ = {lam}: rates {alg:?}: measured {measured:.4e} rad/s, analytic {analytic:.4e} rad/s, rel {rel:.2e}"
            );
            assert!(rel < 0.10, "rates {alg:?} at λ = {lam}: measured {measured:e}, analytic {analytic:e}");
        }
    }
}

/// The ordering the analysis predicts: three-sample beats two-sample beats
/// one-sample by orders of magnitude at small λ.
#[test]
fn val_coning_algorithms_rank_as_predicted() {
    let h = 0.01;
    let c = Coning { omega: 0.2 / h, beta: 1f64.to_radians() };
    let one = analytic_increment_drift(c, h, IncrementAlgorithm::OneSample).abs();
    let two = analytic_increment_drift(c, h, IncrementAlgorithm::TwoSample).abs();
    let three = analytic_increment_drift(c, h, IncrementAlgorithm::ThreeSample).abs();
    assert!(one > 50.0 * two && two > 20.0 * three, "{one:e} {two:e} {three:e}");
}
