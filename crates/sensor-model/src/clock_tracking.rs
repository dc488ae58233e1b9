//! The chips' sample-clock phases from the accelerometers alone (SPEC §9).
//!
//! **What the data show.** With the triads' readings `Y_k` (chips × 3,
//! array frame) at sample `k`, the best rigid-body field (SPEC §2's twelve
//! parameters: for co-located triads, per array axis the span of
//! `{1, r_x, r_y, r_z}` over the chips) leaves the residual
//! `R_k = P⊥ Y_k`. The clock term of SPEC §9 makes it
//!
//! ```text
//! R_k ≈ −P⊥ τ_k v_kᵀ + noise            (rank one)
//! ```
//!
//! with `τ_k` the chips' sample ages and `v_k` a nuisance 3-vector. For
//! ages `τ` the best rank-one fit with that left factor explains
//! `‖R_kᵀ τ‖² / (τᵀ P⊥ τ)` of the residual energy `‖R_k‖²`.
//!
//! **Model.** Chip `i`'s age is `frac(f_i t − ψ_i(t)) / f_i` with its rate
//! `f_i` known (from the gyros, [`crate::clock_fit`]) and a phase
//! `ψ_i(t)` (cycles) that drifts slowly as the clocks wander with
//! temperature: `ψ̇_i = ρ_i`, `ρ_i` a random walk. The readout clock of a
//! new recording may differ from the calibration's by tens of ppm, which
//! shifts every `f_i` alike: acquisition searches that common shift.
//!
//! **Estimation.** Samples whose residual stands out of the noise are kept
//! over a window (default 6 s). Every step (default 2 s) the window's
//! phases are fitted by coordinate ascent of the explained energy
//!
//! ```text
//! S(ψ) = Σ_k ‖R_kᵀ τ_k(ψ)‖² / (τ_k(ψ)ᵀ P⊥ τ_k(ψ))
//! ```
//!
//! (one chip at a time on a shrinking grid; the sawtooth's wrap makes `S`
//! piecewise smooth, so no derivatives), starting from the prediction;
//! the first window, and any window the prediction explains poorly, is
//! searched globally (random starts × common rate shifts). Each fitted
//! phase, with a σ from the window's information, updates a per-chip
//! Kalman filter on `(ψ_i, ρ_i)`.
//!
//! * Streaming: [`ClockTracker::ages_now`] extrapolates the filtered
//!   phases: ages for a sample use only earlier samples.
//! * Offline: [`ClockTracker::finish`] runs the Rauch–Tung–Striebel
//!   smoother over the fits and returns a [`ClockTrack`], phases
//!   interpolated between window centres.
//!
//! Only the ages' part outside the span of `{1, r}` is seen at one sample;
//! over time, the chips' different beats make all of them identifiable. A
//! common error of every age does not matter downstream (it moves only the
//! specific force at O, see `abins_angular_rate`).

use crate::clock::age_from_cycles;
use crate::error::{SensorError, check_positive};
use nalgebra::{DMatrix, Vector3};
use std::collections::VecDeque;

/// Settings of a [`ClockTracker`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClockTrackerConfig {
    /// Length of the window of samples each fit uses, s.
    pub window_s: f64,
    /// Time between fits, s.
    pub step_s: f64,
    /// White noise σ of one accelerometer reading at rest, m/s²: a sample
    /// counts as informative when its residual energy exceeds
    /// [`Self::snr`] times what that noise gives.
    pub noise_sigma_mps2: f64,
    /// Energy ratio over the noise for a sample to be used.
    pub snr: f64,
    /// Random walk of the phase drift rate, cycles/s/√s (the clocks'
    /// wander; the MIMU4444's chips drift by a few mHz a minute).
    pub rate_walk: f64,
    /// Acquisition searches a common rate shift in ±this, Hz.
    pub acquisition_shift_hz: f64,
    /// Step of that search, Hz.
    pub acquisition_shift_step_hz: f64,
    /// Offline: how far after a sample the fits that smooth its phases
    /// reach, s (the phase filters forget over minutes: 30 s gives the
    /// whole-log smoother to a small fraction of its σ).
    pub smoothing_lag_s: f64,
}

