//! Linear least squares for any array with 12 or more independent elements
//! (SPEC §2, linear form).
//!
//! With `W = ω ωᵀ` each reading is linear in `x = (w_O, ε, W)`:
//!
//! ```text
//! A_i = e_iᵀ w_O + (r_i × e_i)ᵀ ε + e_iᵀ (W − tr(W)·I) r_i
//! ```
//!
//! (`W` packed as `(W_xx, W_yy, W_zz, W_xy, W_xz, W_yz)`). The weighted
//! pseudo-inverse `P = (Hᵀ R⁻¹ H)⁻¹ Hᵀ R⁻¹` is factored once at build time
//! (column-equilibrated SVD, so the rank test does not depend on units);
//! each sample is then one 12 × n matrix–vector product.
//!
//! **ω from W.** The estimated `Ŵ` is symmetric but, with noise, not rank 1.
//! We take the dominant eigenpair `(λ, v)` and `ω = ±sqrt(λ) v`, which is the
//! best rank-1 fit to `Ŵ` in the Frobenius norm. It is computed by starting
//! from the largest-diagonal column (`W[:,k]/sqrt(W_kk)`, exact without
//! noise) and refining with two power iterations: the eigenvalue ratio is
//! `O(noise/|ω|²)`, so each iteration shrinks the remaining error by that
//! factor. Compared with the plain column rule this uses all six entries
//! of `Ŵ`, so the noise on ω is spread over all readings; when `|ω|²` is
//! comparable to the noise on `Ŵ` both rules degrade and the result is
//! flagged (a non-positive `λ` is clamped to `ω = 0`).
//!
//! **Sign** (SPEC §8): the global sign is the one closest to the prediction
//! `ω_ref + ½(ε_prev + ε)·Δt` (the prior for the first sample), where
//! `ω_ref` blends the previous signed estimates with that ε integration by
//! their variances and coasts on ε alone while `|ω|` is below the limit of
//! effective use: a rate passing through zero comes out with the right
//! sign, because ε (observed with its sign) carries it across.
//!
//! **Covariance**: to first order `δω = (I − ½ v vᵀ) δW v / |ω|`, so
//! `Cov(ω) = G Cov(W) Gᵀ` with `Cov(x) = (Hᵀ R⁻¹ H)⁻¹` from the build.

use crate::clock_nuisance::{ClockNuisance, ClockNuisanceSpec};
use crate::common::positive_gap;
use crate::common::{check_sample, finite_vec, sigmas};
use crate::{Quality, QualityFlags, RateSolution, RateSolver, SolverError};
use abins_sensor_model::ArrayGeometry;
use nalgebra::{DMatrix, Matrix3, Matrix3x6, SMatrix, SVector, Vector3};

/// Unknowns of the linear model.
const N_X: usize = 12;
/// Relative singular-value threshold of the rank test (whitened and
/// column-equilibrated design). A geometry whose condition number exceeds
/// 1e6 counts as rank deficient: its solution would amplify reading noise
/// a million-fold (a triad array 1 nm out of plane over 4 cm gives 1e8).
const RANK_TOL: f64 = 1e-6;

type Vector12 = SVector<f64, N_X>;
type Matrix6 = SMatrix<f64, 6, 6>;

/// Configuration of a [`LeastSquares`] solver.
#[derive(Debug, Clone)]
pub struct LeastSquaresBuilder {
    geometry: ArrayGeometry,
    reading_sigma: f64,
    reading_sigmas: Option<Vec<f64>>,
    initial_rate: Option<Vector3<f64>>,
    clock: Option<ClockNuisanceSpec>,
}

impl LeastSquaresBuilder {
    /// Model the chips' sample clocks (SPEC §9): [`RateSolver::step_aged`]
    /// then solves for the twelve unknowns and the nuisance `v` together
    /// ([`crate::clock_nuisance`]). Needs a geometry of triads.
    pub fn clock_nuisance(mut self, spec: ClockNuisanceSpec) -> Self {
        self.clock = Some(spec);
        self
    }

