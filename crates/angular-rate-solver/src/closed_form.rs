//! Exact solution for the six radial accelerometers (SPEC §3, eq. 2) with
//! sign resolution (SPEC §8).
//!
//! Magnitudes: `ω_x² = ((A_1+A_4) − (A_2+A_5) − (A_3+A_6)) / (4ρ)` and
//! cyclically; `w_O = (A_1−A_4, A_2−A_5, A_3−A_6) / 2`. The array does not
//! observe ε (SPEC §3), so `epsilon_b` is always `None`. A negative `ω_k²`
//! (noise, when `|ω_k|` is near zero) is clamped to 0 and flagged
//! ([`QualityFlags::negative_square_clamped`]).
//!
//! **Signs.** The readings fix only `|ω_k|`. Each sample scores the eight
//! sign patterns `s ∈ {±1}³` of `ω_s = s ∘ |ω|` with the Gaussian cost
//!
//! ```text
//! J(s) = Σ_k (ω_s,k − p_k)² / σ_c,k²  +  |Δf/Δt + ω_s × f̄|² / σ_f²
//! ```
//!
//! - continuity: `p = ω_ref + ω̇_ref Δt`, where the reference `ω_ref`
//!   follows the signed estimates and `ω̇_ref` is their exponentially
//!   smoothed slope; while `|ω_k|` is inside its noise floor the reference
//!   coasts on the slope instead (a magnitude lost in noise carries no
//!   slope), so a component crossing zero comes out on the other side. The
//!   prior serves for the first sample. `σ_c,k²` is the noise of `|ω_k|`
//!   and of `p` (large near the noise floor, so continuity then defers to
//!   the cue), capped below by a model term (`prediction_sigma`);
//! - specific-force rotation cue (SPEC §8): with small linear jerk of the
//!   centre, `d w_O/dt ≈ −ω × w_O`. `Δf/Δt` is the finite difference of
//!   successive `f_o_b`, `f̄` their mean. It fixes, with sign, the
//!   component of ω across `w_O`. It is informative when
//!   `|ω_⊥|·|w_O| ≫ σ_f = sqrt(σ²/Δt² + σ_jerk²)` — gravity is enough for
//!   `|w_O|`: with σ = 1e-3 m/s² at 1 kHz under gravity one sample
//!   separates the signs of `|ω_⊥| ≳ 0.1 rad/s`. It is silent in free fall
//!   (`w_O ≈ 0`: signs then rest on the prior and continuity alone) and
//!   misleads under linear jerk well above `jerk_sigma` (raise it then).
//!
//! `J` expands to `const − 2 ω_s·b − σ_f⁻² (ω_s·f̄)²` with
//! `b = p/σ_c² − (f̄ × Δf/Δt)/σ_f²`, so the scores cost a few
//! multiplications each.
//!
//! Continuity ties a sample to the previous *estimate*, so a wrong choice
//! at a zero crossing would persist (a "reflected" track). The solver
//! therefore also accumulates the cue's evidence (ΔJ, twice a log-likelihood
//! ratio) for each of the seven flipped versions of the whole track and
//! flips the track when one wins by 20 (odds e¹⁰). Samples during which
//! evidence leans towards a flip are flagged `sign_ambiguous`.
//!
//! **Speed.** The hot path does not allocate. When the cue has confirmed
//! the current signs and every `|ω_k|` is far above its noise floor and
//! agrees with the extrapolation, the full score would pick `sign(p)`, so a
//! fast path does just that; the full logic runs near zero crossings.
//!
//! **Covariance** (first order): `Cov(ω_k², ω_l²) = σ²/(16ρ²)·(6 if k = l
//! else −2)` and `Cov(ω) = D Cov(ω²) D`, `D = diag(s_k / (2|ω_k|))`, with
//! `|ω_k|` floored at its noise floor `(sqrt(6)·σ/(4ρ))^½`.

use crate::common::positive_gap;
use crate::common::{check_sample, finite_vec, non_negative, positive};
use crate::{Quality, QualityFlags, RateSolution, RateSolver, SolverError};
use abins_sensor_model::ArrayGeometry;
use nalgebra::{Matrix3, Vector3};

/// Relative tolerance of the six-radial geometry check.
const GEOMETRY_TOL: f64 = 1e-9;

/// Gain of the exponential smoothing of the reference's slope (time
/// constant about 1/SLOPE_GAIN samples).
const SLOPE_GAIN: f64 = 0.3;

