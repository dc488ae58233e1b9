//! numpy in and out: shapes checked with a message naming the argument.

use numpy::ndarray::{Array2, Array3};
use numpy::prelude::*;
use numpy::{IntoPyArray, PyArray2, PyArray3, PyReadonlyArray2};
use pyo3::prelude::*;

/// The rows of an `(N, cols)` float array (`cols = None`: any), C order
/// copied when the input is not contiguous.
pub fn rows<'a>(
    name: &str,
    a: &'a PyReadonlyArray2<'_, f64>,
    cols: Option<usize>,
) -> PyResult<(std::borrow::Cow<'a, [f64]>, usize, usize)> {
    let shape = a.shape();
    let (n, c) = (shape[0], shape[1]);
    if let Some(want) = cols
        && c != want
    {
        return Err(crate::ConfigError::new_err(format!("{name}: expected shape (N, {want}), got ({n}, {c})")));
    }
    let data = match a.as_slice() {
        Ok(s) => std::borrow::Cow::Borrowed(s),
        Err(_) => std::borrow::Cow::Owned(a.as_array().iter().copied().collect()),
    };
    Ok((data, n, c))
}

/// An `(N, cols)` array from row-major values.
pub fn matrix<'py>(py: Python<'py>, values: Vec<f64>, cols: usize) -> Bound<'py, PyArray2<f64>> {
    let n = values.len().checked_div(cols).unwrap_or(0);
    Array2::from_shape_vec((n, cols), values).expect("whole rows").into_pyarray(py)
}

/// An `(N, a, b)` array from row-major values.
pub fn cube<'py>(py: Python<'py>, values: Vec<f64>, a: usize, b: usize) -> Bound<'py, PyArray3<f64>> {
    let n = values.len() / (a * b);
    Array3::from_shape_vec((n, a, b), values).expect("whole blocks").into_pyarray(py)
}
