//! The gyro-based strapdown chain on IMU arrays (pyins-style data).

use crate::arrays::{matrix, rows};
use crate::{ConfigError, py_err};
use abins_attitude::{IncrementAlgorithm, IncrementSample, RateAlgorithm, RateSample};
use abins_navigation::{EarthModel, ImuInput};
use abins_pipeline::InitialValues;
use abins_pipeline::strapdown::ImuChain;
use abins_replay::{ImuRecord, nav_row};
use nalgebra::Vector3;
use numpy::{PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;

/// The CLI's spelling of an increment algorithm.
fn increment_algorithm(name: &str) -> PyResult<IncrementAlgorithm> {
    Ok(match name {
        "one-sample" => IncrementAlgorithm::OneSample,
        "two-sample" => IncrementAlgorithm::TwoSample,
        "three-sample" => IncrementAlgorithm::ThreeSample,
        other => {
            return Err(ConfigError::new_err(format!(
                "increment_algorithm {other:?}: one of \"one-sample\", \"two-sample\", \"three-sample\""
            )));
        }
    })
}

/// The core of `abins.strapdown`: rows of `time_s` (N,), `a` and `b` (N, 3)
/// (rates: gyro rad/s and accel m/s²; increments: Δθ rad and Δv m/s, body
/// axes), from `initial` = (lat deg, lon deg, alt m, VN, VE, VD m/s, roll,
/// pitch, heading deg); returns (N, 10) rows in `NAV_COLUMNS` order, as
/// `abins strapdown -o NAV.csv` writes them.
#[pyfunction]
#[pyo3(signature = (time_s, a, b, increments, initial, earth_json, rate_algorithm, increment_algorithm))]
#[allow(clippy::too_many_arguments)]
pub fn strapdown_arrays<'py>(
    py: Python<'py>,
    time_s: PyReadonlyArray1<'py, f64>,
    a: PyReadonlyArray2<'py, f64>,
    b: PyReadonlyArray2<'py, f64>,
    increments: bool,
    initial: [f64; 9],
    earth_json: &str,
    rate_algorithm: &str,
    increment_algorithm: &str,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let t = time_s.as_slice().map_err(|_| ConfigError::new_err("time: not contiguous"))?;
    let (a, n, _) = rows("rates or increments (gyro_* / theta_*)", &a, Some(3))?;
    let (b, m, _) = rows("specific force or increments (accel_* / dv_*)", &b, Some(3))?;
    if n != t.len() || m != t.len() {
        return Err(ConfigError::new_err(format!("{} times, {n} and {m} rows of IMU data", t.len())));
    }
    if n == 0 {
        return Err(ConfigError::new_err("the IMU data has no rows"));
    }
    let earth: EarthModel =
        serde_json::from_str(earth_json).map_err(|e| ConfigError::new_err(format!("earth: {e}")))?;
    let input = if increments {
        ImuInput::Increments(self::increment_algorithm(increment_algorithm)?)
    } else {
        let r: RateAlgorithm =
            serde_json::from_value(serde_json::Value::String(rate_algorithm.to_owned())).map_err(|_| {
                ConfigError::new_err(format!("rate_algorithm {rate_algorithm:?}: one of \"linear\", \"quadratic\""))
            })?;
        ImuInput::Rates(r)
    };
    let [lat, lon, alt, vn, ve, vd, roll, pitch, heading] = initial.map(Some);
    let values = InitialValues {
        lat_deg: lat,
        lon_deg: lon,
        alt_m: alt,
        roll_deg: roll,
        pitch_deg: pitch,
        heading_deg: heading,
        vn_mps: vn,
        ve_mps: ve,
        vd_mps: vd,
    };
    let start = values.resolve(false).map_err(py_err)?.0.state(0.0);
    let (a, b): (&[f64], &[f64]) = (&a, &b);
    let out = py
        .detach(|| -> Result<Vec<f64>, abins_pipeline::PipelineError> {
            let mut chain = ImuChain::try_new(start, t[0], earth, input)?;
            let mut out = Vec::with_capacity(10 * n);
            for k in 0..n {
                let (x, y) = (Vector3::from_column_slice(&a[3 * k..]), Vector3::from_column_slice(&b[3 * k..]));
                let record = if increments {
                    ImuRecord::Increment(IncrementSample { time_s: t[k], dtheta_b: x, dv_b: y })
                } else {
                    ImuRecord::Rate(RateSample { time_s: t[k], omega_ib_b: x, f_b: y })
                };
                out.extend_from_slice(&nav_row(chain.push(&record)?.0));
            }
            Ok(out)
        })
        .map_err(py_err)?;
    Ok(matrix(py, out, 10))
}
