//! Fixed-lag Rauch–Tung–Striebel smoother over the [`Recursive`] estimator,
//! for replaying logs, where later samples are available.
//!
//! The filter's estimate at a sample uses that sample and the ones before
//! it. The smoother also uses the `lag` samples after it, through the
//! filter's own dynamic model (`ω⁺ = ω + ε Δt`, ε a random walk, w_O
//! turning with the body): the RTS
//! backward recursion over the stored predictions and updates,
//!
//! ```text
//! C_k  = P_k F_{k+1}ᵀ P⁻_{k+1}⁻¹
//! x̂_k  = x_k + C_k (x̂_{k+1} − x⁻_{k+1})
//! P̂_k  = P_k + C_k (P̂_{k+1} − P⁻_{k+1}) C_kᵀ
//! ```
//!
//! with `x⁻, P⁻` the prediction into sample k+1 and `F` its transition
//! matrix. The measurement linearisation is the (iterated) filter's; this
//! is the extended RTS smoother.
//!
//! Samples are smoothed in blocks: once `2·lag` filtered samples are held,
//! one backward pass over all of them releases the oldest `lag`, each with
//! at least `lag` later samples behind its estimate. Memory is bounded by
//! the lag (about 2 KB a sample held), and the cost is two backward steps
//! a sample on average. Over a lag longer than the filter's memory the
//! result equals the smoother over the whole log.
//!
//! Solutions come out in input order, `lag` to `2·lag` samples after their
//! sample went in; [`FixedLagSmoother::finish`] releases the rest at the end
//! of the data.

use crate::recursive::{FilterStep, Matrix9, Vector9, specific_force_transition};
use crate::{GyroInformation, RateSolution, RateSolver, Recursive, SolverError};
use std::collections::VecDeque;

/// Fixed-lag RTS smoother (see the [module docs](self)).
#[derive(Debug, Clone)]
pub struct FixedLagSmoother {
    filter: Recursive,
    lag: usize,
    /// Filtered samples not yet released, oldest first.
    window: VecDeque<FilterStep>,
    /// Smoothed states of the window, from the last backward pass.
    scratch: Vec<(Vector9, Matrix9)>,
    ready: VecDeque<RateSolution>,
    /// A backward pass went non-finite: every later call fails.
    failed: bool,
}

/// The error of a backward pass that went non-finite, and of every call
/// after it.
const NON_FINITE: SolverError = SolverError::Singular { what: "smoother (non-finite smoothed state)" };

impl FixedLagSmoother {
    /// Smooth `filter`'s estimates over `lag_samples` (≥ 1) later samples.
    /// `filter` should be freshly built (its prior, if any, still pending).
    pub fn new(filter: Recursive, lag_samples: usize) -> Result<Self, SolverError> {
        if lag_samples == 0 {
            return Err(SolverError::InvalidParameter { name: "lag_samples", value: 0.0, expected: ">= 1" });
        }
        Ok(FixedLagSmoother {
            filter,
            lag: lag_samples,
            window: VecDeque::with_capacity(2 * lag_samples),
            scratch: Vec::with_capacity(2 * lag_samples),
            ready: VecDeque::with_capacity(lag_samples),
            failed: false,
        })
    }

    /// The filter being smoothed.
    pub fn filter(&self) -> &Recursive {
        &self.filter
    }

    /// A copy with ω reflected in the filter, every held step and every
    /// solution not yet taken (the other sign hypothesis, [`crate::sign`]).
    pub(crate) fn reflected_copy(&self) -> Self {
        let mut r = self.clone();
        r.filter = self.filter.reflected();
        for s in &mut r.window {
            crate::sign::reflect(&mut s.x_pred, &mut s.p_pred);
            crate::sign::reflect(&mut s.x, &mut s.p);
            let mut unused = Vector9::zeros();
            crate::sign::reflect(&mut unused, &mut s.lambda_pred);
        }
        r.scratch.clear();
        for s in &mut r.ready {
            crate::stage::reflect_solution(s);
        }
        r
    }

    /// The lag, samples.
    pub fn lag(&self) -> usize {
        self.lag
    }

    /// Number of readings each sample must have (the filter's).
    pub fn reading_count(&self) -> usize {
        self.filter.reading_count()
    }

    /// Filter one sample (arguments as [`RateSolver::step`]); when enough
    /// samples are held, smooth and release a block for [`Self::pop`]. A
    /// sample the filter refuses leaves everything as it was. A
    /// non-finite backward pass (overflow on absurd input) is an error,
    /// and so is every later `push` or `finish`: the samples held are lost.
    pub fn push(&mut self, readings: &[f64], dt_s: f64) -> Result<(), SolverError> {
        self.push_inner(readings, None, None, dt_s)
    }

    /// [`Self::push`] with the chips' sample ages, as
    /// [`RateSolver::step_aged`] (the filter must be built with a clock
    /// nuisance).
    pub fn push_aged(&mut self, readings: &[f64], ages_s: &[f64], dt_s: f64) -> Result<(), SolverError> {
        self.push_inner(readings, Some(ages_s), None, dt_s)
    }

    /// [`Self::push`] (with ages where given) with the sample's gyro
    /// readings fused, as [`RateSolver::step_fused`].
    pub fn push_fused(
        &mut self,
        readings: &[f64],
        ages_s: Option<&[f64]>,
        gyro: &GyroInformation,
        dt_s: f64,
    ) -> Result<(), SolverError> {
        self.push_inner(readings, ages_s, Some(gyro), dt_s)
    }

