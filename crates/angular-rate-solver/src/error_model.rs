//! Error model of the six-radial rate estimate (SPEC §4, paper eqs. 3–7).
//!
//! `Δ` is the bound `Δ_A^max` on each reading's total error (m/s²), `ρ`
//! the array radius (m), rates in rad/s. Two first-order bounds exist and
//! every function says which it uses:
//!
//! - the paper's (eq. 3) `3Δ/(2ρ|ω_x|)`, used by eqs. 4–7 and Table 1;
//! - the tight one `3Δ/(4ρ|ω_x|)` (SPEC §4: `|δ(ω_x²)| ≤ 3Δ/(2ρ)`, reached by
//!   the worst of the 2⁶ sign patterns).
//!
//! The functions return `Err(InvalidParameter)` for non-finite or
//! non-positive inputs instead of producing NaN.

use crate::SolverError;
use crate::common::positive;

/// Paper's first-order bound on `|δω_x|` (SPEC §4, eq. 3):
/// `3Δ / (2ρ|ω_x|)`, rad/s.
pub fn paper_rate_error_bound(delta_mps2: f64, rho_m: f64, omega_x_rad_s: f64) -> Result<f64, SolverError> {
    let (d, r, w) = checked(delta_mps2, rho_m, omega_x_rad_s.abs())?;
    Ok(3.0 * d / (2.0 * r * w))
}

/// Tight first-order bound on `|δω_x|` (SPEC §4): `3Δ / (4ρ|ω_x|)`, rad/s,
/// half the paper's.
pub fn tight_rate_error_bound(delta_mps2: f64, rho_m: f64, omega_x_rad_s: f64) -> Result<f64, SolverError> {
    let (d, r, w) = checked(delta_mps2, rho_m, omega_x_rad_s.abs())?;
    Ok(3.0 * d / (4.0 * r * w))
}

/// Exact worst case of `|δω_x|` given `|δ(ω_x²)| ≤ 3Δ/(2ρ)` (the tight
/// bound without linearisation): with `q = 3Δ/(2ρ)`,
/// `max(|ω_x| − sqrt(max(ω_x² − q, 0)), sqrt(ω_x² + q) − |ω_x|)`; the first
/// (downward) branch dominates, and exceeds the first-order
/// `q/(2|ω_x|)` by the remainder `q²/(8|ω_x|³) + O(q³/|ω_x|⁵)`.
pub fn exact_rate_error_bound(delta_mps2: f64, rho_m: f64, omega_x_rad_s: f64) -> Result<f64, SolverError> {
    let (d, r, w) = checked(delta_mps2, rho_m, omega_x_rad_s.abs())?;
    let q = 3.0 * d / (2.0 * r);
    let down = w - (w * w - q).max(0.0).sqrt();
    let up = (w * w + q).sqrt() - w;
    Ok(down.max(up))
}

/// Minimum `|ω_x|` for an allowed error `Δω*` with the paper's bound
/// (SPEC §4, eq. 4): `3Δ / (2ρΔω*)`, rad/s.
pub fn min_rate_for_error(delta_mps2: f64, rho_m: f64, allowed_error_rad_s: f64) -> Result<f64, SolverError> {
    let (d, r, e) = checked(delta_mps2, rho_m, allowed_error_rad_s)?;
    Ok(3.0 * d / (2.0 * r * e))
}

/// The curve of eq. 5 (SPEC §4): `ω_min(Δω*) = max(3Δ/(2ρΔω*), 2Δω*)`,
/// the least rate at which the error is at most `Δω*` and at most half the
/// rate; rad/s.
pub fn min_rate_curve(delta_mps2: f64, rho_m: f64, allowed_error_rad_s: f64) -> Result<f64, SolverError> {
    let e = allowed_error_rad_s;
    Ok(min_rate_for_error(delta_mps2, rho_m, e)?.max(2.0 * e))
}

/// The minimiser of eq. 5: `Δω** = sqrt(3Δ/(4ρ))`, rad/s (SPEC §4).
pub fn optimal_allowed_error(delta_mps2: f64, rho_m: f64) -> Result<f64, SolverError> {
    let (d, r, _) = checked(delta_mps2, rho_m, 1.0)?;
    Ok((3.0 * d / (4.0 * r)).sqrt())
}

/// Eq. 6 (SPEC §4): `ω_min,min = sqrt(3Δ/ρ)`, rad/s, the least rate at
/// which the accelerometric estimate is useful at all.
pub fn min_min_rate(delta_mps2: f64, rho_m: f64) -> Result<f64, SolverError> {
    let (d, r, _) = checked(delta_mps2, rho_m, 1.0)?;
    Ok((3.0 * d / r).sqrt())
}

