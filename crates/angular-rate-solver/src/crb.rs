//! Cramér–Rao bound of `θ = (ω, ε, s)` at one instant (SPEC §7, after Skog
//! et al. 2016), `s` the specific force at the array origin.
//!
//! For a sensor at `r` the 3 × 9 block is
//! `Φ = [A(ω, r) | −[r]× | I₃]`, `A(ω, r) = (ωᵀr) I − 2 r ωᵀ + ω rᵀ`; a
//! single-axis element along `e` contributes the row `eᵀ Φ`, a triad the
//! whole block. `F = Σ Φᵀ Φ / σ²` (plus `I₃/σ_g²` on the ω block per gyro
//! triad) and `CRB = F⁻¹`. The bound does not depend on ε or s.

use crate::SolverError;
use crate::common::positive;
use crate::common::positive_gap;
use abins_sensor_model::ArrayGeometry;
use nalgebra::{Cholesky, Matrix3, SMatrix, Vector3};

/// 9 × 9 matrix over `(ω, ε, s)`.
pub type Matrix9 = SMatrix<f64, 9, 9>;

/// `Φ(ω, r)` of SPEC §7 (3 × 9).
pub fn phi(omega: &Vector3<f64>, r: &Vector3<f64>) -> SMatrix<f64, 3, 9> {
    let a = Matrix3::identity() * omega.dot(r) - 2.0 * r * omega.transpose() + omega * r.transpose();
    let mut p = SMatrix::<f64, 3, 9>::zeros();
    p.fixed_view_mut::<3, 3>(0, 0).copy_from(&a);
    p.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-r.cross_matrix()));
    p.fixed_view_mut::<3, 3>(0, 6).copy_from(&Matrix3::identity());
    p
}

/// Fisher information of `(ω, ε, s)` for an array of single-axis elements
/// with σ per element (m/s², geometry order) and optional gyro triads
/// (one σ_g in rad/s per triad).
pub fn fisher_single_axis(
    geometry: &ArrayGeometry,
    sigmas_mps2: &[f64],
    omega_ib_b: &Vector3<f64>,
    gyro_sigmas_rad_s: &[f64],
) -> Result<Matrix9, SolverError> {
    if sigmas_mps2.len() != geometry.len() {
        return Err(SolverError::ElementCount { expected: geometry.len(), got: sigmas_mps2.len() });
    }
    check_omega(omega_ib_b)?;
    let mut f = Matrix9::zeros();
    for (el, &s) in geometry.elements().iter().zip(sigmas_mps2) {
        let s = positive("sigma", s)?;
        let row = el.axis.transpose() * phi(omega_ib_b, &el.position_m);
        f += row.transpose() * row / (s * s);
    }
    add_gyros(&mut f, gyro_sigmas_rad_s)?;
    Ok(f)
}

/// Fisher information for triads at `positions_m`, σ per axis (same for
/// all), plus optional gyro triads.
pub fn fisher_triads(
    positions_m: &[Vector3<f64>],
    sigma_mps2: f64,
    omega_ib_b: &Vector3<f64>,
    gyro_sigmas_rad_s: &[f64],
) -> Result<Matrix9, SolverError> {
    let s = positive("sigma", sigma_mps2)?;
    check_omega(omega_ib_b)?;
    let mut f = Matrix9::zeros();
    for r in positions_m {
        if r.iter().any(|x| !x.is_finite()) {
            return Err(SolverError::InvalidParameter { name: "position", value: r.norm(), expected: "finite" });
        }
        let p = phi(omega_ib_b, r);
        f += p.transpose() * p / (s * s);
    }
    add_gyros(&mut f, gyro_sigmas_rad_s)?;
    Ok(f)
}

