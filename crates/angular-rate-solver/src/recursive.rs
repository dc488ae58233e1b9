//! Recursive estimator: an (optionally iterated) extended Kalman filter on
//! `x = (ω, ε, w_O)` (SPEC §8, last item).
//!
//! Prediction: `ω⁺ = ω + ε Δt`, `ε⁺ = ε`, `w_O⁺ = w_O − Δt ω × w_O` (the
//! centre's specific force turning in the body frame), with white process
//! noise of spectral densities `q_ω` on ω, `q_ε` (white angular jerk, so
//! `ε` is a random walk and ω an integrated one) and `q_f` on `w_O` (large
//! by default: the centre's specific force is re-estimated every sample).
//!
//! Measurement: the exact nonlinear equation of SPEC §2 (paper eq. 1),
//! `A_i = e_i·w_O + (r_i × e_i)·ε + (ω·r_i)(ω·e_i) − |ω|²(r_i·e_i)`, with
//! white noise σ_i. Its Jacobian row is `e_iᵀ Φ_i` of SPEC §7.
//!
//! The readings enter only through SPEC §2's linear form
//! `A = H_lin x_lin(θ)`, `x_lin = (w_O, ε, W = ωωᵀ)`, so the measurement
//! cost `‖A − H_lin x_lin‖²_{R⁻¹}` equals
//! `x_linᵀ K x_lin − 2 x_linᵀ z + const` with the constant 12 × 12
//! `K = H_linᵀ R⁻¹ H_lin` and the per-sample 12-vector `z = H_linᵀ R⁻¹ A`
//! (exact, for any geometry, whatever its rank). Each sample therefore costs
//! one 12 × n product plus fixed 9- and 12-dimensional algebra, whatever n.
//!
//! The update is done in information form on the whole batch,
//! `Λ = P⁻⁻¹ + Jᵀ K J` (`J = ∂x_lin/∂θ`; two 9 × 9 Cholesky factorisations
//! instead of an n × n innovation inverse or n scalar updates), as a
//! Gauss–Newton step on the MAP cost; `iterations > 1` relinearises
//! (iterated EKF). Measured (`benches/solvers.rs`, 24 elements): this batch
//! form runs about 2–2.5× faster than the same filter with the readings as
//! 24 sequential scalar updates, and its cost grows with n only through the
//! 12 × n product.
//!
//! The filter carries the sign of ω: the centripetal terms give `ω ωᵀ`, the
//! tangential ones give ε with its sign, and the prediction ties them. The
//! global sign comes from the prior; without one the filter starts from
//! the least-squares solution (SPEC §2) whose sign is arbitrary, and every
//! solution is flagged `sign_ambiguous` until [`RateSolver::set_rate_prior`].

use crate::clock_nuisance::{ClockNuisance, ClockNuisanceSpec};
use crate::common::{check_sample, finite_vec, non_negative, positive, sigmas};
use crate::least_squares::{LeastSquares, design_matrix};
use crate::spd;
use crate::{GyroInformation, Quality, QualityFlags, RateSolution, RateSolver, SolverError};
use abins_sensor_model::ArrayGeometry;
use nalgebra::{ArrayStorage, Matrix3, Matrix6x3, SMatrix, SVector, Vector3};

pub(crate) type Vector9 = SVector<f64, 9>;
pub(crate) type Matrix9 = SMatrix<f64, 9, 9>;
pub(crate) type Vector12 = SVector<f64, 12>;
pub(crate) type Matrix12 = SMatrix<f64, 12, 12>;

/// Minimum Gauss–Newton iterations at the first sample, where the
/// linearisation point (prior or least squares) can be far off.
const FIRST_ITERATIONS: usize = 4;

/// Configuration of a [`Recursive`] estimator.
#[derive(Debug, Clone)]
pub struct RecursiveBuilder {
    geometry: ArrayGeometry,
    reading_sigma: f64,
    reading_sigmas: Option<Vec<f64>>,
    initial_rate: Option<Vector3<f64>>,
    initial_rate_sigma: f64,
    q_omega: f64,
    q_eps: f64,
    q_f: f64,
    iterations: usize,
    clock: Option<ClockNuisanceSpec>,
}

impl RecursiveBuilder {
    /// Model the chips' sample clocks (SPEC §9): [`RateSolver::step_aged`]
    /// then takes the clock term as a per-sample nuisance in the update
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