impl Default for ClockTrackerConfig {
    fn default() -> Self {
        ClockTrackerConfig {
            window_s: 6.0,
            step_s: 2.0,
            noise_sigma_mps2: 0.03,
            snr: 9.0,
            rate_walk: 1e-3,
            acquisition_shift_hz: 0.06,
            acquisition_shift_step_hz: 0.01,
            smoothing_lag_s: 30.0,
        }
    }
}

/// Fewest informative samples a window needs for a fit.
const MIN_WINDOW_SAMPLES: usize = 60;
/// A fit explaining less than this fraction of the window's residual
/// energy is searched again globally; below it after that search, the
/// window is not used.
const REACQUIRE_BELOW: f64 = 0.5;
/// Grid of the global search over one chip's phase, cycles.
const ACQUISITION_GRID: usize = 48;
/// Random starts of the global search at each common shift, and the local
/// sweeps after each start's global one (the best start is then refined).
const ACQUISITION_STARTS: u64 = 2;
const SCAN_SWEEPS: usize = 1;
/// Local refinement: sweeps, candidates per chip and the first half-span, cycles.
const LOCAL_SWEEPS: usize = 4;
const LOCAL_CANDIDATES: usize = 9;
const LOCAL_SPAN: f64 = 0.12;
/// σ of a fitted phase is never taken below this, cycles.
const MIN_PHASE_SIGMA: f64 = 0.003;
/// Inflation of the information-based phase variance (the chips' fits are
/// coupled through the projector and the nuisance, which the per-chip
/// information ignores).
const PHASE_VARIANCE_INFLATION: f64 = 4.0;

/// One chip's phase filter: `(ψ, ρ)` and its covariance.
type ChipFilter = ([f64; 2], [[f64; 2]; 2]);

/// One Kalman filter step of the per-chip phase filters, kept for the smoother.
#[derive(Debug, Clone)]
struct FitStep {
    time_s: f64,
    /// The filter restarted here (acquisition): no prediction from before.
    restarted: bool,
    pred: Vec<ChipFilter>,
    filt: Vec<ChipFilter>,
}

/// Accelerometer-only phase tracker (see the [module docs](self)).
#[derive(Debug, Clone)]
pub struct ClockTracker {
    config: ClockTrackerConfig,
    n: usize,
    rates_hz: Vec<f64>,
    /// `P⊥`, row-major n × n.
    proj: Vec<f64>,
    /// Rank of `{1, r}` over the chips.
    span_rank: usize,
    energy_threshold: f64,
    times: VecDeque<f64>,
    /// Residuals of the buffered samples, n rows per sample.
    residuals: VecDeque<[f64; 3]>,
    last_fit_s: Option<f64>,
    /// Per chip `(ψ, ρ)` and covariance, once acquired.
    state: Option<(f64, Vec<ChipFilter>)>,
    /// The fits within the smoothing lag of the newest, oldest first.
    steps: VecDeque<FitStep>,
    /// Every fit's phases, smoothed over the fits up to the lag after it.
    track: ClockTrack,
    stats: ClockTrackerStats,
    explained: Vec<f64>,
}

/// Median of a non-empty slice (reordered).
fn median(x: &mut [f64]) -> Option<f64> {
    if x.is_empty() {
        return None;
    }
    let mid = x.len() / 2;
    Some(*x.select_nth_unstable_by(mid, f64::total_cmp).1)
}

/// What the tracker did (for reports).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ClockTrackerStats {
    /// Windows fitted and used.
    pub fits: usize,
    /// Global searches that (re)started the filters.
    pub acquisitions: usize,
    /// Windows with enough samples whose best fit explained too little.
    pub rejected: usize,
    /// Median fraction of the residual energy the fitted ages explain.
    pub median_explained: Option<f64>,
}