/// CRB = F⁻¹, or [`SolverError::Singular`] when `F` is not positive
/// definite (e.g. ω = 0 without gyros: no centripetal information).
pub fn crb_from_fisher(fisher: &Matrix9) -> Result<Matrix9, SolverError> {
    // Equilibrate so the positive-definiteness test is unit-free.
    let d = fisher.diagonal().map(|v| if v > 0.0 { 1.0 / v.sqrt() } else { 0.0 });
    if d.iter().any(|&v| v == 0.0) {
        return Err(SolverError::Singular { what: "Fisher information" });
    }
    let dm = Matrix9::from_diagonal(&d);
    let fs = dm * fisher * dm;
    let chol = Cholesky::new(fs).ok_or(SolverError::Singular { what: "Fisher information" })?;
    // Reject numerically singular cases Cholesky lets through.
    let l = chol.l();
    let (mn, mx) = l.diagonal().iter().fold((f64::INFINITY, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
    if !positive_gap(mn, 1e-7 * mx) {
        return Err(SolverError::Singular { what: "Fisher information" });
    }
    Ok(dm * chol.inverse() * dm)
}

/// CRB of `(ω, ε, s)` for single-axis elements (see [`fisher_single_axis`]).
pub fn crb_single_axis(
    geometry: &ArrayGeometry,
    sigmas_mps2: &[f64],
    omega_ib_b: &Vector3<f64>,
    gyro_sigmas_rad_s: &[f64],
) -> Result<Matrix9, SolverError> {
    crb_from_fisher(&fisher_single_axis(geometry, sigmas_mps2, omega_ib_b, gyro_sigmas_rad_s)?)
}

/// CRB of `(ω, ε, s)` for triads (see [`fisher_triads`]).
pub fn crb_triads(
    positions_m: &[Vector3<f64>],
    sigma_mps2: f64,
    omega_ib_b: &Vector3<f64>,
    gyro_sigmas_rad_s: &[f64],
) -> Result<Matrix9, SolverError> {
    crb_from_fisher(&fisher_triads(positions_m, sigma_mps2, omega_ib_b, gyro_sigmas_rad_s)?)
}

/// CRB of `(ω, ε, s)` for single-axis elements whose chips' samples were
/// `ages_s` old (one per triad, SPEC §9), with the clock term's nuisance
/// `v` (σ_v per component, m/s³; `None`: unknown, no prior): the Fisher
/// information of `(θ, v)` with `∂A_e/∂v = τ_c e_e`, and the Schur
/// complement on `θ` (the information `v` leaves for `θ`).
pub fn crb_single_axis_aged(
    geometry: &ArrayGeometry,
    sigmas_mps2: &[f64],
    omega_ib_b: &Vector3<f64>,
    ages_s: &[f64],
    sigma_v_mps3: Option<f64>,
) -> Result<Matrix9, SolverError> {
    if sigmas_mps2.len() != geometry.len() {
        return Err(SolverError::ElementCount { expected: geometry.len(), got: sigmas_mps2.len() });
    }
    if ages_s.len() != geometry.triads().len() {
        return Err(SolverError::ElementCount { expected: geometry.triads().len(), got: ages_s.len() });
    }
    check_omega(omega_ib_b)?;
    if sigma_v_mps3.is_none() && ages_s.iter().all(|&t| t == 0.0) {
        // No clock term: nothing to project out.
        return crb_single_axis(geometry, sigmas_mps2, omega_ib_b, &[]);
    }
    let mut f = SMatrix::<f64, 12, 12>::zeros();
    for (i, (el, &s)) in geometry.elements().iter().zip(sigmas_mps2).enumerate() {
        let s = positive("sigma", s)?;
        let mut row = SMatrix::<f64, 1, 12>::zeros();
        row.fixed_columns_mut::<9>(0).copy_from(&(el.axis.transpose() * phi(omega_ib_b, &el.position_m)));
        if let Some(c) = geometry.triad_of_element(i) {
            let t = ages_s[c];
            if !(t.abs() <= crate::MAX_AGE_S) {
                return Err(SolverError::AgeOutOfRange { index: c, value: t, limit: crate::MAX_AGE_S });
            }
            row.fixed_columns_mut::<3>(9).copy_from(&(el.axis.transpose() * t));
        }
        f += row.transpose() * row / (s * s);
    }
    if let Some(sv) = sigma_v_mps3 {
        let sv = positive("sigma_v_mps3", sv)?;
        for k in 9..12 {
            f[(k, k)] += 1.0 / (sv * sv);
        }
    }
    let fvv = f.fixed_view::<3, 3>(9, 9).into_owned();
    let ftv = f.fixed_view::<9, 3>(0, 9).into_owned();
    let fvv_inv =
        fvv.try_inverse().ok_or(SolverError::Singular { what: "Fisher information of the clock nuisance" })?;
    let schur = f.fixed_view::<9, 9>(0, 0).into_owned() - ftv * fvv_inv * ftv.transpose();
    crb_from_fisher(&schur)
}

fn check_omega(w: &Vector3<f64>) -> Result<(), SolverError> {
    crate::common::finite_vec("omega_ib_b", w)
}

fn add_gyros(f: &mut Matrix9, gyro_sigmas: &[f64]) -> Result<(), SolverError> {
    for &g in gyro_sigmas {
        let g = positive("gyro_sigma", g)?;
        for k in 0..3 {
            f[(k, k)] += 1.0 / (g * g);
        }
    }
    Ok(())
}
