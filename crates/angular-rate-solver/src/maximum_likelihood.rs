//! Per-sample maximum likelihood (Gauss–Newton), the reference point of
//! the literature (Skog et al. 2016, SPEC §7).
//!
//! Each sample is solved on its own: the exact measurement equation of SPEC
//! §2 with white noise σ_i, and with the chips' sample ages the clock
//! nuisance `v` of [`crate::clock_nuisance`] (its directions projected
//! out), minimised over `θ = (ω, ε, w_O)` by Gauss–Newton from the
//! least-squares solution. No motion model links the samples: what one
//! sample's readings say about ω, and nothing else, so on unbiased data
//! its error covariance approaches the per-sample CRB at high rates. The
//! sign of ω is the one least squares carries (its ε integration, SPEC
//! §8); the iterations never flip it.
//!
//! The normal equations are those of [`crate::Recursive`]'s update, without
//! the prediction (a vanishing prior keeps them regular where ω, and with
//! it the centripetal information, is near zero).

use crate::clock_nuisance::ClockNuisanceSpec;
use crate::common::{check_sample, sigmas};
use crate::least_squares::LeastSquares;
use crate::recursive::{FilterStep, Matrix9, Recursive, Vector9};
use crate::spd;
use crate::{RateSolution, RateSolver, SolverError};
use abins_sensor_model::ArrayGeometry;
use nalgebra::{ArrayStorage, Vector3};

/// Information of the vanishing prior that keeps the normal equations
/// regular (a σ of 1e4 in SI units on every component).
const PRIOR_INFORMATION: f64 = 1e-8;

/// Configuration of a [`MaximumLikelihood`] solver.
#[derive(Debug, Clone)]
pub struct MaximumLikelihoodBuilder {
    geometry: ArrayGeometry,
    reading_sigma: f64,
    reading_sigmas: Option<Vec<f64>>,
    initial_rate: Option<Vector3<f64>>,
    clock: Option<ClockNuisanceSpec>,
    iterations: usize,
}

impl MaximumLikelihoodBuilder {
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

    /// Model the chips' sample clocks (see [`crate::clock_nuisance`]).
    pub fn clock_nuisance(mut self, spec: ClockNuisanceSpec) -> Self {
        self.clock = Some(spec);
        self
    }

    /// Gauss–Newton iterations per sample (default 5).
    pub fn iterations(mut self, n: usize) -> Self {
        self.iterations = n;
        self
    }

    /// Build; the geometry must support [`LeastSquares`] (rank 12).
    pub fn build(self) -> Result<MaximumLikelihood, SolverError> {
        if self.iterations == 0 {
            return Err(SolverError::InvalidParameter { name: "iterations", value: 0.0, expected: ">= 1" });
        }
        let n = self.geometry.len();
        let sig = sigmas(n, self.reading_sigma, self.reading_sigmas.as_deref())?;
        let mut lsq = LeastSquares::builder(&self.geometry).reading_sigmas(&sig);
        let mut filter = Recursive::builder(&self.geometry).reading_sigmas(&sig);
        if let Some(w) = self.initial_rate {
            lsq = lsq.with_initial_rate(w);
        }
        if let Some(spec) = self.clock {
            lsq = lsq.clock_nuisance(spec);
            filter = filter.clock_nuisance(spec);
        }
        let lsq = lsq.build()?;
        // The normal equations (K₀, the projection and the clock terms) are
        // the recursive estimator's; its motion model is not used.
        let normal = filter.with_initial_rate(Vector3::zeros()).build()?;
        Ok(MaximumLikelihood { lsq, normal, iterations: self.iterations })
    }
}

/// Per-sample maximum-likelihood solver (see the [module docs](self)).
#[derive(Debug, Clone)]
pub struct MaximumLikelihood {
    lsq: LeastSquares,
    normal: Recursive,
    iterations: usize,
}

impl MaximumLikelihood {
    /// Start configuring a solver for `geometry`.
    pub fn builder(geometry: &ArrayGeometry) -> MaximumLikelihoodBuilder {
        MaximumLikelihoodBuilder {
            geometry: geometry.clone(),
            reading_sigma: 1e-3,
            reading_sigmas: None,
            initial_rate: None,
            clock: None,
            iterations: 5,
        }
    }

    fn solve(&mut self, readings: &[f64], ages_s: Option<&[f64]>, dt_s: f64) -> Result<RateSolution, SolverError> {
        check_sample(readings, self.lsq.reading_count(), dt_s)?;
        let (k, z) = self.normal.normal_equations(readings, ages_s)?;
        let start = match ages_s {
            Some(a) => self.lsq.step_aged(readings, a, dt_s)?,
            None => self.lsq.step(readings, dt_s)?,
        };
        let mut x0 = Vector9::zeros();
        x0.fixed_rows_mut::<3>(0).copy_from(&start.omega_ib_b);
        x0.fixed_rows_mut::<3>(3).copy_from(&start.epsilon_b.unwrap_or_else(Vector3::zeros));
        x0.fixed_rows_mut::<3>(6).copy_from(&start.f_o_b);
        let lambda0 = Matrix9::identity() * PRIOR_INFORMATION;
        let mut x = x0;
        let mut chol = None;
        for it in 0..self.iterations {
            let step = Recursive::gauss_newton(&k, &z, &x0, &lambda0, &x, it > 0, None)?;
            x = step.x;
            chol = Some(step.chol);
            if step.decrement < crate::recursive::CONVERGED_DECREMENT {
                break;
            }
        }
        let p = match chol {
            Some(c) => Matrix9::from_data(ArrayStorage(spd::inverse(&c))),
            None => return Err(SolverError::Singular { what: "per-sample information matrix" }),
        };
        if x.iter().any(|v| !v.is_finite()) {
            return Err(SolverError::Singular { what: "per-sample maximum likelihood (non-finite state)" });
        }
        let mut sol = FilterStep::solution_of(&x, &(0.5 * (p + p.transpose())), start.quality.flags.sign_ambiguous);
        sol.quality.flags.negative_square_clamped = start.quality.flags.negative_square_clamped;
        Ok(sol)
    }
}

impl RateSolver for MaximumLikelihood {
    fn reading_count(&self) -> usize {
        self.lsq.reading_count()
    }

    fn step(&mut self, readings: &[f64], dt_s: f64) -> Result<RateSolution, SolverError> {
        self.solve(readings, None, dt_s)
    }

    fn step_aged(&mut self, readings: &[f64], ages_s: &[f64], dt_s: f64) -> Result<RateSolution, SolverError> {
        self.solve(readings, Some(ages_s), dt_s)
    }

    fn set_rate_prior(&mut self, omega_ib_b: Vector3<f64>) {
        self.lsq.set_rate_prior(omega_ib_b);
    }

    fn reset(&mut self) {
        self.lsq.reset();
    }
}
