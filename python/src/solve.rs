//! The angular-rate solvers vectorised over samples, the Cramér–Rao bound
//! and the paper's error model.

use crate::arrays::{cube, matrix, rows};
use crate::geometry::{Calibration, Geometry};
use crate::{ConfigError, DataError, py_err};
use abins_angular_rate::RateSolution;
use abins_pipeline::replay::EstimatorUsed;
use abins_pipeline::{FIRST_SAMPLE_DT_S, ReplayConfig, SolverChoice, build_rate_stage, run_stage};
use nalgebra::Vector3;
use numpy::{PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Parse the Python layer's JSON of keyword options as a replay
/// configuration (its field names; unknown ones refused).
pub(crate) fn config(options_json: &str) -> PyResult<ReplayConfig> {
    serde_json::from_str(options_json).map_err(|e| ConfigError::new_err(format!("options: {e}")))
}

/// Per-sample output of `solve`, row-major: slices of the numpy arrays
/// returned (numpy allocates them, on huge pages where the system allows,
/// so a million samples' outputs do not cost a page fault per 4 KiB).
struct Solved<'a> {
    omega: &'a mut [f64],
    epsilon: &'a mut [f64],
    f: &'a mut [f64],
    cov: Option<&'a mut [f64]>,
    sign_ambiguous: &'a mut [bool],
    below_effective_use: &'a mut [bool],
    negative_square_clamped: &'a mut [bool],
}

impl Solved<'_> {
    /// Sample `k`'s solution.
    fn put(&mut self, k: usize, s: &RateSolution) {
        self.omega[3 * k..3 * k + 3].copy_from_slice(s.omega_ib_b.as_slice());
        self.epsilon[3 * k..3 * k + 3].copy_from_slice(s.epsilon_b.unwrap_or(Vector3::repeat(f64::NAN)).as_slice());
        self.f[3 * k..3 * k + 3].copy_from_slice(s.f_o_b.as_slice());
        if let Some(cov) = self.cov.as_deref_mut() {
            // Row-major: nalgebra stores columns.
            cov[9 * k..9 * k + 9].copy_from_slice(s.quality.omega_cov.transpose().as_slice());
        }
        self.sign_ambiguous[k] = s.quality.flags.sign_ambiguous;
        self.below_effective_use[k] = s.quality.flags.below_effective_use;
        self.negative_square_clamped[k] = s.quality.flags.negative_square_clamped;
    }
}

