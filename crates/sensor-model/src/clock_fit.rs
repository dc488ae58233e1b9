//! The chips' sample clocks from their gyros (SPEC §9), for calibration.
//!
//! Chip `i`'s gyro reads the body rate `τ_i` old, `ω(t − τ_i) ≈ ω − τ_i ε`,
//! so its disagreement with the chips' mean `ḡ` is
//! `g_i − ḡ ≈ −(τ_i − τ̄) ε`: projected on ε,
//!
//! ```text
//! p_i = −(g_i − ḡ) · ε = |ε|² (τ_i − τ̄)
//! ```
//!
//! with `ε` from differencing `ḡ`. Per chip:
//!
//! 1. the beat: the strongest tone of `p_i` on the readout grid (an FFT,
//!    zero-padded eightfold, peak refined by a parabola on the log power).
//!    It gives `f_i` modulo the readout rate and up to the sign of the
//!    beat: `f_i = n/P ± b`, `n = round(f_nom P)`, `P` the readout period;
//! 2. sign and phase: `p_i ≈ g |ε|² τ_i(t) + c |ε|²` over a grid of
//!    phases, for both signs; a flipped sawtooth fits as well with a
//!    negative gain, so the sign is the one with `g > 0` (ages are
//!    positive). The gain itself (ideally 1) is a check;
//! 3. refinement: rate and phase on a shrinking grid, then a second round
//!    with `τ̄` taken out (`|ε|² τ_i = p_i + |ε|² τ̄`, the other chips' ages
//!    from the first round).
//!
//! Only samples with the gyros unsaturated and `|ḡ|` above a threshold
//! carry the tone; the fit needs some tens of seconds of rotation.

use crate::clock::{MAX_FREQUENCY_OFFSET, SampleClock, age_from_cycles};
use crate::error::{SensorError, check_positive};
use nalgebra::Vector3;

/// Samples with `|ḡ|` below this carry no usable tone, rad/s.
pub const MIN_RATE_RAD_S: f64 = 1.0;
/// Fewest usable samples for a fit.
const MIN_SAMPLES: usize = 500;
/// Phase grid of the sign-and-phase step.
const PHASE_GRID: usize = 100;

/// Accumulates the gyro disagreement of an IMU array's chips over a log
/// and fits their clocks (see the [module docs](self)).
#[derive(Debug, Clone)]
pub struct GyroClockFit {
    n: usize,
    /// The last three samples, for the central difference.
    recent: Vec<Recent>,
    times: Vec<f64>,
    weights: Vec<f64>,
    /// `p_i` per usable sample, n per sample.
    p: Vec<f64>,
    /// All sample intervals seen, for the readout period.
    intervals: Vec<f64>,
    last_time: Option<f64>,
}

/// A sample kept for the central difference of the mean gyro.
#[derive(Debug, Clone)]
struct Recent {
    t_s: f64,
    mean_b: Vector3<f64>,
    gyros_b: Vec<Vector3<f64>>,
    usable: bool,
}

/// One chip's fitted clock and how well it fits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChipClockFit {
    /// The clock (phase at the caller's epoch).
    pub clock: SampleClock,
    /// Fitted gain of `|ε|² τ_i` (1 for a perfect model).
    pub gain: f64,
    /// Fraction of the variance of `p_i` the sawtooth explains.
    pub explained: f64,
}

/// The fit of every chip.
#[derive(Debug, Clone, PartialEq)]
pub struct ClockFit {
    /// Per chip, in the caller's order.
    pub chips: Vec<ChipClockFit>,
    /// Usable samples the fit used.
    pub samples: usize,
    /// Readout period found in the log, s.
    pub readout_period_s: f64,
    /// Fraction of the chips' gyro disagreement (all of `g_i − ḡ`, not only
    /// along ε) the fitted ages explain.
    pub disagreement_explained: f64,
}

impl GyroClockFit {
    /// For `chips` gyros.
    pub fn new(chips: usize) -> Self {
        GyroClockFit {
            n: chips,
            recent: Vec::with_capacity(3),
            times: Vec::new(),
            weights: Vec::new(),
            p: Vec::new(),
            intervals: Vec::new(),
            last_time: None,
        }
    }

    /// Usable samples so far.
    pub fn len(&self) -> usize {
        self.times.len()
    }

