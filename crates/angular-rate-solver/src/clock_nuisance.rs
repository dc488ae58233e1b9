//! The chips' sample-clock term as a per-sample nuisance (SPEC §9).
//!
//! A chip whose latest sample is `τ_c` old reads the rigid body `τ_c`
//! earlier; to first order its element `e` reads
//! `A_e = h_eᵀ x − τ_c e_eᵀ v`, with `x` the twelve unknowns of SPEC §2's
//! linear form and `v` the specific force's rate of change over the chip's
//! internal period, common to the chips and aliased by the readout: an
//! unknown per sample. With the column `U_e = τ_c e_eᵀ` (n × 3), the
//! readings' covariance becomes `R = R₀ + σ_v² U Uᵀ`, or with `v` a free
//! unknown (`σ_v → ∞`) `U` is projected out. Either way the normal
//! equations of `x` change by a rank-three term:
//!
//! ```text
//! K = Hᵀ R⁻¹ H = K₀ − C S⁻¹ Cᵀ,     z = Hᵀ R⁻¹ A = z₀ − C S⁻¹ b
//! C = Hᵀ R₀⁻¹ U = Σ_c τ_c G_c,      S = Uᵀ R₀⁻¹ U + I/σ_v² = Σ_c τ_c² M_c + I/σ_v²
//! b = Uᵀ R₀⁻¹ A = Σ_c τ_c Σ_{e∈c} e_e A_e / σ_e²
//! ```
//!
//! (Woodbury), with `G_c = Σ_{e∈c} h_e e_eᵀ/σ_e²` (12 × 3) and
//! `M_c = Σ_{e∈c} e_e e_eᵀ/σ_e²` (3 × 3) fixed by the geometry: a sample
//! costs `8 · 36` multiply-adds for `C` on the MIMU4444, not an n × n
//! inverse. A common part of the ages lies in the span of `w_O`'s columns
//! and moves only `w_O`; so does any error of the ages common to every
//! chip.

use crate::SolverError;
use abins_sensor_model::ArrayGeometry;
use nalgebra::{Matrix3, SMatrix, Vector3};

pub(crate) type Matrix12x3 = SMatrix<f64, 12, 3>;
type Vector12 = nalgebra::SVector<f64, 12>;

/// Largest sample age a solver accepts, s: far beyond any chip's internal
/// period (1 ms for a 1 kHz MEMS), small enough for no product to overflow.
pub const MAX_AGE_S: f64 = 1.0;

/// How the clock term enters a solver (builders' `clock_nuisance`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClockNuisanceSpec {
    /// σ of each component of `v` per sample, m/s³; `None`: `v` is a free
    /// unknown (the readings' three directions `U` are projected out).
    pub sigma_v_mps3: Option<f64>,
}

/// Per-chip terms fixed by the geometry (see the [module docs](self)).
#[derive(Debug, Clone)]
pub(crate) struct ClockNuisance {
    chips: Vec<ChipTerms>,
    inv_var_v: f64,
}

#[derive(Debug, Clone)]
struct ChipTerms {
    elements: std::ops::Range<usize>,
    g: Matrix12x3,
    /// `K₀⁻¹ G_c`, for solvers that hold `K₀⁻¹` ([`ClockNuisance::with_inverse`]).
    g_solved: Option<Matrix12x3>,
    m: Matrix3<f64>,
    /// Columns `e_e / σ_e²` of the chip's three elements.
    weighted_axes: Matrix3<f64>,
    /// Columns `e_e` of the chip's three elements.
    axes: Matrix3<f64>,
}

/// What the clock term adds to one sample's normal equations.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SampleNuisance {
    /// `C = Hᵀ R₀⁻¹ U`.
    pub c: Matrix12x3,
    /// `K₀⁻¹ C`, where the solver gave `K₀⁻¹`.
    pub q: Option<Matrix12x3>,
    /// `S` (invertible: some age is non-zero and every `M_c` is).
    pub s: Matrix3<f64>,
    /// `b = Uᵀ R₀⁻¹ A`.
    pub b: Vector3<f64>,
}