    /// One white-noise σ for every reading, m/s² (default 1e-3).
    pub fn reading_sigma(mut self, sigma_mps2: f64) -> Self {
        self.reading_sigma = sigma_mps2;
        self
    }

    /// One σ per element (geometry order), m/s²: weighted least squares.
    pub fn reading_sigmas(mut self, sigmas_mps2: &[f64]) -> Self {
        self.reading_sigmas = Some(sigmas_mps2.to_vec());
        self
    }

    /// Prior rate at the first sample, rad/s (fixes the global sign).
    pub fn with_initial_rate(mut self, omega_ib_b: Vector3<f64>) -> Self {
        self.initial_rate = Some(omega_ib_b);
        self
    }

    /// Factor the geometry and build. [`SolverError::RankDeficient`] (with
    /// the rank) when the 12 unknowns are not all observable.
    pub fn build(self) -> Result<LeastSquares, SolverError> {
        let n = self.geometry.len();
        let sig = sigmas(n, self.reading_sigma, self.reading_sigmas.as_deref())?;
        if let Some(w) = &self.initial_rate {
            finite_vec("initial_rate", w)?;
        }
        let h = design_matrix(&self.geometry);
        // Whitened, column-equilibrated: Hs = R^-1/2 H D^-1.
        let mut hw = h.clone();
        for (i, s) in sig.iter().enumerate() {
            hw.row_mut(i).scale_mut(1.0 / s);
        }
        let d: Vec<f64> = (0..N_X).map(|j| hw.column(j).norm()).map(|c| if c > 0.0 { c } else { 1.0 }).collect();
        let mut hs = hw.clone();
        for (j, dj) in d.iter().enumerate() {
            hs.column_mut(j).scale_mut(1.0 / dj);
        }
        // Householder QR (not nalgebra's SVD: on the cube of triads, whose
        // equilibrated design has clustered singular values, it returns a
        // decomposition 1 % off, and so a biased pseudo-inverse). The rank
        // test takes the singular values from the eigenvalues of RᵀR.
        let qr = hs.qr();
        let (q, r) = (qr.q(), qr.r());
        let eig = (r.transpose() * &r)
            .try_symmetric_eigen(f64::EPSILON, 10_000)
            .ok_or(SolverError::Singular { what: "eigenvalues of the design's Gram matrix" })?;
        let singular: Vec<f64> = eig.eigenvalues.iter().map(|l| l.max(0.0).sqrt()).collect();
        let smax = singular.iter().copied().fold(0.0, f64::max);
        let rank = singular.iter().filter(|&&s| s > RANK_TOL * smax).count();
        if rank < N_X || n < N_X {
            return Err(SolverError::RankDeficient { rank, required: N_X });
        }
        let r_inv = r.try_inverse().ok_or(SolverError::Singular { what: "R of the design matrix" })?;
        let dinv = DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(N_X, d.iter().map(|x| 1.0 / x)));
        let rinv_half = DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(n, sig.iter().map(|s| 1.0 / s)));
        let pinv = &dinv * &r_inv * q.transpose() * rinv_half;
        let cov_x = &dinv * &r_inv * r_inv.transpose() * &dinv;
        let p_cols = (0..n).map(|i| Vector12::from_iterator(pinv.column(i).iter().copied())).collect();
        let cov_w = Matrix6::from_fn(|r, c| cov_x[(6 + r, 6 + c)]);
        let h_rows: Vec<Vector12> = (0..n).map(|i| Vector12::from_iterator(h.row(i).iter().copied())).collect();
        let cov_x12 = SMatrix::<f64, N_X, N_X>::from_fn(|r, c| cov_x[(r, c)]);
        let nuisance = match &self.clock {
            Some(spec) => Some(ClockNuisance::new(&self.geometry, &h_rows, &sig, spec)?.with_inverse(&cov_x12)),
            None => None,
        };
        // Noise floor of |ω|: below it the first-order covariance is void.
        let omega_floor = (cov_w.trace() / 6.0).sqrt().sqrt();
        let mut s = LeastSquares {
            p_cols,
            h_rows,
            inv_sigmas: sig.iter().map(|s| 1.0 / s).collect(),
            cov_w,
            cov_x: cov_x12,
            nuisance,
            omega_floor,
            initial_rate: self.initial_rate,
            prior: None,
            track: None,
            var_eps: (cov_x[(3, 3)] + cov_x[(4, 4)] + cov_x[(5, 5)]) / 3.0,
        };
        s.prior = s.initial_rate;
        Ok(s)
    }
}

