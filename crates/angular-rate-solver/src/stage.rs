//! The rate stage: what sits between the readings and the strapdown. Samples
//! go in one by one; solutions come out in sample order, at once for a
//! solver ([`Direct`]) or some samples later for the
//! [`crate::FixedLagSmoother`], and all of them after [`RateStage::finish`].

use crate::{GyroInformation, RateSolution, RateSolver, SolverError};

/// Samples in, solutions out in sample order.
pub trait RateStage {
    /// One sample: `readings` in geometry order (m/s²), the chips' sample
    /// ages `ages_s` (one per triad, s; SPEC §9) where the clock model is
    /// on, `dt_s` since the previous sample. A refused sample leaves the
    /// stage as it was.
    fn push(&mut self, readings: &[f64], ages_s: Option<&[f64]>, dt_s: f64) -> Result<(), SolverError>;

    /// [`RateStage::push`] with the sample's gyro readings fused
    /// ([`RateSolver::step_fused`]); a stage whose solver does not fuse
    /// gyros refuses it ([`SolverError::NoGyroFusion`]).
    fn push_fused(
        &mut self,
        readings: &[f64],
        ages_s: Option<&[f64]>,
        gyro: &GyroInformation,
        dt_s: f64,
    ) -> Result<(), SolverError>;

    /// The oldest solution not yet taken, once it is ready.
    fn pop(&mut self) -> Option<RateSolution>;

    /// End of the data: release every solution held.
    fn finish(&mut self) -> Result<(), SolverError>;

    /// The sign decisions of a [`crate::sign::SignTest`] so far (none for
    /// other stages).
    fn sign_decisions(&self) -> &[crate::sign::SignDecision] {
        &[]
    }

    /// The sample (push index) at which a [`crate::sign::SignTest`]'s open
    /// test started; `None` when none is open or the stage tests no sign.
    fn sign_test_open_since(&self) -> Option<u64> {
        None
    }
}

/// Any [`RateSolver`] as a stage: each sample's solution is ready at once.
pub struct Direct<S: ?Sized> {
    ready: Option<RateSolution>,
    solver: Box<S>,
}

impl<S: RateSolver + ?Sized> Direct<S> {
    /// `solver`, sample by sample.
    pub fn new(solver: Box<S>) -> Self {
        Direct { ready: None, solver }
    }

    /// The solver.
    pub fn solver(&self) -> &S {
        &self.solver
    }
}

impl<S: RateSolver + ?Sized> RateStage for Direct<S> {
    fn push(&mut self, readings: &[f64], ages_s: Option<&[f64]>, dt_s: f64) -> Result<(), SolverError> {
        let solution = match ages_s {
            None => self.solver.step(readings, dt_s)?,
            Some(a) => self.solver.step_aged(readings, a, dt_s)?,
        };
        self.ready = Some(solution);
        Ok(())
    }

    fn push_fused(
        &mut self,
        readings: &[f64],
        ages_s: Option<&[f64]>,
        gyro: &GyroInformation,
        dt_s: f64,
    ) -> Result<(), SolverError> {
        self.ready = Some(self.solver.step_fused(readings, ages_s, gyro, dt_s)?);
        Ok(())
    }

    fn pop(&mut self) -> Option<RateSolution> {
        self.ready.take()
    }

    fn finish(&mut self) -> Result<(), SolverError> {
        Ok(())
    }
}

impl RateStage for crate::FixedLagSmoother {
    fn push(&mut self, readings: &[f64], ages_s: Option<&[f64]>, dt_s: f64) -> Result<(), SolverError> {
        match ages_s {
            None => crate::FixedLagSmoother::push(self, readings, dt_s),
            Some(a) => self.push_aged(readings, a, dt_s),
        }
    }

    fn push_fused(
        &mut self,
        readings: &[f64],
        ages_s: Option<&[f64]>,
        gyro: &GyroInformation,
        dt_s: f64,
    ) -> Result<(), SolverError> {
        crate::FixedLagSmoother::push_fused(self, readings, ages_s, gyro, dt_s)
    }

    fn pop(&mut self) -> Option<RateSolution> {
        crate::FixedLagSmoother::pop(self)
    }

    fn finish(&mut self) -> Result<(), SolverError> {
        crate::FixedLagSmoother::finish(self)
    }
}

/// A solution with ω reflected (the other sign hypothesis's).
pub(crate) fn reflect_solution(s: &mut RateSolution) {
    s.omega_ib_b = -s.omega_ib_b;
}

impl crate::sign::Hypothesis for Direct<crate::Recursive> {
    fn last_evidence(&self) -> f64 {
        self.solver.last_evidence()
    }

    fn last_rate(&self) -> Option<(nalgebra::Vector3<f64>, nalgebra::Matrix3<f64>)> {
        self.solver.rate_estimate()
    }

    fn reflected(&self) -> Self {
        let mut ready = self.ready;
        if let Some(s) = &mut ready {
            reflect_solution(s);
        }
        Direct { ready, solver: Box::new(self.solver.reflected()) }
    }
}

impl crate::sign::Hypothesis for crate::FixedLagSmoother {
    fn last_evidence(&self) -> f64 {
        self.filter().last_evidence()
    }

    fn last_rate(&self) -> Option<(nalgebra::Vector3<f64>, nalgebra::Matrix3<f64>)> {
        self.filter().rate_estimate()
    }

    fn reflected(&self) -> Self {
        self.reflected_copy()
    }
}
