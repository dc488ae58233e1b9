//! The gyros' residual bias, observed by the accelerometers at rest (the
//! fused solver's gyro-bias states).
//!
//! At rest the specific force is gravity, fixed in the navigation frame,
//! so in the body frame it turns only as the body turns against that
//! frame: `ḟ_b = −(ω − ω_n) × f_b`, with `ω_n` the Earth's rate in body
//! axes (as the navigation models the Earth; zero on a flat, non-rotating
//! one). The gyros read `g = ω + b`. When the accelerometers see `f_b`
//! stand still while the gyros say it turns by `−(g − b − ω_n) × f_b`, the
//! difference is the gyros' bias: its two components across `f_b` are observed (the tilt
//! rate a bias would cause), to a precision that improves as `T^{3/2}`
//! over a rest of `T` seconds; its component along `f_b` (a heading rate)
//! is not, until a later rest in another orientation sees it across.
//!
//! [`GravityBiasObserver`] is a six-state Kalman filter, `x = [f_b; b]`:
//!
//! - predict over `Δt` with the gyro rate, `w = g − b − ω_n`:
//!   `f⁺ = f − Δt w × f`, `b⁺ = b`; Jacobian `[[I − Δt [w×], −Δt [f×]],
//!   [0, I]]`; process
//!   noise `q_f² Δt I + Δt² σ_g² [f×][f×]ᵀ` on `f` (the specific force's
//!   slow wander and the gyro noise turned into it) and `q_b² Δt I` on `b`
//!   (the bias's random walk);
//! - update with the accelerometers' static estimate `f̂` (least squares of
//!   `A_i = e_i·f` over the elements, covariance `R = (Σ e_i e_iᵀ / σ_i²)⁻¹`):
//!   what the array measures at rest, where `ω` and `ε` are zero. `R` is
//!   scaled up to the scatter of `f̂` measured over the rest's first
//!   [`BiasObserverConfig::settle_s`] when that is larger (a σ set too low
//!   would otherwise make every update overconfident).
//!
//! Only rest is modelled: a sample is used when the gyro rate (less the
//! estimate, or as it is, whichever is smaller; the first with 3σ of the
//! estimate along it added to the limit) and every sample within
//! [`BiasObserverConfig::settle_s`] before and after it stay below
//! [`BiasObserverConfig::still_rate_rad_s`] (the onset and the ringing of a
//! motion are left out; a wrong estimate cannot shut the observer out of
//! the rests that would correct it), and its innovation passes a χ² gate.
//! At each new rest the specific-force states restart from the
//! measurement; the bias and its covariance carry over (growing by the
//! random walk in between).

use crate::SolverError;
use crate::common::{check_sample, finite_vec, non_negative, positive};
use nalgebra::{Matrix3, Matrix6, Vector3};
use std::collections::VecDeque;

/// How the observer models the gyros and the rests.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BiasObserverConfig {
    /// Random walk of the bias, rad/s/√s.
    pub bias_walk_rad_s_sqrt_s: f64,
    /// σ of the bias before any rest, rad/s (what is left after the
    /// calibration's bias came off).
    pub initial_bias_sigma_rad_s: f64,
    /// Random walk of the specific force at rest, m/s²/√s (the
    /// accelerometers' slow drift; not the reading noise).
    pub force_walk_mps2_sqrt_s: f64,
    /// White noise σ of the gyro rate fed to [`GravityBiasObserver::step`],
    /// rad/s per sample.
    pub gyro_sigma_rad_s: f64,
    /// A bias-corrected gyro rate above this is motion, rad/s.
    pub still_rate_rad_s: f64,
    /// Samples within this time of a motion are not used, s.
    pub settle_s: f64,
    /// Innovations with χ² (3 degrees of freedom) above this are motion.
    pub gate_chi2: f64,
}