/// Rows of SPEC §2's linear form ([`abins_sensor_model::design_row`]),
/// unknowns `(w_O, ε, W_xx, W_yy, W_zz, W_xy, W_xz, W_yz)`.
pub(crate) fn design_matrix(g: &ArrayGeometry) -> DMatrix<f64> {
    let n = g.len();
    let mut h = DMatrix::zeros(n, N_X);
    for (i, el) in g.elements().iter().enumerate() {
        let row = abins_sensor_model::design_row(el);
        for (j, v) in row.iter().enumerate() {
            h[(i, j)] = *v;
        }
    }
    h
}

/// Least-squares solver of SPEC §2 (see the [module docs](self)).
#[derive(Debug, Clone)]
pub struct LeastSquares {
    p_cols: Vec<Vector12>,
    /// Rows of the design matrix, for the residual.
    h_rows: Vec<Vector12>,
    inv_sigmas: Vec<f64>,
    cov_w: Matrix6,
    cov_x: SMatrix<f64, N_X, N_X>,
    /// The chips' clock term, when built with one.
    nuisance: Option<ClockNuisance>,
    omega_floor: f64,
    initial_rate: Option<Vector3<f64>>,
    prior: Option<Vector3<f64>>,
    /// Sign reference carried between samples.
    track: Option<Track>,
    /// Mean variance of one ε component, rad²/s⁴.
    var_eps: f64,
}

/// The rate the sign is referred to: a scalar-gain blend of the signed
/// estimates and the ε integration `ω + ½(ε_prev + ε)·Δt`, which coasts
/// through the samples below the limit of effective use (where `|ω|`, and
/// with it the direction of ω from W, is lost in noise).
#[derive(Debug, Clone, Copy)]
struct Track {
    omega: Vector3<f64>,
    var: f64,
    eps: Vector3<f64>,
}

/// Unsigned ω from a W estimate: (ω, clamped).
#[inline(always)]
fn rate_from_w(w: &Matrix3<f64>) -> (Vector3<f64>, bool) {
    let diag = w.diagonal();
    let k = diag.imax();
    if !positive_gap(diag[k], 0.0) {
        return (Vector3::zeros(), true);
    }
    // Two power iterations without intermediate normalisation: the scale
    // grows by about λ² and only the direction is kept.
    let v = w * (w * w.column(k));
    let vn = v.norm();
    if !positive_gap(vn, 0.0) {
        return (Vector3::zeros(), true);
    }
    let v = v / vn;
    let lambda = v.dot(&(w * v));
    if !positive_gap(lambda, 0.0) {
        return (Vector3::zeros(), true);
    }
    (v * lambda.sqrt(), false)
}

impl LeastSquares {
    /// Start configuring a solver for `geometry` (factored by `build`).
    pub fn builder(geometry: &ArrayGeometry) -> LeastSquaresBuilder {
        LeastSquaresBuilder {
            geometry: geometry.clone(),
            reading_sigma: 1e-3,
            reading_sigmas: None,
            initial_rate: None,
            clock: None,
        }
    }

