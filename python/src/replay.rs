//! `abins replay` and reading logs, to numpy.

use crate::arrays::matrix;
use crate::{InputError, py_err};
use abins_navigation::{EarthModel, STANDARD_GRAVITY_MPS2};
use abins_pipeline::{
    FrameConvention, InitialValues, OutputOptions, PipelineError, ReplayFiles, Solved, TIMESERIES_COLUMNS,
    replay_log_into, replay_start, timeseries_values,
};
use abins_sensor_model::{ArraySample, SampleSource};
use nalgebra::Vector3;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

/// The initial state as the Python layer passes it: lat, lon, alt, roll,
/// pitch, heading, vn, ve, vd (degrees, m, m/s), each optional as the
/// CLI's flags are.
type InitialArgs = [Option<f64>; 9];

fn values_of(given: &InitialArgs) -> InitialValues {
    let [lat_deg, lon_deg, alt_m, roll_deg, pitch_deg, heading_deg, vn_mps, ve_mps, vd_mps] = *given;
    InitialValues { lat_deg, lon_deg, alt_m, roll_deg, pitch_deg, heading_deg, vn_mps, ve_mps, vd_mps }
}

/// The core of `abins.replay`: returns (rows (N, 24) in `TIMESERIES_COLUMNS`
/// order, summary JSON, notes); `out` and `report` are written as the CLI
/// writes them.
#[pyfunction]
#[pyo3(signature = (path, geometry, calibration, out, report, initial, level_s, frame_convention, output_rate_hz, display_rate_hz, options_json))]
#[allow(clippy::too_many_arguments)]
pub fn replay_arrays<'py>(
    py: Python<'py>,
    path: PathBuf,
    geometry: Option<PathBuf>,
    calibration: Option<PathBuf>,
    out: Option<PathBuf>,
    report: Option<PathBuf>,
    initial: InitialArgs,
    level_s: Option<f64>,
    frame_convention: &str,
    output_rate_hz: Option<f64>,
    display_rate_hz: f64,
    options_json: &str,
) -> PyResult<(Bound<'py, numpy::PyArray2<f64>>, String, Vec<String>)> {
    let mut config = crate::solve::config(options_json)?;
    let frame_convention = match frame_convention {
        "enu" => FrameConvention::Enu,
        "ned" => FrameConvention::Ned,
        other => {
            return Err(crate::ConfigError::new_err(format!("frame_convention {other:?}: one of \"enu\", \"ned\"")));
        }
    };
    let files = ReplayFiles {
        input: path.clone(),
        geometry,
        calibration,
        out,
        report,
        // As the CLI's --output-rate and --display-rate (0: every sample).
        output: OutputOptions {
            frame_convention,
            output_rate_hz,
            display_rate_hz: (display_rate_hz != 0.0).then_some(display_rate_hz),
        },
    };
    let input = path.display().to_string();
    let run = py.detach(|| -> Result<(Vec<f64>, String, Vec<String>), PipelineError> {
        let log = files.open_log()?;
        let start = replay_start(&values_of(&initial), level_s, &files, log.truth.is_some())?;
        let mut notes = start.notes(level_s);
        // The CLI's --gravity-mps2: here the flat Earth's own, if given.
        let lab_gravity_mps2 = match config.earth {
            EarthModel::FlatLocal { gravity_mps2 } => gravity_mps2,
            _ => STANDARD_GRAVITY_MPS2,
        };
        config.earth = start.earth(config.earth, lab_gravity_mps2);
        let mut rows = Vec::new();
        let mut collect = |s: &Solved<'_>| {
            rows.extend_from_slice(&timeseries_values(s));
            Ok(())
        };
        let summary = replay_log_into(&config, &files, log, start.initial, &[], |_| {}, &mut collect)?;
        let json = serde_json::to_string(&summary).map_err(|e| PipelineError::Data(format!("summary: {e}")))?;
        notes.extend(summary.warnings.iter().map(|w| format!("warning: {w}")));
        Ok((rows, json, notes))
    });
    let (rows, json, notes) = run.map_err(|e| {
        // As the CLI: errors name their file; say which replay where they do not.
        let err = py_err(e);
        let text = err.value(py).to_string();
        if text.contains(&input) {
            err
        } else {
            let ty = err.get_type(py);
            PyErr::from_type(ty, format!("replaying {input}: {text}"))
        }
    })?;
    Ok((matrix(py, rows, TIMESERIES_COLUMNS.len()), json, notes))
}