impl Default for BiasObserverConfig {
    /// A MEMS gyro after a bias calibration on another recording: a
    /// residual of up to a few 0.1 °/s that walks by about 0.06 °/s in ten
    /// minutes (measured at the MIMU4444's static poses, `benchsuite/`).
    fn default() -> Self {
        BiasObserverConfig {
            bias_walk_rad_s_sqrt_s: 5e-5,
            initial_bias_sigma_rad_s: 0.01,
            force_walk_mps2_sqrt_s: 2e-4,
            gyro_sigma_rad_s: 1e-3,
            // About 1.1 °/s: a scale-factor error of 1 % at this rate is
            // 0.01 °/s, below what the observer resolves in a rest.
            still_rate_rad_s: 0.02,
            settle_s: 0.5,
            // χ²(3) at 0.1 %.
            gate_chi2: 16.27,
        }
    }
}

/// What the observer did over a log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BiasObserverStats {
    /// Samples whose specific force updated the bias.
    pub updates: u64,
    /// Times the specific-force states restarted from a measurement: at
    /// the start of each rest, and after a run of gated samples.
    pub restarts: u64,
    /// Samples at rest whose innovation failed the χ² gate (not used).
    pub gated: u64,
    /// The last rest's `R` against the configured one (≥ 1: the scatter of
    /// `f̂` measured while settling, where that was larger).
    pub noise_scale: f64,
}

impl Default for BiasObserverStats {
    fn default() -> Self {
        BiasObserverStats { updates: 0, restarts: 0, gated: 0, noise_scale: 1.0 }
    }
}

/// Samples of `f̂` while settling needed to measure its scatter.
const MIN_SCATTER_SAMPLES: usize = 10;

/// Consecutive gated samples that restart the specific-force states.
const GATED_RUN_RESTART: u32 = 3;

/// One rest sample waiting for the samples after it.
#[derive(Debug, Clone, Copy)]
struct Held {
    f_hat: Vector3<f64>,
    gyro_rad_s: Vector3<f64>,
    dt_s: f64,
}

/// The gyros' bias from the accelerometers at rest (module docs).
#[derive(Debug, Clone)]
pub struct GravityBiasObserver {
    config: BiasObserverConfig,
    /// `(Σ e eᵀ / σ²)⁻¹ e_i / σ_i²` as columns: readings → static `f̂`.
    static_gain: Vec<Vector3<f64>>,
    /// Covariance of `f̂` from the configured σ, (m/s²)².
    static_cov: Matrix3<f64>,
    /// The current rest's: `static_cov`, scaled to the measured scatter.
    rest_cov: Matrix3<f64>,
    /// `f̂` while settling: count, first value, and the sums of its
    /// differences from the first and of their outer products.
    settle_scatter: (usize, Vector3<f64>, Vector3<f64>, Matrix3<f64>),
    force: Vector3<f64>,
    bias: Vector3<f64>,
    /// Covariance of `[f; b]`.
    p: Matrix6<f64>,
    /// The specific-force states hold a rest (else restart at the next).
    tracking: bool,
    /// Time still so far, s.
    still_run_s: f64,
    /// Consecutive samples that failed the χ² gate.
    gated_run: u32,
    /// Still samples not yet `settle_s` before the latest.
    held: VecDeque<Held>,
    /// Their intervals' sum, s.
    held_s: f64,
    /// The previous sample's time, s.
    last_time_s: Option<f64>,
    stats: BiasObserverStats,
}

