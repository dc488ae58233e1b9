//! The sign of ω from the accelerometers alone (SPEC §8), for the
//! recursive estimator without any prior: two sign hypotheses run side by
//! side and the data decide between them.
//!
//! The readings see ω only through `ω ωᵀ`, so at one instant `ω` and `−ω`
//! (with the same ε and w_O) fit them equally. Over time they do not where
//! the geometry observes ε: the filter's dynamics `ω⁺ = ω + ε Δt` carry
//! the true track, while the reflected track would need `−ε`, which the
//! tangential readings contradict as soon as ω changes. [`SignTest`] runs
//! the filter (or its smoother) twice, once reflected (`ω → −ω`), on the
//! same readings, adds up each one's per-sample evidence
//! ([`crate::Recursive`]'s `−2 log p(A_k | A_<k)`, Laplace approximation
//! of the MAP update), and keeps the hypothesis whose evidence leads by
//! [`DECIDE_MARGIN`]; the other is dropped. Solutions before a decision
//! come from the leading hypothesis, flagged `sign_ambiguous`.
//!
//! Started near `ω = 0` (a log that begins at rest) the two copies are the
//! same state, and where ε is observable both take the sign of the motion
//! from it through the dynamics: once their tracks meet away from zero the
//! test closes as `agreed`.
//!
//! Near `ω = 0` the sign is open again (the track may cross zero or turn
//! back): when the kept estimate's |ω| falls below [`REEXAMINE_SIGMAS`]
//! times its own σ, a reflected copy starts again and the test reruns.
//! Every decision is recorded ([`SignDecision`]).

use crate::recursive::{Matrix9, Vector9};
use crate::{GyroInformation, RateSolution, RateStage, SolverError};

/// `−2 log` likelihood ratio at which a hypothesis is kept (e¹⁰ ≈ 22 000 : 1).
pub const DECIDE_MARGIN: f64 = 20.0;

/// A decided sign is re-examined once |ω| is below this many σ of ω.
pub const REEXAMINE_SIGMAS: f64 = 3.0;

/// A rate stage that can be run as one sign hypothesis.
pub trait Hypothesis: RateStage {
    /// The latest sample's evidence, `−2 log p(A_k | A_<k)` up to a
    /// constant that is the same for every hypothesis on the same readings.
    fn last_evidence(&self) -> f64;
    /// The latest filtered (ω, P_ωω) (for the near-zero test).
    fn last_rate(&self) -> Option<(nalgebra::Vector3<f64>, nalgebra::Matrix3<f64>)>;
    /// A copy with ω reflected (`ω → −ω` in every state it holds).
    fn reflected(&self) -> Self
    where
        Self: Sized;
}

/// One decision between the two hypotheses.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SignDecision {
    /// Zero-based index of the sample at which it was made.
    pub sample: u64,
    /// Index of the sample at which this test started (0, or where |ω|
    /// came near zero).
    pub started_at_sample: u64,
    /// `−2 log` likelihood ratio of the kept hypothesis over the other.
    pub margin: f64,
    /// The kept hypothesis is the reflected one (the sign was flipped).
    pub flipped: bool,
    /// The two tracks met (each within [`REEXAMINE_SIGMAS`] σ of the
    /// other, away from zero): started near ω = 0, both took their sign
    /// from ε through the dynamics, and there was nothing left to decide.
    pub agreed: bool,
}

/// Two sign hypotheses over one estimator (see the [module docs](self)).
pub struct SignTest<H: Hypothesis> {
    kept: H,
    rival: Option<H>,
    /// Σ evidence(rival) − Σ evidence(kept) since the test started.
    margin: f64,
    pushed: u64,
    decisions: Vec<SignDecision>,
    /// Sample intervals whose solutions come out flagged: from a test's
    /// start to its decision (`None`: still open), oldest first.
    open: std::collections::VecDeque<(u64, Option<u64>)>,
    popped: u64,
}

impl<H: Hypothesis> SignTest<H> {
    /// Test the sign of `stage` (built without a prior) from its first sample.
    pub fn new(stage: H) -> Self {
        SignTest {
            kept: stage,
            rival: None,
            margin: 0.0,
            pushed: 0,
            decisions: Vec::new(),
            open: std::collections::VecDeque::from([(0, None)]),
            popped: 0,
        }
    }

    /// The decisions so far, oldest first.
    pub fn decisions(&self) -> &[SignDecision] {
        &self.decisions
    }

