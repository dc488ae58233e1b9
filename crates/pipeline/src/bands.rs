//! Per-band statistics of the accelerometric rate against a reference:
//! the relative error, the Cramér–Rao bound under the white and the clock
//! noise models, and the readings' scatter about the best rigid-body field.

use abins_angular_rate::{ClockNuisanceSpec, LeastSquares};
use abins_sensor_model::ArrayGeometry;
use nalgebra::Vector3;
use serde::Serialize;

/// The bands of true rate (deg/s) the rate statistics are split into.
pub const RATE_BANDS_DPS: [(f64, f64); 3] = [(300.0, 800.0), (800.0, 1500.0), (1500.0, 2000.0)];

/// Quantiles of a positive quantity from a log-spaced histogram (bounded
/// memory whatever the log length; resolution 1 % of the value).
#[derive(Debug, Clone)]
pub(crate) struct LogHistogram {
    counts: Vec<u64>,
    total: u64,
}

impl LogHistogram {
    const LO: f64 = 1e-6;
    const PER_DECADE: f64 = 230.0; // 10^(1/230) ≈ 1.01
    const DECADES: f64 = 9.0;

    pub(crate) fn new() -> Self {
        LogHistogram { counts: vec![0; (Self::PER_DECADE * Self::DECADES) as usize + 2], total: 0 }
    }

    pub(crate) fn add(&mut self, x: f64) {
        let bin = if x <= Self::LO || x.is_nan() {
            0
        } else {
            (((x / Self::LO).log10() * Self::PER_DECADE) as usize + 1).min(self.counts.len() - 1)
        };
        self.counts[bin] += 1;
        self.total += 1;
    }

    /// The `q` quantile (0..1), to the histogram's 1 % resolution (bin centre).
    pub(crate) fn quantile(&self, q: f64) -> Option<f64> {
        if self.total == 0 {
            return None;
        }
        let target = (q * self.total as f64).ceil().max(1.0) as u64;
        let mut seen = 0;
        for (bin, &c) in self.counts.iter().enumerate() {
            seen += c;
            if seen >= target {
                return Some(if bin == 0 {
                    Self::LO
                } else {
                    Self::LO * 10f64.powf((bin as f64 - 0.5) / Self::PER_DECADE)
                });
            }
        }
        None
    }
}

/// Relative rate error in one band of true rate.
#[derive(Debug, Clone, Serialize)]
pub struct BandSummary {
    /// Band of |ω_ref|, deg/s.
    pub band_dps: (f64, f64),
    /// Samples in the band.
    pub samples: u64,
    /// Median of |ω̂ − ω_ref| / |ω_ref|.
    pub median_rel_error: Option<f64>,
    /// 90th percentile of the same.
    pub p90_rel_error: Option<f64>,
    /// Median of √trace(CRB_ω) / |ω_ref| (SPEC §7, at the reference rate,
    /// with the solver's σ, white noise) over every [`CRB_STRIDE`]-th sample
    /// of the band; `None` where the geometry does not observe (ω, ε, s),
    /// e.g. the six radial accelerometers.
    pub median_rel_sqrt_crb: Option<f64>,
    /// The same under the clock model's noise (SPEC §9: the nuisance `v` at
    /// each sample's ages projected out), where the clock model is on.
    pub median_rel_sqrt_crb_clock: Option<f64>,
    /// Median scatter of the readings about the best rigid-body field (the
    /// 12-parameter fit of SPEC §2, `LeastSquares::residual_scale` × σ),
    /// m/s², over the same samples: the noise the data actually show.
    /// `None` without redundancy (12 or fewer independent elements).
    pub median_residual_sigma_mps2: Option<f64>,
    /// The same scatter with the clock term fitted too (15 parameters),
    /// where the clock model is on.
    pub median_residual_sigma_clock_mps2: Option<f64>,
    /// Median of √trace(CRB_ω) / |ω_ref| with σ replaced by each sample's
    /// scatter about the rigid-body field: what an efficient per-sample
    /// estimator could do on these readings.
    pub median_rel_sqrt_crb_at_residual: Option<f64>,
    /// The clock model's √CRB at the scatter left by the clock model.
    pub median_rel_sqrt_crb_clock_at_residual: Option<f64>,
}

/// The CRB (a 9 × 9 inversion) is evaluated on every this-many samples of
/// a band: its median changes slowly with ω, and replay must stay fast.
pub const CRB_STRIDE: u64 = 8;

/// Quantile histograms of one band.
#[derive(Debug, Clone)]
struct BandStats {
    errors: LogHistogram,
    crbs: LogHistogram,
    crbs_clock: LogHistogram,
    residual_sigmas: LogHistogram,
    residual_sigmas_clock: LogHistogram,
    crbs_at_residual: LogHistogram,
    crbs_clock_at_residual: LogHistogram,
}