impl ClockNuisance {
    /// For `geometry`'s triads (one chip each), design rows `rows` (SPEC §2,
    /// geometry order) and per-element σ.
    pub(crate) fn new(
        geometry: &ArrayGeometry,
        rows: &[Vector12],
        sigmas: &[f64],
        spec: &ClockNuisanceSpec,
    ) -> Result<Self, SolverError> {
        if geometry.triads().is_empty() {
            return Err(SolverError::GeometryMismatch {
                index: 0,
                reason: "the clock model needs chips: an array of triaxial IMUs",
            });
        }
        let inv_var_v = match spec.sigma_v_mps3 {
            None => 0.0,
            Some(s) => {
                let s = crate::common::positive("sigma_v_mps3", s)?;
                1.0 / (s * s)
            }
        };
        let chips = geometry
            .triads()
            .iter()
            .map(|t| {
                let mut g = Matrix12x3::zeros();
                let mut m = Matrix3::zeros();
                let mut weighted_axes = Matrix3::zeros();
                let mut axes = Matrix3::zeros();
                for (k, e) in t.element_range().enumerate() {
                    let axis = geometry.elements()[e].axis;
                    let w = 1.0 / (sigmas[e] * sigmas[e]);
                    g += rows[e] * axis.transpose() * w;
                    m += axis * axis.transpose() * w;
                    weighted_axes.set_column(k, &(axis * w));
                    axes.set_column(k, &axis);
                }
                ChipTerms { elements: t.element_range(), g, g_solved: None, m, weighted_axes, axes }
            })
            .collect();
        Ok(ClockNuisance { chips, inv_var_v })
    }

    /// Precompute `K₀⁻¹ G_c` (for least squares, which solves with `K₀⁻¹`).
    pub(crate) fn with_inverse(mut self, k0_inv: &SMatrix<f64, 12, 12>) -> Self {
        for c in &mut self.chips {
            c.g_solved = Some(k0_inv * c.g);
        }
        self
    }

    /// The clock term `τ_c e_eᵀ u` of element `element` (0 for an element
    /// outside every chip).
    pub(crate) fn reading_term(&self, element: usize, ages_s: &[f64], u: &Vector3<f64>) -> f64 {
        self.chips
            .iter()
            .zip(ages_s)
            .find(|(c, _)| c.elements.contains(&element))
            .map_or(0.0, |(c, &t)| t * c.axes.column(element - c.elements.start).dot(u))
    }

    /// The sample's terms for ages `ages_s` (one per chip, checked) and
    /// readings `a`; `None` when the ages are all zero (no clock term).
    #[inline]
    pub(crate) fn sample(&self, ages_s: &[f64], a: &[f64]) -> Result<Option<SampleNuisance>, SolverError> {
        if ages_s.len() != self.chips.len() {
            return Err(SolverError::ElementCount { expected: self.chips.len(), got: ages_s.len() });
        }
        let mut ok = true;
        for &t in ages_s {
            ok &= t.abs() <= MAX_AGE_S;
        }
        if !ok {
            let (index, &value) = ages_s.iter().enumerate().find(|(_, t)| !(t.abs() <= MAX_AGE_S)).unwrap_or((0, &0.0));
            return Err(SolverError::AgeOutOfRange { index, value, limit: MAX_AGE_S });
        }
        if ages_s.iter().all(|&t| t == 0.0) {
            return Ok(None);
        }
        let mut c = Matrix12x3::zeros();
        let mut s = Matrix3::identity() * self.inv_var_v;
        let mut b = Vector3::zeros();
        for (ch, &t) in self.chips.iter().zip(ages_s) {
            add_scaled(c.as_mut_slice(), t, ch.g.as_slice());
            add_scaled(s.as_mut_slice(), t * t, ch.m.as_slice());
            let e0 = ch.elements.start;
            b += ch.weighted_axes * (Vector3::new(a[e0], a[e0 + 1], a[e0 + 2]) * t);
        }
        let q = self.chips.first().and_then(|c| c.g_solved).map(|_| {
            let mut q = Matrix12x3::zeros();
            for (ch, &t) in self.chips.iter().zip(ages_s) {
                if let Some(gs) = &ch.g_solved {
                    add_scaled(q.as_mut_slice(), t, gs.as_slice());
                }
            }
            q
        });
        Ok(Some(SampleNuisance { c, q, s, b }))
    }
}

/// `out += t · x`, element-wise.
#[inline(always)]
fn add_scaled(out: &mut [f64], t: f64, x: &[f64]) {
    for (o, x) in out.iter_mut().zip(x) {
        *o += t * x;
    }
}

impl SampleNuisance {
    /// `K₀ − C S⁻¹ Cᵀ` and `z₀ − C S⁻¹ b` (`None` if `S` does not invert).
    #[inline]
    pub(crate) fn reduce(&self, k0: &SMatrix<f64, 12, 12>, z0: &Vector12) -> Option<(SMatrix<f64, 12, 12>, Vector12)> {
        let s_inv = self.s.try_inverse().filter(|m| m.iter().all(|x| x.is_finite()))?;
        let cs = self.c * s_inv;
        Some((k0 - cs * self.c.transpose(), z0 - cs * self.b))
    }
}