    /// Whether no usable sample was seen.
    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }

    /// One sample: `t_s` seconds since the caller's epoch, each chip's gyro
    /// (array frame, bias removed), and whether the sample may be used
    /// (e.g. no gyro saturated). A sample also serves as a neighbour for
    /// the difference of ε only when usable.
    pub fn push(&mut self, t_s: f64, gyros_b: &[Vector3<f64>], usable: bool) -> Result<(), SensorError> {
        if gyros_b.len() != self.n {
            return Err(SensorError::ReadingCount { what: "chip gyros", expected: self.n, got: gyros_b.len() });
        }
        if let Some(last) = self.last_time {
            let dt = t_s - last;
            if !(dt > 0.0) {
                return Err(SensorError::InvalidParameter { name: "t_s", value: t_s, reason: "must increase" });
            }
            self.intervals.push(dt);
        }
        self.last_time = Some(t_s);
        let finite = gyros_b.iter().all(|g| g.iter().all(|x| x.is_finite()));
        let mean = if finite { gyros_b.iter().sum::<Vector3<f64>>() / self.n as f64 } else { Vector3::zeros() };
        if self.recent.len() == 3 {
            self.recent.remove(0);
        }
        self.recent.push(Recent { t_s, mean_b: mean, gyros_b: gyros_b.to_vec(), usable: usable && finite });
        if let [a, b, c] = &self.recent[..]
            && a.usable
            && b.usable
            && c.usable
            && b.mean_b.norm() >= MIN_RATE_RAD_S
        {
            let eps = (c.mean_b - a.mean_b) / (c.t_s - a.t_s);
            self.times.push(b.t_s);
            self.weights.push(eps.norm_squared());
            for g in &b.gyros_b {
                self.p.push(-(g - b.mean_b).dot(&eps));
            }
        }
        Ok(())
    }

    /// Fit every chip's clock around the nominal internal rate.
    pub fn solve(&self, nominal_rate_hz: f64) -> Result<ClockFit, SensorError> {
        check_positive("nominal_rate_hz", nominal_rate_hz)?;
        let k = self.times.len();
        if k < MIN_SAMPLES {
            return Err(SensorError::InvalidParameter {
                name: "usable samples",
                value: k as f64,
                reason: "too little fast rotation to fit the chips' clocks (need 500 samples above 1 rad/s)",
            });
        }
        let mut iv = self.intervals.clone();
        let mid = iv.len() / 2;
        let period = *iv.select_nth_unstable_by(mid, f64::total_cmp).1;
        let n_alias = (nominal_rate_hz * period).round().max(1.0);
        let mut chips = Vec::with_capacity(self.n);
        for i in 0..self.n {
            let p: Vec<f64> = (0..k).map(|s| self.p[s * self.n + i]).collect();
            chips.push(self.fit_chip(&p, period, n_alias, nominal_rate_hz)?);
        }
        // Second round: take the chips' mean age out of each p_i.
        let mut mean_age = vec![0.0; k];
        for c in &chips {
            for (m, &t) in mean_age.iter_mut().zip(&self.times) {
                *m += c.clock.age_s(t) / self.n as f64;
            }
        }
        let mut refined = Vec::with_capacity(self.n);
        for (i, c) in chips.iter().enumerate() {
            let p: Vec<f64> = (0..k).map(|s| self.p[s * self.n + i] + self.weights[s] * mean_age[s]).collect();
            refined.push(self.refine(&p, c.clock)?);
        }
        // The disagreement the ages explain: Σ|p_i − |ε|²(τ_i − τ̄)|² against Σ|p_i|².
        let (mut tot, mut left) = (0.0, 0.0);
        for s in 0..k {
            let t = self.times[s];
            let ages: Vec<f64> = refined.iter().map(|c| c.clock.age_s(t)).collect();
            let mean = ages.iter().sum::<f64>() / self.n as f64;
            for (i, a) in ages.iter().enumerate() {
                let p = self.p[s * self.n + i];
                tot += p * p;
                left += (p - self.weights[s] * (a - mean)).powi(2);
            }
        }
        Ok(ClockFit {
            chips: refined,
            samples: k,
            readout_period_s: period,
            disagreement_explained: 1.0 - left / tot.max(f64::MIN_POSITIVE),
        })
    }

    /// Steps 1 and 2 for one chip.
    fn fit_chip(&self, p: &[f64], period: f64, n_alias: f64, nominal: f64) -> Result<ChipClockFit, SensorError> {
        let beat = strongest_tone(&self.times, p, period)?;
        let mut best: Option<ChipClockFit> = None;
        for sign in [1.0, -1.0] {
            let rate = n_alias / period + sign * beat;
            let y = rate / nominal - 1.0;
            if y.abs() > MAX_FREQUENCY_OFFSET {
                continue;
            }
            for g in 0..PHASE_GRID {
                let clock = SampleClock::try_new(nominal, y, g as f64 / PHASE_GRID as f64)?;
                let fit = self.sawtooth_fit(p, &clock);
                if fit.gain > 0.0 && best.as_ref().is_none_or(|b| fit.explained > b.explained) {
                    best = Some(fit);
                }
            }
        }
        best.ok_or(SensorError::Numerical { what: "clock fit (no sawtooth with a positive gain)" })
    }

    /// Step 3: rate and phase on a shrinking grid around `clock`.
    fn refine(&self, p: &[f64], clock: SampleClock) -> Result<ChipClockFit, SensorError> {
        let duration = self.times.last().copied().unwrap_or(0.0) - self.times.first().copied().unwrap_or(0.0);
        let mut best = self.sawtooth_fit(p, &clock);
        // A rate error δf shifts the phase by δf·duration over the log.
        let mut df_span = 0.25 / (duration.max(1.0) * clock.nominal_rate_hz);
        let mut phase_span = 0.05;
        for _ in 0..8 {
            let c0 = best.clock;
            for a in -2..=2 {
                for b in -2..=2 {
                    let y = c0.frequency_offset + df_span * f64::from(a) / 2.0;
                    let Ok(c) =
                        SampleClock::try_new(c0.nominal_rate_hz, y, c0.phase_cycles + phase_span * f64::from(b) / 2.0)
                    else {
                        continue;
                    };
                    let fit = self.sawtooth_fit(p, &c);
                    if fit.gain > 0.0 && fit.explained > best.explained {
                        best = fit;
                    }
                }
            }
            df_span *= 0.5;
            phase_span *= 0.5;
        }
        Ok(best)
    }

    /// Weighted least squares of `p ≈ g w τ(t) + c w` for one clock.
    fn sawtooth_fit(&self, p: &[f64], clock: &SampleClock) -> ChipClockFit {
        let f = clock.rate_hz();
        let (mut saa, mut sab, mut sbb, mut sap, mut sbp, mut spp) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        for ((&t, &w), &pv) in self.times.iter().zip(&self.weights).zip(p) {
            let a = w * age_from_cycles(f * t - clock.phase_cycles, f);
            let b = w;
            saa += a * a;
            sab += a * b;
            sbb += b * b;
            sap += a * pv;
            sbp += b * pv;
            spp += pv * pv;
        }
        let det = saa * sbb - sab * sab;
        let (g, c) =
            if det > 0.0 { ((sap * sbb - sab * sbp) / det, (saa * sbp - sab * sap) / det) } else { (0.0, 0.0) };
        // Explained fraction of the variance about the constant-only fit.
        let rss = spp - g * sap - c * sbp;
        let rss0 = spp - if sbb > 0.0 { sbp * sbp / sbb } else { 0.0 };
        ChipClockFit { clock: *clock, gain: g, explained: if rss0 > 0.0 { 1.0 - rss / rss0 } else { 0.0 } }
    }
}