/// Per-band relative rate error against a reference rate (issue: real-array evaluation).
pub struct RateBands {
    geometry: ArrayGeometry,
    /// RMS of the per-element σ: the scatter's unit.
    sigma_rms_mps2: f64,
    sigmas: Vec<f64>,
    /// The rigid-body fit, for the readings' scatter (where the geometry has
    /// rank 12), with the clock nuisance where the array has chips.
    rigid_fit: Option<LeastSquares>,
    bands: Vec<BandStats>,
    /// Whether the geometry observes (ω, ε, s) at all (checked once).
    crb_regular: bool,
}

impl RateBands {
    /// For `geometry`, with the per-reading σ (m/s², geometry order) the CRB assumes.
    pub fn new(geometry: &ArrayGeometry, sigmas_mps2: &[f64]) -> Self {
        let n = RATE_BANDS_DPS.len();
        // A generic rate: singular here means the geometry cannot observe ε or s.
        let generic = Vector3::new(3.0, -5.0, 7.0);
        let crb_regular = abins_angular_rate::crb::crb_single_axis(geometry, sigmas_mps2, &generic, &[]).is_ok();
        let mut fit = LeastSquares::builder(geometry).reading_sigmas(sigmas_mps2);
        if !geometry.triads().is_empty() {
            fit = fit.clock_nuisance(ClockNuisanceSpec { sigma_v_mps3: None });
        }
        let h = LogHistogram::new();
        let stats = BandStats {
            errors: h.clone(),
            crbs: h.clone(),
            crbs_clock: h.clone(),
            residual_sigmas: h.clone(),
            residual_sigmas_clock: h.clone(),
            crbs_at_residual: h.clone(),
            crbs_clock_at_residual: h,
        };
        RateBands {
            geometry: geometry.clone(),
            sigma_rms_mps2: (sigmas_mps2.iter().map(|s| s * s).sum::<f64>() / sigmas_mps2.len().max(1) as f64).sqrt(),
            sigmas: sigmas_mps2.to_vec(),
            rigid_fit: fit.build().ok(),
            bands: vec![stats; n],
            crb_regular,
        }
    }

    /// Add one sample: the estimate and the reference rate, rad/s, the
    /// readings the estimate came from (m/s², geometry order) and the
    /// chips' sample ages where the clock model is on.
    pub fn add(&mut self, estimate: &Vector3<f64>, reference: &Vector3<f64>, readings: &[f64], ages: Option<&[f64]>) {
        let w = reference.norm();
        let dps = w.to_degrees();
        let Some(band) = RATE_BANDS_DPS.iter().position(|(lo, hi)| dps >= *lo && dps < *hi) else {
            return;
        };
        let b = &mut self.bands[band];
        b.errors.add((estimate - reference).norm() / w);
        if !self.crb_regular || !(b.errors.total - 1).is_multiple_of(CRB_STRIDE) {
            return;
        }
        let rel_sqrt_trace =
            |crb: &abins_angular_rate::crb::Matrix9| (crb[(0, 0)] + crb[(1, 1)] + crb[(2, 2)]).max(0.0).sqrt() / w;
        if let Ok(crb) = abins_angular_rate::crb::crb_single_axis(&self.geometry, &self.sigmas, reference, &[]) {
            let rel = rel_sqrt_trace(&crb);
            b.crbs.add(rel);
            // The CRB scales with σ: at the readings' own scatter it is
            // `scale` times the one at the configured σ.
            if let Some(Ok(Some(scale))) = self.rigid_fit.as_ref().map(|f| f.residual_scale(readings)) {
                b.residual_sigmas.add(scale * self.sigma_rms_mps2);
                b.crbs_at_residual.add(scale * rel);
            }
        }
        if let Some(ages) = ages
            && let Ok(crb) =
                abins_angular_rate::crb::crb_single_axis_aged(&self.geometry, &self.sigmas, reference, ages, None)
        {
            let rel = rel_sqrt_trace(&crb);
            b.crbs_clock.add(rel);
            if let Some(Ok(Some(scale))) = self.rigid_fit.as_ref().map(|f| f.residual_scale_aged(readings, ages)) {
                b.residual_sigmas_clock.add(scale * self.sigma_rms_mps2);
                b.crbs_clock_at_residual.add(scale * rel);
            }
        }
    }

    /// The table.
    pub fn summary(&self) -> Vec<BandSummary> {
        RATE_BANDS_DPS
            .iter()
            .enumerate()
            .map(|(k, band)| {
                let b = &self.bands[k];
                BandSummary {
                    band_dps: *band,
                    samples: b.errors.total,
                    median_rel_error: b.errors.quantile(0.5),
                    p90_rel_error: b.errors.quantile(0.9),
                    median_rel_sqrt_crb: b.crbs.quantile(0.5),
                    median_rel_sqrt_crb_clock: b.crbs_clock.quantile(0.5),
                    median_residual_sigma_mps2: b.residual_sigmas.quantile(0.5),
                    median_residual_sigma_clock_mps2: b.residual_sigmas_clock.quantile(0.5),
                    median_rel_sqrt_crb_at_residual: b.crbs_at_residual.quantile(0.5),
                    median_rel_sqrt_crb_clock_at_residual: b.crbs_clock_at_residual.quantile(0.5),
                }
            })
            .collect()
    }
}
