//! `abins.Geometry` and `abins.Calibration`.

use crate::arrays::{cube, matrix, rows};
use crate::{ConfigError, input_err, py_err};
use abins_calibration::Calibration as Cal;
use abins_replay::GeometryFile;
use abins_sensor_model::{ArrayGeometry, ImuTriad, SensingElement};
use nalgebra::{Matrix3, Vector3};
use numpy::prelude::*;
use numpy::{PyArray2, PyArray3, PyReadonlyArray2, PyReadonlyArray3};
use pyo3::prelude::*;
use pyo3::types::PyAny;
use std::path::PathBuf;

/// The array: positions (m) and unit sensing axes of its n single-axis
/// accelerometers in the array (body) frame, in reading order; for an
/// array of IMUs also the triads.
///
/// Build it from a geometry TOML file (`Geometry.from_toml`), from the
/// record an MCAP log embeds (`Geometry.from_mcap`), from arrays of
/// positions and axes (`Geometry(positions_m, axes)`) or of triad
/// positions and rotations (`Geometry.from_triads`).
#[pyclass(module = "abins", frozen)]
pub struct Geometry {
    pub(crate) inner: ArrayGeometry,
    /// The file it came from (a replay reads the log's topics there).
    pub(crate) file: Option<PathBuf>,
}

fn geometry_error(e: abins_sensor_model::SensorError) -> PyErr {
    ConfigError::new_err(format!("geometry: {}", crate::message(&e)))
}

#[pymethods]
impl Geometry {
    /// `Geometry(positions_m, axes)`: n single-axis accelerometers, each
    /// an (n, 3) array (axes need not be unit length; they are normalised).
    #[new]
    fn new(positions_m: PyReadonlyArray2<'_, f64>, axes: PyReadonlyArray2<'_, f64>) -> PyResult<Self> {
        let (p, n, _) = rows("positions_m", &positions_m, Some(3))?;
        let (a, m, _) = rows("axes", &axes, Some(3))?;
        if n != m {
            return Err(ConfigError::new_err(format!("geometry: {n} positions but {m} axes")));
        }
        let elements = (0..n)
            .map(|i| {
                SensingElement::try_new(
                    Vector3::from_column_slice(&p[3 * i..]),
                    Vector3::from_column_slice(&a[3 * i..]),
                )
                .map_err(|e| ConfigError::new_err(format!("geometry: element {i}: {}", crate::message(&e))))
            })
            .collect::<PyResult<Vec<_>>>()?;
        Ok(Geometry { inner: ArrayGeometry::try_new(elements).map_err(geometry_error)?, file: None })
    }

    /// An array of IMUs: triad positions (k, 3), m, and rotations sensor →
    /// array (k, 3, 3), each proper orthonormal; readings are x, y, z per
    /// triad in that order.
    #[staticmethod]
    fn from_triads(positions_m: PyReadonlyArray2<'_, f64>, rotations: PyReadonlyArray3<'_, f64>) -> PyResult<Self> {
        let (p, k, _) = rows("positions_m", &positions_m, Some(3))?;
        let shape = rotations.shape();
        if shape[0] != k || shape[1] != 3 || shape[2] != 3 {
            return Err(ConfigError::new_err(format!(
                "rotations: expected shape ({k}, 3, 3), got ({}, {}, {})",
                shape[0], shape[1], shape[2]
            )));
        }
        let r = rotations.as_array();
        let imus = (0..k)
            .map(|i| ImuTriad {
                position_m: Vector3::from_column_slice(&p[3 * i..]),
                array_from_sensor: Matrix3::from_fn(|row, col| r[[i, row, col]]),
            })
            .collect();
        Ok(Geometry { inner: ArrayGeometry::try_from_triads(imus).map_err(geometry_error)?, file: None })
    }

    /// The geometry file at `path` (TOML, as `abins replay --geometry` reads it).
    #[staticmethod]
    fn from_toml(path: PathBuf) -> PyResult<Self> {
        let f = GeometryFile::load(&path).map_err(input_err)?;
        Ok(Geometry { inner: f.geometry().clone(), file: Some(path) })
    }

    /// The geometry an MCAP log embeds (`abins simulate` and `abins replay`
    /// outputs do).
    #[staticmethod]
    fn from_mcap(path: PathBuf) -> PyResult<Self> {
        let log = abins_pipeline::Log::open(&path, None).map_err(py_err)?;
        Ok(Geometry { inner: log.geometry.geometry().clone(), file: None })
    }

    /// Element positions, (n, 3), m, array frame.
    #[getter]
    fn positions_m<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix(py, self.inner.elements().iter().flat_map(|e| e.position_m.iter().copied()).collect(), 3)
    }

    /// Unit sensing axes, (n, 3), array frame.
    #[getter]
    fn axes<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix(py, self.inner.elements().iter().flat_map(|e| e.axis.iter().copied()).collect(), 3)
    }

    /// Triad positions, (k, 3), m (k = 0 for single-axis arrays).
    #[getter]
    fn triad_positions_m<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix(py, self.inner.triads().iter().flat_map(|t| t.imu.position_m.iter().copied()).collect(), 3)
    }

    /// Triad rotations sensor → array, (k, 3, 3).
    #[getter]
    fn triad_rotations<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray3<f64>> {
        let v = self
            .inner
            .triads()
            .iter()
            .flat_map(|t| {
                let r = t.imu.array_from_sensor;
                (0..9).map(move |k| r[(k / 3, k % 3)])
            })
            .collect();
        cube(py, v, 3, 3)
    }

    /// The file it was read from, if any.
    #[getter]
    fn path(&self) -> Option<PathBuf> {
        self.file.clone()
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    fn __repr__(&self) -> String {
        format!(
            "Geometry({} elements, {} triads{})",
            self.inner.len(),
            self.inner.triads().len(),
            self.file.as_ref().map(|p| format!(", from {}", p.display())).unwrap_or_default()
        )
    }
}

/// A calibration file from `abins calibrate` (TOML), for a geometry with
/// that many triads: per-triad accelerometer and gyro corrections, the
/// chips' clocks, the delay and the estimator settings.
#[pyclass(module = "abins", frozen)]
pub struct Calibration {
    pub(crate) inner: Cal,
    pub(crate) file: PathBuf,
}

#[pymethods]
impl Calibration {
    /// Read `path` for `geometry` (its triad count is checked).
    #[staticmethod]
    fn from_toml(path: PathBuf, geometry: &Geometry) -> PyResult<Self> {
        let inner = abins_calibration::load_calibration(&path, geometry.inner.triads().len()).map_err(input_err)?;
        Ok(Calibration { inner, file: path })
    }

    /// Everything in it, as the file's own fields (SI units).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let text = serde_json::to_string(&self.inner).map_err(|e| ConfigError::new_err(e.to_string()))?;
        py.import("json")?.call_method1("loads", (text,))
    }

    /// How far the accelerometers' samples lag the gyros', s (0 when not
    /// calibrated; the file's `accel_delay_s`).
    #[getter]
    fn accel_delay_s(&self) -> f64 {
        self.inner.accel_delay_s.unwrap_or(0.0)
    }

    /// The file it was read from.
    #[getter]
    fn path(&self) -> PathBuf {
        self.file.clone()
    }

    fn __repr__(&self) -> String {
        format!("Calibration(from {})", self.file.display())
    }
}