/// The core of `abins.solve` (see its docstring in `abins/__init__.py`).
#[pyfunction]
#[pyo3(signature = (geometry, readings, stamp_ns, first_dt_s, initial_rate, calibration, covariance, options_json))]
#[allow(clippy::too_many_arguments)]
pub fn solve<'py>(
    py: Python<'py>,
    geometry: &Geometry,
    readings: PyReadonlyArray2<'py, f64>,
    stamp_ns: PyReadonlyArray1<'py, i64>,
    first_dt_s: Option<f64>,
    initial_rate: Option<[f64; 3]>,
    calibration: Option<&Calibration>,
    covariance: bool,
    options_json: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let n_el = geometry.inner.len();
    let (data, n, _) = rows("readings", &readings, Some(n_el))?;
    let stamps = stamp_ns.as_slice().map_err(|_| ConfigError::new_err("stamp_ns: not contiguous"))?;
    if stamps.len() != n {
        return Err(ConfigError::new_err(format!("stamp_ns: {} stamps for {n} rows of readings", stamps.len())));
    }
    if let Some(k) = (1..n).find(|&k| stamps[k] <= stamps[k - 1]) {
        return Err(ConfigError::new_err(format!(
            "stamp_ns: not increasing at row {k} ({} after {})",
            stamps[k],
            stamps[k - 1]
        )));
    }
    let config = config(options_json)?;
    if config.solver == Some(SolverChoice::Fused) {
        return Err(ConfigError::new_err(
            "solver \"fused\" needs the gyros: use abins.replay(..., solver=\"fused\") on the log",
        ));
    }
    let used = EstimatorUsed::resolve(&config, &geometry.inner, calibration.map(|c| &c.inner)).map_err(py_err)?;
    // As the replay: the calibration's element positions are the solver's
    // geometry; with no_gyro nothing anchors the sign (the closed form
    // keeps its own cue).
    let refined = match calibration {
        Some(c) => Some(c.inner.refined_geometry(&geometry.inner).map_err(|e| {
            ConfigError::new_err(format!("the calibration's element positions: {}", crate::message(&e)))
        })?),
        None => None,
    };
    let g = refined.as_ref().unwrap_or(&geometry.inner);
    let prior = initial_rate.map(Vector3::from).filter(|_| !config.no_gyro);
    let sign_test = config.no_gyro && used.solver != SolverChoice::ClosedForm;
    let first_dt = first_dt_s.unwrap_or(FIRST_SAMPLE_DT_S);
    let data: &[f64] = &data;
    let omega = numpy::PyArray2::<f64>::zeros(py, [n, 3], false);
    let epsilon = numpy::PyArray2::<f64>::zeros(py, [n, 3], false);
    let f = numpy::PyArray2::<f64>::zeros(py, [n, 3], false);
    let cov = covariance.then(|| numpy::PyArray3::<f64>::zeros(py, [n, 3, 3], false));
    let flags = [(); 3].map(|()| numpy::PyArray1::<bool>::zeros(py, n, false));
    {
        let mut omega_rw = omega.readwrite();
        let mut epsilon_rw = epsilon.readwrite();
        let mut f_rw = f.readwrite();
        let mut cov_rw = cov.as_ref().map(|c| c.readwrite());
        let [mut a, mut b, mut c] = flags.each_ref().map(|x| x.readwrite());
        let fresh = |e: numpy::AsSliceError| DataError::new_err(format!("output array: {e}"));
        let mut out = Solved {
            omega: omega_rw.as_slice_mut().map_err(fresh)?,
            epsilon: epsilon_rw.as_slice_mut().map_err(fresh)?,
            f: f_rw.as_slice_mut().map_err(fresh)?,
            cov: match cov_rw.as_mut() {
                Some(c) => Some(c.as_slice_mut().map_err(fresh)?),
                None => None,
            },
            sign_ambiguous: a.as_slice_mut().map_err(fresh)?,
            below_effective_use: b.as_slice_mut().map_err(fresh)?,
            negative_square_clamped: c.as_slice_mut().map_err(fresh)?,
        };
        py.detach(|| -> Result<(), abins_pipeline::PipelineError> {
            let mut stage = build_rate_stage(
                used.solver,
                g,
                &used.reading_sigmas_mps2,
                prior,
                used.tuning(),
                used.smoother_lag_samples,
                None,
                sign_test,
            )?;
            let samples = (0..n).map(|k| (stamps[k] as f64 * 1e-9, stamps[k], &data[k * n_el..(k + 1) * n_el], None));
            run_stage(stage.as_mut(), samples, first_dt, |k, s| out.put(k, &s))
        })
        .map_err(py_err)?;
    }
    let d = PyDict::new(py);
    d.set_item("omega_ib_b_rad_s", omega)?;
    d.set_item("epsilon_b_rad_s2", epsilon)?;
    d.set_item("f_o_b_mps2", f)?;
    if let Some(cov) = cov {
        d.set_item("omega_cov_rad2_s2", cov)?;
    }
    let [a, b, c] = flags;
    d.set_item("sign_ambiguous", a)?;
    d.set_item("below_effective_use", b)?;
    d.set_item("negative_square_clamped", c)?;
    d.set_item("solver", used.solver.name())?;
    Ok(d)
}

/// Cramér–Rao bound of `(ω, ε, w_O)` (9 × 9, SI) at each rate of `omega_ib_b`
/// (N, 3), rad/s, for single-axis readings of σ `sigmas_mps2` (one per
/// element) and optional gyro axes of σ `gyro_sigmas_rad_s` (SPEC §7).
#[pyfunction]
#[pyo3(signature = (geometry, omega_ib_b, sigmas_mps2, gyro_sigmas_rad_s=None))]
pub fn crb<'py>(
    py: Python<'py>,
    geometry: &Geometry,
    omega_ib_b: PyReadonlyArray2<'py, f64>,
    sigmas_mps2: Vec<f64>,
    gyro_sigmas_rad_s: Option<Vec<f64>>,
) -> PyResult<Bound<'py, numpy::PyArray3<f64>>> {
    let (w, n, _) = rows("omega_ib_b", &omega_ib_b, Some(3))?;
    let gyro = gyro_sigmas_rad_s.unwrap_or_default();
    let mut out = Vec::with_capacity(81 * n);
    for k in 0..n {
        let omega = Vector3::from_column_slice(&w[3 * k..]);
        let c = abins_angular_rate::crb::crb_single_axis(&geometry.inner, &sigmas_mps2, &omega, &gyro)
            .map_err(|e| DataError::new_err(format!("CRB at row {k}: {}", crate::message(&e))))?;
        out.extend((0..81).map(|i| c[(i / 9, i % 9)]));
    }
    Ok(cube(py, out, 9, 9))
}

