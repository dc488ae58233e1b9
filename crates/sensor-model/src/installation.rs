//! Installation errors and their effect on the readings (SPEC §5, paper
//! eqs. 8–10).
//!
//! An element nominally at `r` sensing along `e = e(φ, θ)` is installed at
//! `r* = r + δr`, `|δr| ≤ Δρ`, along `e* = e(φ + δφ, θ + δθ)`,
//! `|δφ|, |δθ| ≤ δ`. To first order its reading moves by
//!
//! ```text
//! δA = <f, δe> + <ε × δr + ω × (ω × δr), e>
//! δe = e_θ δθ + sin θ e_φ δφ
//!    = (cos θ cos φ δθ − sin θ sin φ δφ, −sin θ δθ, cos θ sin φ δθ + sin θ cos φ δφ)
//! ```
//!
//! and for `|r| ≤ ρ` the worst case is
//! `|δA| ≤ √2 (|w_O| + ρ|ε| + 2ρ|ω|²) δ + (|ε| + 2|ω|²) Δρ`.
//!
//! ## Second-order remainder (ours, not in the paper)
//!
//! `f` is affine in the position, `f(r + δr) = f(r) + L δr` with
//! `L δr = ε × δr + ω × (ω × δr)`, so with `Δe = e* − e` the exact deviation is
//!
//! ```text
//! ΔA = <f, Δe> + <L δr, e> + <L δr, Δe>,   ΔA − δA = <f, Δe − δe> + <L δr, Δe>.
//! ```
//!
//! Along `g(t) = e(φ + t δφ, θ + t δθ)`: `|g'| = √(δθ² + sin²θ δφ²) ≤ √2 δ`,
//! so `|Δe| ≤ √2 δ`; `g'' = e_φφ δφ² + 2 e_φθ δφ δθ + e_θθ δθ²` with
//! `|e_φφ| = sin θ`, `|e_φθ| = |cos θ|`, `|e_θθ| = 1`, so
//! `|g''| ≤ (1 + sin θ + 2|cos θ|) δ² ≤ (1 + √5) δ²` and, by Taylor's
//! remainder, `|Δe − δe| ≤ ½ (1 + √5) δ²`. With `|f| ≤ |w_O| + ρ|ε| + ρ|ω|²`
//! and `|L δr| ≤ (|ε| + |ω|²) Δρ`:
//!
//! ```text
//! |ΔA − δA| ≤ R₂ = ½(1 + √5)(|w_O| + ρ|ε| + ρ|ω|²) δ² + √2 (|ε| + |ω|²) Δρ δ
//! ```
//!
//! hence `|ΔA| ≤ bound₁ + R₂` exactly (no neglected terms).

use crate::error::{SensorError, check_non_negative};
use crate::geometry::SensingElement;
use crate::measurement::{ArrayKinematics, ideal_reading};
use nalgebra::Vector3;

/// First-order change of the axis, `δe = e_θ δθ + sin θ e_φ δφ` (SPEC §5).
pub fn axis_change_first_order(element: &SensingElement, d_phi_rad: f64, d_theta_rad: f64) -> Vector3<f64> {
    let (phi, theta) = element.angles();
    let (st, ct) = theta.sin_cos();
    let (sp, cp) = phi.sin_cos();
    Vector3::new(
        ct * cp * d_theta_rad - st * sp * d_phi_rad,
        -st * d_theta_rad,
        ct * sp * d_theta_rad + st * cp * d_phi_rad,
    )
}

/// First-order reading deviation `δA = <f, δe> + <ε × δr + ω × (ω × δr), e>`
/// of SPEC §5, with `f` the specific force at the nominal position.
pub fn installation_deviation_first_order(
    element: &SensingElement,
    k: &ArrayKinematics,
    d_phi_rad: f64,
    d_theta_rad: f64,
    d_r_m: &Vector3<f64>,
) -> f64 {
    let f = k.specific_force_at(&element.position_m);
    let de = axis_change_first_order(element, d_phi_rad, d_theta_rad);
    let l_dr = k.epsilon_b.cross(d_r_m) + k.omega_ib_b.cross(&k.omega_ib_b.cross(d_r_m));
    f.dot(&de) + l_dr.dot(&element.axis)
}

/// Exact deviation: the reading of the installed element
/// ([`SensingElement::perturbed`]) minus the nominal reading.
pub fn installation_deviation_exact(
    element: &SensingElement,
    k: &ArrayKinematics,
    d_phi_rad: f64,
    d_theta_rad: f64,
    d_r_m: &Vector3<f64>,
) -> f64 {
    ideal_reading(&element.perturbed(d_phi_rad, d_theta_rad, *d_r_m), k) - ideal_reading(element, k)
}