impl ClockTracker {
    /// A tracker for chips at `chip_positions_m` (array frame) sampling at
    /// `rates_hz`. Needs more chips than the span of `{1, r}` (at least
    /// five non-coplanar, or four coplanar).
    pub fn try_new(
        chip_positions_m: &[Vector3<f64>],
        rates_hz: &[f64],
        config: ClockTrackerConfig,
    ) -> Result<Self, SensorError> {
        let n = chip_positions_m.len();
        if rates_hz.len() != n {
            return Err(SensorError::ReadingCount { what: "chip rates", expected: n, got: rates_hz.len() });
        }
        for &r in rates_hz {
            check_positive("rates_hz[i]", r)?;
        }
        for (name, v) in [
            ("window_s", config.window_s),
            ("step_s", config.step_s),
            ("noise_sigma_mps2", config.noise_sigma_mps2),
            ("snr", config.snr),
            ("acquisition_shift_step_hz", config.acquisition_shift_step_hz),
            ("smoothing_lag_s", config.smoothing_lag_s),
        ] {
            check_positive(name, v)?;
        }
        crate::error::check_non_negative("rate_walk", config.rate_walk)?;
        crate::error::check_non_negative("acquisition_shift_hz", config.acquisition_shift_hz)?;
        let (proj, span_rank) = complement_projector(chip_positions_m)?;
        let dof = 3 * (n - span_rank);
        if dof < 6 {
            return Err(SensorError::InvalidParameter {
                name: "chip count",
                value: n as f64,
                reason: "clock tracking needs at least two chips beyond the span of {1, r}",
            });
        }
        let energy_threshold = config.snr * dof as f64 * config.noise_sigma_mps2.powi(2);
        Ok(ClockTracker {
            config,
            n,
            rates_hz: rates_hz.to_vec(),
            proj,
            span_rank,
            energy_threshold,
            times: VecDeque::new(),
            residuals: VecDeque::new(),
            last_fit_s: None,
            state: None,
            steps: VecDeque::new(),
            track: ClockTrack { rates_hz: rates_hz.to_vec(), knots: Vec::new(), stats: ClockTrackerStats::default() },
            stats: ClockTrackerStats::default(),
            explained: Vec::new(),
        })
    }

    /// Number of chips.
    pub fn chips(&self) -> usize {
        self.n
    }

    /// One sample: `t_s` seconds since the caller's epoch (increasing),
    /// `chip_f_b` each chip's specific force in the array frame (m/s²).
    /// Non-finite readings are ignored (the sample carries no information).
    pub fn push(&mut self, t_s: f64, chip_f_b: &[Vector3<f64>]) -> Result<(), SensorError> {
        if chip_f_b.len() != self.n {
            return Err(SensorError::ReadingCount { what: "chip readings", expected: self.n, got: chip_f_b.len() });
        }
        if !t_s.is_finite() {
            return Err(SensorError::InvalidParameter { name: "t_s", value: t_s, reason: "must be finite" });
        }
        if let Some(&last) = self.times.back()
            && t_s < last
        {
            return Err(SensorError::InvalidParameter { name: "t_s", value: t_s, reason: "time went backwards" });
        }
        let last_fit = *self.last_fit_s.get_or_insert(t_s);
        if chip_f_b.iter().all(|f| f.iter().all(|x| x.is_finite())) {
            let mut energy = 0.0;
            let start = self.residuals.len();
            for i in 0..self.n {
                let mut r = [0.0; 3];
                for (j, f) in chip_f_b.iter().enumerate() {
                    let p = self.proj[i * self.n + j];
                    for a in 0..3 {
                        r[a] += p * f[a];
                    }
                }
                energy += r.iter().map(|x| x * x).sum::<f64>();
                self.residuals.push_back(r);
            }
            if energy > self.energy_threshold {
                self.times.push_back(t_s);
            } else {
                self.residuals.truncate(start);
            }
        }
        // Forget what left the window.
        while let Some(&t0) = self.times.front() {
            if t_s - t0 <= self.config.window_s {
                break;
            }
            self.times.pop_front();
            self.residuals.drain(..self.n);
        }
        if t_s - last_fit >= self.config.step_s {
            self.last_fit_s = Some(t_s);
            self.fit_window();
        }
        Ok(())
    }

    /// Whether the phases have been acquired (a window was fitted).
    pub fn acquired(&self) -> bool {
        self.state.is_some()
    }

    /// Streaming ages at `t_s`: the filtered phases extrapolated with their
    /// drift rates. `false` (and `out` untouched) before acquisition.
    pub fn ages_now(&self, t_s: f64, out: &mut [f64]) -> bool {
        let Some((t_fit, chips)) = &self.state else {
            return false;
        };
        for ((o, (x, _)), f) in out.iter_mut().zip(chips).zip(&self.rates_hz) {
            let psi = x[0] + x[1] * (t_s - t_fit);
            *o = age_from_cycles(f * t_s - psi, *f);
        }
        true
    }