/// Evidence (ΔJ, chi-square units) that flips the sign track: a likelihood
/// ratio of e^10 for the flipped track.
const FLIP_THRESHOLD: f64 = 20.0;

/// Configuration of a [`ClosedFormSixRadial`] solver.
#[derive(Debug, Clone)]
pub struct ClosedFormSixRadialBuilder {
    geometry: ArrayGeometry,
    reading_sigma: f64,
    error_bound: Option<f64>,
    initial_rate: Option<Vector3<f64>>,
    cue: bool,
    jerk_sigma: f64,
    prediction_sigma: f64,
}

impl ClosedFormSixRadialBuilder {
    /// White-noise σ of each reading, m/s² (default 1e-3). Sets the
    /// covariance in [`Quality`] and the weights of the sign logic.
    pub fn reading_sigma(mut self, sigma_mps2: f64) -> Self {
        self.reading_sigma = sigma_mps2;
        self
    }

    /// Bound `Δ_A^max` on each reading's total error, m/s², for the
    /// effective-use flag (SPEC §4, eq. 6); default `3 · reading_sigma`.
    pub fn error_bound(mut self, delta_mps2: f64) -> Self {
        self.error_bound = Some(delta_mps2);
        self
    }

    /// Prior rate at the first sample (gyro truth or known spin sense),
    /// rad/s. Without it the first sample's signs are `+` and flagged
    /// ambiguous, and later samples are only as right as the cue makes them.
    pub fn with_initial_rate(mut self, omega_ib_b: Vector3<f64>) -> Self {
        self.initial_rate = Some(omega_ib_b);
        self
    }

    /// Use the specific-force rotation cue (default true).
    pub fn specific_force_cue(mut self, on: bool) -> Self {
        self.cue = on;
        self
    }

    /// σ of the unmodelled rate of change of the centre's specific force in
    /// inertial axes (linear jerk), m/s³ (default 1). The cue's noise model.
    pub fn jerk_sigma(mut self, sigma_m_s3: f64) -> Self {
        self.jerk_sigma = sigma_m_s3;
        self
    }

    /// σ of the continuity extrapolation's model error per step, rad/s
    /// (default 0.01): roughly angular jerk × Δt².
    pub fn prediction_sigma(mut self, sigma_rad_s: f64) -> Self {
        self.prediction_sigma = sigma_rad_s;
        self
    }

    /// Check the geometry and the parameters, precompute, and build.
    ///
    /// The geometry must be the six radial sensors of SPEC §3 in the order
    /// +x, +y, +z, −x, −y, −z, all at the same radius ρ (relative tolerance
    /// 1e-9), else [`SolverError::GeometryMismatch`].
    pub fn build(self) -> Result<ClosedFormSixRadial, SolverError> {
        let rho_m = six_radial_rho(&self.geometry)?;
        let sigma = positive("reading_sigma", self.reading_sigma)?;
        let delta = positive("error_bound", self.error_bound.unwrap_or(3.0 * sigma))?;
        let jerk_sigma = non_negative("jerk_sigma", self.jerk_sigma)?;
        let prediction_sigma = non_negative("prediction_sigma", self.prediction_sigma)?;
        if let Some(w) = &self.initial_rate {
            finite_vec("initial_rate", w)?;
        }
        // ω_k² is a ±1 combination of six readings over 4ρ (eq. 2).
        let cov_sq_unit = sigma * sigma / (16.0 * rho_m * rho_m);
        let var_sq = 6.0 * cov_sq_unit;
        let mut s = ClosedFormSixRadial {
            rho_m,
            inv_4rho: 1.0 / (4.0 * rho_m),
            sigma2: sigma * sigma,
            cov_sq: Matrix3::new(6.0, -2.0, -2.0, -2.0, 6.0, -2.0, -2.0, -2.0, 6.0) * cov_sq_unit,
            inv_var_sq: 1.0 / var_sq,
            sd_sq: var_sq.sqrt(),
            mag_floor: var_sq.sqrt().sqrt(),
            omega_min_min2: 3.0 * delta / rho_m,
            cue: self.cue,
            jerk_var: jerk_sigma * jerk_sigma,
            inv_pred_var: 1.0 / (prediction_sigma * prediction_sigma),
            initial_rate: self.initial_rate,
            prior: None,
            prev: Vector3::zeros(),
            slope: Vector3::zeros(),
            n_prev: 0,
            f_prev: Vector3::zeros(),
            have_f: false,
            flip_evidence: [0.0; 7],
            confirmed: false,
            fast_sq: 9.0 * var_sq.sqrt(),
        };
        s.reset();
        s.prior = s.initial_rate;
        Ok(s)
    }
}

