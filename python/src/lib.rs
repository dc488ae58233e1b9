//! Python bindings of abins (`import abins`): thin wrappers over the Rust
//! crates, never a second implementation. Every function here converts
//! numpy arrays and Python values to the crates' types, calls the same
//! function the CLI calls, and converts back; the Python layer
//! (`python/abins/__init__.py`) adds pandas DataFrames.
//!
//! Units and frames are the crates' (SI, array/body axes, NED); degrees
//! only where the CLI takes or prints them (initial state, navigation
//! output), and the names say so.

use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;

mod arrays;
mod geometry;
mod replay;
mod solve;
mod strapdown;

create_exception!(
    _abins,
    AbinsError,
    PyException,
    "Base of every abins error; the message is the CLI's (`abins: error: ...`)."
);
create_exception!(
    _abins,
    ConfigError,
    AbinsError,
    "A setting or argument out of range, unknown or inconsistent (the CLI's flag errors)."
);
create_exception!(
    _abins,
    InputError,
    AbinsError,
    "A file that cannot be read, or whose content is not what it claims (names the file, topic, message or line)."
);
create_exception!(
    _abins,
    DataError,
    AbinsError,
    "The data cannot be processed: a solver or a chain failed on it (names the time or sample)."
);

/// The message the CLI prints for `e` (after `abins: error: `).
pub(crate) fn message(e: &(dyn std::error::Error + 'static)) -> String {
    abins_replay::error_chain(e)
}

/// A pipeline error as the Python exception of its kind.
pub(crate) fn py_err(e: abins_pipeline::PipelineError) -> PyErr {
    use abins_pipeline::PipelineError as E;
    let text = message(&e);
    match e {
        E::Config(_) => ConfigError::new_err(text),
        // A file, or the samples read from one (a bad row, a truncated log).
        E::Io(_) | E::Source(_) => InputError::new_err(text),
        _ => DataError::new_err(text),
    }
}

/// A file-level error of the replay crate.
pub(crate) fn input_err(e: abins_replay::ReplayError) -> PyErr {
    InputError::new_err(message(&e))
}

/// The compiled core of the `abins` package (see `abins/__init__.py`).
#[pymodule]
fn _abins(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("AbinsError", py.get_type::<AbinsError>())?;
    m.add("ConfigError", py.get_type::<ConfigError>())?;
    m.add("InputError", py.get_type::<InputError>())?;
    m.add("DataError", py.get_type::<DataError>())?;
    m.add_class::<geometry::Geometry>()?;
    m.add_class::<geometry::Calibration>()?;
    m.add_function(wrap_pyfunction!(solve::solve, m)?)?;
    m.add_function(wrap_pyfunction!(solve::crb, m)?)?;
    m.add_function(wrap_pyfunction!(solve::bounds, m)?)?;
    m.add_function(wrap_pyfunction!(solve::rate_error_bound, m)?)?;
    m.add_function(wrap_pyfunction!(solve::required_accuracy, m)?)?;
    m.add_function(wrap_pyfunction!(strapdown::strapdown_arrays, m)?)?;
    m.add_function(wrap_pyfunction!(replay::replay_arrays, m)?)?;
    m.add_function(wrap_pyfunction!(replay::read_log, m)?)?;
    m.add_function(wrap_pyfunction!(replay::simulate, m)?)?;
    m.add("TIMESERIES_COLUMNS", abins_pipeline::TIMESERIES_COLUMNS.to_vec())?;
    m.add("DEFAULT_DISPLAY_RATE_HZ", abins_pipeline::DEFAULT_DISPLAY_RATE_HZ)?;
    m.add("NAV_COLUMNS", abins_replay::NAV_HEADER.split(',').collect::<Vec<_>>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