impl GravityBiasObserver {
    /// For elements sensing along the unit `axes_b` with reading noise
    /// `sigmas_mps2` (one each). Refused: axes that do not span three
    /// directions (the static specific force is then not measured), a
    /// length mismatch, or a setting that is negative or not finite.
    pub fn try_new(
        config: BiasObserverConfig,
        axes_b: &[Vector3<f64>],
        sigmas_mps2: &[f64],
    ) -> Result<Self, SolverError> {
        for (name, v) in [
            ("bias walk (rad/s/√s)", config.bias_walk_rad_s_sqrt_s),
            ("initial bias sigma (rad/s)", config.initial_bias_sigma_rad_s),
            ("specific-force walk (m/s²/√s)", config.force_walk_mps2_sqrt_s),
            ("gyro sigma (rad/s)", config.gyro_sigma_rad_s),
            ("settle time (s)", config.settle_s),
        ] {
            non_negative(name, v)?;
        }
        positive("still rate (rad/s)", config.still_rate_rad_s)?;
        positive("chi-square gate", config.gate_chi2)?;
        if axes_b.len() != sigmas_mps2.len() {
            return Err(SolverError::ReadingCount { expected: axes_b.len(), got: sigmas_mps2.len() });
        }
        let mut information = Matrix3::zeros();
        for (e, &s) in axes_b.iter().zip(sigmas_mps2) {
            positive("reading sigma (m/s²)", s)?;
            information += e * e.transpose() / (s * s);
        }
        let static_cov = information.cholesky().map(|c| c.inverse()).ok_or_else(|| SolverError::RankDeficient {
            rank: information.rank(1e-9 * information.trace()),
            required: 3,
        })?;
        let static_gain = axes_b.iter().zip(sigmas_mps2).map(|(e, s)| static_cov * e / (s * s)).collect();
        let mut p = Matrix6::zeros();
        let s0 = config.initial_bias_sigma_rad_s;
        p.fixed_view_mut::<3, 3>(3, 3).copy_from(&(Matrix3::identity() * s0 * s0));
        Ok(GravityBiasObserver {
            config,
            static_gain,
            static_cov,
            rest_cov: static_cov,
            settle_scatter: (0, Vector3::zeros(), Vector3::zeros(), Matrix3::zeros()),
            force: Vector3::zeros(),
            bias: Vector3::zeros(),
            p,
            tracking: false,
            still_run_s: 0.0,
            gated_run: 0,
            held: VecDeque::new(),
            held_s: 0.0,
            last_time_s: None,
            stats: BiasObserverStats::default(),
        })
    }

    /// The bias estimate, rad/s, body axes: subtract it from the gyro rate.
    pub fn bias_b(&self) -> Vector3<f64> {
        self.bias
    }

    /// Its covariance, (rad/s)².
    pub fn bias_covariance(&self) -> Matrix3<f64> {
        self.p.fixed_view::<3, 3>(3, 3).into_owned()
    }

    /// What the observer did so far.
    pub fn stats(&self) -> BiasObserverStats {
        self.stats
    }

    /// The accelerometers' static estimate of the specific force from
    /// `readings` (m/s², element order): what they measure when ω = ε = 0.
    pub fn static_specific_force(&self, readings: &[f64]) -> Result<Vector3<f64>, SolverError> {
        if readings.len() != self.static_gain.len() {
            return Err(SolverError::ReadingCount { expected: self.static_gain.len(), got: readings.len() });
        }
        Ok(self.static_gain.iter().zip(readings).map(|(k, a)| k * *a).sum())
    }