    /// One σ per element (geometry order), m/s².
    pub fn reading_sigmas(mut self, sigmas_mps2: &[f64]) -> Self {
        self.reading_sigmas = Some(sigmas_mps2.to_vec());
        self
    }

    /// Prior rate at the first sample, rad/s: fixes the global sign.
    pub fn with_initial_rate(mut self, omega_ib_b: Vector3<f64>) -> Self {
        self.initial_rate = Some(omega_ib_b);
        self
    }

    /// σ of the initial rate (prior or least squares) per component, rad/s
    /// (default 1).
    pub fn initial_rate_sigma(mut self, sigma_rad_s: f64) -> Self {
        self.initial_rate_sigma = sigma_rad_s;
        self
    }

    /// Spectral density of white noise on ω, rad/s/√s (default 0).
    pub fn rate_noise(mut self, q: f64) -> Self {
        self.q_omega = q;
        self
    }

    /// Spectral density of the angular jerk driving ε, rad/s²/√s
    /// (default 100: ε may change by about `100·sqrt(Δt)` rad/s² a step).
    pub fn angular_accel_noise(mut self, q: f64) -> Self {
        self.q_eps = q;
        self
    }

    /// Spectral density of the random walk of w_O, m/s²/√s (default 1e3).
    pub fn specific_force_noise(mut self, q: f64) -> Self {
        self.q_f = q;
        self
    }

    /// Gauss–Newton iterations per sample (default 1 = plain EKF).
    pub fn iterations(mut self, n: usize) -> Self {
        self.iterations = n;
        self
    }

    /// Precompute and build. Without an initial rate the geometry must
    /// support [`LeastSquares`] (rank 12), which initialises the filter.
    pub fn build(self) -> Result<Recursive, SolverError> {
        let n = self.geometry.len();
        let sig = sigmas(n, self.reading_sigma, self.reading_sigmas.as_deref())?;
        let init_sigma = positive("initial_rate_sigma", self.initial_rate_sigma)?;
        let q_omega = non_negative("rate_noise", self.q_omega)?;
        let q_eps = non_negative("angular_accel_noise", self.q_eps)?;
        let q_f = non_negative("specific_force_noise", self.q_f)?;
        if self.iterations == 0 {
            return Err(SolverError::InvalidParameter { name: "iterations", value: 0.0, expected: ">= 1" });
        }
        if let Some(w) = &self.initial_rate {
            finite_vec("initial_rate", w)?;
        }
        let mut lsq_builder = LeastSquares::builder(&self.geometry).reading_sigmas(&sig);
        if let Some(spec) = self.clock {
            lsq_builder = lsq_builder.clock_nuisance(spec);
        }
        let lsq = match lsq_builder.build() {
            Ok(l) => Some(l),
            Err(e) if self.initial_rate.is_none() => return Err(e),
            Err(_) => None,
        };
        // z-projection Hᵀ R⁻¹ (12 × n, by columns) and K = Hᵀ R⁻¹ H.
        let h = design_matrix(&self.geometry);
        let mut zcols = Vec::with_capacity(n);
        let mut rows = Vec::with_capacity(n);
        let mut k = Matrix12::zeros();
        for (i, s) in sig.iter().enumerate() {
            let row = Vector12::from_iterator(h.row(i).iter().copied());
            let w = 1.0 / (s * s);
            k += w * row * row.transpose();
            zcols.push(w * row);
            rows.push(row);
        }
        let nuisance = match &self.clock {
            Some(spec) => Some(ClockNuisance::new(&self.geometry, &rows, &sig, spec)?),
            None => None,
        };
        let mut out = Recursive {
            zcols,
            k,
            nuisance,
            init_sigma,
            q_omega2: q_omega * q_omega,
            q_eps2: q_eps * q_eps,
            q_f2: q_f * q_f,
            iterations: self.iterations,
            lsq,
            prior: None,
            anchored: false,
            state: None,
            last_evidence: 0.0,
        };
        out.set_pending(self.initial_rate);
        Ok(out)
    }
}

/// Recursive estimator (see the [module docs](self)).
#[derive(Debug, Clone)]
pub struct Recursive {
    /// Columns of `H_linᵀ R⁻¹`, one per element.
    zcols: Vec<Vector12>,
    /// `H_linᵀ R⁻¹ H_lin`.
    k: Matrix12,
    /// The chips' clock term, when built with one.
    nuisance: Option<ClockNuisance>,
    init_sigma: f64,
    q_omega2: f64,
    q_eps2: f64,
    q_f2: f64,
    iterations: usize,
    lsq: Option<LeastSquares>,
    prior: Option<Vector3<f64>>,
    anchored: bool,
    state: Option<(Vector9, Matrix9)>,
    /// The latest sample's evidence (see [`crate::sign`]).
    last_evidence: f64,
}