/// ρ of a six-radial array (SPEC §3), or why it is not one.
fn six_radial_rho(g: &ArrayGeometry) -> Result<f64, SolverError> {
    let els = g.elements();
    if els.len() != 6 {
        return Err(SolverError::GeometryMismatch { index: els.len(), reason: "six-radial needs exactly 6 elements" });
    }
    let rho = els[0].position_m.norm();
    if !positive_gap(rho, 0.0) {
        return Err(SolverError::GeometryMismatch { index: 0, reason: "radius rho must be > 0" });
    }
    for (i, el) in els.iter().enumerate() {
        let mut e = Vector3::zeros();
        e[i % 3] = if i < 3 { 1.0 } else { -1.0 };
        if (el.axis - e).norm() > GEOMETRY_TOL {
            return Err(SolverError::GeometryMismatch {
                index: i,
                reason: "axes must be +x,+y,+z,-x,-y,-z in that order",
            });
        }
        if (el.position_m - e * rho).norm() > GEOMETRY_TOL * rho {
            return Err(SolverError::GeometryMismatch {
                index: i,
                reason: "position must be rho * axis with one common rho",
            });
        }
    }
    Ok(rho)
}

/// The exact six-radial solver (SPEC §3, eq. 2) with sign resolution
/// (SPEC §8). See the [module docs](self) for the formulas.
#[derive(Debug, Clone)]
pub struct ClosedFormSixRadial {
    rho_m: f64,
    inv_4rho: f64,
    sigma2: f64,
    /// Cov(ω²), rad⁴/s⁴.
    cov_sq: Matrix3<f64>,
    inv_var_sq: f64,
    /// σ of ω_k², and its square root (the noise floor of |ω_k|).
    sd_sq: f64,
    mag_floor: f64,
    omega_min_min2: f64,
    cue: bool,
    jerk_var: f64,
    inv_pred_var: f64,
    initial_rate: Option<Vector3<f64>>,
    prior: Option<Vector3<f64>>,
    prev: Vector3<f64>,
    /// Smoothed rate of change of the reference, rad/s².
    slope: Vector3<f64>,
    n_prev: u8,
    f_prev: Vector3<f64>,
    have_f: bool,
    flip_evidence: [f64; 7],
    /// The cue has confirmed the current signs (all flip evidence low).
    confirmed: bool,
    /// ω_k² above which a component is far from its noise floor.
    fast_sq: f64,
}

impl ClosedFormSixRadial {
    /// Start configuring a solver for `geometry` (checked by `build`).
    pub fn builder(geometry: &ArrayGeometry) -> ClosedFormSixRadialBuilder {
        ClosedFormSixRadialBuilder {
            geometry: geometry.clone(),
            reading_sigma: 1e-3,
            error_bound: None,
            initial_rate: None,
            cue: true,
            jerk_sigma: 1.0,
            prediction_sigma: 1e-2,
        }
    }

    /// The common radius ρ of the array, m.
    pub fn rho_m(&self) -> f64 {
        self.rho_m
    }