    /// What the tracker has done so far.
    pub fn stats(&self) -> ClockTrackerStats {
        self.stats
    }

    /// The phases at `t_s`, smoothed over the fits up to
    /// [`ClockTrackerConfig::smoothing_lag_s`] after it (every fit when
    /// `t_s` is that far behind the newest sample; fewer for later
    /// times): what offline replay uses, delaying each sample by the lag.
    /// `false` before acquisition.
    pub fn smoothed_ages_at(&self, t_s: f64, out: &mut [f64]) -> bool {
        self.track.ages_at(t_s, out)
    }

    /// End of the data: the track smoothed over every fit, for offline use
    /// (empty without any fit).
    pub fn finish(self) -> ClockTrack {
        let mut track = self.track;
        track.stats = self.stats;
        track
    }

    /// Append the newest fit to the track and run the smoother back over
    /// the fits within the lag (Rauch–Tung–Striebel per chip, within each
    /// run between restarts); older knots keep their values.
    fn smooth_back(&mut self) {
        let Some(newest) = self.steps.back() else { return };
        self.track.knots.push(Knot {
            time_s: newest.time_s,
            restarted: newest.restarted,
            chips: newest.filt.iter().map(|c| c.0).collect(),
        });
        let offset = self.track.knots.len() - self.steps.len();
        for j in (0..self.steps.len() - 1).rev() {
            let next = &self.steps[j + 1];
            if next.restarted {
                break;
            }
            let dt = next.time_s - self.steps[j].time_s;
            for i in 0..self.n {
                let (xf, pf) = self.steps[j].filt[i];
                let (xp, pp) = next.pred[i];
                let xs_next = self.track.knots[offset + j + 1].chips[i];
                // C = P_f Fᵀ P_p⁻¹, F = [[1, dt], [0, 1]].
                let pft = [[pf[0][0] + dt * pf[0][1], pf[0][1]], [pf[1][0] + dt * pf[1][1], pf[1][1]]];
                let det = pp[0][0] * pp[1][1] - pp[0][1] * pp[1][0];
                if !(det > 0.0) {
                    continue;
                }
                let inv = [[pp[1][1] / det, -pp[0][1] / det], [-pp[1][0] / det, pp[0][0] / det]];
                let c = [
                    [pft[0][0] * inv[0][0] + pft[0][1] * inv[1][0], pft[0][0] * inv[0][1] + pft[0][1] * inv[1][1]],
                    [pft[1][0] * inv[0][0] + pft[1][1] * inv[1][0], pft[1][0] * inv[0][1] + pft[1][1] * inv[1][1]],
                ];
                let d = [xs_next[0] - xp[0], xs_next[1] - xp[1]];
                self.track.knots[offset + j].chips[i] =
                    [xf[0] + c[0][0] * d[0] + c[0][1] * d[1], xf[1] + c[1][0] * d[0] + c[1][1] * d[1]];
            }
        }
        let horizon = newest.time_s - self.config.smoothing_lag_s;
        while self.steps.len() > 1 && self.steps[1].time_s < horizon {
            self.steps.pop_front();
        }
    }

