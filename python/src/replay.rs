//! `abins replay` and reading logs, to numpy.

use crate::arrays::matrix;
use crate::{InputError, py_err};
use abins_navigation::{EarthModel, STANDARD_GRAVITY_MPS2};
use abins_pipeline::{
    DEFAULT_DISPLAY_RATE_HZ, FrameConvention, Initial, OutputOptions, PipelineError, ReplayFiles, Solved,
    TIMESERIES_COLUMNS, mean_array_specific_force, replay_log_into, timeseries_values,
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

/// The CLI's initial-state rules (`abins replay`): nothing given and a
/// truth embedded: the truth's; else the values given, lat and lon
/// required unless both are absent (a flat-Earth lab frame at the start).
fn initial_of(
    given: &InitialArgs,
    level_s: Option<f64>,
    files: &ReplayFiles,
    has_truth: bool,
    earth: &mut EarthModel,
    notes: &mut Vec<String>,
) -> Result<Option<abins_navigation::NavState>, PipelineError> {
    if given.iter().all(Option::is_none) && has_truth {
        return Ok(None);
    }
    let [lat, lon, alt, roll, pitch, heading, vn, ve, vd] = *given;
    for (v, name) in given.iter().zip(["lat", "lon", "alt", "roll", "pitch", "heading", "vn", "ve", "vd"]) {
        if let Some(x) = v
            && !x.is_finite()
        {
            return Err(PipelineError::Config(format!("initial {name} is not finite: {x}")));
        }
    }
    let lab = lat.is_none() && lon.is_none();
    let (lat_deg, lon_deg) = if lab {
        (0.0, 0.0)
    } else {
        let need = |v: Option<f64>, name: &str| {
            v.ok_or_else(|| PipelineError::Config(format!("initial {name} is required (lat= and lon= together)")))
        };
        let lat_deg = need(lat, "lat")?;
        if lat_deg.abs() >= 90.0 {
            return Err(PipelineError::Config(format!("initial latitude {lat_deg} deg is outside (-90, 90)")));
        }
        (lat_deg, need(lon, "lon")?)
    };
    let z = |x: Option<f64>| x.unwrap_or(0.0);
    let mut initial = Initial {
        lat_deg,
        lon_deg,
        alt_m: z(alt),
        roll_deg: roll,
        pitch_deg: pitch,
        heading_deg: z(heading),
        v_n: Vector3::new(z(vn), z(ve), z(vd)),
    };
    if let Some(s) = level_s.filter(|_| roll.is_none() || pitch.is_none()) {
        let f = mean_array_specific_force(files, s)?;
        if let Some((r, p)) = initial.level(&files.input.display().to_string(), &f)? {
            notes.push(format!(
                "levelled from the first {s} s: roll {:.4} deg, pitch {:.4} deg",
                r.to_degrees(),
                p.to_degrees()
            ));
        }
    }
    if lab {
        notes.push(
            "no lat/lon: navigating in a flat-Earth lab frame at the start point (positions are metres from it; \
             rate and attitude are unaffected)"
                .into(),
        );
        let g = match earth {
            EarthModel::FlatLocal { gravity_mps2 } => *gravity_mps2,
            _ => STANDARD_GRAVITY_MPS2,
        };
        *earth = EarthModel::FlatLocal { gravity_mps2: g };
    }
    Ok(Some(initial.state(0.0)))
}

/// The core of `abins.replay`: returns (rows (N, 24) in `TIMESERIES_COLUMNS`
/// order, summary JSON, notes); `out` and `report` are written as the CLI
/// writes them.
#[pyfunction]
#[pyo3(signature = (path, geometry, calibration, out, report, initial, level_s, frame_convention, options_json))]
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
        output: OutputOptions {
            frame_convention,
            output_rate_hz: None,
            display_rate_hz: Some(DEFAULT_DISPLAY_RATE_HZ),
        },
    };
    let input = path.display().to_string();
    let run = py.detach(|| -> Result<(Vec<f64>, String, Vec<String>), PipelineError> {
        let log = files.open_log()?;
        let mut notes = Vec::new();
        let start = initial_of(&initial, level_s, &files, log.truth.is_some(), &mut config.earth, &mut notes)?;
        let mut rows = Vec::new();
        let mut collect = |s: &Solved<'_>| {
            rows.extend_from_slice(&timeseries_values(s));
            Ok(())
        };
        let summary = replay_log_into(&config, &files, log, start, &[], |_| {}, &mut collect)?;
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