/// Loose initial σ of ε (rad/s²) and w_O (m/s²) when no least squares is
/// available: the first update determines them.
const LOOSE_EPS_SIGMA: f64 = 100.0;
const LOOSE_F_SIGMA: f64 = 100.0;

impl Recursive {
    /// Start configuring an estimator for `geometry`.
    pub fn builder(geometry: &ArrayGeometry) -> RecursiveBuilder {
        RecursiveBuilder {
            geometry: geometry.clone(),
            reading_sigma: 1e-3,
            reading_sigmas: None,
            initial_rate: None,
            initial_rate_sigma: 1.0,
            q_omega: 0.0,
            q_eps: 100.0,
            q_f: 1e3,
            iterations: 1,
            clock: None,
        }
    }

    /// The full state `(ω, ε, w_O)` and its covariance, once initialised.
    pub fn state(&self) -> Option<(SVector<f64, 9>, SMatrix<f64, 9, 9>)> {
        self.state
    }

    /// The latest filtered ω and its covariance, once initialised.
    pub fn rate_estimate(&self) -> Option<(Vector3<f64>, Matrix3<f64>)> {
        let (x, p) = self.state.as_ref()?;
        Some((x.fixed_rows::<3>(0).into_owned(), p.fixed_view::<3, 3>(0, 0).into_owned()))
    }

    fn set_pending(&mut self, prior: Option<Vector3<f64>>) {
        self.prior = prior;
        self.anchored = prior.is_some();
        self.state = None;
    }

    /// Initial (x, P) at the first sample.
    fn initialise(
        &mut self,
        readings: &[f64],
        ages_s: Option<&[f64]>,
        dt_s: f64,
    ) -> Result<(Vector9, Matrix9), SolverError> {
        let s2 = self.init_sigma * self.init_sigma;
        let mut p = Matrix9::zeros();
        let mut x = Vector9::zeros();
        match &mut self.lsq {
            Some(lsq) => {
                match self.prior {
                    Some(w) => lsq.set_rate_prior(w),
                    None => lsq.reset(),
                }
                let sol = match ages_s {
                    Some(a) => lsq.step_aged(readings, a, dt_s)?,
                    None => lsq.step(readings, dt_s)?,
                };
                let eps = sol.epsilon_b.unwrap_or_else(Vector3::zeros);
                x.fixed_rows_mut::<3>(0).copy_from(&sol.omega_ib_b);
                x.fixed_rows_mut::<3>(3).copy_from(&eps);
                x.fixed_rows_mut::<3>(6).copy_from(&sol.f_o_b);
                // Loose on ε and w_O too: the first update re-estimates them
                // from the same sample without double counting much.
                let cov = lsq.linear_covariance();
                for k in 0..3 {
                    p[(k, k)] = s2;
                    p[(3 + k, 3 + k)] = 100.0 * cov[(3 + k, 3 + k)] + 1.0;
                    p[(6 + k, 6 + k)] = 100.0 * cov[(k, k)] + 1.0;
                }
            }
            None => {
                // build() guarantees a prior when least squares is absent.
                let w = self.prior.unwrap_or_else(Vector3::zeros);
                x.fixed_rows_mut::<3>(0).copy_from(&w);
                for k in 0..3 {
                    p[(k, k)] = s2;
                    p[(3 + k, 3 + k)] = LOOSE_EPS_SIGMA * LOOSE_EPS_SIGMA;
                    p[(6 + k, 6 + k)] = LOOSE_F_SIGMA * LOOSE_F_SIGMA;
                }
            }
        }
        if let Some(w) = self.prior {
            x.fixed_rows_mut::<3>(0).copy_from(&w);
        }
        Ok((x, p))
    }