    /// Fit the phases of the current window and update the filters.
    fn fit_window(&mut self) {
        let k = self.times.len();
        if k < MIN_WINDOW_SAMPLES {
            return;
        }
        let centre = self.times.iter().sum::<f64>() / k as f64;
        let mut win = Window::new(self, centre);
        let fit = match &self.state {
            Some((t_prev, chips)) => {
                // Predict every chip's filter to the window centre.
                let dt = centre - t_prev;
                let q = self.config.rate_walk.powi(2);
                let pred: Vec<_> = chips.iter().map(|(x, p)| predict(x, p, dt, q)).collect();
                let rates: Vec<f64> = pred.iter().map(|(x, _)| x[1]).collect();
                let start: Vec<f64> = pred.iter().map(|(x, _)| x[0]).collect();
                win.set_rates(&rates);
                let (psi, score) = win.ascend(start, false, LOCAL_SWEEPS);
                if score >= REACQUIRE_BELOW {
                    Some((psi, score, pred, false))
                } else {
                    match self.acquire(&mut win) {
                        Some((psi, score, rates)) if score >= REACQUIRE_BELOW => {
                            Some((psi, score, restart(&rates, self.config.acquisition_shift_step_hz), true))
                        }
                        _ => None,
                    }
                }
            }
            None => match self.acquire(&mut win) {
                Some((psi, score, rates)) if score >= REACQUIRE_BELOW => {
                    Some((psi, score, restart(&rates, self.config.acquisition_shift_step_hz), true))
                }
                _ => None,
            },
        };
        let Some((psi, score, pred, restarted)) = fit else {
            self.stats.rejected += 1;
            return;
        };
        let sigmas = win.phase_sigmas(&psi);
        let filt: Vec<_> = pred
            .iter()
            .zip(&psi)
            .zip(&sigmas)
            .map(
                |(((x, p), &z), &s)| {
                    if restarted { ([z, x[1]], [[s * s, 0.0], [0.0, p[1][1]]]) } else { update(x, p, z, s * s) }
                },
            )
            .collect();
        self.stats.fits += 1;
        self.stats.acquisitions += usize::from(restarted);
        self.explained.push(score);
        self.stats.median_explained = median(&mut self.explained.clone());
        self.steps.push_back(FitStep { time_s: centre, restarted, pred, filt: filt.clone() });
        self.state = Some((centre, filt));
        self.smooth_back();
    }

    /// Global search of the window: phases from random starts, for every
    /// common rate shift; the best `(ψ, score, drift rates)`.
    fn acquire(&self, win: &mut Window) -> Option<(Vec<f64>, f64, Vec<f64>)> {
        let c = &self.config;
        let steps = (c.acquisition_shift_hz / c.acquisition_shift_step_hz).round() as i64;
        let mut best: Option<(Vec<f64>, f64, Vec<f64>)> = None;
        let mut seed = 0x2545_f491_4f6c_dd1d_u64;
        for s in -steps..=steps {
            // A chip clock faster by Δ Hz than assumed has its phase
            // drifting at −Δ cycles/s in this parametrisation.
            let rates = vec![-(s as f64) * c.acquisition_shift_step_hz; self.n];
            win.set_rates(&rates);
            for _ in 0..ACQUISITION_STARTS {
                let start: Vec<f64> = (0..self.n).map(|_| next_unit(&mut seed)).collect();
                let (psi, score) = win.ascend(start, true, SCAN_SWEEPS);
                if best.as_ref().is_none_or(|b| score > b.1) {
                    best = Some((psi, score, rates.clone()));
                }
            }
        }
        // Refine the best start of the scan.
        let (psi, _, rates) = best?;
        win.set_rates(&rates);
        let (psi, score) = win.ascend(psi, false, LOCAL_SWEEPS);
        Some((psi, score, rates))
    }
}

/// Initial filter state after an acquisition: the drift rate known to half
/// the shift step.
fn restart(rates: &[f64], shift_step_hz: f64) -> Vec<ChipFilter> {
    let s = 0.5 * shift_step_hz;
    rates.iter().map(|&r| ([0.0, r], [[0.0, 0.0], [0.0, s * s]])).collect()
}

fn predict(x: &[f64; 2], p: &[[f64; 2]; 2], dt: f64, q: f64) -> ChipFilter {
    let xn = [x[0] + dt * x[1], x[1]];
    let p00 = p[0][0] + 2.0 * dt * p[0][1] + dt * dt * p[1][1] + q * dt.abs().powi(3) / 3.0;
    let p01 = p[0][1] + dt * p[1][1] + q * dt * dt.abs() / 2.0;
    let p11 = p[1][1] + q * dt.abs();
    (xn, [[p00, p01], [p01, p11]])
}

/// Kalman update with a wrapped phase measurement `z` (cycles) of variance `r`.
fn update(x: &[f64; 2], p: &[[f64; 2]; 2], z: f64, r: f64) -> ChipFilter {
    let nu = wrap_half(z - x[0]);
    let s = p[0][0] + r;
    let k = [p[0][0] / s, p[1][0] / s];
    let xn = [x[0] + k[0] * nu, x[1] + k[1] * nu];
    let pn = [[(1.0 - k[0]) * p[0][0], (1.0 - k[0]) * p[0][1]], [p[1][0] - k[1] * p[0][0], p[1][1] - k[1] * p[0][1]]];
    let off = 0.5 * (pn[0][1] + pn[1][0]);
    (xn, [[pn[0][0], off], [off, pn[1][1]]])
}