    fn push_inner(
        &mut self,
        readings: &[f64],
        ages_s: Option<&[f64]>,
        gyro: Option<&GyroInformation>,
        dt_s: f64,
    ) -> Result<(), SolverError> {
        if self.failed {
            return Err(NON_FINITE);
        }
        let step = self.filter.step_recorded(readings, ages_s, gyro, dt_s)?;
        self.window.push_back(step);
        if self.window.len() >= 2 * self.lag {
            self.release(self.window.len() - self.lag)?;
        }
        Ok(())
    }

    /// Anchor the sign of ω at the next sample, as
    /// [`RateSolver::set_rate_prior`] does for the filter. The filter
    /// restarts there, so smoothing does not cross that sample: the samples
    /// before it are smoothed over what came before only.
    pub fn set_rate_prior(&mut self, omega_ib_b: nalgebra::Vector3<f64>) {
        self.filter.set_rate_prior(omega_ib_b);
    }

    /// The oldest released solution, if any (input order).
    pub fn pop(&mut self) -> Option<RateSolution> {
        self.ready.pop_front()
    }

    /// Samples taken but not yet returned by [`Self::pop`].
    pub fn pending(&self) -> usize {
        self.window.len() + self.ready.len()
    }

    /// End of the data: smooth and release every sample held. The last
    /// samples have fewer later samples behind them (the very last is the
    /// filter's own estimate). Pushing may continue afterwards.
    pub fn finish(&mut self) -> Result<(), SolverError> {
        if self.failed {
            return Err(NON_FINITE);
        }
        self.release(self.window.len())
    }

    /// One backward pass over the window; release its oldest `count`.
    fn release(&mut self, count: usize) -> Result<(), SolverError> {
        let Some(last) = self.window.back() else {
            return Ok(());
        };
        self.scratch.clear();
        self.scratch.resize(self.window.len(), (last.x, last.p));
        for k in (0..self.window.len() - 1).rev() {
            let (cur, next) = (&self.window[k], &self.window[k + 1]);
            self.scratch[k] = if next.started {
                // The filter restarted at k + 1: nothing links the two.
                (cur.x, cur.p)
            } else {
                let (xs_next, ps_next) = self.scratch[k + 1];
                backward_step(cur, next, &xs_next, &ps_next)
            };
        }
        if self.scratch[..count].iter().any(|(x, p)| x.iter().chain(p.iter()).any(|v| !v.is_finite())) {
            self.failed = true;
            return Err(NON_FINITE);
        }
        for (step, (x, p)) in self.window.drain(..count).zip(&self.scratch) {
            self.ready.push_back(FilterStep::solution_of(x, p, step.sign_ambiguous));
        }
        Ok(())
    }
}

/// One RTS step: the smoothed state at `cur` from the smoothed state at
/// `next` and the prediction `cur → next`.
#[inline(always)]
fn backward_step(cur: &FilterStep, next: &FilterStep, xs_next: &Vector9, ps_next: &Matrix9) -> (Vector9, Matrix9) {
    // P Fᵀ for the filter's transition from `cur` (`Recursive::predict`):
    // the specific force's columns from the state before the step, then
    // column r < 3 of Fᵀ (row r of F) adds Δt × column r + 3 to column r.
    let (a, b) = specific_force_transition(&cur.x, next.dt_s);
    let mut pft = cur.p;
    let cols = cur.p.fixed_columns::<3>(0) * a.transpose() + cur.p.fixed_columns::<3>(6) * b.transpose();
    pft.fixed_columns_mut::<3>(6).copy_from(&cols);
    for r in 0..3 {
        for i in 0..9 {
            pft[(i, r)] += next.dt_s * cur.p[(i, r + 3)];
        }
    }
    let gain = pft * next.lambda_pred;
    let x = cur.x + gain * (xs_next - next.x_pred);
    let p = cur.p + gain * (ps_next - next.p_pred) * gain.transpose();
    (x, 0.5 * (p + p.transpose()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_zero_lag_is_refused_and_a_broken_pass_stops_everything() {
        let g = abins_sensor_model::ArrayGeometry::try_new(
            (0..12)
                .map(|i| {
                    let mut axis = nalgebra::Vector3::zeros();
                    axis[i % 3] = 1.0;
                    let corner = [[1.0, 1.0, 1.0], [-1.0, 1.0, -1.0], [1.0, -1.0, -1.0], [-1.0, -1.0, 1.0]][i / 3];
                    abins_sensor_model::SensingElement { position_m: nalgebra::Vector3::from(corner) * 0.05, axis }
                })
                .collect(),
        )
        .unwrap();
        let filter = Recursive::builder(&g).build().unwrap();
        assert!(matches!(FixedLagSmoother::new(filter.clone(), 0), Err(SolverError::InvalidParameter { .. })));

        // A backward pass that overflows (white box: a held covariance made
        // huge) is an error, and so is everything after it.
        let mut s = FixedLagSmoother::new(filter, 5).unwrap();
        let readings = vec![0.0; 12];
        s.push(&readings, 1e-3).unwrap();
        s.push(&readings, 1e-3).unwrap();
        s.window[0].p *= f64::MAX;
        assert_eq!(s.finish(), Err(NON_FINITE));
        assert_eq!(s.pop(), None);
        assert_eq!(s.push(&readings, 1e-3), Err(NON_FINITE));
        assert_eq!(s.finish(), Err(NON_FINITE));
    }
}