    /// `x⁺ = f(x)` and `F P Fᵀ + Q` for the linearised transition
    /// `F = [[I, Δt I, 0], [0, I, 0], [Δt [w_O×], 0, I − Δt [ω×]]]`
    /// (see [`specific_force_transition`]).
    #[inline(always)]
    fn predict(&self, x: &mut Vector9, p: &mut Matrix9, dt: f64) {
        // The specific force's rows first, from the state before the step:
        // F = F_ω F_f, F_f acting on the w_O rows, F_ω on the ω rows.
        let (a, b) = specific_force_transition(x, dt);
        let omega = x.fixed_rows::<3>(0).into_owned();
        let f = x.fixed_rows::<3>(6).into_owned();
        x.fixed_rows_mut::<3>(6).copy_from(&(f - dt * omega.cross(&f)));
        let rows = a * p.fixed_rows::<3>(0) + b * p.fixed_rows::<3>(6);
        p.fixed_rows_mut::<3>(6).copy_from(&rows);
        let cols = p.fixed_columns::<3>(0) * a.transpose() + p.fixed_columns::<3>(6) * b.transpose();
        p.fixed_columns_mut::<3>(6).copy_from(&cols);
        let eps = x.fixed_rows::<3>(3).into_owned();
        x.fixed_rows_mut::<3>(0).axpy(dt, &eps, 1.0);
        for c in 0..9 {
            for r in 0..3 {
                p[(r, c)] += dt * p[(r + 3, c)];
            }
        }
        for r in 0..9 {
            for c in 0..3 {
                p[(r, c)] += dt * p[(r, c + 3)];
            }
        }
        // White angular jerk: ε random walk, ω its integral.
        let (qe, dt2) = (self.q_eps2, dt * dt);
        for k in 0..3 {
            p[(k, k)] += qe * dt2 * dt / 3.0 + self.q_omega2 * dt;
            p[(k, k + 3)] += qe * dt2 / 2.0;
            p[(k + 3, k)] += qe * dt2 / 2.0;
            p[(k + 3, k + 3)] += qe * dt;
            p[(k + 6, k + 6)] += self.q_f2 * dt;
        }
    }

    /// `z = H_linᵀ R⁻¹ A`.
    #[inline(always)]
    fn project(&self, readings: &[f64]) -> Vector12 {
        let mut z = Vector12::zeros();
        for (c, &a) in self.zcols.iter().zip(readings) {
            z.axpy(a, c, 1.0);
        }
        z
    }

    /// The sample's measurement as normal equations of the linear unknowns:
    /// `K = H_linᵀ R⁻¹ H_lin` and `z = H_linᵀ R⁻¹ A`, with the clock term
    /// reduced out when ages are given.
    #[inline(always)]
    pub(crate) fn normal_equations(
        &self,
        readings: &[f64],
        ages_s: Option<&[f64]>,
    ) -> Result<(Matrix12, Vector12), SolverError> {
        let z0 = self.project(readings);
        match (ages_s, &self.nuisance) {
            (None, _) => Ok((self.k, z0)),
            (Some(_), None) => Err(SolverError::NoClockModel),
            (Some(a), Some(nu)) => match nu.sample(a, readings)? {
                Some(sn) => sn.reduce(&self.k, &z0).ok_or(SolverError::Singular { what: "clock nuisance (S)" }),
                None => Ok((self.k, z0)),
            },
        }
    }