    /// Signed solution (the signs of `s` applied to `m`), covariance, flags,
    /// and the state update.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn finish(
        &mut self,
        f: Vector3<f64>,
        m: Vector3<f64>,
        s: Vector3<f64>,
        inv_m: &Vector3<f64>,
        sq: Vector3<f64>,
        inv_dt: f64,
        p: &Vector3<f64>,
        sign_ambiguous: bool,
        negative_square_clamped: bool,
        fast: bool,
    ) -> RateSolution {
        // copysign, not a multiply: bit operations keep the sample-to-sample
        // dependency chain (reference → sign → estimate) short.
        let omega = m.zip_map(&s, f64::copysign);
        // Cov(ω²) = σ²/(16ρ²)·[6 on, −2 off the diagonal]; Cov(ω) = D Cov D
        // with D = diag(s_k / (2|ω_k|)).
        let d = (0.5 * inv_m).zip_map(&s, f64::copysign);
        let omega_cov = (d * d.transpose()).component_mul(&self.cov_sq);
        let below_effective_use = sq.sum() < self.omega_min_min2;

        // Reference track: follows the estimates, but coasts on the slope
        // through a component's noise floor, where |ω_k| (so any slope from
        // it) is noise; the crossing is then carried by the earlier slope.
        if fast {
            // Every component is far outside its noise floor.
            let sample = (omega - self.prev) * inv_dt;
            self.slope = (1.0 - SLOPE_GAIN) * self.slope + SLOPE_GAIN * sample;
            self.prev = omega;
        } else if self.n_prev == 0 {
            self.prev = omega;
            self.slope = Vector3::zeros();
        } else {
            // Branch-free masks (1 = use the sample). Near the floor |ω_k| is
            // biased up by noise, so the slope only learns well outside it
            // (where the fast path also starts).
            let (thr, far) = (3.0 * self.sd_sq, self.fast_sq);
            let keep = sq.map(|q| if q < thr { 0.0 } else { 1.0 });
            let learn = sq.map(|q| if q < far { 0.0 } else { SLOPE_GAIN });
            let sample = (omega - self.prev) * inv_dt;
            self.slope += learn.component_mul(&(sample - self.slope));
            self.prev = p + keep.component_mul(&(omega - p));
        }
        self.n_prev = (self.n_prev + 1).min(2);
        self.f_prev = f;
        self.have_f = true;
        self.prior = None;

        RateSolution {
            f_o_b: f,
            omega_ib_b: omega,
            epsilon_b: None,
            quality: Quality {
                omega_cov,
                flags: QualityFlags { negative_square_clamped, sign_ambiguous, below_effective_use },
            },
        }
    }

    /// The unsigned solution of eq. 2: `(w_O, ω²)` with ω² unclamped.
    #[inline(always)]
    fn magnitudes(&self, a: &[f64]) -> (Vector3<f64>, Vector3<f64>) {
        let f = Vector3::new(0.5 * (a[0] - a[3]), 0.5 * (a[1] - a[4]), 0.5 * (a[2] - a[5]));
        let (s14, s25, s36) = (a[0] + a[3], a[1] + a[4], a[2] + a[5]);
        let sq = Vector3::new(s14 - s25 - s36, s25 - s14 - s36, s36 - s14 - s25) * self.inv_4rho;
        (f, sq)
    }
}

impl RateSolver for ClosedFormSixRadial {
    fn reading_count(&self) -> usize {
        6
    }

    #[inline]
    fn step(&mut self, readings: &[f64], dt_s: f64) -> Result<RateSolution, SolverError> {
        check_sample(readings, 6, dt_s)?;
        let (f, sq) = self.magnitudes(readings);
        let negative_square_clamped = sq.x < 0.0 || sq.y < 0.0 || sq.z < 0.0;
        let sq = sq.map(|v| v.max(0.0));
        let m = sq.map(f64::sqrt);
        let inv_dt = 1.0 / dt_s;

        // 1/|ω_k| floored at the noise floor of |ω_k| (where the first-order
        // theory fails), with one division for all three.
        let mf = m.map(|v| v.max(self.mag_floor));
        let ip = 1.0 / (mf.x * mf.y * mf.z);
        let inv_m = Vector3::new(mf.y * mf.z * ip, mf.x * mf.z * ip, mf.x * mf.y * ip);

        // Fast path: the track's signs are confirmed by the cue (or the cue
        // is off), every |ω_k| is far above its noise floor and agrees with
        // the extrapolation. The full score would then pick sign(p): a flip
        // of a component of magnitude ≫ the floor costs ≫ 1 in continuity.
        if self.confirmed && self.n_prev == 2 {
            let p = self.prev + self.slope * dt_s;
            let far = self.fast_sq;
            let ok = |k: usize| sq[k] > far && p[k].abs() > 0.5 * m[k];
            if ok(0) && ok(1) && ok(2) {
                return Ok(self.finish(f, m, p, &inv_m, sq, inv_dt, &p, false, negative_square_clamped, true));
            }
        }

        // Continuity reference; `inv_extrap` scales the variance of
        // (current − reference) in units of var|ω_k| = var(ω_k²)/(4ω_k²).
        let (mut p, inv_extrap) = match (self.n_prev, self.prior) {
            (0, Some(prior)) => (prior, 1.0),
            (0, None) => (Vector3::zeros(), 0.0),
            (1, _) => (self.prev, 0.5),
            // var(p) ≈ var|ω| (reference) + SLOPE_GAIN/(2 − SLOPE_GAIN)·2·var|ω|
            // (smoothed slope × Δt) ≈ 1.35 var|ω|; plus the current sample.
            _ => (self.prev + self.slope * dt_s, 0.42),
        };
        // Precision min(1/var_noise, 1/var_model): within a factor 2 of
        // 1/(var_noise + var_model), without a division per component.
        let k_noise = 4.0 * self.inv_var_sq * inv_extrap;
        let wc = mf.map(|v| (k_noise * v * v).min(self.inv_pred_var));
        let b = p.component_mul(&wc);

        // Specific-force rotation cue.
        let (mut wf, mut fm, mut c) = (0.0, Vector3::zeros(), Vector3::zeros());
        if self.cue && self.have_f {
            let g = (f - self.f_prev) * inv_dt;
            fm = 0.5 * (f + self.f_prev);
            c = fm.cross(&g);
            wf = 1.0 / (self.sigma2 * inv_dt * inv_dt + self.jerk_var);
        }

        // Maximise score(s) = 2 s·u + wf (s·v)² over s ∈ {±1}³; s and −s
        // share the quadratic term, so four patterns with the better global
        // sign cover all eight.
        let u_cue = -wf * m.component_mul(&c);
        let u = m.component_mul(&b) + u_cue;
        let v = m.component_mul(&fm);
        let mut best = f64::NEG_INFINITY;
        let mut s_best = Vector3::new(1.0, 1.0, 1.0);
        for (sy, sz) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
            let lin = u.x + sy * u.y + sz * u.z;
            let quad = v.x + sy * v.y + sz * v.z;
            let score = 2.0 * lin.abs() + wf * quad * quad;
            // Strict `>`: with no information at all, `+,+,+` wins.
            if score > best {
                best = score;
                let g = if lin < 0.0 { -1.0 } else { 1.0 };
                s_best = Vector3::new(g, g * sy, g * sz);
            }
        }