/// Eq. 7 (SPEC §4): the largest admissible total accelerometer error,
/// `Δ_A^max,max = (2/3) ρ ω* Δω_max`, m/s², for an object always turning at
/// least at `ω*` with an allowed error `Δω_max ≤ ω*/2`
/// (`InvalidParameter` if `Δω_max > ω*/2`, where eq. 7 does not apply).
pub fn required_accuracy(rho_m: f64, min_rate_rad_s: f64, allowed_error_rad_s: f64) -> Result<f64, SolverError> {
    let (r, w, e) = checked(rho_m, min_rate_rad_s, allowed_error_rad_s)?;
    if e > 0.5 * w {
        return Err(SolverError::InvalidParameter {
            name: "allowed_error_rad_s",
            value: e,
            expected: "<= min_rate_rad_s / 2",
        });
    }
    Ok(2.0 / 3.0 * r * w * e)
}

/// The region of effective use (SPEC §4, Fig. 3): true when the point
/// `(Δω*, |ω|)` lies on or above the curve of eq. 5 (paper's bound).
/// Invalid inputs give `false`.
pub fn in_effective_use_region(delta_mps2: f64, rho_m: f64, allowed_error_rad_s: f64, omega_rad_s: f64) -> bool {
    min_rate_curve(delta_mps2, rho_m, allowed_error_rad_s).is_ok_and(|m| omega_rad_s.abs() >= m)
}

/// One row of the paper's Table 1 (SPEC §4).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Table1Row {
    /// Accelerometer error bound `Δ_A^max`, m/s².
    pub delta_mps2: f64,
    /// `ω_min,min = sqrt(3Δ/ρ)` (eq. 6), rad/s.
    pub omega_min_min_rad_s: f64,
}

/// The paper's Table 1 as published (SPEC §4, ρ = 0.1 m): `Δ_A^max` in
/// m/s² and `ω_min,min` in deg/s, rounded as printed. The first column is
/// what `abins bounds` tabulates by default; the second is the independent
/// reference the tests check [`table1`] against.
#[allow(clippy::approx_constant)] // 3.14 deg/s is the paper's number, not π
pub const PAPER_TABLE1: [(f64, f64); 10] = [
    (0.0001, 3.14),
    (0.00025, 4.96),
    (0.0005, 7.02),
    (0.001, 9.93),
    (0.0025, 15.70),
    (0.005, 22.20),
    (0.01, 31.39),
    (0.025, 49.64),
    (0.05, 70.21),
    (0.1, 99.29),
];

/// The paper's Table 1: `ω_min,min` (eq. 6) for each `Δ_A^max` at radius
/// `rho_m` (the paper uses ρ = 0.1 m).
pub fn table1(rho_m: f64, deltas_mps2: &[f64]) -> Result<Vec<Table1Row>, SolverError> {
    deltas_mps2.iter().map(|&d| Ok(Table1Row { delta_mps2: d, omega_min_min_rad_s: min_min_rate(d, rho_m)? })).collect()
}

fn checked(a: f64, b: f64, c: f64) -> Result<(f64, f64, f64), SolverError> {
    Ok((positive("first argument", a)?, positive("second argument", b)?, positive("third argument", c)?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minimiser_and_min_min_agree() {
        let (d, r) = (0.001, 0.1);
        let e = optimal_allowed_error(d, r).unwrap();
        let m = min_rate_curve(d, r, e).unwrap();
        assert!((m - min_min_rate(d, r).unwrap()).abs() < 1e-12 * m);
        // Neighbours of the minimiser are higher.
        assert!(min_rate_curve(d, r, 1.01 * e).unwrap() > m);
        assert!(min_rate_curve(d, r, 0.99 * e).unwrap() > m);
        assert!(in_effective_use_region(d, r, e, 1.0001 * m));
        assert!(!in_effective_use_region(d, r, e, 0.9999 * m));
    }

    #[test]
    fn eq7_inverts_eq4() {
        let (r, w, e) = (0.1, 3.0, 0.5);
        let d = required_accuracy(r, w, e).unwrap();
        assert!((min_rate_for_error(d, r, e).unwrap() - w).abs() < 1e-12);
        assert!(required_accuracy(r, w, 2.0).is_err());
        assert!(tight_rate_error_bound(0.0, r, w).is_err());
        assert!(paper_rate_error_bound(d, r, f64::NAN).is_err());
    }
}