/// Frequency in `(0, 1/(2P))` of the strongest tone of `x(t)` sampled near
/// a grid of period `P`, Hz.
fn strongest_tone(times: &[f64], x: &[f64], period: f64) -> Result<f64, SensorError> {
    let t0 = times[0];
    let last = ((times[times.len() - 1] - t0) / period).round() as usize;
    let len = ((last + 1) * 8).next_power_of_two();
    if len > 1 << 26 {
        return Err(SensorError::InvalidParameter {
            name: "log duration / readout period",
            value: last as f64,
            reason: "too long for the clock fit's FFT (over 8 M readouts)",
        });
    }
    let mut re = vec![0.0; len];
    let mut im = vec![0.0; len];
    for (&t, &v) in times.iter().zip(x) {
        let k = ((t - t0) / period).round() as usize;
        re[k] += v;
    }
    fft(&mut re, &mut im);
    let power: Vec<f64> = re.iter().zip(&im).map(|(a, b)| a * a + b * b).collect();
    let half = len / 2;
    let (kmax, _) = (1..half).fold((1, f64::NEG_INFINITY), |acc, k| if power[k] > acc.1 { (k, power[k]) } else { acc });
    let mut offset = 0.0;
    if kmax > 1 && kmax + 1 < half {
        let (a, b, c) = (power[kmax - 1].ln(), power[kmax].ln(), power[kmax + 1].ln());
        let denom = a - 2.0 * b + c;
        if denom < 0.0 {
            offset = 0.5 * (a - c) / denom;
        }
    }
    Ok((kmax as f64 + offset) / (len as f64 * period))
}

/// In-place iterative radix-2 FFT (`len` a power of two).
fn fft(re: &mut [f64], im: &mut [f64]) {
    let n = re.len();
    let mut j = 0;
    for i in 1..n {
        let mut bit = n >> 1;
        while j & bit != 0 {
            j ^= bit;
            bit >>= 1;
        }
        j |= bit;
        if i < j {
            re.swap(i, j);
            im.swap(i, j);
        }
    }
    let mut size = 2;
    while size <= n {
        let ang = -2.0 * std::f64::consts::PI / size as f64;
        let (wr, wi) = (ang.cos(), ang.sin());
        for start in (0..n).step_by(size) {
            let (mut cr, mut ci) = (1.0, 0.0);
            for k in 0..size / 2 {
                let (a, b) = (start + k, start + k + size / 2);
                let (tr, ti) = (re[b] * cr - im[b] * ci, re[b] * ci + im[b] * cr);
                re[b] = re[a] - tr;
                im[b] = im[a] - ti;
                re[a] += tr;
                im[a] += ti;
                let nr = cr * wr - ci * wi;
                ci = cr * wi + ci * wr;
                cr = nr;
            }
        }
        size <<= 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fft_finds_a_tone() {
        let p = 0.016;
        let f = 2.37;
        let times: Vec<f64> = (0..4000).map(|k| k as f64 * p).collect();
        let x: Vec<f64> = times.iter().map(|t| (2.0 * std::f64::consts::PI * f * t + 0.4).cos()).collect();
        let got = strongest_tone(&times, &x, p).unwrap();
        assert!((got - f).abs() < 1e-3, "{got}");
    }
}