    /// One sample at `time_s` (s, increasing): the readings (m/s², element
    /// order), the gyro rate `gyro_rad_s` (body axes, calibrated bias
    /// already off, this observer's not) and the Earth's rate `earth_rate_b`
    /// (body axes, rad/s: what the gyros read at rest; zero on a flat,
    /// non-rotating Earth). The first sample only starts the clock.
    /// Refused: a reading count that does not match, a non-finite input or
    /// a time not after the previous one; the state is then as it was.
    pub fn step(
        &mut self,
        time_s: f64,
        readings: &[f64],
        gyro_rad_s: &Vector3<f64>,
        earth_rate_b: &Vector3<f64>,
    ) -> Result<(), SolverError> {
        finite_vec("gyro rate (rad/s)", gyro_rad_s)?;
        finite_vec("Earth rate (rad/s)", earth_rate_b)?;
        let Some(t0) = self.last_time_s else {
            check_sample(readings, self.static_gain.len(), 1.0)?;
            if !time_s.is_finite() {
                return Err(SolverError::InvalidParameter { name: "time (s)", value: time_s, expected: "finite" });
            }
            self.last_time_s = Some(time_s);
            return Ok(());
        };
        let dt_s = time_s - t0;
        check_sample(readings, self.static_gain.len(), dt_s)?;
        let f_hat = self.static_specific_force(readings)?;
        self.last_time_s = Some(time_s);
        // The bias's random walk, whether at rest or not.
        let q = self.config.bias_walk_rad_s_sqrt_s.powi(2) * dt_s;
        for i in 3..6 {
            self.p[(i, i)] += q;
        }
        let rate = gyro_rad_s - earth_rate_b;
        if !self.is_still(&rate) {
            // Motion: what was held lies within `settle_s` of it.
            self.held.clear();
            self.held_s = 0.0;
            self.still_run_s = 0.0;
            self.settle_scatter.0 = 0;
            self.tracking = false;
            return Ok(());
        }
        self.still_run_s += dt_s;
        if self.still_run_s <= self.config.settle_s {
            // The ringing after a motion: only the scatter of f̂ is kept.
            let (n, first, sum, sum_sq) = &mut self.settle_scatter;
            if *n == 0 {
                (*first, *sum, *sum_sq) = (f_hat, Vector3::zeros(), Matrix3::zeros());
            }
            let d = f_hat - *first;
            *n += 1;
            *sum += d;
            *sum_sq += d * d.transpose();
            return Ok(());
        }
        self.held.push_back(Held { f_hat, gyro_rad_s: rate, dt_s });
        self.held_s += dt_s;
        // The oldest held sample has `settle_s` of still samples after it.
        if self.held_s - self.held[0].dt_s > self.config.settle_s {
            let h = self.held.pop_front().expect("not empty");
            self.held_s -= h.dt_s;
            self.update(&h);
        }
        Ok(())
    }

    /// The gyros say the body is still: the rate less the estimate is
    /// within the still limit plus 3σ of the estimate along it, or the rate
    /// as it is within the limit.
    fn is_still(&self, rate: &Vector3<f64>) -> bool {
        let still = self.config.still_rate_rad_s;
        let corrected = rate - self.bias;
        let n = corrected.norm();
        if n <= still || rate.norm() <= still {
            return true;
        }
        let u = corrected / n;
        let sigma_along = (u.transpose() * self.bias_covariance() * u)[0].max(0.0).sqrt();
        n <= still + 3.0 * sigma_along
    }

    /// `R` of a rest whose settling measured the scatter `settle_scatter`.
    fn rest_covariance(&self) -> (Matrix3<f64>, f64) {
        let (n, _, sum, sum_sq) = self.settle_scatter;
        if n < MIN_SCATTER_SAMPLES {
            return (self.static_cov, 1.0);
        }
        let scatter = (sum_sq - sum * sum.transpose() / n as f64) / (n - 1) as f64;
        let scale = (scatter.trace() / self.static_cov.trace()).max(1.0);
        (self.static_cov * scale, scale)
    }