    /// Covariance of the 12 linear unknowns `(w_O, ε, W)` (SPEC §2), from
    /// the build-time factorisation.
    pub fn linear_covariance(&self) -> SMatrix<f64, N_X, N_X> {
        self.cov_x
    }

    /// The raw 12-vector `(w_O, ε, W_xx, W_yy, W_zz, W_xy, W_xz, W_yz)`
    /// for one sample (no validation beyond the count, no state change).
    pub fn solve_linear(&self, readings: &[f64]) -> Result<SVector<f64, N_X>, SolverError> {
        if readings.len() != self.p_cols.len() {
            return Err(SolverError::ReadingCount { expected: self.p_cols.len(), got: readings.len() });
        }
        Ok(self.linear(readings))
    }

    /// How far the readings scatter about the best rigid-body field (the
    /// 12-parameter fit of SPEC §2's linear form), relative to the
    /// configured σ: `sqrt(χ² / (n − 12))`, `χ² = Σ ((A_i − (H x̂)_i)/σ_i)²`.
    /// About 1 when the readings are a rigid body's specific forces plus
    /// white noise of the configured σ (the mean of its square is exactly 1
    /// then); `None` with exactly 12 elements (no redundancy). Whatever the
    /// estimator, this is a property of the data: a value of k means the
    /// readings behave as if σ were k times larger.
    pub fn residual_scale(&self, readings: &[f64]) -> Result<Option<f64>, SolverError> {
        let x = self.solve_linear(readings)?;
        let dof = readings.len() - N_X;
        if dof == 0 {
            return Ok(None);
        }
        let chi2: f64 = self
            .h_rows
            .iter()
            .zip(readings)
            .zip(&self.inv_sigmas)
            .map(|((h, a), w)| ((a - h.dot(&x)) * w).powi(2))
            .sum();
        Ok(Some((chi2 / dof as f64).sqrt()))
    }

    #[inline(always)]
    fn linear(&self, readings: &[f64]) -> Vector12 {
        let mut x = Vector12::zeros();
        for (p, &a) in self.p_cols.iter().zip(readings) {
            x.axpy(a, p, 1.0);
        }
        x
    }

    /// First-order Cov(ω) for the unit eigenvector `v` and `|ω|`.
    #[inline(always)]
    fn omega_cov(&self, cov_w: &Matrix6, v: &Vector3<f64>, norm: f64) -> Matrix3<f64> {
        let m = Matrix3x6::new(
            v.x, 0.0, 0.0, v.y, v.z, 0.0, //
            0.0, v.y, 0.0, v.x, 0.0, v.z, //
            0.0, 0.0, v.z, 0.0, v.x, v.y,
        );
        let g = (Matrix3::identity() - 0.5 * v * v.transpose()) * m / norm.max(self.omega_floor);
        g * cov_w * g.transpose()
    }

    /// The linear unknowns with the clock nuisance solved for too
    /// ([`crate::clock_nuisance`]: the Schur complement on `v`), and the
    /// covariance of their `W` block; `None` without a clock term.
    #[inline]
    fn linear_aged(&self, readings: &[f64], ages_s: &[f64]) -> Result<(Vector12, Matrix6, Vector3<f64>), SolverError> {
        let x0 = self.linear(readings);
        let Some(nu) = &self.nuisance else {
            return Err(SolverError::NoClockModel);
        };
        let Some(sn) = nu.sample(ages_s, readings)? else {
            return Ok((x0, self.cov_w, Vector3::zeros()));
        };
        let q = sn.q.ok_or(SolverError::Singular { what: "clock nuisance without K₀⁻¹" })?;
        // (S − Cᵀ K₀⁻¹ C) u = b − Cᵀ x̂₀,   x = x̂₀ − K₀⁻¹ C u.
        let y = sn.s - sn.c.transpose() * q;
        let y_inv = y.try_inverse().ok_or(SolverError::Singular { what: "clock nuisance (Schur complement)" })?;
        let u = y_inv * (sn.b - sn.c.transpose() * x0);
        let x = x0 - q * u;
        let qw = q.fixed_rows::<6>(6);
        let cov_w = self.cov_w + qw * y_inv * qw.transpose();
        Ok((x, cov_w, u))
    }

