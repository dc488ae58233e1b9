//! Input checks shared by the solvers.

use crate::SolverError;

/// Validate one sample's inputs (count, finiteness, dt).
#[inline(always)]
pub(crate) fn check_sample(readings: &[f64], expected: usize, dt_s: f64) -> Result<(), SolverError> {
    if readings.len() != expected {
        return Err(SolverError::ReadingCount { expected, got: readings.len() });
    }
    // `!(dt > 0)` also rejects NaN.
    if !(dt_s > 0.0 && dt_s.is_finite()) {
        return Err(SolverError::NonPositiveDt { dt_s });
    }
    // One pass, no early exit on the good path: `a · 0` is NaN exactly for
    // a non-finite `a`, so the sum is NaN iff some reading is not finite;
    // the index is looked for only on the error path.
    let mut acc = 0.0f64;
    for &a in readings {
        acc += a * 0.0;
    }
    if acc.is_nan()
        && let Some((index, &value)) = readings.iter().enumerate().find(|(_, a)| !a.is_finite())
    {
        return Err(SolverError::NonFiniteReading { index, value });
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