/// The paper's error analysis (SPEC §4–5) for six radial accelerometers at
/// radius `rho_m`: what `abins bounds --format csv` prints, section by
/// section, as arrays in the CLI's column order.
#[pyfunction]
#[pyo3(signature = (rho_m, delta_a_mps2=None, omega_star_dps=None, specific_force_mps2=None, angular_accel_rad_s2=0.0))]
pub fn bounds<'py>(
    py: Python<'py>,
    rho_m: f64,
    delta_a_mps2: Option<Vec<f64>>,
    omega_star_dps: Option<Vec<f64>>,
    specific_force_mps2: Option<f64>,
    angular_accel_rad_s2: f64,
) -> PyResult<Bound<'py, PyDict>> {
    use abins_pipeline::bounds::{BoundsInput, DEFAULT_SPECIFIC_FORCE_MPS2, PAPER_OMEGA_STAR_DPS};
    let input = BoundsInput {
        rho_m,
        delta_a_mps2: delta_a_mps2
            .unwrap_or_else(|| abins_angular_rate::error_model::PAPER_TABLE1.iter().map(|r| r.0).collect()),
        omega_star_dps: omega_star_dps.unwrap_or_else(|| PAPER_OMEGA_STAR_DPS.to_vec()),
        specific_force_mps2: specific_force_mps2.unwrap_or(DEFAULT_SPECIFIC_FORCE_MPS2),
        angular_accel_rad_s2,
    };
    let t = input.tables().map_err(py_err)?;
    let d = PyDict::new(py);
    fn flat<const N: usize>(rows: &[[f64; N]]) -> Vec<f64> {
        rows.iter().flatten().copied().collect()
    }
    d.set_item("table1", matrix(py, flat(&t.table1), 2))?;
    d.set_item("curve", matrix(py, flat(&t.curve), 3))?;
    d.set_item("requirement", matrix(py, flat(&t.requirement), 3))?;
    d.set_item("installation", matrix(py, flat(&t.installation), 6))?;
    Ok(d)
}

/// Bound on the rate error of the six radial accelerometers (SPEC §4):
/// `kind` "paper" (eq. 5), "tight" or "exact", rad/s, for reading errors
/// bounded by `delta_mps2` at radius `rho_m` and rate component
/// `omega_x_rad_s`.
#[pyfunction]
#[pyo3(signature = (delta_mps2, rho_m, omega_x_rad_s, kind="paper"))]
pub fn rate_error_bound(delta_mps2: f64, rho_m: f64, omega_x_rad_s: f64, kind: &str) -> PyResult<f64> {
    use abins_angular_rate::error_model as em;
    let f = match kind {
        "paper" => em::paper_rate_error_bound,
        "tight" => em::tight_rate_error_bound,
        "exact" => em::exact_rate_error_bound,
        other => {
            return Err(ConfigError::new_err(format!("kind {other:?}: one of \"paper\", \"tight\", \"exact\"")));
        }
    };
    f(delta_mps2, rho_m, omega_x_rad_s).map_err(|e| ConfigError::new_err(crate::message(&e)))
}

/// Accelerometer error bound ΔA_max,max (m/s²) that keeps the rate error
/// within `allowed_error_rad_s` for every rate above `min_rate_rad_s`
/// (SPEC §5, eq. 7), radius `rho_m`.
#[pyfunction]
pub fn required_accuracy(rho_m: f64, min_rate_rad_s: f64, allowed_error_rad_s: f64) -> PyResult<f64> {
    abins_angular_rate::error_model::required_accuracy(rho_m, min_rate_rad_s, allowed_error_rad_s)
        .map_err(|e| ConfigError::new_err(crate::message(&e)))
}