/// Magnitudes that the worst case of SPEC §5 depends on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InstallationEnvelope {
    /// `|w_O|`, m/s².
    pub f_o_mps2: f64,
    /// `|ω|`, rad/s.
    pub omega_rad_s: f64,
    /// `|ε|`, rad/s².
    pub epsilon_rad_s2: f64,
    /// ρ: largest distance of an element from `O`, m.
    pub rho_m: f64,
}

/// The two coefficients of SPEC §5's bound,
/// `|δA| ≤ axis · δ + position · Δρ`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InstallationCoefficients {
    /// `√2 (|w_O| + ρ|ε| + 2ρ|ω|²)`, (m/s²)/rad.
    pub axis_mps2_per_rad: f64,
    /// `|ε| + 2|ω|²`, (m/s²)/m = 1/s².
    pub position_mps2_per_m: f64,
}

impl InstallationEnvelope {
    /// Validated envelope (every magnitude finite and non-negative).
    pub fn try_new(f_o_mps2: f64, omega_rad_s: f64, epsilon_rad_s2: f64, rho_m: f64) -> Result<Self, SensorError> {
        check_non_negative("f_o_mps2", f_o_mps2)?;
        check_non_negative("omega_rad_s", omega_rad_s)?;
        check_non_negative("epsilon_rad_s2", epsilon_rad_s2)?;
        check_non_negative("rho_m", rho_m)?;
        Ok(InstallationEnvelope { f_o_mps2, omega_rad_s, epsilon_rad_s2, rho_m })
    }

    /// Envelope of one instant's kinematics for an array of radius `rho_m`.
    pub fn of_kinematics(k: &ArrayKinematics, rho_m: f64) -> Result<Self, SensorError> {
        k.check_finite()?;
        Self::try_new(k.f_o_b.norm(), k.omega_ib_b.norm(), k.epsilon_b.norm(), rho_m)
    }

    /// The coefficients of SPEC §5. Paper's example (9.81 m/s², 32 rad/s,
    /// ε = 0, ρ = 0.01 m): 42.8 ≈ 43 and 2048.
    pub fn coefficients(&self) -> InstallationCoefficients {
        let w2 = self.omega_rad_s * self.omega_rad_s;
        InstallationCoefficients {
            axis_mps2_per_rad: std::f64::consts::SQRT_2
                * (self.f_o_mps2 + self.rho_m * self.epsilon_rad_s2 + 2.0 * self.rho_m * w2),
            position_mps2_per_m: self.epsilon_rad_s2 + 2.0 * w2,
        }
    }

    /// Second-order remainder `R₂` (module docs): `|ΔA − δA| ≤ R₂` for every
    /// element with `|r| ≤ ρ`, `|δφ|, |δθ| ≤ δ`, `|δr| ≤ Δρ`.
    pub fn second_order_remainder(&self, axis_error_rad: f64, position_error_m: f64) -> Result<f64, SensorError> {
        check_non_negative("axis_error_rad", axis_error_rad)?;
        check_non_negative("position_error_m", position_error_m)?;
        let w2 = self.omega_rad_s * self.omega_rad_s;
        let f_max = self.f_o_mps2 + self.rho_m * (self.epsilon_rad_s2 + w2);
        let golden = 0.5 * (1.0 + 5f64.sqrt());
        Ok(golden * f_max * axis_error_rad * axis_error_rad
            + std::f64::consts::SQRT_2 * (self.epsilon_rad_s2 + w2) * position_error_m * axis_error_rad)
    }

    /// Rigorous bound on the exact deviation: SPEC §5's first-order bound
    /// plus [`Self::second_order_remainder`].
    pub fn exact_bound(&self, axis_error_rad: f64, position_error_m: f64) -> Result<f64, SensorError> {
        Ok(self.coefficients().first_order_bound(axis_error_rad, position_error_m)?
            + self.second_order_remainder(axis_error_rad, position_error_m)?)
    }
}

impl InstallationCoefficients {
    /// `axis · δ + position · Δρ` (SPEC §5).
    pub fn first_order_bound(&self, axis_error_rad: f64, position_error_m: f64) -> Result<f64, SensorError> {
        check_non_negative("axis_error_rad", axis_error_rad)?;
        check_non_negative("position_error_m", position_error_m)?;
        Ok(self.axis_mps2_per_rad * axis_error_rad + self.position_mps2_per_m * position_error_m)
    }