        // Ambiguity: the cost of flipping one component, or all (ΔJ = score
        // difference), below one unit for a component above the noise floor.
        let lin = s_best.dot(&u);
        let quad = s_best.dot(&v);
        let mut sign_ambiguous = 4.0 * lin.abs() < 1.0 && sq.sum() > 3.0 * self.sd_sq;
        for k in 0..3 {
            let q2 = quad - 2.0 * s_best[k] * v[k];
            let dj = 4.0 * s_best[k] * u[k] + wf * (quad * quad - q2 * q2);
            sign_ambiguous |= dj < 1.0 && sq[k] > 3.0 * self.sd_sq;
        }
        if self.n_prev == 0 && self.prior.is_none() && !self.have_f {
            sign_ambiguous = true;
        }

        // Track-flip test. Continuity ties each sample to the previous
        // *estimate*, so a wrong choice at a zero crossing (where |ω_k| is
        // lost in noise) would persist. Accumulate the cue's evidence
        // (ΔJ, a log-likelihood ratio ×2) for the seven flipped versions of
        // the whole track (flip_evidence[D − 1] for the bit set D); flip the
        // track when one wins by FLIP_THRESHOLD.
        // Flipping the set D of components changes the cue score by
        // ΔJ_D = 4(−A_D + wf·B_D·(B_D − s·v)) with A_D, B_D the sums over D of
        // s_k·u_cue,k and s_k·v_k: seven subset sums, no vector work.
        let a = s_best.component_mul(&u_cue);
        let bq = s_best.component_mul(&v);
        let mut low_mask = 0u8;
        for k in 0..3 {
            // Inside its noise floor (|ω_k|² within 3σ of zero) a
            // component's sign is being decided afresh.
            low_mask |= u8::from(sq[k] < 3.0 * self.sd_sq) << k;
        }
        // Subset sums for D = 1..7 (bit k set = component k flipped).
        let sa = [a[0], a[1], a[0] + a[1], a[2], a[0] + a[2], a[1] + a[2], a[0] + a[1] + a[2]];
        let sb = [bq[0], bq[1], bq[0] + bq[1], bq[2], bq[0] + bq[2], bq[1] + bq[2], bq[0] + bq[1] + bq[2]];
        let mut max_l = f64::NEG_INFINITY;
        for j in 0..7 {
            let dj = 4.0 * (wf * sb[j] * (sb[j] - quad) - sa[j]);
            // Memory of a correct track is capped at −FLIP_THRESHOLD, and
            // dropped for a component inside its noise floor, so that the
            // cue acts quickly after a zero crossing.
            let touches_low = (j as u8 + 1) & low_mask != 0;
            let floor = if touches_low { 0.0 } else { -FLIP_THRESHOLD };
            let l = self.flip_evidence[j] + dj;
            let l = if l > floor { l } else { floor };
            self.flip_evidence[j] = l;
            max_l = if l > max_l { l } else { max_l };
        }
        sign_ambiguous |= max_l > 0.25 * FLIP_THRESHOLD;
        let mut flip = 0u8;
        if max_l > FLIP_THRESHOLD {
            // Rare: take the strongest flipped track.
            for j in 0..7 {
                if self.flip_evidence[j] == max_l {
                    flip = j as u8 + 1;
                }
            }
        }
        if flip != 0 {
            let d = Vector3::from_fn(|k, _| if flip >> k & 1 == 1 { -1.0 } else { 1.0 });
            s_best.component_mul_assign(&d);
            self.prev.component_mul_assign(&d);
            self.slope.component_mul_assign(&d);
            p.component_mul_assign(&d);
            self.flip_evidence = [0.0; 7];
        }
        self.confirmed = !self.cue || max_l <= -0.5 * FLIP_THRESHOLD;
        Ok(self.finish(f, m, s_best, &inv_m, sq, inv_dt, &p, sign_ambiguous, negative_square_clamped, false))
    }

    fn set_rate_prior(&mut self, omega_ib_b: Vector3<f64>) {
        self.n_prev = 0;
        self.prior = Some(omega_ib_b);
        self.flip_evidence = [0.0; 7];
        self.confirmed = false;
    }

    fn reset(&mut self) {
        self.prior = None;
        self.prev = Vector3::zeros();
        self.slope = Vector3::zeros();
        self.n_prev = 0;
        self.f_prev = Vector3::zeros();
        self.have_f = false;
        self.flip_evidence = [0.0; 7];
        self.confirmed = false;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use abins_sensor_model::SensingElement;

    fn six(rho: f64) -> ArrayGeometry {
        let mut v = Vec::new();
        for i in 0..6 {
            let mut e = Vector3::zeros();
            e[i % 3] = if i < 3 { 1.0 } else { -1.0 };
            v.push(SensingElement { position_m: e * rho, axis: e });
        }
        ArrayGeometry::try_new(v).unwrap()
    }

    #[test]
    fn rejects_wrong_geometry_and_inputs() {
        let mut els = six(0.1).elements().to_vec();
        els.swap(0, 1);
        let g = ArrayGeometry::try_new(els).unwrap();
        assert!(matches!(
            ClosedFormSixRadial::builder(&g).build(),
            Err(SolverError::GeometryMismatch { index: 0, .. })
        ));
        let mut els = six(0.1).elements().to_vec();
        els[4].position_m *= 1.01;
        let g = ArrayGeometry::try_new(els).unwrap();
        assert!(matches!(
            ClosedFormSixRadial::builder(&g).build(),
            Err(SolverError::GeometryMismatch { index: 4, .. })
        ));
        let mut s = ClosedFormSixRadial::builder(&six(0.1)).build().unwrap();
        assert_eq!(s.step(&[0.0; 5], 0.01), Err(SolverError::ReadingCount { expected: 6, got: 5 }));
        assert!(matches!(s.step(&[0.0; 6], 0.0), Err(SolverError::NonPositiveDt { .. })));
        assert!(matches!(s.step(&[0.0; 6], f64::NAN), Err(SolverError::NonPositiveDt { .. })));
        let mut a = [0.0; 6];
        a[3] = f64::INFINITY;
        assert!(matches!(s.step(&a, 0.01), Err(SolverError::NonFiniteReading { index: 3, .. })));
        assert!(ClosedFormSixRadial::builder(&six(0.1)).reading_sigma(-1.0).build().is_err());
    }

    #[test]
    fn clamps_negative_square_and_flags_it() {
        let mut s = ClosedFormSixRadial::builder(&six(0.1)).build().unwrap();
        // A_1 + A_4 > 0 alone makes ω_y² and ω_z² negative (eq. 2).
        let r = s.step(&[0.01, 0.0, 0.0, 0.01, 0.0, 0.0], 0.01).unwrap();
        assert!(r.quality.flags.negative_square_clamped);
        assert_eq!(r.omega_ib_b.y, 0.0);
        assert_eq!(r.omega_ib_b.z, 0.0);
        assert!(r.quality.flags.below_effective_use);
    }
}