/// Every sample of an array log (MCAP or CSV), as `abins replay` reads it
/// before calibration: a dict of `stamp_ns` (N,) int64, `time_s` (N,),
/// `readings_mps2` (N, n, geometry order) and `gyro_b_rad_s` (N, 3, array
/// axes; NaN where the log has none).
#[pyfunction]
#[pyo3(signature = (path, geometry=None))]
pub fn read_log<'py>(py: Python<'py>, path: PathBuf, geometry: Option<PathBuf>) -> PyResult<Bound<'py, PyDict>> {
    let log = abins_pipeline::Log::open(&path, geometry.as_deref()).map_err(py_err)?;
    let n_el = log.geometry.geometry().len();
    let mut reader = log.reader;
    let read = py.detach(|| {
        let (mut stamps, mut times, mut readings, mut gyro) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut s = ArraySample::default();
        while reader.next_into(&mut s)? {
            stamps.push(s.stamp_ns);
            times.push(s.time_s);
            readings.extend_from_slice(&s.readings_mps2);
            gyro.extend(s.gyro_b_rad_s.unwrap_or(Vector3::repeat(f64::NAN)).iter());
        }
        Ok::<_, <abins_pipeline::LogReader as SampleSource>::Error>((stamps, times, readings, gyro))
    });
    let (stamps, times, readings, gyro) =
        read.map_err(|e| InputError::new_err(format!("{}: {}", path.display(), crate::message(&e))))?;
    let d = PyDict::new(py);
    d.set_item("stamp_ns", PyArray1::from_vec(py, stamps))?;
    d.set_item("time_s", PyArray1::from_vec(py, times))?;
    d.set_item("readings_mps2", matrix(py, readings, n_el))?;
    d.set_item("gyro_b_rad_s", matrix(py, gyro, 3))?;
    Ok(d)
}

/// `abins simulate` (built-in scenarios and error presets): writes an MCAP
/// log of `scenario` on the array of the geometry file `geometry`, with
/// its truth (unless `truth=False`); returns the number of samples.
#[pyfunction]
#[pyo3(signature = (path, scenario, geometry, *, rate_hz=1000.0, errors="mems", gyro_errors="ideal", seed=1, truth=true))]
#[allow(clippy::too_many_arguments)]
pub fn simulate(
    py: Python<'_>,
    path: PathBuf,
    scenario: &str,
    geometry: PathBuf,
    rate_hz: f64,
    errors: &str,
    gyro_errors: &str,
    seed: u64,
    truth: bool,
) -> PyResult<u64> {
    use abins_simulation::{ErrorSpec, GyroErrorSpec};
    let scenario = abins_trajectory::Scenario::named(scenario).ok_or_else(|| {
        crate::ConfigError::new_err(format!(
            "unknown scenario {scenario:?}: one of {}",
            abins_trajectory::Scenario::names().join(", ")
        ))
    })?;
    let preset = |name: &str| -> PyResult<(ErrorSpec, GyroErrorSpec)> {
        match name {
            "ideal" => Ok((ErrorSpec::ideal(), GyroErrorSpec::ideal())),
            "mems" => Ok((ErrorSpec::realistic(), GyroErrorSpec::realistic())),
            "navigation" => Ok((ErrorSpec::navigation_grade(), GyroErrorSpec::navigation_grade())),
            other => Err(crate::ConfigError::new_err(format!(
                "error preset {other:?}: one of \"ideal\", \"mems\", \"navigation\""
            ))),
        }
    };
    let (accel, _) = preset(errors)?;
    let (_, gyro) = preset(gyro_errors)?;
    abins_replay::refuse_clobbering(&[geometry.as_path()], &[path.as_path()], &[]).map_err(crate::input_err)?;
    let geometry = abins_replay::GeometryFile::load(&geometry).map_err(crate::input_err)?;
    let spec = abins_pipeline::SimulationSpec {
        scenario: &scenario,
        geometry: &geometry,
        accel: &accel,
        gyro: &gyro,
        rate_hz,
        seed,
        truth,
        timing: None,
    };
    py.detach(|| abins_pipeline::simulate_to(&spec, &path)).map_err(|e| {
        let err = py_err(e);
        let text = err.value(py).to_string();
        PyErr::from_type(err.get_type(py), format!("simulating into {}: {text}", path.display()))
    })
}