    /// One Gauss–Newton step of the MAP cost linearised at `xj` (a Newton
    /// step with `newton`, where the full Hessian is positive definite);
    /// returns the new state, the Cholesky factor of the Gauss–Newton
    /// information matrix and the step's decrement.
    #[inline(always)]
    pub(crate) fn gauss_newton(
        k: &Matrix12,
        z: &Vector12,
        x_pred: &Vector9,
        lambda_pred: &Matrix9,
        xj: &Vector9,
        newton: bool,
        gyro: Option<&GyroInformation>,
    ) -> Result<GaussNewtonStep, SolverError> {
        let (wx, wy, wz) = (xj[0], xj[1], xj[2]);
        let xl = x_lin(xj);
        // ∂W/∂ω.
        let d = Matrix6x3::new(
            2.0 * wx,
            0.0,
            0.0, //
            0.0,
            2.0 * wy,
            0.0, //
            0.0,
            0.0,
            2.0 * wz, //
            wy,
            wx,
            0.0, //
            wz,
            0.0,
            wx, //
            0.0,
            wz,
            wy,
        );
        let r = z - k * xl;
        let mut rhs = Vector9::zeros();
        rhs.fixed_rows_mut::<3>(0).copy_from(&(d.transpose() * r.fixed_rows::<6>(6)));
        rhs.fixed_rows_mut::<3>(3).copy_from(&r.fixed_rows::<3>(3));
        rhs.fixed_rows_mut::<3>(6).copy_from(&r.fixed_rows::<3>(0));
        rhs -= lambda_pred * (xj - x_pred);
        if let Some(g) = gyro {
            // The gyros' term of the cost, Σ (g − u·(ω + d ε))²/σ², linear
            // in (ω, ε): gradient along (I, d I).
            let seen = xj.fixed_rows::<3>(0) + g.delay_s * xj.fixed_rows::<3>(3);
            let r_g = g.weighted_rate - g.information * seen;
            let mut top = rhs.fixed_rows_mut::<3>(0);
            top += r_g;
            let mut mid = rhs.fixed_rows_mut::<3>(3);
            mid += g.delay_s * r_g;
        }
        // K J by blocks (θ = (ω, ε, w_O)), then Jᵀ (K J).
        let mut kj = SMatrix::<f64, 12, 9>::zeros();
        kj.fixed_columns_mut::<3>(0).copy_from(&(k.fixed_columns::<6>(6) * d));
        kj.fixed_columns_mut::<3>(3).copy_from(&k.fixed_columns::<3>(3));
        kj.fixed_columns_mut::<3>(6).copy_from(&k.fixed_columns::<3>(0));
        let mut lambda = *lambda_pred;
        {
            let mut b = lambda.fixed_rows_mut::<3>(0);
            b += d.transpose() * kj.fixed_rows::<6>(6);
        }
        {
            let mut b = lambda.fixed_rows_mut::<3>(3);
            b += kj.fixed_rows::<3>(3);
        }
        {
            let mut b = lambda.fixed_rows_mut::<3>(6);
            b += kj.fixed_rows::<3>(0);
        }
        if let Some(g) = gyro {
            let d = g.delay_s;
            let mut b = lambda.fixed_view_mut::<3, 3>(0, 0);
            b += g.information;
            if d != 0.0 {
                let mut b = lambda.fixed_view_mut::<3, 3>(0, 3);
                b += d * g.information;
                let mut b = lambda.fixed_view_mut::<3, 3>(3, 0);
                b += d * g.information;
                let mut b = lambda.fixed_view_mut::<3, 3>(3, 3);
                b += d * d * g.information;
            }
        }
        // The lower triangle is what the factorisation reads; rows of a
        // column-major array are its columns, fine for a symmetric matrix.
        let l = spd::cholesky(&lambda.data.0).ok_or(SolverError::Singular { what: "filter information matrix" })?;
        // Newton: the cost's curvature also has the residual's term,
        // −Σ_j r_j ∂²W_j/∂ω² on the ω block (W is quadratic in ω). Where
        // the readings misfit the model by several σ, Gauss–Newton without it
        // converges only linearly; with it, quadratically near the optimum.
        // Far from it the full Hessian may be indefinite: then the
        // Gauss–Newton step.
        let newton_chol = newton
            .then(|| {
                let (rxx, ryy, rzz, rxy, rxz, ryz) = (r[6], r[7], r[8], r[9], r[10], r[11]);
                let c = nalgebra::Matrix3::new(2.0 * rxx, rxy, rxz, rxy, 2.0 * ryy, ryz, rxz, ryz, 2.0 * rzz);
                let mut h = lambda;
                let mut b = h.fixed_view_mut::<3, 3>(0, 0);
                b -= c;
                spd::cholesky(&h.data.0)
            })
            .flatten();
        let dx = Vector9::from(spd::solve(newton_chol.as_ref().unwrap_or(&l), &rhs.data.0[0]));
        let decrement = rhs.dot(&dx);
        Ok(GaussNewtonStep { x: xj + dx, chol: l, decrement })
    }
}

/// The specific force's rows of the transition over `dt` from state `x`:
/// `w_O⁺ = w_O − Δt ω × w_O`, so `∂w_O⁺/∂ω = Δt [w_O×]` (returned first)
/// and `∂w_O⁺/∂w_O = I − Δt [ω×]`.
///
/// In the body frame the centre's specific force turns against the body's
/// rotation: `ḟ_b = −ω × f_b + C_bn ḟ_n` (gravity and a steady
/// acceleration are fixed in the navigation frame and rotate in the body
/// frame); `q_f` models the rest, `C_bn ḟ_n`. The reflected track `−ω`
/// turns the observed specific force the wrong way, which is what tells the
/// two sign hypotheses apart on any geometry (SPEC §8; [`crate::sign`]).
#[inline(always)]
pub(crate) fn specific_force_transition(x: &Vector9, dt: f64) -> (Matrix3<f64>, Matrix3<f64>) {
    let (w, f) = (x.fixed_rows::<3>(0).into_owned(), x.fixed_rows::<3>(6).into_owned());
    (f.cross_matrix() * dt, Matrix3::identity() - w.cross_matrix() * dt)
}