    /// [`Self::residual_scale`] with the clock nuisance fitted too (SPEC
    /// §9): `sqrt(χ² / (n − 15))`; `None` without redundancy beyond the
    /// fifteen unknowns.
    pub fn residual_scale_aged(&self, readings: &[f64], ages_s: &[f64]) -> Result<Option<f64>, SolverError> {
        let mut r = vec![0.0; readings.len()];
        self.residuals_aged(readings, ages_s, &mut r)?;
        let Some(dof) = readings.len().checked_sub(N_X + 3).filter(|&d| d > 0) else {
            return Ok(None);
        };
        let chi2: f64 = r.iter().zip(&self.inv_sigmas).map(|(r, w)| (r * w).powi(2)).sum();
        Ok(Some((chi2 / dof as f64).sqrt()))
    }

    /// Each reading's residual about the best rigid-body field with the clock
    /// nuisance fitted too (SPEC §2, §9), m/s², into `out` (geometry order).
    pub fn residuals_aged(&self, readings: &[f64], ages_s: &[f64], out: &mut [f64]) -> Result<(), SolverError> {
        if readings.len() != self.p_cols.len() {
            return Err(SolverError::ReadingCount { expected: self.p_cols.len(), got: readings.len() });
        }
        if out.len() != readings.len() {
            return Err(SolverError::ReadingCount { expected: readings.len(), got: out.len() });
        }
        let (x, _, u) = self.linear_aged(readings, ages_s)?;
        let nu = self.nuisance.as_ref().ok_or(SolverError::NoClockModel)?;
        for (i, ((o, h), a)) in out.iter_mut().zip(&self.h_rows).zip(readings).enumerate() {
            *o = a - h.dot(&x) - nu.reading_term(i, ages_s, &u);
        }
        Ok(())
    }

    /// ω, its covariance and flags from the linear unknowns (both steps).
    #[inline(always)]
    fn solve_from_linear(&mut self, x: &Vector12, cov_w: &Matrix6, dt_s: f64) -> RateSolution {
        let f = Vector3::new(x[0], x[1], x[2]);
        let eps = Vector3::new(x[3], x[4], x[5]);
        let w = Matrix3::new(x[6], x[9], x[10], x[9], x[7], x[11], x[10], x[11], x[8]);
        let (mut omega, negative_square_clamped) = rate_from_w(&w);
        let norm = omega.norm();
        let v = if norm > 0.0 { omega / norm } else { Vector3::x() };
        let omega_cov = self.omega_cov(cov_w, &v, norm);

        let below_effective_use = omega_cov.trace() > 0.25 * norm * norm;
        let var_m = omega_cov.trace() / 3.0;

        // Sign reference: the tracked rate integrated with ε, or the prior.
        let reference = match (self.prior, self.track) {
            (Some(p), _) => Some((p, f64::INFINITY)),
            (None, Some(t)) => Some((t.omega + 0.5 * (t.eps + eps) * dt_s, t.var + self.var_eps * dt_s * dt_s)),
            (None, None) => None,
        };
        let mut sign_ambiguous = true;
        let track = match reference {
            Some((p, var_p)) => {
                let dot = omega.dot(&p);
                if dot < 0.0 {
                    omega = -omega;
                }
                // ±ω differ in squared distance to p by 4|ω·p|; compare
                // with the variance of that difference (about 4 pᵀCov p).
                let var = (p.transpose() * omega_cov * p)[0];
                sign_ambiguous = dot * dot < var;
                if below_effective_use {
                    // Coast on ε: this ω says nothing about direction.
                    let var_p = if var_p.is_finite() { var_p } else { 0.01 * p.norm_squared() + var_m };
                    Track { omega: p, var: var_p, eps }
                } else if var_p.is_finite() {
                    let k = var_p / (var_p + var_m);
                    Track { omega: p + k * (omega - p), var: (1.0 - k) * var_p, eps }
                } else {
                    Track { omega, var: var_m, eps }
                }
            }
            None => Track { omega, var: var_m, eps },
        };

        self.prior = None;
        self.track = Some(track);
        RateSolution {
            f_o_b: f,
            omega_ib_b: omega,
            epsilon_b: Some(eps),
            quality: Quality {
                omega_cov,
                flags: QualityFlags { negative_square_clamped, sign_ambiguous, below_effective_use },
            },
        }
    }
}

