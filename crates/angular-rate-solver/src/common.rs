//! Input checks shared by the solvers.

use crate::SolverError;

/// Largest reading magnitude a solver accepts, m/s² (10⁸ g): far beyond
/// any accelerometer's range, so a larger value is corrupt data, and small
/// enough that no product the solvers form can overflow.
pub const MAX_READING_MPS2: f64 = 1e9;

/// Range of time steps a solver accepts, s: 1 ns (the resolution of ROS
/// stamps) to about 30 years. Outside it, 1/Δt or ε Δt overflow.
pub const DT_RANGE_S: (f64, f64) = (1e-9, 1e9);

/// Validate one sample's inputs (count, finite readings within
/// [`MAX_READING_MPS2`], Δt within [`DT_RANGE_S`]).
#[inline(always)]
pub(crate) fn check_sample(readings: &[f64], expected: usize, dt_s: f64) -> Result<(), SolverError> {
    if readings.len() != expected {
        return Err(SolverError::ReadingCount { expected, got: readings.len() });
    }
    // `!(dt > 0)` also rejects NaN.
    if !(dt_s > 0.0 && dt_s.is_finite()) {
        return Err(SolverError::NonPositiveDt { dt_s });
    }
    if !(DT_RANGE_S.0..=DT_RANGE_S.1).contains(&dt_s) {
        return Err(SolverError::TimeStepOutOfRange { dt_s, range_s: DT_RANGE_S });
    }
    // One pass, no early exit on the good path: `|a| <= MAX` is false for
    // NaN, infinity and out-of-range values alike; the index is looked for
    // only on the error path.
    let mut ok = true;
    for &a in readings {
        ok &= a.abs() <= MAX_READING_MPS2;
    }
    if !ok && let Some((index, &value)) = readings.iter().enumerate().find(|(_, a)| !(a.abs() <= MAX_READING_MPS2)) {
        return Err(if value.is_finite() {
            SolverError::ReadingOutOfRange { index, value, limit: MAX_READING_MPS2 }
        } else {
            SolverError::NonFiniteReading { index, value }
        });
    }
    Ok(())
}

/// A strictly positive finite parameter.
pub(crate) fn positive(name: &'static str, value: f64) -> Result<f64, SolverError> {
    if value > 0.0 && value.is_finite() {
        Ok(value)
    } else {
        Err(SolverError::InvalidParameter { name, value, expected: "finite and > 0" })
    }
}

/// A non-negative finite parameter.
pub(crate) fn non_negative(name: &'static str, value: f64) -> Result<f64, SolverError> {
    if value >= 0.0 && value.is_finite() {
        Ok(value)
    } else {
        Err(SolverError::InvalidParameter { name, value, expected: "finite and >= 0" })
    }
}

/// A finite vector parameter.
pub(crate) fn finite_vec(name: &'static str, v: &nalgebra::Vector3<f64>) -> Result<(), SolverError> {
    match v.iter().find(|x| !x.is_finite()) {
        Some(&value) => Err(SolverError::InvalidParameter { name, value, expected: "finite" }),
        None => Ok(()),
    }
}

/// Per-element σ list from either one common σ or a list; all > 0.
pub(crate) fn sigmas(n: usize, common: f64, per_element: Option<&[f64]>) -> Result<Vec<f64>, SolverError> {
    match per_element {
        None => Ok(vec![positive("reading_sigma", common)?; n]),
        Some(s) => {
            if s.len() != n {
                return Err(SolverError::ElementCount { expected: n, got: s.len() });
            }
            s.iter().map(|&x| positive("reading_sigmas[i]", x)).collect()
        }
    }
}

/// `a > b`, false when either is NaN (so `!positive_gap(..)` rejects NaN).
#[inline(always)]
pub(crate) fn positive_gap(a: f64, b: f64) -> bool {
    a > b
}