/// `x_lin(θ) = (w_O, ε, W_xx, W_yy, W_zz, W_xy, W_xz, W_yz)` of a state
/// `θ = (ω, ε, w_O)`, `W = ω ωᵀ` (SPEC §2's linear unknowns).
#[inline(always)]
fn x_lin(x: &Vector9) -> Vector12 {
    let (wx, wy, wz) = (x[0], x[1], x[2]);
    Vector12::from([x[6], x[7], x[8], x[3], x[4], x[5], wx * wx, wy * wy, wz * wz, wx * wy, wx * wz, wy * wz])
}

/// One filter step as the smoother needs it: the prediction the update
/// started from and the updated state, each with its covariance.
#[derive(Debug, Clone, Copy)]
pub(crate) struct FilterStep {
    /// Time step of the prediction into this sample, s.
    pub dt_s: f64,
    /// The filter (re)started at this sample: there is no prediction from
    /// the previous one (`x_pred` is the initial state).
    pub started: bool,
    /// Predicted state and its covariance and information matrix.
    pub x_pred: Vector9,
    pub p_pred: Matrix9,
    pub lambda_pred: Matrix9,
    /// Updated state and covariance.
    pub x: Vector9,
    pub p: Matrix9,
    /// No prior has fixed the sign of ω.
    pub sign_ambiguous: bool,
}

/// The result of one Gauss–Newton step.
pub(crate) struct GaussNewtonStep {
    /// The new linearisation point.
    pub x: Vector9,
    /// Cholesky factor of the information matrix at the old point.
    pub chol: [[f64; 9]; 9],
    /// `gᵀ Λ⁻¹ g`: the step's squared length in the information metric
    /// (the cost decrease the quadratic model predicts, twice).
    pub decrement: f64,
}

/// Gauss–Newton stops once a step's decrement is below this (a step of
/// 1e-4 σ): further steps change nothing the covariance can see.
pub(crate) const CONVERGED_DECREMENT: f64 = 1e-6;

impl FilterStep {
    /// The solution of a state `(ω, ε, w_O)` with covariance `p`.
    pub(crate) fn solution_of(x: &Vector9, p: &Matrix9, sign_ambiguous: bool) -> RateSolution {
        let omega = Vector3::new(x[0], x[1], x[2]);
        let omega_cov = p.fixed_view::<3, 3>(0, 0).into_owned();
        RateSolution {
            f_o_b: Vector3::new(x[6], x[7], x[8]),
            omega_ib_b: omega,
            epsilon_b: Some(Vector3::new(x[3], x[4], x[5])),
            quality: Quality {
                omega_cov,
                flags: QualityFlags {
                    negative_square_clamped: false,
                    sign_ambiguous,
                    below_effective_use: omega_cov.trace() > 0.25 * omega.norm_squared(),
                },
            },
        }
    }

    /// The filtered solution of this step.
    pub(crate) fn solution(&self) -> RateSolution {
        Self::solution_of(&self.x, &self.p, self.sign_ambiguous)
    }
}