/// `x` wrapped into `[−0.5, 0.5)`.
fn wrap_half(x: f64) -> f64 {
    (x + 0.5).rem_euclid(1.0) - 0.5
}

/// A deterministic uniform draw in `[0, 1)` (xorshift64*): the search's
/// starts must not depend on a global generator.
fn next_unit(state: &mut u64) -> f64 {
    *state ^= *state >> 12;
    *state ^= *state << 25;
    *state ^= *state >> 27;
    (state.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
}

/// `P⊥ = I − B B⁺` for `B = [1, r_x, r_y, r_z]` over the chips, row-major,
/// and the rank of `B`.
fn complement_projector(positions: &[Vector3<f64>]) -> Result<(Vec<f64>, usize), SensorError> {
    let n = positions.len();
    if n == 0 {
        return Err(SensorError::Empty);
    }
    let b = DMatrix::from_fn(n, 4, |i, j| if j == 0 { 1.0 } else { positions[i][j - 1] });
    if b.iter().any(|x| !x.is_finite()) {
        return Err(SensorError::InvalidParameter { name: "chip position", value: f64::NAN, reason: "must be finite" });
    }
    // An orthonormal basis of the columns by modified Gram–Schmidt, twice
    // (not an SVD: nalgebra's is inaccurate when singular values cluster,
    // as on a symmetric board); a column left with less than 1e-9 of its
    // norm is dependent (coplanar chips: r_z is).
    let mut basis: Vec<nalgebra::DVector<f64>> = Vec::new();
    for j in 0..4 {
        let col = b.column(j).into_owned();
        let norm = col.norm();
        if !(norm > 0.0) {
            continue;
        }
        let mut v = col / norm;
        for _ in 0..2 {
            for q in &basis {
                let c = q.dot(&v);
                v -= q * c;
            }
        }
        let left = v.norm();
        if left > 1e-9 {
            basis.push(v / left);
        }
    }
    let rank = basis.len();
    let mut proj = vec![0.0; n * n];
    for q in &basis {
        for a in 0..n {
            for b2 in 0..n {
                proj[a * n + b2] -= q[a] * q[b2];
            }
        }
    }
    for a in 0..n {
        proj[a * n + a] += 1.0;
    }
    Ok((proj, rank))
}

/// One window's samples, prepared for the phase fit.
struct Window<'a> {
    n: usize,
    proj: &'a [f64],
    rates_hz: &'a [f64],
    centre_s: f64,
    times: Vec<f64>,
    residuals: Vec<[f64; 3]>,
    energy: f64,
    dof_per_sample: usize,
    /// `frac(f_i t_k − ρ_i (t_k − c))`, per sample and chip.
    cycles: Vec<f64>,
}

impl<'a> Window<'a> {
    fn new(t: &'a ClockTracker, centre_s: f64) -> Self {
        let residuals: Vec<[f64; 3]> = t.residuals.iter().copied().collect();
        let energy = residuals.iter().map(|r| r.iter().map(|x| x * x).sum::<f64>()).sum();
        Window {
            n: t.n,
            proj: &t.proj,
            rates_hz: &t.rates_hz,
            centre_s,
            times: t.times.iter().copied().collect(),
            residuals,
            energy,
            dof_per_sample: 3 * (t.n - t.span_rank),
            cycles: Vec::new(),
        }
    }

    fn set_rates(&mut self, drift: &[f64]) {
        self.cycles.clear();
        for &t in &self.times {
            for (f, d) in self.rates_hz.iter().zip(drift) {
                let x = f * t - d * (t - self.centre_s);
                self.cycles.push(x - x.floor());
            }
        }
    }

    fn age(&self, k: usize, i: usize, psi: f64) -> f64 {
        age_from_cycles(self.cycles[k * self.n + i] - psi, self.rates_hz[i])
    }