impl RateSolver for LeastSquares {
    fn reading_count(&self) -> usize {
        self.p_cols.len()
    }

    #[inline]
    fn step(&mut self, readings: &[f64], dt_s: f64) -> Result<RateSolution, SolverError> {
        check_sample(readings, self.p_cols.len(), dt_s)?;
        let x = self.linear(readings);
        let cov_w = self.cov_w;
        Ok(self.solve_from_linear(&x, &cov_w, dt_s))
    }

    #[inline]
    fn step_aged(&mut self, readings: &[f64], ages_s: &[f64], dt_s: f64) -> Result<RateSolution, SolverError> {
        check_sample(readings, self.p_cols.len(), dt_s)?;
        let (x, cov_w, _) = self.linear_aged(readings, ages_s)?;
        Ok(self.solve_from_linear(&x, &cov_w, dt_s))
    }

    fn set_rate_prior(&mut self, omega_ib_b: Vector3<f64>) {
        self.track = None;
        self.prior = Some(omega_ib_b);
    }

    fn reset(&mut self) {
        self.track = None;
        self.prior = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use abins_sensor_model::SensingElement;

    #[test]
    fn rank_deficient_geometry_reports_rank() {
        // Six radial sensors: ε and the off-diagonal of W are unobservable.
        let mut v = Vec::new();
        for i in 0..6 {
            let mut e = Vector3::zeros();
            e[i % 3] = if i < 3 { 1.0 } else { -1.0 };
            v.push(SensingElement { position_m: e * 0.1, axis: e });
        }
        let g = ArrayGeometry::try_new(v).unwrap();
        match LeastSquares::builder(&g).build() {
            Err(SolverError::RankDeficient { rank, required: 12 }) => assert!(rank < 12),
            other => panic!("unexpected {other:?}"),
        }
    }

    /// nalgebra 0.34's SVD of the cube's equilibrated design is 1 % off (its
    /// singular values cluster); the pseudo-inverse must still be exact.
    #[test]
    fn regress_exact_on_the_cube_of_triads() {
        let g = ArrayGeometry::cube_corner_triads(0.02).unwrap();
        let k = abins_sensor_model::ArrayKinematics {
            f_o_b: Vector3::new(0.4, -1.0, -9.8),
            omega_ib_b: Vector3::new(12.0, -20.0, 7.0),
            epsilon_b: Vector3::new(300.0, 80.0, -150.0),
        };
        let mut a = vec![0.0; g.len()];
        abins_sensor_model::ideal_readings(&g, &k, &mut a).unwrap();
        let lsq = LeastSquares::builder(&g).reading_sigma(0.01).build().unwrap();
        let x = lsq.solve_linear(&a).unwrap();
        for (got, want) in x.iter().zip(abins_sensor_model::unknowns_of(&k)) {
            assert!((got - want).abs() < 1e-9 * (1.0 + want.abs()), "{got} vs {want}");
        }
    }

    #[test]
    fn rate_from_rank_one_is_exact() {
        let om = Vector3::new(0.3, -2.0, 1.1);
        let (w, c) = rate_from_w(&(om * om.transpose()));
        assert!(!c);
        assert!((w - om).norm().min((w + om).norm()) < 1e-12);
    }
}