    fn restart(&mut self, f_hat: &Vector3<f64>) {
        self.force = *f_hat;
        self.gated_run = 0;
        let pbb = self.bias_covariance();
        self.p = Matrix6::zeros();
        self.p.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.rest_cov);
        self.p.fixed_view_mut::<3, 3>(3, 3).copy_from(&pbb);
        self.tracking = true;
        self.stats.restarts += 1;
    }

    /// Predict to a held rest sample and update with its `f̂`.
    fn update(&mut self, h: &Held) {
        if !self.tracking {
            // A new rest: its R from how f̂ scattered while it settled.
            (self.rest_cov, self.stats.noise_scale) = self.rest_covariance();
            self.settle_scatter.0 = 0;
            self.restart(&h.f_hat);
            return;
        }
        let c = &self.config;
        let dt = h.dt_s;
        let f = self.force;
        let w = h.gyro_rad_s - self.bias;
        let sf = f.cross_matrix();
        let mut jac = Matrix6::identity();
        jac.fixed_view_mut::<3, 3>(0, 0).copy_from(&(Matrix3::identity() - dt * w.cross_matrix()));
        jac.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-dt * sf));
        let q_ff = Matrix3::identity() * (c.force_walk_mps2_sqrt_s.powi(2) * dt)
            + sf * sf.transpose() * (dt * c.gyro_sigma_rad_s).powi(2);
        self.force = f - dt * w.cross(&f);
        self.p = jac * self.p * jac.transpose();
        let mut pff = self.p.fixed_view_mut::<3, 3>(0, 0);
        pff += q_ff;
        // Update: z = f̂ = f + v, v ~ N(0, R).
        let r = self.rest_cov;
        let innovation = h.f_hat - self.force;
        let s = self.p.fixed_view::<3, 3>(0, 0) + r;
        let s_inv = s.cholesky().map(|c| c.inverse());
        let chi2 = s_inv.map_or(f64::INFINITY, |s_inv| (innovation.transpose() * s_inv * innovation)[0]);
        let (Some(s_inv), true) = (s_inv, chi2 <= c.gate_chi2) else {
            // One outlier is skipped (the prediction stands); a run of
            // them is a motion the gyros did not see (a push, a bump):
            // the specific force restarts from the measurement.
            self.stats.gated += 1;
            self.gated_run += 1;
            if self.gated_run >= GATED_RUN_RESTART {
                self.restart(&h.f_hat);
            }
            return;
        };
        self.gated_run = 0;
        let ph = self.p.fixed_columns::<3>(0).into_owned(); // P Hᵀ, 6×3
        let gain = ph * s_inv;
        let dx = gain * innovation;
        self.force += dx.fixed_rows::<3>(0);
        self.bias += dx.fixed_rows::<3>(3);
        // Joseph form: (I − K H) P (I − K H)ᵀ + K R Kᵀ, symmetric and SPD.
        let mut i_kh = Matrix6::identity();
        let mut kh = i_kh.fixed_columns_mut::<3>(0);
        kh -= gain;
        self.p = i_kh * self.p * i_kh.transpose() + gain * r * gain.transpose();
        self.stats.updates += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    /// Three orthogonal pairs of axes (any spanning set would do).
    fn axes() -> Vec<Vector3<f64>> {
        vec![Vector3::x(), Vector3::y(), Vector3::z(), -Vector3::x(), -Vector3::y(), -Vector3::z()]
    }

    #[test]
    fn refuses_axes_that_do_not_span_space() {
        let flat = vec![Vector3::x(), Vector3::y(), -Vector3::x()];
        let err = GravityBiasObserver::try_new(BiasObserverConfig::default(), &flat, &[0.01; 3]).unwrap_err();
        assert!(matches!(err, SolverError::RankDeficient { rank: 2, required: 3 }), "{err}");
        assert!(GravityBiasObserver::try_new(BiasObserverConfig::default(), &axes(), &[0.01; 5]).is_err());
        let c = BiasObserverConfig { still_rate_rad_s: 0.0, ..Default::default() };
        assert!(GravityBiasObserver::try_new(c, &axes(), &[0.01; 6]).is_err());
    }

    #[test]
    fn static_estimate_is_the_least_squares_specific_force() {
        let o = GravityBiasObserver::try_new(BiasObserverConfig::default(), &axes(), &[0.01; 6]).unwrap();
        let f = Vector3::new(1.0, -2.0, 9.5);
        let readings: Vec<f64> = axes().iter().map(|e| e.dot(&f)).collect();
        approx::assert_relative_eq!(o.static_specific_force(&readings).unwrap(), f, epsilon = 1e-12);
        approx::assert_relative_eq!(o.static_cov, Matrix3::identity() * (0.01f64.powi(2) / 2.0), epsilon = 1e-18);
    }

    /// Rests in three orientations with a constant gyro bias, readings with
    /// white noise: after the first rest the bias across gravity is found
    /// within its reported σ, the component along gravity keeps its prior;
    /// after three orientations every component is found, the errors within
    /// 3σ and σ far below the prior.
    #[test]
    fn val_recovers_the_bias_across_gravity_at_each_rest() {
        let sigma = 0.02;
        let bias = Vector3::new(0.0015, -0.0012, 0.0009); // about 0.05–0.09 °/s
        let config = BiasObserverConfig { bias_walk_rad_s_sqrt_s: 0.0, ..Default::default() };
        let mut o = GravityBiasObserver::try_new(config, &axes(), &[sigma; 6]).unwrap();
        let mut rng = rand::rngs::StdRng::seed_from_u64(15);
        let noise = Normal::new(0.0, sigma).unwrap();
        let gyro_noise = Normal::new(0.0, 1e-3).unwrap();
        let dt = 0.01;
        let g_n = Vector3::new(0.0, 0.0, -9.81); // specific force at rest, NED
        let poses = [
            UnitQuaternion::identity(),
            UnitQuaternion::from_euler_angles(1.2, 0.3, 0.0),
            UnitQuaternion::from_euler_angles(0.2, -1.3, 0.5),
        ];
        let mut t = 0.0;
        for (k, q_nb) in poses.iter().enumerate() {
            // 20 s at rest: f_b = C_bn f_n, the gyros read only their bias.
            let f_b = q_nb.inverse() * g_n;
            for _ in 0..2000 {
                t += dt;
                let readings: Vec<f64> = axes().iter().map(|e| e.dot(&f_b) + noise.sample(&mut rng)).collect();
                let g = bias + Vector3::from_fn(|_, _| gyro_noise.sample(&mut rng));
                o.step(t, &readings, &g, &Vector3::zeros()).unwrap();
            }
            let err = o.bias_b() - bias;
            let cov = o.bias_covariance();
            let up = f_b.normalize();
            let across = err - up * up.dot(&err);
            // The error across gravity against its σ there.
            let p_across =
                (Matrix3::identity() - up * up.transpose()) * cov * (Matrix3::identity() - up * up.transpose());
            let sigma_across = p_across.trace().sqrt();
            assert!(sigma_across < 1e-4, "pose {k}: σ across gravity {sigma_across:e} rad/s");
            assert!(across.norm() < 3.0 * sigma_across, "pose {k}: {across:?} against σ {sigma_across:e}");
            if k == 0 {
                // Along gravity nothing is learnt: the prior σ stands.
                let sigma_along = (up.transpose() * cov * up)[0].sqrt();
                assert!(sigma_along > 0.9 * config.initial_bias_sigma_rad_s, "σ along gravity {sigma_along}");
            }
            // A motion between the poses.
            t += dt;
            o.step(t, &axes().iter().map(|e| e.dot(&f_b)).collect::<Vec<_>>(), &Vector3::x(), &Vector3::zeros())
                .unwrap();
        }
        let err = o.bias_b() - bias;
        let sigmas = o.bias_covariance().diagonal().map(f64::sqrt);
        for i in 0..3 {
            assert!(sigmas[i] < 1e-4, "σ {sigmas:?}");
            assert!(err[i].abs() < 3.0 * sigmas[i], "error {err:?} against σ {sigmas:?}");
        }
        let s = o.stats();
        assert_eq!(s.restarts, 3, "{s:?}");
        assert!(s.updates > 3 * 1800, "{s:?}");
    }

    /// Readings three times noisier than the configured σ (the CLI's
    /// default σ on a MEMS array): the rest's `R` is scaled to the scatter
    /// measured while settling (about 9), so the bias is still found
    /// within its σ instead of being driven off by overconfident updates.
    #[test]
    fn val_a_sigma_set_too_low_is_scaled_to_the_measured_scatter() {
        let (sigma_true, sigma_set) = (0.03, 0.01);
        let bias = Vector3::new(0.0015, -0.0012, 0.0009);
        let mut o = GravityBiasObserver::try_new(BiasObserverConfig::default(), &axes(), &[sigma_set; 6]).unwrap();
        let mut rng = rand::rngs::StdRng::seed_from_u64(16);
        let noise = Normal::new(0.0, sigma_true).unwrap();
        let f_b = UnitQuaternion::from_euler_angles(0.4, -0.2, 0.0).inverse() * Vector3::new(0.0, 0.0, -9.81);
        for k in 0..4000 {
            let readings: Vec<f64> = axes().iter().map(|e| e.dot(&f_b) + noise.sample(&mut rng)).collect();
            o.step(k as f64 * 0.005, &readings, &bias, &Vector3::zeros()).unwrap();
        }
        let s = o.stats();
        assert!((6.0..12.0).contains(&s.noise_scale), "{s:?}");
        let up = f_b.normalize();
        let err = o.bias_b() - bias;
        let across = (err - up * up.dot(&err)).norm();
        let proj = Matrix3::identity() - up * up.transpose();
        let sigma_across = (proj * o.bias_covariance() * proj).trace().sqrt();
        assert!(across < 3.0 * sigma_across, "{across:e} against σ {sigma_across:e}; {s:?}");
        assert!(s.updates > 3500 && s.restarts == 1, "{s:?}");
    }

    /// A body that truly turns slowly (0.5 °/s, below the still limit) with
    /// unbiased gyros: the turn is in the gyros and in the accelerometers
    /// alike, so no bias is invented.
    #[test]
    fn val_a_slow_true_turn_is_not_taken_for_a_bias() {
        let config = BiasObserverConfig::default();
        let mut o = GravityBiasObserver::try_new(config, &axes(), &[0.01; 6]).unwrap();
        let w = Vector3::new(0.5f64.to_radians(), 0.0, 0.0);
        let g_n = Vector3::new(0.0, 0.0, -9.81);
        let dt = 0.01;
        let mut q_nb = UnitQuaternion::identity();
        for k in 0..3000 {
            let f_b = q_nb.inverse() * g_n;
            let readings: Vec<f64> = axes().iter().map(|e| e.dot(&f_b)).collect();
            o.step(k as f64 * dt, &readings, &w, &Vector3::zeros()).unwrap();
            q_nb *= UnitQuaternion::from_scaled_axis(w * dt);
        }
        assert!(o.stats().updates > 2500);
        assert!(o.bias_b().norm() < 2e-6, "bias {:?} rad/s", o.bias_b());
    }

    #[test]
    fn motion_and_its_settling_are_not_used() {
        let config = BiasObserverConfig { settle_s: 0.5, ..Default::default() };
        let mut o = GravityBiasObserver::try_new(config, &axes(), &[0.01; 6]).unwrap();
        let f_b = Vector3::new(0.0, 0.0, -9.81);
        let readings: Vec<f64> = axes().iter().map(|e| e.dot(&f_b)).collect();
        let dt = 0.01;
        // 0.9 s still, then one moving sample, then 0.4 s still: the
        // samples before the motion are all within 0.5 s of its start or
        // of the rest's, those after it within 0.5 s of its end.
        for k in 0..90 {
            o.step(k as f64 * dt, &readings, &Vector3::zeros(), &Vector3::zeros()).unwrap();
        }
        o.step(0.9, &readings, &Vector3::new(0.0, 0.1, 0.0), &Vector3::zeros()).unwrap();
        for k in 0..40 {
            o.step(0.91 + k as f64 * dt, &readings, &Vector3::zeros(), &Vector3::zeros()).unwrap();
        }
        let s = o.stats();
        assert_eq!(s.updates + s.restarts, 0, "{s:?}");
        // A time not after the last (1.30 s), a short sample, a NaN rate.
        assert!(o.step(1.3, &readings, &Vector3::zeros(), &Vector3::zeros()).is_err());
        assert!(o.step(2.0, &readings[..5], &Vector3::zeros(), &Vector3::zeros()).is_err());
        assert!(o.step(2.0, &readings, &Vector3::zeros(), &Vector3::new(f64::NAN, 0.0, 0.0)).is_err());
        assert!(o.step(2.0, &readings, &Vector3::zeros(), &Vector3::zeros()).is_ok());
    }
}