    /// Coordinate ascent of the explained energy from `psi` over `sweeps`
    /// local sweeps; the global variant first sweeps each chip's phase on a
    /// full grid.
    fn ascend(&self, mut psi: Vec<f64>, global: bool, local_sweeps: usize) -> (Vec<f64>, f64) {
        let (n, kk) = (self.n, self.times.len());
        let mut tau = vec![0.0; kk * n];
        for k in 0..kk {
            for i in 0..n {
                tau[k * n + i] = self.age(k, i, psi[i]);
            }
        }
        // Per sample: a = R_kᵀ τ, p = P⊥ τ, numerator and denominator.
        let mut a = vec![[0.0; 3]; kk];
        let mut p = vec![0.0; kk * n];
        let (mut num, mut den) = (vec![0.0; kk], vec![0.0; kk]);
        for k in 0..kk {
            self.refresh(k, &tau, &mut a[k], &mut p[k * n..(k + 1) * n], &mut num[k], &mut den[k]);
        }
        let sweeps = if global { local_sweeps + 1 } else { local_sweeps };
        let mut cands = Vec::with_capacity(ACQUISITION_GRID);
        let mut scores = Vec::with_capacity(ACQUISITION_GRID);
        for sweep in 0..sweeps {
            for i in 0..n {
                cands.clear();
                if global && sweep == 0 {
                    cands.extend((0..ACQUISITION_GRID).map(|g| psi[i] + g as f64 / ACQUISITION_GRID as f64));
                } else {
                    let level = if global { sweep - 1 } else { sweep };
                    let span = LOCAL_SPAN / f64::from(1u32 << level);
                    let m = (LOCAL_CANDIDATES / 2) as f64;
                    cands.extend((0..LOCAL_CANDIDATES).map(|g| psi[i] + span * (g as f64 - m) / m));
                }
                scores.clear();
                scores.resize(cands.len(), 0.0);
                let pii = self.proj[i * n + i];
                for k in 0..kk {
                    let r = self.residuals[k * n + i];
                    let ar = a[k][0] * r[0] + a[k][1] * r[1] + a[k][2] * r[2];
                    let rr = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
                    let pt = p[k * n + i];
                    let t0 = tau[k * n + i];
                    for (s, &c) in scores.iter_mut().zip(&cands) {
                        let d = self.age(k, i, c) - t0;
                        let nn = num[k] + d * (2.0 * ar + d * rr);
                        let dd = den[k] + d * (2.0 * pt + d * pii);
                        if dd > 0.0 {
                            *s += nn / dd;
                        }
                    }
                }
                let (best, _) = scores
                    .iter()
                    .enumerate()
                    .fold((0, f64::NEG_INFINITY), |acc, (g, &s)| if s > acc.1 { (g, s) } else { acc });
                psi[i] = cands[best].rem_euclid(1.0);
                // Apply the change to chip i's ages and the per-sample sums.
                for k in 0..kk {
                    let new = self.age(k, i, psi[i]);
                    let d = new - tau[k * n + i];
                    if d != 0.0 {
                        tau[k * n + i] = new;
                        let r = self.residuals[k * n + i];
                        for (ax, rx) in a[k].iter_mut().zip(r) {
                            *ax += d * rx;
                        }
                        for j in 0..n {
                            p[k * n + j] += d * self.proj[j * n + i];
                        }
                        num[k] = a[k].iter().map(|x| x * x).sum();
                        den[k] = (0..n).map(|j| tau[k * n + j] * p[k * n + j]).sum();
                    }
                }
            }
        }
        let explained: f64 = num.iter().zip(&den).filter(|(_, d)| **d > 0.0).map(|(nn, d)| nn / d).sum();
        (psi, explained / self.energy.max(f64::MIN_POSITIVE))
    }

    fn refresh(&self, k: usize, tau: &[f64], a: &mut [f64; 3], p: &mut [f64], num: &mut f64, den: &mut f64) {
        let n = self.n;
        *a = [0.0; 3];
        for i in 0..n {
            let t = tau[k * n + i];
            let r = self.residuals[k * n + i];
            for (ax, rx) in a.iter_mut().zip(r) {
                *ax += t * rx;
            }
            p[i] = (0..n).map(|j| self.proj[i * n + j] * tau[k * n + j]).sum();
        }
        *num = a.iter().map(|x| x * x).sum();
        *den = (0..n).map(|i| tau[k * n + i] * p[i]).sum();
    }