    /// Largest δ (with Δρ = 0) whose first-order bound stays within
    /// `budget_mps2` (e.g. eq. 7's `Δ_A^max,max`); infinite when the axis
    /// coefficient is zero.
    pub fn allowed_axis_error_rad(&self, budget_mps2: f64) -> Result<f64, SensorError> {
        check_non_negative("budget_mps2", budget_mps2)?;
        Ok(safe_div(budget_mps2, self.axis_mps2_per_rad))
    }

    /// Largest Δρ (with δ = 0) whose first-order bound stays within
    /// `budget_mps2`; infinite when the position coefficient is zero.
    pub fn allowed_position_error_m(&self, budget_mps2: f64) -> Result<f64, SensorError> {
        check_non_negative("budget_mps2", budget_mps2)?;
        Ok(safe_div(budget_mps2, self.position_mps2_per_m))
    }
}

fn safe_div(budget: f64, coefficient: f64) -> f64 {
    if coefficient > 0.0 { budget / coefficient } else { f64::INFINITY }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::ArrayGeometry;
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};

    #[test]
    fn val_paper_example_coefficients_43_and_2048() {
        // SPEC §5: |w_O| = 9.81, |ω| = 32, ε = 0, ρ = 0.01 → 43 δ + 2048 Δρ.
        let c = InstallationEnvelope::try_new(9.81, 32.0, 0.0, 0.01).unwrap().coefficients();
        // √2 · (9.81 + 2 · 0.01 · 1024) = √2 · 30.29 = 42.836…, the paper's 43.
        assert!((c.axis_mps2_per_rad - std::f64::consts::SQRT_2 * 30.29).abs() < 1e-12);
        assert_eq!(c.axis_mps2_per_rad.round(), 43.0);
        assert_eq!(c.position_mps2_per_m, 2048.0);
        // Inversion: a budget of 0.01 m/s² allows δ ≈ 2.3e-4 rad or Δρ ≈ 4.9 µm.
        let d = c.allowed_axis_error_rad(0.01).unwrap();
        let r = c.allowed_position_error_m(0.01).unwrap();
        assert!((c.first_order_bound(d, 0.0).unwrap() - 0.01).abs() < 1e-15);
        assert!((c.first_order_bound(0.0, r).unwrap() - 0.01).abs() < 1e-15);
        assert!((r - 0.01 / 2048.0).abs() < 1e-18);
        assert!(c.allowed_axis_error_rad(-1.0).is_err());
        let still = InstallationEnvelope::try_new(0.0, 0.0, 0.0, 0.01).unwrap().coefficients();
        assert_eq!(still.allowed_position_error_m(0.01).unwrap(), f64::INFINITY);
        assert!(InstallationEnvelope::try_new(f64::NAN, 0.0, 0.0, 0.01).is_err());
    }

    #[test]
    fn val_first_order_matches_hand_case() {
        // +x sensor (φ = 0, θ = π/2): δe = (0, −δθ, δφ). Under f = (0, 3, 4)
        // with no rotation, δA = −3 δθ + 4 δφ.
        let el = SensingElement { position_m: Vector3::new(0.01, 0.0, 0.0), axis: Vector3::x() };
        let k = ArrayKinematics { f_o_b: Vector3::new(0.0, 3.0, 4.0), ..Default::default() };
        let da = installation_deviation_first_order(&el, &k, 1e-3, 2e-3, &Vector3::zeros());
        assert!((da - (-3.0 * 2e-3 + 4.0 * 1e-3)).abs() < 1e-15);
        // Pure spin about z, radial shift δr = (d, 0, 0): δA = −|ω|² d.
        let k = ArrayKinematics { omega_ib_b: Vector3::new(0.0, 0.0, 10.0), ..Default::default() };
        let da = installation_deviation_first_order(&el, &k, 0.0, 0.0, &Vector3::new(1e-4, 0.0, 0.0));
        assert!((da + 100.0 * 1e-4).abs() < 1e-15);
    }

    fn in_ball(rng: &mut StdRng, radius: f64) -> Vector3<f64> {
        loop {
            let v = Vector3::from_fn(|_, _| rng.random_range(-1.0..=1.0));
            if v.norm_squared() <= 1.0 {
                return radius * v;
            }
        }
    }

    /// Worst `|ΔA| / (bound₁ + R₂)` over `draws` random kinematics × every
    /// element of `g`, asserting on the way that `|ΔA| ≤ bound₁ + R₂` and
    /// `|ΔA − δA| ≤ R₂`. Kinematics: |w_O| ≤ 20 m/s², |ω| ≤ 40 rad/s,
    /// |ε| ≤ 2000 rad/s². Slack 1e-12 m/s² for rounding: two readings of at
    /// most ~60 m/s² and the first-order sum, each to a few ulp ≈ 1e-14.
    fn monte_carlo(g: &ArrayGeometry, draws: usize, delta: f64, d_rho: f64, seed: u64) -> f64 {
        let rho = g.max_radius_m();
        let mut rng = StdRng::seed_from_u64(seed);
        let slack = 1e-12;
        let mut worst_ratio: f64 = 0.0;
        for _ in 0..draws {
            let k = ArrayKinematics {
                f_o_b: in_ball(&mut rng, 20.0),
                omega_ib_b: in_ball(&mut rng, 40.0),
                epsilon_b: in_ball(&mut rng, 2000.0),
            };
            let env = InstallationEnvelope::of_kinematics(&k, rho).unwrap();
            let bound1 = env.coefficients().first_order_bound(delta, d_rho).unwrap();
            let r2 = env.second_order_remainder(delta, d_rho).unwrap();
            for el in g.elements() {
                let d_phi = rng.random_range(-delta..=delta);
                let d_theta = rng.random_range(-delta..=delta);
                let d_r = in_ball(&mut rng, d_rho);
                let exact = installation_deviation_exact(el, &k, d_phi, d_theta, &d_r);
                let first = installation_deviation_first_order(el, &k, d_phi, d_theta, &d_r);
                assert!(exact.abs() <= bound1 + r2 + slack, "exact {exact} > {bound1} + {r2}");
                assert!((exact - first).abs() <= r2 + slack, "remainder {} > {r2}", (exact - first).abs());
                worst_ratio = worst_ratio.max(exact.abs() / (bound1 + r2));
            }
        }
        worst_ratio
    }

    #[test]
    fn val_installation_monte_carlo_within_bound() {
        // 10⁵ draws per tolerance setting on the paper's array (ρ = 0.01 m);
        // the large setting makes R₂ a visible share of the bound.
        let paper = ArrayGeometry::six_radial(0.01).unwrap();
        for (delta, d_rho) in [(1e-3, 1e-4), (0.05, 2e-3)] {
            let worst = monte_carlo(&paper, 100_000, delta, d_rho, 20261214);
            eprintln!("six radial, δ = {delta}, Δρ = {d_rho}: worst |ΔA| / bound = {worst:.3}");
            // The bound is not vacuous: the worst draw reaches a fair part of it.
            assert!(worst > 0.2, "worst ratio {worst}");
        }
        // Axes off the coordinate planes exercise every term of δe.
        for g in [ArrayGeometry::six_face_diagonal(0.01).unwrap(), ArrayGeometry::tetrahedron_triads(0.01).unwrap()] {
            let worst = monte_carlo(&g, 20_000, 0.05, 2e-3, 7);
            eprintln!("{} elements, δ = 0.05, Δρ = 2e-3: worst |ΔA| / bound = {worst:.3}", g.len());
        }
    }

    #[test]
    fn val_first_order_error_is_second_order() {
        // Shrinking (δφ, δθ, δr) by 2 shrinks ΔA − δA by 4 (within 10 %)
        // once h is small enough for the cubic term to be negligible.
        let g = ArrayGeometry::six_radial(0.01).unwrap();
        let k = ArrayKinematics {
            f_o_b: Vector3::new(3.0, -9.0, 2.0),
            omega_ib_b: Vector3::new(10.0, 20.0, -15.0),
            epsilon_b: Vector3::new(500.0, -200.0, 100.0),
        };
        for el in g.elements() {
            let resid = |h: f64| {
                let (dp, dt, dr) = (0.7 * h, -0.4 * h, Vector3::new(0.3, -0.2, 0.5) * 0.01 * h);
                installation_deviation_exact(el, &k, dp, dt, &dr)
                    - installation_deviation_first_order(el, &k, dp, dt, &dr)
            };
            let (a, b) = (resid(1e-3), resid(5e-4));
            assert!(a.abs() > 1e-10, "residual too small to test: {a}");
            assert!((a / b - 4.0).abs() < 0.4, "ratio {}", a / b);
        }
    }
}