impl Recursive {
    /// [`RateSolver::step`], returning the prediction and update (inlined,
    /// so that `step` does not copy out what it does not use).
    #[inline(always)]
    pub(crate) fn step_recorded(
        &mut self,
        readings: &[f64],
        ages_s: Option<&[f64]>,
        gyro: Option<&GyroInformation>,
        dt_s: f64,
    ) -> Result<FilterStep, SolverError> {
        check_sample(readings, self.zcols.len(), dt_s)?;
        // The measurement (clock term checked before any state changes).
        let (k, z) = self.normal_equations(readings, ages_s)?;
        let (x_pred, p_pred, iters, started) = match self.state {
            Some((mut x, mut p)) => {
                self.predict(&mut x, &mut p, dt_s);
                (x, p, self.iterations, false)
            }
            None => {
                // Gyros that see every axis anchor the sign from the start.
                if let Some(g) = gyro.filter(|g| self.prior.is_none() && g.sees_every_axis())
                    && let Some(inv) = g.information.try_inverse()
                {
                    self.prior = Some(inv * g.weighted_rate);
                }
                let (x, p) = self.initialise(readings, ages_s, dt_s)?;
                (x, p, self.iterations.max(FIRST_ITERATIONS), true)
            }
        };
        if gyro.is_some_and(GyroInformation::sees_every_axis) {
            self.anchored = true;
        }
        let lp = spd::cholesky(&p_pred.data.0).ok_or(SolverError::Singular { what: "predicted covariance" })?;
        let lambda_pred = Matrix9::from_data(ArrayStorage(spd::inverse(&lp)));
        let mut xj = x_pred;
        let mut chol = None;
        for it in 0..iters {
            let GaussNewtonStep { x: xn, chol: c, decrement } =
                Self::gauss_newton(&k, &z, &x_pred, &lambda_pred, &xj, it > 0, gyro)?;
            xj = xn;
            chol = Some(c);
            if decrement < CONVERGED_DECREMENT {
                break;
            }
        }
        let Some(c) = chol else {
            return Err(SolverError::Singular { what: "filter information matrix" });
        };
        let p = Matrix9::from_data(ArrayStorage(spd::inverse(&c)));
        // −2 log p(A | past) up to a constant of the readings alone (Laplace
        // at the update): the MAP cost plus log det Λ_post − log det Λ_pred.
        // The accelerometers' only: the sign test it serves runs without
        // gyros (with them, Λ_post's determinant holds their information
        // and the cost lacks their residual).
        let log_det = |l: &[[f64; 9]; 9]| 2.0 * (0..9).map(|i| l[i][i].ln()).sum::<f64>();
        let xl = x_lin(&xj);
        let dx = xj - x_pred;
        let evidence = xl.dot(&(k * xl)) - 2.0 * xl.dot(&z) + dx.dot(&(lambda_pred * dx)) + log_det(&c) + log_det(&lp);
        if xj.iter().any(|v| !v.is_finite()) {
            return Err(SolverError::Singular { what: "filter update (non-finite state)" });
        }
        let p = 0.5 * (p + p.transpose());
        self.state = Some((xj, p));
        self.last_evidence = evidence;
        self.prior = None;
        Ok(FilterStep { dt_s, started, x_pred, p_pred, lambda_pred, x: xj, p, sign_ambiguous: !self.anchored })
    }
}

impl Recursive {
    /// The latest sample's evidence `−2 log p(A_k | A_<k)`, up to a
    /// constant of the readings alone (the sign test's statistic).
    pub fn last_evidence(&self) -> f64 {
        self.last_evidence
    }

    /// A copy with ω reflected (`ω → −ω`, with the covariance's cross
    /// terms): the other sign hypothesis on the same readings.
    pub fn reflected(&self) -> Self {
        let mut r = self.clone();
        if let Some((x, p)) = &mut r.state {
            crate::sign::reflect(x, p);
        }
        r.prior = r.prior.map(|w| -w);
        r
    }
}

impl RateSolver for Recursive {
    fn reading_count(&self) -> usize {
        self.zcols.len()
    }

    fn step(&mut self, readings: &[f64], dt_s: f64) -> Result<RateSolution, SolverError> {
        self.step_recorded(readings, None, None, dt_s).map(|r| r.solution())
    }

    fn step_aged(&mut self, readings: &[f64], ages_s: &[f64], dt_s: f64) -> Result<RateSolution, SolverError> {
        self.step_recorded(readings, Some(ages_s), None, dt_s).map(|r| r.solution())
    }

    fn step_fused(
        &mut self,
        readings: &[f64],
        ages_s: Option<&[f64]>,
        gyro: &GyroInformation,
        dt_s: f64,
    ) -> Result<RateSolution, SolverError> {
        self.step_recorded(readings, ages_s, Some(gyro), dt_s).map(|r| r.solution())
    }

    fn set_rate_prior(&mut self, omega_ib_b: Vector3<f64>) {
        self.set_pending(Some(omega_ib_b));
    }