    /// σ of each fitted phase, cycles, from the window's information about
    /// it (the fitted nuisance's size against the unexplained scatter).
    fn phase_sigmas(&self, psi: &[f64]) -> Vec<f64> {
        let (n, kk) = (self.n, self.times.len());
        let mut info = vec![0.0; n];
        let mut unexplained = 0.0;
        let mut tau = vec![0.0; n];
        for k in 0..kk {
            for (i, t) in tau.iter_mut().enumerate() {
                *t = self.age(k, i, psi[i]);
            }
            let mut a = [0.0; 3];
            for (i, t) in tau.iter().enumerate() {
                for (ax, rx) in a.iter_mut().zip(self.residuals[k * n + i]) {
                    *ax += t * rx;
                }
            }
            let den: f64 = (0..n).map(|i| tau[i] * (0..n).map(|j| self.proj[i * n + j] * tau[j]).sum::<f64>()).sum();
            if den <= 0.0 {
                continue;
            }
            let v2 = a.iter().map(|x| x * x).sum::<f64>() / (den * den);
            let e: f64 = (0..n).map(|i| self.residuals[k * n + i].iter().map(|x| x * x).sum::<f64>()).sum();
            unexplained += (e - v2 * den).max(0.0);
            for (i, inf) in info.iter_mut().enumerate() {
                *inf += self.proj[i * n + i] * v2;
            }
        }
        let dof = (kk * (self.dof_per_sample - 3)).max(1) as f64;
        let s2 = (unexplained / dof).max(f64::MIN_POSITIVE);
        info.iter()
            .zip(self.rates_hz)
            .map(|(&inf, &f)| {
                let var = PHASE_VARIANCE_INFLATION * s2 * f * f / inf.max(f64::MIN_POSITIVE);
                var.sqrt().max(MIN_PHASE_SIGMA)
            })
            .collect()
    }
}

/// One smoothed fit: per chip `(ψ, ρ)` at `time_s`.
#[derive(Debug, Clone, PartialEq)]
struct Knot {
    time_s: f64,
    restarted: bool,
    chips: Vec<[f64; 2]>,
}

/// The smoothed phases over a whole log, for offline replay
/// ([`ClockTracker::finish`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ClockTrack {
    rates_hz: Vec<f64>,
    knots: Vec<Knot>,
    stats: ClockTrackerStats,
}

impl ClockTrack {
    /// Whether any window was fitted (without, there are no ages).
    pub fn is_empty(&self) -> bool {
        self.knots.is_empty()
    }

    /// What the tracker did.
    pub fn stats(&self) -> ClockTrackerStats {
        self.stats
    }

    /// Each chip's phase (cycles, unwrapped within a run) at `t_s`.
    pub fn phases_at(&self, t_s: f64, out: &mut [f64]) -> bool {
        if self.knots.is_empty() {
            return false;
        }
        let j = self.knots.partition_point(|k| k.time_s <= t_s);
        let interpolate = j > 0 && j < self.knots.len() && !self.knots[j].restarted;
        for (i, o) in out.iter_mut().enumerate().take(self.rates_hz.len()) {
            *o = if interpolate {
                let (a, b) = (&self.knots[j - 1], &self.knots[j]);
                let w = (t_s - a.time_s) / (b.time_s - a.time_s);
                a.chips[i][0] + w * (b.chips[i][0] - a.chips[i][0])
            } else {
                // Before the first fit, after the last, or across a restart:
                // extrapolate the nearest fit with its drift rate.
                let before_is_nearer =
                    j == self.knots.len() || (j > 0 && t_s - self.knots[j - 1].time_s <= self.knots[j].time_s - t_s);
                let k = if before_is_nearer { &self.knots[j - 1] } else { &self.knots[j] };
                k.chips[i][0] + k.chips[i][1] * (t_s - k.time_s)
            };
        }
        true
    }

    /// Each chip's sample age at `t_s`, s; `false` (and `out` untouched)
    /// for an empty track.
    pub fn ages_at(&self, t_s: f64, out: &mut [f64]) -> bool {
        let mut psi = vec![0.0; self.rates_hz.len()];
        if !self.phases_at(t_s, &mut psi) {
            return false;
        }
        for ((o, p), f) in out.iter_mut().zip(&psi).zip(&self.rates_hz) {
            *o = age_from_cycles(f * t_s - p, *f);
        }
        true
    }
}