    /// The rival's evidence leads: its solutions come out while the test
    /// is open. (A hysteresis on the lead, tried at 4, made it worse on the
    /// face-diagonal six: there the margin stays within a few units of zero
    /// and its sign is what carries the information.)
    fn rival_leads(&self) -> bool {
        self.rival.is_some() && self.margin < 0.0
    }

    /// Where the latest test started (the back of `open`).
    fn started_at(&self) -> u64 {
        self.open.back().map_or(0, |(start, _)| *start)
    }

    fn after_push(&mut self, first: bool) {
        let k = self.pushed;
        self.pushed += 1;
        if first {
            // The first sample fixed the kept hypothesis's sign arbitrarily:
            // its reflection is the rival.
            self.rival = Some(self.kept.reflected());
            return;
        }
        if let Some(rival) = &self.rival {
            self.margin += rival.last_evidence() - self.kept.last_evidence();
            let agreed = match (self.kept.last_rate(), rival.last_rate()) {
                (Some((a, p)), Some((b, _))) => {
                    let sigma = p.trace().sqrt();
                    a.norm() > REEXAMINE_SIGMAS * sigma && (a - b).norm() < REEXAMINE_SIGMAS * sigma
                }
                _ => false,
            };
            if agreed || self.margin.abs() >= DECIDE_MARGIN {
                let flipped = !agreed && self.margin < 0.0;
                let rival = self.rival.take().expect("checked above");
                if flipped {
                    self.kept = rival;
                }
                self.decisions.push(SignDecision {
                    sample: k,
                    started_at_sample: self.started_at(),
                    margin: self.margin.abs(),
                    flipped,
                    agreed,
                });
                self.margin = 0.0;
                if let Some(last) = self.open.back_mut() {
                    last.1 = Some(k);
                }
            }
        } else if let Some((w, p)) = self.kept.last_rate() {
            let sigma = p.trace().sqrt();
            if w.norm() < REEXAMINE_SIGMAS * sigma {
                self.rival = Some(self.kept.reflected());
                self.open.push_back((k, None));
            }
        }
    }
}

impl<H: Hypothesis> RateStage for SignTest<H> {
    fn push(&mut self, readings: &[f64], ages_s: Option<&[f64]>, dt_s: f64) -> Result<(), SolverError> {
        let first = self.pushed == 0;
        if let Some(r) = &mut self.rival {
            r.push(readings, ages_s, dt_s)?;
        }
        self.kept.push(readings, ages_s, dt_s)?;
        self.after_push(first);
        Ok(())
    }

    fn push_fused(
        &mut self,
        _readings: &[f64],
        _ages_s: Option<&[f64]>,
        _gyro: &GyroInformation,
        _dt_s: f64,
    ) -> Result<(), SolverError> {
        // With gyros there is no sign to test.
        Err(SolverError::NoGyroFusion)
    }

    fn pop(&mut self) -> Option<RateSolution> {
        let mut s = self.kept.pop()?;
        let rival_leads = self.rival_leads();
        if let Some(r) = &mut self.rival {
            // Released in lockstep; while the test is open the hypothesis
            // whose evidence leads gives the solution.
            let theirs = r.pop();
            if rival_leads && let Some(t) = theirs {
                s = t;
            }
        }
        let j = self.popped;
        while self.open.front().is_some_and(|(_, end)| end.is_some_and(|e| e < j)) {
            self.open.pop_front();
        }
        s.quality.flags.sign_ambiguous = self.open.front().is_some_and(|(start, _)| *start <= j);
        self.popped += 1;
        Some(s)
    }

    fn finish(&mut self) -> Result<(), SolverError> {
        if let Some(r) = &mut self.rival {
            r.finish()?;
        }
        self.kept.finish()
    }

    fn sign_decisions(&self) -> &[SignDecision] {
        &self.decisions
    }

    fn sign_test_open_since(&self) -> Option<u64> {
        self.rival.is_some().then(|| self.started_at())
    }
}

/// `T x` and `T P T` for `T = diag(−I₃, I₃, I₃)` (ω reflected).
pub(crate) fn reflect(x: &mut Vector9, p: &mut Matrix9) {
    for k in 0..3 {
        x[k] = -x[k];
    }
    for r in 0..9 {
        for c in 0..9 {
            if (r < 3) != (c < 3) {
                p[(r, c)] = -p[(r, c)];
            }
        }
    }
}