    fn reset(&mut self) {
        self.set_pending(None);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use abins_sensor_model::SensingElement;

    fn six_radial() -> ArrayGeometry {
        let els = (0..6)
            .map(|i| {
                let mut e = Vector3::zeros();
                e[i % 3] = if i < 3 { 1.0 } else { -1.0 };
                SensingElement { position_m: e * 0.1, axis: e }
            })
            .collect();
        ArrayGeometry::try_new(els).unwrap()
    }

    #[test]
    fn specific_force_transition_is_the_jacobian_of_the_prediction() {
        // w_O⁺ = w_O − Δt ω × w_O, differentiated numerically.
        let x = Vector9::from([3.0, -2.0, 5.0, 0.1, 0.2, 0.3, 1.0, -4.0, -9.0]);
        let dt = 1e-2;
        let next = |x: &Vector9| {
            let (w, f) = (x.fixed_rows::<3>(0).into_owned(), x.fixed_rows::<3>(6).into_owned());
            f - dt * w.cross(&f)
        };
        let (a, b) = specific_force_transition(&x, dt);
        for j in 0..3 {
            for (block, offset) in [(&a, 0), (&b, 6)] {
                let mut hi = x;
                let mut lo = x;
                hi[offset + j] += 1e-6;
                lo[offset + j] -= 1e-6;
                let column = (next(&hi) - next(&lo)) / 2e-6;
                assert!(
                    (column - block.column(j)).norm() < 1e-8,
                    "column {j} at {offset}: {column} vs {}",
                    block.column(j)
                );
            }
        }
    }

    #[test]
    fn predict_is_f_p_ft_plus_q_with_the_full_transition() {
        // The in-place block updates against an explicit 9 × 9 F and Q.
        let g = six_radial();
        let r = Recursive::builder(&g)
            .with_initial_rate(Vector3::x())
            .rate_noise(0.3)
            .angular_accel_noise(7.0)
            .specific_force_noise(2.0)
            .build()
            .unwrap();
        let x0 = Vector9::from([3.0, -2.0, 5.0, 0.1, 0.2, 0.3, 1.0, -4.0, -9.0]);
        let a = Matrix9::from_fn(|i, j| ((i * 7 + j * 3) % 5) as f64 * 0.1 + if i == j { 1.0 } else { 0.0 });
        let p0 = a * a.transpose();
        let dt = 1e-2;
        let (mut x, mut p) = (x0, p0);
        r.predict(&mut x, &mut p, dt);
        let (fa, fb) = specific_force_transition(&x0, dt);
        let mut f = Matrix9::identity();
        f.fixed_view_mut::<3, 3>(0, 3).copy_from(&(Matrix3::identity() * dt));
        f.fixed_view_mut::<3, 3>(6, 0).copy_from(&fa);
        f.fixed_view_mut::<3, 3>(6, 6).copy_from(&fb);
        let (qw, qe, qf) = (0.3f64.powi(2), 7.0f64.powi(2), 2.0f64.powi(2));
        let mut q = Matrix9::zeros();
        for k in 0..3 {
            q[(k, k)] = qe * dt.powi(3) / 3.0 + qw * dt;
            q[(k, k + 3)] = qe * dt * dt / 2.0;
            q[(k + 3, k)] = qe * dt * dt / 2.0;
            q[(k + 3, k + 3)] = qe * dt;
            q[(k + 6, k + 6)] = qf * dt;
        }
        let expected = f * p0 * f.transpose() + q;
        assert!((p - expected).abs().max() < 1e-12 * expected.abs().max(), "{p} vs {expected}");
        // The mean: ω + ε Δt, ε, w_O − Δt ω × w_O (ω before the step).
        let (w, e, wo) = (x0.fixed_rows::<3>(0), x0.fixed_rows::<3>(3), x0.fixed_rows::<3>(6));
        assert_eq!(x.fixed_rows::<3>(0).into_owned(), w + dt * e);
        assert_eq!(x.fixed_rows::<3>(6).into_owned(), wo - dt * w.cross(&wo));
    }

    #[test]
    fn rank_deficient_needs_a_prior_and_then_runs() {
        let g = six_radial();
        assert!(matches!(Recursive::builder(&g).build(), Err(SolverError::RankDeficient { .. })));
        let w = Vector3::new(20.0, -3.0, 1.0);
        let mut r = Recursive::builder(&g).with_initial_rate(w * 1.05).build().unwrap();
        // Ideal readings, ε = 0 (it is unobservable here anyway).
        let a: Vec<f64> = g.elements().iter().map(|el| (w.cross(&w.cross(&el.position_m))).dot(&el.axis)).collect();
        let mut sol = r.step(&a, 1e-3).unwrap();
        for _ in 0..200 {
            sol = r.step(&a, 1e-3).unwrap();
        }
        assert!((sol.omega_ib_b - w).norm() < 1e-6 * w.norm(), "{}", sol.omega_ib_b);
        assert!(r.step(&a[..5], 1e-3).is_err());
        assert!(r.step(&a, -1.0).is_err());
        assert!(Recursive::builder(&g).with_initial_rate(w).iterations(0).build().is_err());
    }
}
